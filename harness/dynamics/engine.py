"""The generated laws in a closed loop around MuJoCo's free-floating multibody dynamics.

MuJoCo integrates the robot of ``mjcf`` (free base, no gravity, no contact); the operator
loop's step of the generated C (``sct_loop_step``, harness/c/sct_loop.h, through
``clib.LoopStep``: the law, rate scaling to the model's limits, the joint-limit and
singular-law safe stops, the same C as teleop_loop and the console) runs at the control
rate on MuJoCo's sensed state; a joint servo makes the joints follow its rates.

One control period T (default DEFAULT_DT = 0.01 s, 100 Hz; a run's ``step_scale`` shortens
it as for the kinematic simulator, never below one physics step):

0. start: phi0, base at the origin with attitude E; the joints at the law's rate at phi0 and
   the base at the velocity of zero momentum (``start="moving"``, the kinematic simulator's
   initial state, so a comparison isolates dynamics, sampling and servo), or all at rest;
1. sense: base quaternion qpos[3:7] (base -> inertial, w first, the API's quat) and the
   joint angles qpos[7:], plus optional Gaussian noise on the angles (fixed seed);
2. command: the loop step from the sensed state predicts, by RK4 of the zero-momentum
   model (symbolic/MATH.md section 6), the joint angles phi_next at the period's end; the
   servo is commanded the period's mean rate (phi_next - phi) / T (``command="predicted"``)
   or the law's rate at the sample instant (``command="sampled"``); with a ``delay`` of d
   control periods (to the physics step) a command reaches the servo d periods after its
   sample (``delay=1``: the command of the previous sample over the whole period);
3. act: over the period, at every physics step, the servo's joint torques (the period's
   physics steps, the servo and the sensing are one call of the plant's C,
   harness/dynamics/plant.py).

The servo (``servo="torque"``, the default) is computed torque: the joint torques tau that
give joint accelerations a = K_v e + K_i z with the base free, e = phidot_cmd - phidot the
rate error and z its integral (a PI velocity loop, K_i = K_v^2 / 4 critically damped: a
joint's dry friction, which a proportional servo meets only with a lasting rate error, is
overcome by the integral; z holds while the torque is clipped). From MuJoCo's
dense inertia M = [[M_bb, M_bm], [M_mb, M_mm]] and bias forces c = [c_b; c_m] (symbolic/
MATH.md section 2 for the partition), the base rows M_bb a_b + M_bm a + c_b = 0 give
tau = (M_mm - M_mb M_bb^-1 M_bm) a + c_m - M_mb M_bb^-1 c_b, applied by ``<motor>``
actuators and held over the physics step (a digital drive at the physics rate). Optional
torque limits clip tau. ``servo="velocity"`` uses MuJoCo's ``<velocity kv>`` actuators
instead (``kv`` in N m s/rad): the first, naive set-up.

Choices, measured by ``sc-teleop mujoco-report`` (harness/reports/mujoco.md, rrc7, run 2's
first 20 s unless said; the numbers are there): joint torques are internal, so the exact flow
conserves linear and angular momentum; what drifts is the integrator's error. MuJoCo's
first-order integrators (Euler, implicitfast, implicit) leave a drift of the linear
momentum orders of magnitude above RK4's with either servo (the numbers: the report); the velocity servos are stiff (kv / link inertia) and diverge
under explicit RK4 within the first period, so they need those integrators (the first,
naive set-up, whose hand ends millimetres off its line). Computed torque is not stiff:
explicit RK4 at the 1 ms physics step keeps the momentum to rounding. The hand's distance
from its line then falls with the servo's lag, about 1/K_v; DEFAULT_GAIN = 1000 1/s is
K_v h = 1, half the held proportional torque's stability bound (K_v h < 2), and
DEFAULT_INTEGRAL critically damps the PI loop. Commanding the loop step's predicted mean
rate instead of the sampled rate removes the hold's error (run 3's fast start most); a
1 kHz control rate helps only the sampled command.

The result is a ``LoopTrajectory``: a ``simulate.Trajectory`` sampled at the control
instants (so claims and figures read it like the kinematic simulator's) whose diagnostics
hold MuJoCo's achieved joint rates, base angular velocity (inertial frame), hand position
and velocity, with det(A) and c^T c of the generated C at the true state, and besides them
the commanded rates, the base position and the system's linear momentum and angular
momentum about its centroid. Stop rules as the kinematic simulator's (CLAIMS.md): the
commanded hand speed |J phidot_cmd| below STALL_RATIO of its first value ("stalled"), a
commanded joint speed above UNSTABLE_SPEED or not finite, or MuJoCo's integration diverging
("unstable"), the time limit; and
the loop step's own stops (a law error: "safe stop"; a joint leaving its range: "joint
limit"; rates beyond 1/SCT_LOOP_MIN_SCALE of the limits: "rate stall").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sc_teleop.codegen.spec import Status
from sc_teleop.harness.clib import (
    LOOP_JOINT_LIMIT,
    LOOP_SAFE_STOP,
    LOOP_STALLED,
    Library,
    LoopStep,
    load_library,
)
from sc_teleop.harness.dynamics.backend import mujoco
from sc_teleop.harness.dynamics.mjcf import INTEGRATORS, KV_DEFAULT, mjcf
from sc_teleop.harness.dynamics.plant import PLANT_DIVERGED, MujocoPlant
from sc_teleop.harness.paper.simulate import (
    STALL_RATIO,
    STOP_STALLED,
    STOP_TIME,
    STOP_UNSTABLE,
    UNSTABLE_SPEED,
    RunSpec,
    Trajectory,
    diag_columns,
)
from sc_teleop.symbolic.defaults import DEFAULT_DT
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.laws import has_nullspace
from sc_teleop.symbolic.model import Model

#: the engines a run can use: the zero-momentum kinematic simulator or this closed loop
ENGINES = ("kinematic", "mujoco")
#: the joint servos (module docstring)
SERVOS = ("torque", "velocity")
#: what the servo is commanded: the loop step's predicted mean rate over the period, or the law's sampled rate
COMMANDS = ("predicted", "sampled")
#: how a run starts: moving as the law commands at phi0 (the kinematic simulator's start), or at rest
STARTS = ("moving", "rest")
#: MuJoCo's physics step [s]
PHYSICS_STEP = 0.001
#: the computed-torque servo's gain K_v [1/s]; with the torque held over the physics step h a
#: proportional servo multiplies the joint rate error by 1 - K_v h per step: stable for K_v h < 2
#: (``servo_radius``; 1/h: the error is gone after one step)
DEFAULT_GAIN = 1000.0
#: the servo's integral gain K_i [1/s^2] (a = K_v e + K_i z, z the integral of the rate error e):
#: K_v^2 / 4, the critically damped PI loop (s^2 + K_v s + K_i = (s + K_v / 2)^2); with the torque
#: held over h = 1 ms its error map has the double eigenvalue 1 - K_v h / 2 = 0.5 (``servo_radius``)
DEFAULT_INTEGRAL = DEFAULT_GAIN ** 2 / 4.0
#: the loop step's stops, as a run's stop reason
STOP_SAFE, STOP_JOINT_LIMIT, STOP_RATE_STALL = "safe stop", "joint limit", "rate stall"
_LOOP_STOPS = {LOOP_SAFE_STOP: STOP_SAFE, LOOP_JOINT_LIMIT: STOP_JOINT_LIMIT, LOOP_STALLED: STOP_RATE_STALL}


def servo_radius(gain: float, integral: float, h: float) -> float:
    """The spectral radius of the held-torque PI servo's error map over one physics step h:
    e' = e - h (K_v e + K_i z), z' = z + h e (a radius below 1: the servo is stable); without
    the integral (K_i = 0) the map of e alone, 1 - h K_v."""
    if integral == 0.0:
        return abs(1.0 - h * gain)
    A = np.array([[1.0 - h * gain, -h * integral], [h, 1.0]])
    return float(np.abs(np.linalg.eigvals(A)).max())


@dataclass(frozen=True)
class LoopSetup:
    """How the closed loop runs (module docstring)."""

    control_rate: float = 1.0 / DEFAULT_DT
    physics_step: float = PHYSICS_STEP
    integrator: str = "RK4"
    servo: str = "torque"
    gain: float = DEFAULT_GAIN           # computed torque's K_v [1/s]
    integral: float = DEFAULT_INTEGRAL   # computed torque's K_i [1/s^2] (0: a proportional servo)
    kv: float = KV_DEFAULT               # velocity actuators' kv [N m s/rad]
    command: str = "predicted"
    delay: float = 0.0                   # control periods from sample to command (physics-step resolution)
    noise: float = 0.0                   # std of the sensed joint angles [rad]
    seed: int = 0
    limits: bool = False                 # the model's rate and angle limits in the loop step
    start: str = "moving"                # the joints at the law's first rate (zero momentum), or at rest
    torque_limit: float = math.inf       # |tau_i| clip [N m]

    def check(self) -> None:
        """A ``UsageError`` naming the first option that cannot be run."""
        positive = {"--control-rate": self.control_rate, "--physics-step": self.physics_step,
                    "--servo-gain": self.gain, "--kv": self.kv, "--torque-limit": self.torque_limit}
        for name, v in positive.items():
            if not (v > 0) or (math.isinf(v) and name != "--torque-limit") or math.isnan(v):
                raise UsageError(f"{name} must be a positive number, got {v}")
        for option, choice, known in (("--servo", self.servo, SERVOS), ("--command", self.command, COMMANDS),
                                      ("--start", self.start, STARTS), ("--integrator", self.integrator, INTEGRATORS)):
            if choice not in known:
                raise UsageError(f"{option} must be one of {', '.join(known)}, got {choice!r}")
        if not (self.integral >= 0 and math.isfinite(self.integral)):
            raise UsageError(f"--servo-integral must be a number >= 0 [1/s^2], got {self.integral}")
        if self.servo == "torque" and not servo_radius(self.gain, self.integral, self.physics_step) < 1.0:
            raise UsageError(f"--servo-gain {self.gain:g} with --servo-integral {self.integral:g} at --physics-step "
                             f"{self.physics_step:g}: the held torque's servo is unstable (its error map's "
                             f"spectral radius is {servo_radius(self.gain, self.integral, self.physics_step):.3g} >= 1)")
        if not (self.delay >= 0 and math.isfinite(self.delay)):
            raise UsageError(f"--delay must be a number of control periods >= 0, got {self.delay}")
        if not (self.noise >= 0 and math.isfinite(self.noise)):
            raise UsageError(f"--noise must be a standard deviation >= 0 [rad], got {self.noise}")
        if 1.0 / self.control_rate < self.physics_step * (1 - 1e-9):
            raise UsageError(f"the control period 1/{self.control_rate:g} s is shorter than the physics step "
                             f"{self.physics_step:g} s")

    def substeps(self, step_scale: float = 1.0) -> int:
        """Physics steps per control period (the run's step_scale shortens the period)."""
        return max(1, round(step_scale / (self.control_rate * self.physics_step)))

    def describe(self) -> str:
        servo = (f"computed torque K_v {self.gain:g} 1/s, K_i {self.integral:g} 1/s^2" if self.servo == "torque"
                 else f"velocity actuators kv {self.kv:g} N m s/rad")
        extra = [f"delay {self.delay:g} period" if self.delay else "", f"noise {self.noise:g} rad" if self.noise else "",
                 "model limits" if self.limits else "", "start at rest" if self.start == "rest" else "",
                 f"torque limit {self.torque_limit:g} N m" if math.isfinite(self.torque_limit) else ""]
        return (f"MuJoCo {self.integrator} {self.physics_step:g} s, control {self.control_rate:g} Hz ({self.command} "
                f"rate), {servo}" + "".join(f", {e}" for e in extra if e))


@dataclass
class LoopTrajectory(Trajectory):
    """A closed-loop run (module docstring): the Trajectory's rows at the control instants
    with MuJoCo's base position, commanded rates and momentum beside them."""

    base: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))          # r_0, inertial [m]
    phidot_cmd: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))    # applied over [t_k, t_k+1)
    linear_momentum: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))   # [kg m/s]
    angular_momentum: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # about the centroid [kg m^2/s]
    rate_peak: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))   # max |phidot_i| over [t_k, t_k+1)
    torque_peak: np.ndarray = field(default_factory=lambda: np.zeros(0))      # max |tau_i| over the run [N m]
    setup_off_line: np.ndarray = field(default_factory=lambda: np.zeros(0))   # E(t_k) [m] (``setup_error``)
    total_mass: float = 0.0
    law_calls: int = 0
    wall: float = 0.0

    #: what ``law_off_line`` measures (claims and runs print it)
    OFF_LINE_WHAT = "max distance from the line beyond the set-up's error"

    @property
    def r_0(self) -> np.ndarray:
        """Base centroid as MuJoCo integrates it (r_0(0) = 0)."""
        return self.base - self.base[0]

    def columns(self) -> tuple[list[str], np.ndarray]:
        """The kinematic simulator's columns (phidot: MuJoCo's achieved rates), then the
        commanded rates, the base position and the momentum."""
        names, data = super().columns()
        n = self.phi.shape[1]
        names = names + [f"phidot_cmd{i + 1}" for i in range(n)] + ["r_0_x", "r_0_y", "r_0_z", "P_x", "P_y", "P_z",
                                                                   "L_x", "L_y", "L_z"]
        return names, np.column_stack([data, self.phidot_cmd, self.r_0, self.linear_momentum,
                                       self.angular_momentum])

    @property
    def hand_speed(self) -> np.ndarray:
        return np.linalg.norm(self._col("v_e")[:, :3], axis=1)

    @property
    def law_off_line(self) -> np.ndarray:
        """The hand's distance from the commanded line beyond the set-up's share of it,
        max(0, off_line - setup_off_line) at each control instant (``setup_error``): at most
        the distance the law's own motion over the periods puts between the hand and the line."""
        return np.maximum(self.off_line - self.setup_off_line, 0.0)

    @property
    def momentum_drift(self) -> float:
        """max_t |P(t) - P(0)| / (total mass x peak hand speed): the linear momentum the
        integrator made, relative to the run's scale; NaN for a run that stopped before its
        first period ended (nothing was integrated: not a perfect result)."""
        if len(self.t) < 2:
            return math.nan
        dp = np.linalg.norm(self.linear_momentum - self.linear_momentum[0], axis=1).max()
        return float(dp / max(self.total_mass * self.hand_speed.max(), 1e-300))


