"""The named ``casadi.Function`` objects: one list used by codegen, harness and tests.

Inputs everywhere: ``quat`` (4: base attitude, unit quaternion w, x, y, z, base ->
inertial) and ``phi`` (n joint angles, rad); the laws also take ``S`` (6: unit command
screw [v; w], inertial frame), ``ell`` (command magnitude) and ``param`` (eps for
sc_nullspace, lambda for dls, unused otherwise). Matrices are CasADi dense (column-major
inside CasADi; the C API of ``codegen`` presents them row-major).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import cast

import casadi as ca

from . import closed_forms as cf
from . import laws
from .jacobian import generalized_jacobian
from .kinematics import chain, joint_trig, quat_to_R
from .model import Model
from .momentum import inv3_spd, momentum

INPUTS_STATE = ("quat", "phi")

#: Householder reflections before the minors in the laws' closed forms (n = 7; see
#: closed_forms.householder_sc): 2 measured fastest (harness/reports/bench.md).
LAW_REFLECTIONS = 2

#: (sqrt, fmax, fabs, ge) on CasADi SX for closed_forms.householder_sc.
SX_OPS = (ca.sqrt, ca.fmax, ca.fabs, lambda a, b: a >= b)
INPUTS_LAW = ("quat", "phi", "S", "ell", "param")


class UnsupportedForModel(ValueError):
    """A function the math defines only for n = 7 was requested for another n."""


@dataclass
class _Sym:
    quat: ca.SX
    phi: ca.SX
    S: ca.SX
    ell: ca.SX
    param: ca.SX
    cphi: ca.SX | None = None    # trig="core": cos(phi_i), sin(phi_i) as inputs
    sphi: ca.SX | None = None

#: Builder(trig=...): "sx" (default) sin and cos of the joint angles by the arithmetic of
#: symbolic/trig.py, "libm" by CasADi's sin and cos, "core" as inputs cphi, sphi
TRIG_MODES = ("sx", "libm", "core")


def _function(name: str, inputs: list[ca.SX], outputs: Iterable[ca.SX], names_in: Iterable[str],
              names_out: Iterable[str]) -> ca.Function:
    """casadi.Function with common subexpressions merged (ca.cse): expressions that are
    built twice (e.g. Ht_w^{-1} in J and in w0) are evaluated once. CSE merges only
    identical operations on identical operands, so every value is bit-for-bit unchanged."""
    return ca.Function(name, inputs, ca.cse(list(outputs)), list(names_in), list(names_out))


def _blockdiag_rot(R0: ca.SX) -> ca.SX:
    Z = ca.SX.zeros(3, 3)
    return ca.vertcat(ca.horzcat(R0, Z), ca.horzcat(Z, R0))


def _as_rows(X: ca.SX) -> list[list[ca.SX]]:
    return [[X[i, j] for j in range(X.shape[1])] for i in range(X.shape[0])]


class Builder:
    """Builds every symbolic quantity once for a model; ``functions()`` wraps them.

    ``trig`` (TRIG_MODES) selects how cos(phi_i), sin(phi_i) enter: "sx", the public
    functions (the arithmetic of symbolic/trig.py's double steps, which the double C
    evaluates in a vectorizable loop); "libm", CasADi's cos and sin (for C emitted straight
    from a graph with phi as input, as harness/checks/float_accuracy's float prototypes);
    "core", the same graph with inputs (quat, cphi, sphi) in place of phi, from which
    codegen emits the C of both precisions that follows their trig loops. Every mode builds
    the identical graph below the trig values."""

    def __init__(self, model: Model, trig: str = "sx"):
        if trig not in TRIG_MODES:
            raise ValueError(f"trig must be one of {TRIG_MODES}, got {trig!r}")
        self.model = model
        self.trig = trig
        n = model.n
        s = _Sym(
            quat=ca.SX.sym("quat", 4),
            phi=ca.SX.sym("phi", n),
            S=ca.SX.sym("S", 6),
            ell=ca.SX.sym("ell"),
            param=ca.SX.sym("param"),
        )
        self.sym = s
        self.R0 = quat_to_R(s.quat)
        self.D = _blockdiag_rot(self.R0)
        if trig == "core":
            s.cphi, s.sphi = ca.SX.sym("cphi", n), ca.SX.sym("sphi", n)
            cos_phi, sin_phi = [s.cphi[i] for i in range(n)], [s.sphi[i] for i in range(n)]
            self._state_in = [s.quat, s.cphi, s.sphi]
            self._state_names = ["quat", "cphi", "sphi"]
        else:
            cos_phi, sin_phi = joint_trig(s.phi, trig)
            self._state_in = [s.quat, s.phi]
            self._state_names = list(INPUTS_STATE)
        self.ch = chain(model, cos_phi, sin_phi)
        self.mom = momentum(model, self.ch)
        self.J_b = generalized_jacobian(model, self.ch, self.mom)   # base frame
        rows = _as_rows(self.J_b)
        self._rows = rows
        self.S_b = ca.mtimes(self.D.T, s.S)                          # D^T S
        # The laws: x = J^T adj(A) S, det(A) and (n = 7) the cofactor vector n from
        # LAW_REFLECTIONS Householder reflections of J^T and the division-free minors of the
        # reduced block (closed_forms.householder_sc; a full Householder QR for n != 7):
        # two thirds of the operations of the minors of [S | J], divisors >= 1e-36.
        x_list, self.det_A_law, n_law = cf.householder_sc(
            SX_OPS, rows, [self.S_b[i] for i in range(6)], with_null=laws.has_nullspace(n),
            k_refl=LAW_REFLECTIONS if laws.has_nullspace(n) else None)
        self.x_sc = ca.vertcat(*x_list)
        if laws.has_nullspace(n):
            self.n_law = ca.vertcat(*cast(list[ca.SX], n_law))
            self.c_law = ca.mtimes(self.mom.Ht_wphi, self.n_law)
            self.cTc_law = ca.dot(self.c_law, self.c_law)
            # closed_forms (and the configuration searches, which differentiate them): the
            # polynomial forms, n from the maximal minors of J, det(A) = |n|^2 (Cauchy-Binet).
            n_list = cf.cofactor_vector(rows)
            self.n_cof = ca.vertcat(*n_list)
            self.c_b = ca.mtimes(self.mom.Ht_wphi, self.n_cof)
            self.cTc = ca.dot(self.c_b, self.c_b)
            self.det_A = ca.dot(self.n_cof, self.n_cof)
        else:
            self.det_A = cf.det_gram(rows, self.minors6)           # Cauchy-Binet

    @property
    def minors6(self) -> cf.Minors:
        """The maximal (6 x 6) minors of J^B, by column subset."""
        if not hasattr(self, "_minors6"):
            self._minors6 = cf.maximal_minors(self._rows)
        return self._minors6

    @property
    def W_b(self) -> ca.SX:
        """W[i, K] = (-1)^i det(J^B without row i, columns K): adj(A^B) = W W^T."""
        if not hasattr(self, "_W_b"):
            Wd = cf.deleted_row_minors(self._rows)
            keys = list(Wd[0])
            self._W_b = ca.vertcat(*[ca.horzcat(*[Wd[i][K] for K in keys]) for i in range(6)])
        return cast(ca.SX, self._W_b)

    # -- helpers ---------------------------------------------------------------------

    def _require_nullspace(self, name: str) -> None:
        if not laws.has_nullspace(self.model.n):
            raise UnsupportedForModel(
                f"{name} needs the cofactor null-space vector, defined for n = {laws.NULLSPACE_JOINTS} joints; "
                f"model {self.model.name!r} has n = {self.model.n}"
            )

    def _w0(self, phidot: ca.SX, Ht_wphi_phidot: ca.SX | None = None) -> ca.SX:
        """w0 = -Ht_w^{-1} Ht_wphi phidot (eq. 2), rotated to the inertial frame
        (Ht_wphi phidot passed in when the law already has it)."""
        if Ht_wphi_phidot is None:
            Ht_wphi_phidot = ca.mtimes(self.mom.Ht_wphi, phidot)
        w0_b = -ca.mtimes(inv3_spd(self.mom.Ht_w), Ht_wphi_phidot)
        return ca.mtimes(self.R0, w0_b)

    # -- functions -------------------------------------------------------------------

    def kinematics(self) -> ca.Function:
        R0 = self.R0
        return _function(
            "kinematics",
            self._state_in,
            [ca.mtimes(R0, self.ch.p_e), ca.mtimes(R0, self.ch.R_e), ca.mtimes(R0, self.mom.r_0g)],
            self._state_names,
            ["p_e", "R_e", "r_0g"],
        )

    def joint_positions(self) -> ca.Function:
        """p_j: the joint points p_1..p_n (column i = joint i) relative to the base centroid,
        inertial frame (symbolic/MATH.md section 1: p_1 = R_0 c0, p_{i+1} = r_i + R_i cc(:,i,i+1));
        with p_e of kinematics, the polyline that draws the arm."""
        return _function("joint_positions", self._state_in, [ca.mtimes(self.R0, ca.horzcat(*self.ch.p))],
                         self._state_names, ["p_j"])

    def momentum(self) -> ca.Function:
        R0, D, m = self.R0, self.D, self.mom
        return _function(
            "momentum",
            self._state_in,
            [
                ca.mtimes(ca.mtimes(D, m.H_b), D.T),
                ca.mtimes(D, m.H_bphi),
                # Ht_w, Ht_wphi from the sums H_b, H_bphi already need (the laws use the
                # equal centroid form, momentum._about_centroid, which needs no H_vphi)
                ca.mtimes(ca.mtimes(R0, m.Ht_w_b), R0.T),
                ca.mtimes(R0, m.Ht_wphi_b),
            ],
            self._state_names,
            ["H_b", "H_bphi", "Ht_w", "Ht_wphi"],
        )

    def gjacobian(self) -> ca.Function:
        return _function("gjacobian", self._state_in, [ca.mtimes(self.D, self.J_b)],
                           self._state_names, ["J"])

    def closed_forms(self) -> ca.Function:
        """det(A), adj(A) (inertial frame: D adj(A^B) D^T), and for n = 7 n, c, c^T c."""
        D = self.D
        adj = ca.mtimes(ca.mtimes(D, ca.mtimes(self.W_b, self.W_b.T)), D.T)
        outs, names = [self.det_A, adj], ["det_A", "adj_A"]
        if laws.has_nullspace(self.model.n):
            outs += [self.n_cof, ca.mtimes(self.R0, self.c_b), self.cTc]
            names += ["n_cof", "c", "cTc"]
        return _function("closed_forms", self._state_in, outs, self._state_names, names)

    def _law_function(self, name: str, phidot: ca.SX, Ht_wphi_phidot: ca.SX | None = None) -> ca.Function:
        s = self.sym
        return _function(name, self._state_in + [s.S, s.ell, s.param],
                           [phidot, self._w0(phidot, Ht_wphi_phidot)],
                           self._state_names + list(INPUTS_LAW[2:]), ["phidot", "w0"])

    def law(self, name: str) -> ca.Function:
        s, J = self.sym, self.J_b
        image = None
        if name == "pinv":
            phidot = laws.pinv(self.x_sc, self.det_A_law, s.ell)
        elif name == "sc_pinv":
            phidot = laws.sc_pinv(self.x_sc, s.ell)
        elif name == "dls":
            phidot = laws.dls(J, ca.mtimes(J, J.T), self.S_b, s.ell, s.param)
        elif name == "nullspace":
            self._require_nullspace(name)
            phidot, image = laws.nullspace(self.x_sc, self.det_A_law, self.n_law, self.c_law, self.cTc_law,
                                    self.mom.Ht_wphi, s.ell)
        elif name == "sc_nullspace":
            self._require_nullspace(name)
            phidot, image = laws.sc_nullspace(self.x_sc, self.n_law, self.c_law, self.cTc_law, self.mom.Ht_wphi,
                                       s.ell, s.param)
        else:
            raise KeyError(f"unknown law {name!r} (known: {', '.join(laws.LAW_NAMES)})")
        return self._law_function(name, phidot, image)

    def body_poses(self) -> ca.Function:
        """Centroids r_k (3 x (n+1), base centroid at the origin) and attitudes R_k
        (3 x 3(n+1), horizontally stacked), inertial frame. For tests and plotting."""
        R0 = self.R0
        r = ca.horzcat(*[ca.mtimes(R0, rk) for rk in self.ch.r])
        R = ca.horzcat(*[ca.mtimes(R0, Rk) for Rk in self.ch.R])
        return _function("body_poses", self._state_in, [r, R], self._state_names, ["r", "R"])

    def functions(self, include_unsupported: bool = False) -> dict[str, ca.Function]:
        """The public functions, in their canonical order. For n != 7 the two nullspace
        laws are left out (``law()`` raises UnsupportedForModel for them)."""
        out = {
            "kinematics": self.kinematics(),
            "joint_positions": self.joint_positions(),
            "momentum": self.momentum(),
            "gjacobian": self.gjacobian(),
            "closed_forms": self.closed_forms(),
        }
        for name in laws.LAW_NAMES:
            if name in laws.NULLSPACE_LAWS and not laws.has_nullspace(self.model.n):
                continue
            out[name] = self.law(name)
        return out


def build_functions(model: Model) -> dict[str, ca.Function]:
    """All public functions of ``model`` (see ``Builder.functions``)."""
    return Builder(model).functions()
