"""Zero-momentum simulator of the free-flying robot under a velocity law (symbolic/MATH.md section 6).

State x = [q; phi]: base attitude quaternion q = [w, x, y, z] (base -> inertial) and the
joint angles. One evaluation of a law gives phidot and the base angular velocity
w0 = -Ht_w^{-1} Ht_wphi phidot (eq. 2, zero momentum, inertial frame); the quaternion
follows from w0 by qdot = 1/2 [0; w0] (x) q (Hamilton product, w0 in the inertial frame).
The base position is not integrated: the system centroid is fixed, so
r_0 = r_g - r_0g(q, phi) with r_g = r_0g(q(0), phi(0)) (then r_0(0) = 0), and the
end-effector path is p_e_abs = r_0 + p_e.

Integration: classical fixed-step RK4 on (q, phi). The law is evaluated at the stage
quaternion normalized as the C API does (q * (1/sqrt(|q|^2)); the CasADi back end repeats
that arithmetic symbolically), and q is renormalized after every step: the exact flow
keeps |q| = 1, RK4 does not, and the drift would otherwise enter R_0.

Stop rules (harness/paper/CLAIMS.md): end-effector speed |J phidot| below STALL_RATIO of its
initial value ("stalled"), joint speed |phidot| above UNSTABLE_SPEED rad/s or a non-finite
rate ("unstable"), or the time limit ("time limit"). A stall or instability is located
inside the step where it happens by bisection on the step length, so the reported stop
(time, distance, det(A) there) converges with the step like the rest of the trajectory.

Two back ends with one interface (``make_backend``): ``casadi`` (the named
``casadi.Function`` objects of ``symbolic.functions``, composed symbolically into one RK4
step Function that ``mapaccum`` repeats ``CHUNK`` times per call), and ``c`` (the
generated C through its Python API, harness.clib: one call per RK4 stage, and per chunk
one batch call of each diagnostic function over the chunk's states). Both
integrate the same arithmetic; their trajectories agree to 1e-9.

Null-vector reading (symbolic/MATH.md section 5, open question): ``variant="cofactor"`` is the
project's sc_nullspace (eq. 13 with the cofactor vector n). ``variant="unit"`` uses the
unit null vector u = n/|n|: with c_u = Ht_wphi u, eq. (13) becomes
phidot = x - u sbar_u c_u^T Ht_wphi x, sbar_u = 1/max(c_u^T c_u, eps), x = l J^T adj(A) S;
since u c_u^T = n c^T/|n|^2 and |n|^2 = det(A) this is
phidot = x - n (c^T Ht_wphi x) / max(c^T c, eps det(A)), evaluated without forming n/|n|.
It is bounded (|n| |c| <= |Ht_wphi| det(A), so the correction is at most |Ht_wphi|^2 |x|/eps)
but it is 0/0 at a kinematic singularity, where it is discontinuous: not singularity-safe,
so it exists only here (CasADi back end), not in the generated C.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from sc_teleop.codegen.spec import Status
from sc_teleop.harness.bisection import bisect
from sc_teleop.harness.clib import Library, load_library
from sc_teleop.symbolic.defaults import DEFAULT_DT, ELL_PAPER
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import LAW_PARAM, has_nullspace
from sc_teleop.symbolic.model import Model

#: the paper's command (SIMULATION STUDY): S = [-1/sqrt2, 0, -1/sqrt2, 0, 0, 0], l = 3, eps = 0.01
S_PAPER = (-1.0 / math.sqrt(2.0), 0.0, -1.0 / math.sqrt(2.0), 0.0, 0.0, 0.0)
EPS_PAPER = LAW_PARAM["sc_nullspace"]
PHI1 = (0.0, -math.pi / 2, 0.0, math.pi / 2, 0.0, math.pi / 2, 0.0)
PHI2 = (1.3328, -2.0443, -0.7994, 1.4801, -1.3123, 1.029, -0.7661)

STALL_RATIO = 1e-6
UNSTABLE_SPEED = 100.0
#: RK4 steps per CasADi call (mapaccum); the stop rules are checked after each call
CHUNK = 250
VARIANTS = ("cofactor", "unit")


def diag_layout(n: int) -> tuple[tuple[str, int], ...]:
    """Diagnostics evaluated at every saved state of an n-joint model, in column order
    (c^T c is 0 where the cofactor vector does not exist: symbolic.laws.has_nullspace)."""
    return (("phidot", n), ("w0", 3), ("p_e", 3), ("r_0g", 3), ("det_A", 1), ("cTc", 1), ("v_e", 6))


def diag_columns(n: int) -> list[str]:
    return [f"{name}{k + 1}" if size > 1 else name for name, size in diag_layout(n) for k in range(size)]


STOP_STALLED, STOP_UNSTABLE, STOP_TIME = "stalled", "unstable", "time limit"


class SimulationError(RuntimeError):
    """The simulator cannot run as asked (missing or mismatched C library, bad option)."""


@dataclass(frozen=True)
class RunSpec:
    """One simulated run: a law, an initial configuration and the command."""

    name: str
    law: str
    phi0: tuple
    t_max: float
    S: tuple = S_PAPER
    ell: float = ELL_PAPER
    param: float = 0.0
    variant: str = "cofactor"
    title: str = ""
    #: the run's RK4 step is step_scale times the simulator's dt (finer for the non-SC laws)
    step_scale: float = 1.0


# ------------------------------------------------------------------------ quaternions

def quat_mul(p: Any, q: Any) -> list[Any]:
    """Hamilton product p (x) q of [w, x, y, z] quaternions (numpy or CasADi)."""
    pw, px, py, pz = p[0], p[1], p[2], p[3]
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    return [
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ]


def quat_rate(w0: Any, q: Any) -> list[Any]:
    """qdot = 1/2 [0; w0] (x) q, w0 the angular velocity in the inertial frame."""
    return [0.5 * v for v in quat_mul([0.0, w0[0], w0[1], w0[2]], q)]


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """log(R_0) as an axis-angle vector [rad] for rows of unit quaternions (angle in [0, pi])."""
    q = np.atleast_2d(np.asarray(q, float))
    q = np.where(q[:, :1] < 0.0, -q, q)
    v = q[:, 1:]
    s = np.linalg.norm(v, axis=1)
    ang = 2.0 * np.arctan2(s, q[:, 0])
    # angle/sin(angle/2) -> 2 as the angle -> 0 (series keeps full precision near 0)
    k = np.where(s > 1e-8, ang / np.maximum(s, 1e-300), 2.0 + s * s / 3.0)
    return v * k[:, None]


def wrap(a: Any) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def rk4_step(rates: Callable[[Any], tuple[Any, ...]], x: Any, h: Any) -> tuple[Any, tuple[Any, ...]]:
    """One classical RK4 step of xdot = f(x), f(x) = rates(x)[0], numpy or CasADi alike:
    (x + h/6 (k1 + 2 k2 + 2 k3 + k4), the rest of rates(x) at the step's start)."""
    k1, *start = rates(x)
    k2 = rates(x + (h / 2) * k1)[0]
    k3 = rates(x + (h / 2) * k2)[0]
    k4 = rates(x + h * k3)[0]
    return x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4), tuple(start)