@dataclass(frozen=True)
class PlantSpec:
    """The spacecraft the loop drives, where it is not the law's model: a dispersed model
    (harness/campaign/dispersions.py), joint damping [N m s/rad] and dry friction [N m]
    (MuJoCo's ``damping`` and ``frictionloss``), the base's initial attitude (unit quaternion
    [w, x, y, z], base -> inertial). None: as the law's model, no damping or friction, E."""

    model: Model | None = None
    damping: np.ndarray | None = None
    friction: np.ndarray | None = None
    quat0: np.ndarray | None = None


def _plant(model: Model, setup: LoopSetup, spec: PlantSpec) -> MujocoPlant:
    """MuJoCo's model of the plant (``mjcf``) with its C period (harness/dynamics/plant.py)."""
    pm = spec.model if spec.model is not None else model
    acts = "torque" if setup.servo == "torque" else "velocity"
    xml = mjcf(pm, acts, setup.kv, setup.physics_step, setup.integrator, damping=spec.damping,
               frictionloss=spec.friction)
    return MujocoPlant(xml, pm.name, model.n, setup.servo, setup.gain, setup.integral, setup.torque_limit)


def _loop_step(lib: Library, model: Model, spec: RunSpec, period: float, limits: bool,
               use_float: bool = False) -> LoopStep:
    lim: dict[str, Any] = {"use_float": use_float}
    if limits:
        lim = {"phidot_max": np.where(np.isfinite(model.phidot_max), model.phidot_max, 1e300),
               "phi_min": model.phi_min, "phi_max": model.phi_max}
    return lib.loop_step(spec.law, period, spec.S, spec.ell, spec.param, **lim)


def closed_loop(model: Model, spec: RunSpec, setup: LoopSetup | None = None, lib: Library | None = None,
                progress: Callable[[float], None] | None = None, plant: PlantSpec | None = None,
                use_float: bool = False, wrap_step: Callable[[LoopStep], Any] | None = None) -> LoopTrajectory:
    """Run ``spec`` in the closed loop (module docstring) until a stop rule fires; the law is
    ``model``'s generated C (in float with ``use_float``), the plant ``plant`` (default:
    ``model`` itself). ``wrap_step``: what computes each control step in place of the host's
    loop step, made from it (the processor in the loop: harness/targets/pil.py); it answers
    ``step(quat, phi)`` with the loop state and holds ``phidot``, ``phi_next`` and
    ``law_status`` as LoopStep does."""
    setup = setup if setup is not None else LoopSetup()
    setup.check()
    if spec.variant != "cofactor":
        raise UsageError(f"variant {spec.variant!r} is not in the generated C: the MuJoCo engine runs the C")
    lib = lib if lib is not None else load_library(model=model)
    t_start = time.perf_counter()
    pspec = plant if plant is not None else PlantSpec()
    pl = _plant(model, setup, pspec)
    k_sub = setup.substeps(spec.step_scale)
    lag, k_switch = divmod(round(setup.delay * k_sub), k_sub)    # whole periods, then physics steps
    period = k_sub * setup.physics_step
    host_step = _loop_step(lib, model, spec, period, setup.limits, use_float)
    step = host_step if wrap_step is None else wrap_step(host_step)
    gj = lib.evaluator("gjacobian")
    rng = np.random.default_rng(setup.seed)
    n = model.n
    phi0 = np.asarray(spec.phi0, float)
    quat0 = np.array([1.0, 0.0, 0.0, 0.0]) if pspec.quat0 is None else np.asarray(pspec.quat0, float)
    step.step(quat0, phi0)
    moving = setup.start == "moving" and bool(np.all(np.isfinite(step.phidot)))
    phidot0 = step.phidot.copy() if moving else np.zeros(n)
    pl.reset(phi0, phidot0, quat0)
    sense, sl = pl.sense_buf, pl.slices
    n_total = max(1, int(math.ceil(spec.t_max / period - 1e-9)))
    states = np.empty((n_total + 1, sense.size))
    cmds = np.zeros((n_total + 1, n))
    peaks = np.zeros((n_total, n))
    issued: list[np.ndarray] = []      # the command computed at each sample
    sensed = np.empty((n_total, 4 + n))    # per period: the state the loop step saw, and its prediction
    predicted_x = np.empty((n_total, 4 + n))
    v0, stop, calls, k, advanced = None, STOP_TIME, 0, 0, 0
    quat, phi, J = sense[sl["quat"]], sense[sl["phi"]], gj.outputs["J"]
    q_in, phi_in = gj.inputs["quat"], gj.inputs["phi"]
    predicted = setup.command == "predicted"
    for k in range(n_total + 1):
        states[k] = sense
        if k == n_total:
            break
        phi_sensed = phi + (rng.normal(0.0, setup.noise, n) if setup.noise > 0 else 0.0)
        state = step.step(quat, phi_sensed)
        calls += 1
        if state in _LOOP_STOPS:
            stop = STOP_UNSTABLE if step.law_status == Status.SCT_E_SINGULAR else _LOOP_STOPS[state]
            break
        cmd = (step.phi_next - phi_sensed) / period if predicted else step.phidot.copy()
        q_in[:] = quat
        phi_in[:] = phi_sensed
        gj()
        v_cmd = _norm(J @ cmd)
        if not _norm(cmd) <= UNSTABLE_SPEED:          # also a command that is not finite
            stop = STOP_UNSTABLE
            cmds[k] = cmd
            break
        if v0 is None:
            v0 = v_cmd
        elif v_cmd < STALL_RATIO * v0:
            stop = STOP_STALLED
            cmds[k] = cmd
            break
        issued.append(cmd)
        # with a delay, the commands before the first sample are the start's rates
        old, new = (issued[j] if j >= 0 else phidot0 for j in (k - lag - 1, k - lag))
        cmds[k] = new
        sensed[k, :4], sensed[k, 4:] = quat, phi_sensed
        predicted_x[k, :4], predicted_x[k, 4:] = step.quat_next, step.phi_next
        if pl.period(old, new, k_switch, k_sub) == PLANT_DIVERGED:
            # MuJoCo resets its state on a bad acceleration: the run ends at the last state it had
            stop = STOP_UNSTABLE
            break
        peaks[k] = pl.peak
        advanced += 1
        if progress and k % 1000 == 0:
            progress((k + 1) * period)
    rows = k + 1
    X = states[:rows]
    col = {name: X[:, sl[name]] for name in sl}
    det_A, cTc = _measures(lib, n, col["quat"], col["phi"])
    d = np.column_stack([col["phidot"], col["w0"], col["hand"] - col["base"], col["com"] - col["base"], det_A, cTc,
                         col["v_e"]])
    tr = LoopTrajectory(spec=spec, dt=period, backend="mujoco", t=period * np.arange(rows),
                        x=np.column_stack([col["quat"], col["phi"]]), d=d, stop=stop, base=col["base"].copy(),
                        phidot_cmd=cmds[:rows].copy(), linear_momentum=col["P"].copy(),
                        angular_momentum=col["L"].copy(), total_mass=pl.total_mass, law_calls=calls,
                        rate_peak=peaks[:advanced].copy(), torque_peak=pl.torque_peak.copy())
    tr.setup_off_line = setup_error(lib, col["hand"] - col["com"], col["com"], sensed[:advanced],
                                    predicted_x[:advanced], tr.direction)
    assert tr.d.shape[1] == len(diag_columns(n))
    tr.wall = time.perf_counter() - t_start
    return tr