# ------------------------------------------------------------------------ back ends

def unit_variant_law(builder: Builder, fns: dict[str, ca.Function]) -> ca.Function:
    """sc_nullspace with the unit null vector n/|n| (module docstring; symbolic/MATH.md section 5)."""
    s = builder.sym
    q, phi, S, ell, eps = s.quat, s.phi, s.S, s.ell, s.param
    x, _ = fns["sc_pinv"](q, phi, S, ell, eps)
    det_A, _, n_cof, c, cTc = fns["closed_forms"](q, phi)
    _, _, Ht_w, Ht_wphi = fns["momentum"](q, phi)
    den = ca.fmax(ca.fmax(cTc, eps * det_A), 1e-300)     # 1e-300: 0/0 -> 0 at rank J < 6
    phidot = x - n_cof * (ca.dot(c, ca.mtimes(Ht_wphi, x)) / den)
    w0 = -ca.solve(Ht_w, ca.mtimes(Ht_wphi, phidot))
    return ca.Function("sc_nullspace_unit", [q, phi, S, ell, eps], [phidot, w0],
                       ["quat", "phi", "S", "ell", "param"], ["phidot", "w0"])


class CasadiBackend:
    """RK4 steps and diagnostics as CasADi Functions built from the public functions."""

    name = "casadi"

    def __init__(self, model: Model, law: str, variant: str = "cofactor", builder: Builder | None = None):
        if variant not in VARIANTS:
            raise SimulationError(f"unknown variant {variant!r} (known: {', '.join(VARIANTS)})")
        if variant == "unit" and law != "sc_nullspace":
            raise SimulationError("the unit null-vector variant exists for sc_nullspace only")
        b = builder if builder is not None else Builder(model)
        fns = b.functions()
        n = model.n
        self.n = n
        f = unit_variant_law(b, fns) if variant == "unit" else fns[law]
        x = ca.SX.sym("x", 4 + n)
        h, S, ell, par = ca.SX.sym("h"), ca.SX.sym("S", 6), ca.SX.sym("ell"), ca.SX.sym("param")

        def rates(xs: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
            qs, ps = xs[:4], xs[4:]
            qn = qs * (1.0 / ca.sqrt(qs[0] * qs[0] + qs[1] * qs[1] + qs[2] * qs[2] + qs[3] * qs[3]))
            pd, w0 = f(qn, ps, S, ell, par)
            return ca.vertcat(*quat_rate(w0, qs), pd), pd, w0, qn

        xn, (pd1, w01, q1n) = rk4_step(rates, x, h)
        qn = xn[:4] * (1.0 / ca.sqrt(xn[0] * xn[0] + xn[1] * xn[1] + xn[2] * xn[2] + xn[3] * xn[3]))
        xn = ca.vertcat(qn, xn[4:])
        # diagnostics of the state x (start of the step), in diag_layout(n) order
        p_e, _, r_0g = fns["kinematics"](q1n, x[4:])
        cf = fns["closed_forms"](q1n, x[4:])
        det_A, cTc = (cf[0], cf[4]) if has_nullspace(n) else (cf[0], ca.SX(0.0))
        J = fns["gjacobian"](q1n, x[4:])
        diag = ca.vertcat(pd1, w01, p_e, r_0g, det_A, cTc, ca.mtimes(J, pd1))
        opts = {"cse": True}
        self.step = ca.Function("rk4_step", [x, h, S, ell, par], [xn, diag],
                                ["x", "h", "S", "ell", "param"], ["x_next", "diag"], opts)
        self._acc: dict[int, ca.Function] = {}

    def steps(self, x0: np.ndarray, h: float, k: int, spec: RunSpec) -> tuple[np.ndarray, np.ndarray]:
        """k RK4 steps from x0: (states x_1..x_k as k x (4+n), diagnostics of x_0..x_{k-1})."""
        if k not in self._acc:
            self._acc[k] = self.step.mapaccum(f"rk4_{k}", k)
        X, D = self._acc[k](x0, h, ca.DM(spec.S), spec.ell, spec.param)
        return np.array(X).T, np.array(D).T

    def diag(self, x: np.ndarray, spec: RunSpec) -> np.ndarray:
        return np.array(self.step(x, 0.0, ca.DM(spec.S), spec.ell, spec.param)[1]).ravel()


class CBackend:
    """The generated C in the loop: every law evaluation is one call into libsct_shared
    through the Python API (harness.clib), with preallocated buffers (``Library.evaluator``);
    the diagnostics of a chunk's states are one batch call of each diagnostic function."""

    name = "c"

    def __init__(self, model: Model, law: str, variant: str = "cofactor", lib: Library | None = None):
        if variant != "cofactor":
            raise SimulationError(f"variant {variant!r} is not in the generated C (CasADi back end only)")
        lib = lib if lib is not None else load_library(model=model)
        if lib.precision != "double" or lib.model_sha256 != model.sha256:
            raise SimulationError(f"{lib.path}: a {lib.precision} library of model sha256 {lib.model_sha256[:16]}, "
                                  f"the simulator needs double of {model.path} ({model.sha256[:16]})")
        self.n = model.n
        self.law = law
        self._lib = lib
        # inputs of every function start with [quat; phi] = the state x
        self._law = lib.evaluator(law)
        self._pd, self._w0 = self._law.outputs["phidot"], self._law.outputs["w0"]

    def _set_command(self, spec: RunSpec) -> None:
        ins = self._law.inputs
        ins["S"][:] = spec.S
        ins["ell"][0] = spec.ell
        ins["param"][0] = spec.param

    def _rates(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ev = self._law
        ev.inp[:4 + self.n] = x
        if ev() != Status.SCT_OK:      # SCT_E_SINGULAR (a non-SC law at a singularity): not finite
            return np.full(4 + self.n, np.nan), np.full(self.n, np.nan), np.full(3, np.nan)
        pd, w0 = self._pd.copy(), self._w0.copy()
        return np.array(quat_rate(w0, x[:4]) + list(pd)), pd, w0

    def _step(self, x: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xn, (pd1, w01) = rk4_step(self._rates, x, h)
        q = xn[:4]
        xn[:4] = q * (1.0 / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]))
        return xn, pd1, w01

    def _diag(self, xs: np.ndarray, PD: np.ndarray, W0: np.ndarray) -> np.ndarray:
        """The diagnostics (diag_layout) of the states ``xs`` (rows) with their phidot and w0:
        one batch call of each diagnostic function over the rows (the batch entries give the
        per-call functions' values bit for bit), J phidot row by row."""
        quat, phi = xs[:, :4], xs[:, 4:]
        kin = self._lib.call("kinematics", quat=quat, phi=phi)
        cf = self._lib.call("closed_forms", quat=quat, phi=phi)
        J = self._lib.call("gjacobian", quat=quat, phi=phi)["J"]
        k = xs.shape[0]
        cTc = cf["cTc"].reshape(k, 1) if "cTc" in cf else np.zeros((k, 1))   # the cofactor vector exists for n = 7 only
        Jpd = np.array([J[i] @ PD[i] for i in range(k)]).reshape(k, 6)
        return np.hstack([PD, W0, kin["p_e"].reshape(k, 3), kin["r_0g"].reshape(k, 3),
                          cf["det_A"].reshape(k, -1), cTc, Jpd])

    def steps(self, x0: np.ndarray, h: float, k: int, spec: RunSpec) -> tuple[np.ndarray, np.ndarray]:
        self._set_command(spec)
        X, XS = np.zeros((k, 4 + self.n)), np.zeros((k, 4 + self.n))
        PD, W0 = np.zeros((k, self.n)), np.zeros((k, 3))
        x = np.array(x0, float)
        for i in range(k):
            xn, PD[i], W0[i] = self._step(x, h)
            XS[i] = x
            X[i] = x = xn
        return X, self._diag(XS, PD, W0)

    def diag(self, x: np.ndarray, spec: RunSpec) -> np.ndarray:
        self._set_command(spec)
        x = np.asarray(x, float)
        _, pd, w0 = self._rates(x)
        return self._diag(x[None, :], pd[None, :], w0[None, :])[0]


#: a simulator back end (make_backend)
Backend = CasadiBackend | CBackend


def make_backend(name: str, model: Model, law: str, variant: str = "cofactor", **kw: Any) -> Backend:
    if name == "casadi":
        return CasadiBackend(model, law, variant, **kw)
    if name == "c":
        return CBackend(model, law, variant, **kw)
    raise SimulationError(f"unknown back end {name!r} (casadi or c)")


# ------------------------------------------------------------------------ trajectory

@dataclass
class Trajectory:
    """A simulated run: states and per-state diagnostics, and derived paper quantities."""

    spec: RunSpec
    dt: float
    backend: str
    t: np.ndarray
    x: np.ndarray            # [q; phi] per row
    d: np.ndarray            # diagnostics per row (diag_layout(n) order)
    stop: str
    extra: dict = field(default_factory=dict)

    def _col(self, name: str) -> np.ndarray:
        off = 0
        for nm, size in diag_layout(self.x.shape[1] - 4):
            if nm == name:
                return self.d[:, off] if size == 1 else self.d[:, off:off + size]
            off += size
        raise KeyError(name)

    @property
    def q(self) -> np.ndarray:
        return self.x[:, :4]

    @property
    def phi(self) -> np.ndarray:
        return self.x[:, 4:]

    @property
    def phidot(self) -> np.ndarray:
        return self._col("phidot")

    @property
    def w0(self) -> np.ndarray:
        return self._col("w0")

    @property
    def det_A(self) -> np.ndarray:
        return self._col("det_A")

    @property
    def cTc(self) -> np.ndarray:
        return self._col("cTc")

    @property
    def joint_speed(self) -> np.ndarray:
        return np.linalg.norm(self.phidot, axis=1)

    @property
    def ee_speed(self) -> np.ndarray:
        return np.linalg.norm(self._col("v_e"), axis=1)

    @property
    def r_0(self) -> np.ndarray:
        """Base centroid: r_0 = r_g - r_0g, r_g fixed with r_0(0) = 0."""
        r = self._col("r_0g")
        return r[0] - r

    @property
    def p_e(self) -> np.ndarray:
        """End-effector point in the inertial frame, p_e_abs = r_0 + p_e."""
        return self.r_0 + self._col("p_e")

    @property
    def rotvec(self) -> np.ndarray:
        return rotation_vector(self.q)

    @property
    def base_angle(self) -> np.ndarray:
        """Base rotation angle |log R_0| [rad]."""
        return np.linalg.norm(self.rotvec, axis=1)

    @property
    def direction(self) -> np.ndarray:
        v = np.asarray(self.spec.S[:3], float)
        return v / np.linalg.norm(v)

    @property
    def travel(self) -> np.ndarray:
        """End-effector travel along the commanded line [m]."""
        return (self.p_e - self.p_e[0]) @ self.direction

    @property
    def off_line(self) -> np.ndarray:
        """Distance of the end effector from the commanded line [m]."""
        dp = self.p_e - self.p_e[0]
        return np.linalg.norm(dp - np.outer(dp @ self.direction, self.direction), axis=1)

    #: what ``law_off_line`` measures (claims and runs print it)
    OFF_LINE_WHAT = "max distance from the line"

    @property
    def law_off_line(self) -> np.ndarray:
        """The distance from the commanded line that the law is answerable for: all of it in
        the zero-momentum simulator (the law's rates integrated by RK4); the closed loop
        takes out the set-up's share (harness/dynamics/engine.py, LoopTrajectory)."""
        return self.off_line

    def columns(self) -> tuple[list[str], np.ndarray]:
        """The CSV columns: t, phi, phidot, p_e (inertial), base rotation vector, det(A), c^T c,
        and the helpers travel, joint speed, end-effector speed, base angle, quaternion."""
        n = self.phi.shape[1]
        names = (["t"] + [f"phi{i + 1}" for i in range(n)] + [f"phidot{i + 1}" for i in range(n)]
                 + ["p_e_x", "p_e_y", "p_e_z", "rotvec_x", "rotvec_y", "rotvec_z", "det_A", "cTc",
                    "travel", "joint_speed", "ee_speed", "base_angle", "q_w", "q_x", "q_y", "q_z"])
        data = np.column_stack([self.t, self.phi, self.phidot, self.p_e, self.rotvec, self.det_A, self.cTc,
                                self.travel, self.joint_speed, self.ee_speed, self.base_angle, self.q])
        return names, data

    def write_csv(self, path: Path) -> None:
        names, data = self.columns()
        with open(path, "w", newline="") as fh:
            fh.write(f"# {self.spec.name}: law {self.spec.law} ({self.spec.variant}), dt {self.dt:g} s, "
                     f"back end {self.backend}, stop: {self.stop}. Units: s, rad, rad/s, m, rad, -, kg^2 m^4\n")
            w = csv.writer(fh)
            w.writerow(names)
            for row in data:
                w.writerow([f"{v:.12g}" for v in row])


# ------------------------------------------------------------------------ integrator

def _violation(d: np.ndarray, n: int, v0: float, first: bool) -> str | None:
    """The stop rule a state's diagnostics meet, if any (harness/paper/CLAIMS.md)."""
    if not np.all(np.isfinite(d)) or np.linalg.norm(d[:n]) > UNSTABLE_SPEED:
        return STOP_UNSTABLE
    if not first and np.linalg.norm(d[-6:]) < STALL_RATIO * v0:
        return STOP_STALLED
    return None


def simulate(model: Model, spec: RunSpec, dt: float = DEFAULT_DT, backend: str | Backend = "casadi",
             chunk: int = CHUNK, progress: Callable[[float], None] | None = None) -> Trajectory:
    """Integrate ``spec`` with RK4 of step ``dt`` until a stop rule fires (module docstring).

    ``backend`` is a back-end name or an instance from ``make_backend``."""
    if not (dt > 0 and math.isfinite(dt)):
        raise SimulationError(f"step must be positive, got {dt!r}")
    dt = dt * spec.step_scale
    be = make_backend(backend, model, spec.law, spec.variant) if isinstance(backend, str) else backend
    n = model.n
    x = np.concatenate([[1.0, 0.0, 0.0, 0.0], np.asarray(spec.phi0, float)])
    v0 = float(np.linalg.norm(be.diag(x, spec)[-6:]))
    Xs, Ds, Ts = [x[None, :]], [], [np.zeros(1)]        # chunks: states, their diagnostics, times
    done, x_last, t_last = 0, x, 0.0                     # states after the first, the last state and its time
    n_total = max(1, int(math.ceil(spec.t_max / dt - 1e-9)))
    stop = STOP_TIME
    while done < n_total:
        k = min(chunk, n_total - done)
        Xc, Dc = be.steps(x_last, dt, k, spec)      # Dc[i]: diagnostics of state done + i
        hit = _first_violation(Dc, n, v0, done == 0)
        if hit is None:
            Tc = t_last + dt * np.arange(1, k + 1)
            Xs.append(Xc)
            Ds.append(Dc)
            Ts.append(Tc)
            done, x_last, t_last = done + k, Xc[-1], Tc[-1]
            if progress:
                progress(t_last)
            continue
        i, stop = hit
        j = done + i                                # first state that meets the rule
        if j == 0:                                  # unstable at the start: nothing to refine
            return Trajectory(spec=spec, dt=dt, backend=be.name, t=np.zeros(1), x=x[None, :], d=Dc[:1], stop=stop)
        X = np.concatenate([*Xs, Xc[:i]])[:j]
        D = np.concatenate([*Ds, Dc[:i]])[:j]
        T = np.concatenate([*Ts, t_last + dt * np.arange(1, i + 1)])[:j]
        xr, dr, hr = _refine(be, spec, X[-1], dt, stop, v0, n)
        X, D, T = np.vstack([X, xr]), np.vstack([D, dr]), np.append(T, T[-1] + hr)
        return Trajectory(spec=spec, dt=dt, backend=be.name, t=T, x=X, d=D, stop=stop)
    D = np.concatenate([*Ds, be.diag(x_last, spec)[None, :]])
    return Trajectory(spec=spec, dt=dt, backend=be.name, t=np.concatenate(Ts), x=np.concatenate(Xs), d=D, stop=stop)


def _first_violation(D: np.ndarray, n: int, v0: float, first: bool) -> tuple[int, str] | None:
    """(the first row of the diagnostics ``D`` of consecutive states that meets a stop rule,
    the rule), None if none does; ``first``: row 0 is the start state (no stall rule there).
    Rows clear of both rules by a relative margin of 1e-9 are screened out together; every
    other row is judged by ``_violation`` in order, so the answer is ``_violation``'s."""
    with np.errstate(over="ignore", invalid="ignore"):
        speed = np.linalg.norm(D[:, :n], axis=1)
        hand = np.linalg.norm(D[:, -6:], axis=1)
        clear = np.isfinite(D).all(axis=1) & (speed < UNSTABLE_SPEED * (1 - 1e-9)) & (hand > STALL_RATIO * v0 * (1 + 1e-9))
    for i in np.flatnonzero(~clear):
        if r := _violation(D[i], n, v0, first and i == 0):
            return int(i), r
    return None


def _refine(be: Backend, spec: RunSpec, x_prev: np.ndarray, h: float, reason: str, v0: float, n: int,
            iters: int = 48) -> tuple[np.ndarray, np.ndarray, float]:
    """Step length h* in (0, h] at which the stop rule ``reason`` is met exactly (bisection on
    log(|phidot|/UNSTABLE_SPEED) or log(|v_e|/(STALL_RATIO v0)))."""

    def g(hh: float) -> tuple[np.ndarray, np.ndarray, float]:
        xn = be.steps(x_prev, hh, 1, spec)[0][0]
        dn = be.diag(xn, spec)
        if not np.all(np.isfinite(dn)):
            return xn, dn, np.inf if reason == STOP_UNSTABLE else -np.inf
        if reason == STOP_UNSTABLE:
            return xn, dn, math.log(max(float(np.linalg.norm(dn[:n])), 1e-300) / UNSTABLE_SPEED)
        return xn, dn, math.log(STALL_RATIO * v0 / max(float(np.linalg.norm(dn[-6:])), 1e-300))

    _, hi = bisect(lambda hh: g(hh)[2] < 0, 0.0, h, iters)
    xn, dn, _ = g(hi)
    return xn, dn, hi