def setup_error(lib: Library, h: np.ndarray, com: np.ndarray, sensed: np.ndarray, predicted: np.ndarray,
                direction: np.ndarray) -> np.ndarray:
    """E(t_K), the share of the hand's distance from the commanded line (unit ``direction``)
    at each control instant t_K that the set-up made, not the law [m].

    With h_k the hand relative to the system centroid (MuJoCo's, at t_k), f(x) = p_e - r_0g the
    model's (the generated ``kinematics``), s_k the state the loop step saw at t_k and x_k its
    prediction of the state at t_k+1 (the zero-momentum model's RK4 under the law), the hand's
    motion splits exactly into the law's and the rest:

        p(t_K) - p(0) = sum_k<K [f(x_k) - f(s_k)] + sum_k<K e_k + (r_g(t_K) - r_g(0)),
        e_k = [h_k+1 - f(x_k)] + [f(s_k) - h_k]

    (the servo's tracking, the held command, the sensor noise, the delay, the model's
    agreement with MuJoCo: e_k; the integrator's momentum: the centroid's drift). The
    distance from the line is a seminorm (|P v|, P = E - d d^T), so by the triangle
    inequality off_line(t_K) <= |P sum_k<K [f(x_k) - f(s_k)]| + E(t_K) with

        E(t_K) = sum_k<K |P e_k| + |P (r_g(t_K) - r_g(0))|:

    a distance beyond E is the law's own motion leaving the line (``law_off_line``). ``h`` and
    ``com`` have a row per instant, ``sensed`` and ``predicted`` (quat, phi) a row per period."""
    K = len(predicted)
    P = np.eye(3) - np.outer(direction, direction)
    out = np.zeros(len(h))
    if K:
        f = {}
        for name, X in (("s", sensed), ("x", predicted)):
            r = lib.call("kinematics", np.ascontiguousarray(X[:, :4]), np.ascontiguousarray(X[:, 4:]))
            f[name] = np.asarray(r["p_e"], float).reshape(K, 3) - np.asarray(r["r_0g"], float).reshape(K, 3)
        e = (h[1:K + 1] - f["x"]) + (f["s"] - h[:K])
        out[1:K + 1] = np.cumsum(np.linalg.norm(e @ P, axis=1))
    out += np.linalg.norm((com - com[0]) @ P, axis=1)
    return out


def _norm(v: np.ndarray) -> float:
    """|v|_2 as numpy.linalg.norm computes a vector's (sqrt of v . v: the same bits), without its
    overhead in the loop."""
    return math.sqrt(float(v @ v))


def _measures(lib: Library, n: int, quat: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """det(A) and c^T c (zeros without a null space) of the generated C at the rows' states:
    one batch call of ``closed_forms`` (the per-call function's bits)."""
    r = lib.call("closed_forms", np.ascontiguousarray(quat), np.ascontiguousarray(phi))
    det_A = np.asarray(r["det_A"], dtype=float).reshape(-1)
    cTc = np.asarray(r["cTc"], dtype=float).reshape(-1) if has_nullspace(n) else np.zeros_like(det_A)
    return det_A, cTc


# --- the options of the commands that run an engine (reproduce, runs) --------------------------------

def add_options(p: Any) -> None:
    """``--engine`` and the closed loop's options (an argparse parser)."""
    d = LoopSetup()
    p.add_argument("--engine", choices=ENGINES, default="kinematic",
                   help="the zero-momentum kinematic simulator, or the generated C in a closed loop around MuJoCo's "
                        "free-floating dynamics (harness/dynamics/engine.py)")
    p.add_argument("--control-rate", type=float, default=d.control_rate,
                   help=f"mujoco: the loop step's rate [Hz] (default {d.control_rate:g})")
    p.add_argument("--physics-step", type=float, default=d.physics_step,
                   help=f"mujoco: MuJoCo's step [s] (default {d.physics_step:g})")
    p.add_argument("--integrator", choices=INTEGRATORS, default=d.integrator,
                   help=f"mujoco: MuJoCo's integrator (default {d.integrator})")
    p.add_argument("--servo", choices=SERVOS, default=d.servo,
                   help="mujoco: computed torque with the base free, or MuJoCo's velocity actuators (default torque)")
    p.add_argument("--servo-gain", type=float, default=d.gain,
                   help=f"mujoco: computed torque's K_v [1/s] (default {d.gain:g})")
    p.add_argument("--servo-integral", type=float, default=d.integral,
                   help=f"mujoco: computed torque's K_i [1/s^2] (default {d.integral:g} = K_v^2 / 4; 0: proportional)")
    p.add_argument("--kv", type=float, default=d.kv,
                   help=f"mujoco: the velocity actuators' kv [N m s/rad] (default {d.kv:g})")
    p.add_argument("--command", choices=COMMANDS, default=d.command,
                   help="mujoco: the servo follows the loop step's predicted mean rate or the law's sampled rate "
                        "(default predicted)")
    p.add_argument("--delay", type=float, default=0.0,
                   help="mujoco: control periods between sample and command (>= 0; to the physics step)")
    p.add_argument("--noise", type=float, default=0.0, help="mujoco: std of the sensed joint angles [rad]")
    p.add_argument("--limits", action="store_true", help="mujoco: the model's rate and angle limits in the loop step")
    p.add_argument("--start", choices=STARTS, default=d.start,
                   help="mujoco: the joints start at the law's rate at phi0 with zero momentum (the kinematic "
                        "engine's start) or at rest (default moving)")
    p.add_argument("--torque-limit", type=float, default=math.inf, help="mujoco: joint torque clip [N m]")


def setup_from(args: Any) -> LoopSetup | None:
    """The LoopSetup of parsed ``add_options`` options (checked; MuJoCo's presence too), or
    None for the kinematic engine."""
    if args.engine != "mujoco":
        return None
    setup = LoopSetup(control_rate=args.control_rate, physics_step=args.physics_step, integrator=args.integrator,
                      servo=args.servo, gain=args.servo_gain, integral=args.servo_integral, kv=args.kv, command=args.command, delay=args.delay,
                      noise=args.noise, limits=args.limits, torque_limit=args.torque_limit,
                      start=args.start)
    setup.check()
    mujoco()
    return setup
