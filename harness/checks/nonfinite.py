"""No NaN or Inf from the generated C (``sc-teleop robustness``, check 2; the rules are in
harness/checks/robustness.py's docstring).

Every law in both precisions at exactly or root-found singular configurations (arm straight,
det(A) = 0, c = 0, wrist axes aligned) and at extreme but finite inputs: the status is one
the API documents, the outputs are finite, and zero on a nonzero status. The quaternion rule
of the C API on both sides of SCT_QUAT_TOL, and non-finite inputs (SCT_E_NONFINITE, zeros).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sc_teleop.codegen.spec import QUAT_TOL, QUAT_TOL_C, Status
from sc_teleop.harness.checks.bound import IDENT, singular_points
from sc_teleop.harness.checks.pair import PRECISION, LibraryPair
from sc_teleop.harness.configs import library_measures
from sc_teleop.harness.paper.simulate import PHI1, S_PAPER
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import LAW_NAMES, LAW_PARAM, SC_LAWS
from sc_teleop.symbolic.model import Link, Model
from sc_teleop.symbolic.rotations import rot_x, rot_y, rot_z

#: the quaternion rule is checked at these multiples of SCT_QUAT_TOL on both sides of
#: |q|^2 = 1 (inside, outside); float keeps clear of the rounding of |q|^2 (ulp(1) = 1.2e-7)
QUAT_SIDES = {"d": (0.9, 1.1), "f": (0.95, 1.05)}
#: the command of every check: the paper's S
S0 = np.array(S_PAPER)


def scaled_tol(k: float) -> str:
    """k x SCT_QUAT_TOL written as the header writes the tolerance (``0.9e-5`` for 1e-5)."""
    mantissa, exponent = QUAT_TOL_C.split("e")
    return f"{k * float(mantissa):g}e{exponent}"


def wrist_aligned(model: Model) -> list[tuple[str, np.ndarray, float]]:
    """Configurations where two joint axes i, i+2 are parallel: z_i and z_{i+2} are related by
    frame i+1's rotation only, so scan phi_{i+1}. Returns (name, phi, |z_i x z_{i+2}|)."""

    def frame(link: Link, phi: float) -> np.ndarray:
        Q = link.Qi
        return rot_x(Q[0]) @ rot_y(Q[1]) @ rot_z(Q[2] + phi)

    out = []
    n = model.n
    e3 = np.array([0.0, 0.0, 1.0])
    for i in range(n - 2):                       # axes i and i+2 (0-based joints)
        A1, A2 = model.links[i + 1], model.links[i + 2]

        def mis(t: float, A1: Link = A1, A2: Link = A2) -> float:
            # z_{i+2} in frame i: R_{i+1} R_{i+2} e3 (phi_{i+2} does not move its own z)
            return float(np.linalg.norm(np.cross(e3, frame(A1, t) @ frame(A2, 0.0) @ e3)))

        ts = np.linspace(-math.pi, math.pi, 3601)
        vals = np.array([mis(t) for t in ts])
        t = ts[int(np.argmin(vals))]
        lo, hi = t - 2e-3, t + 2e-3                # golden-section polish
        for _ in range(80):
            a, b = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
            if mis(a) < mis(b):
                hi = b
            else:
                lo = a
        t = 0.5 * (lo + hi)
        snap = round(t / (math.pi / 2)) * (math.pi / 2)
        t = snap if mis(snap) <= mis(t) + 1e-15 else t
        if mis(t) < 1e-9:
            # the other joints random (fixed seed), so that it is not the straight arm
            phi = np.random.default_rng(100 + i).uniform(-math.pi, math.pi, n)
            phi[i + 1] = t
            out.append((f"axes {i + 1} and {i + 3} aligned (phi_{i + 2} = {t:+.6f})", phi, mis(t)))
    return out


@dataclass
class Check:
    config: str
    law: str
    precision: str
    case: str
    status: int
    finite: bool
    zero_if_error: bool
    ok: bool
    detail: str = ""


def _expect_ok(law: str, ell_sane: bool = True) -> set[Status]:
    return {Status.SCT_OK} if law in SC_LAWS + ("dls",) and ell_sane else {Status.SCT_OK, Status.SCT_E_SINGULAR}


class _Checker:
    """Evaluates one case in the C and records it as a Check."""

    def __init__(self, libs: LibraryPair):
        self.libs = libs
        self.rows: list[Check] = []

    def add(self, config: str, law: str, prec: str, case: str, q: Any, phi: Any, S: Any, ell: float,
            param: float, allowed: set[Status]) -> None:
        if prec == "f":     # a finite double beyond float's range is inf once converted
            vals = np.abs(np.r_[np.ravel(q), np.ravel(phi), np.ravel(S), ell, param])
            if np.any(vals[np.isfinite(vals)] > np.finfo(np.float32).max):
                allowed = {Status.SCT_E_NONFINITE}
        with np.errstate(over="ignore"):
            r = self.libs[prec].call(law, q, phi, S, ell, param)
        st, pd, w0 = int(r["status"]), np.asarray(r["phidot"], float), np.asarray(r["w0"], float)
        finite = bool(np.all(np.isfinite(pd)) and np.all(np.isfinite(w0)))
        zero = st == Status.SCT_OK or bool(np.all(pd == 0) and np.all(w0 == 0))
        ok = finite and zero and st in allowed
        self.rows.append(Check(config, law, PRECISION[prec], case, st, finite, zero, ok))

    def commands(self, name: str, phi: np.ndarray) -> None:
        """Every law with sane, zero, large and overflowing commands at phi."""
        huge_phi = np.abs(phi).max() > 1e30 if len(phi) else False
        for prec in ("d", "f"):
            for law in LAW_NAMES:
                P = LAW_PARAM[law]
                sane = not huge_phi or prec == "d"        # 1e300 is inf in float: SCT_E_NONFINITE
                allowed = {Status.SCT_E_NONFINITE} if huge_phi and prec == "f" else _expect_ok(law)
                self.add(name, law, prec, "ell = 1", IDENT, phi, S0, 1.0, P, allowed)
                if not sane:
                    continue
                self.add(name, law, prec, "ell = 0", IDENT, phi, S0, 0.0, P, _expect_ok(law))
                self.add(name, law, prec, "ell = 1e3, S = e_1..e_6 sum", IDENT, phi, np.ones(6), 1e3, P, _expect_ok(law))
                big = 1e30 if prec == "f" else 1e300
                self.add(name, law, prec, f"ell = {big:g}", IDENT, phi, S0, big, P, {Status.SCT_OK, Status.SCT_E_SINGULAR})
                self.add(name, law, prec, "ell = -1e-30", IDENT, phi, S0, -1e-30, P, _expect_ok(law))

    def parameters(self, name: str, phi: np.ndarray) -> None:
        """sc_nullspace's eps and dls's lambda at their extremes."""
        either = {Status.SCT_OK, Status.SCT_E_SINGULAR}
        for prec in ("d", "f"):
            for eps in (1e-300 if prec == "d" else 1e-38, 1e-45 if prec == "f" else 5e-324, 1e30):
                self.add(name, "sc_nullspace", prec, f"eps = {eps:g}", IDENT, phi, S0, 1.0, eps, either)
            for lam in (1e-300 if prec == "d" else 1e-38, -0.05, 1e30):
                self.add(name, "dls", prec, f"lambda = {lam:g}", IDENT, phi, S0, 1.0, lam, either)
            self.add(name, "sc_nullspace", prec, "eps = 0", IDENT, phi, S0, 1.0, 0.0, {Status.SCT_E_PARAM})
            self.add(name, "sc_nullspace", prec, "eps = -0.0", IDENT, phi, S0, 1.0, -0.0, {Status.SCT_E_PARAM})
            self.add(name, "dls", prec, "lambda = 0", IDENT, phi, S0, 1.0, 0.0, {Status.SCT_E_PARAM})

    def inputs(self, name: str, phi: np.ndarray) -> None:
        """The quaternion rule and NaN / Inf in every input."""
        for prec in ("d", "f"):
            for law in LAW_NAMES:
                P = LAW_PARAM[law]
                for case, q, allowed in quat_cases(prec):
                    self.add(name, law, prec, case, q, phi, S0, 1.0, P,
                             _expect_ok(law) if allowed == Status.SCT_OK else {allowed})
                for tag, bad in (("nan", math.nan), ("inf", math.inf), ("-inf", -math.inf)):
                    nonfinite = {Status.SCT_E_NONFINITE}
                    self.add(name, law, prec, f"{tag} in q", (1.0, bad, 0.0, 0.0), phi, S0, 1.0, P, nonfinite)
                    self.add(name, law, prec, f"{tag} in phi", IDENT, np.r_[phi[:-1], bad], S0, 1.0, P, nonfinite)
                    self.add(name, law, prec, f"{tag} in S", IDENT, phi, np.r_[bad, S0[1:]], 1.0, P, nonfinite)
                    self.add(name, law, prec, f"{tag} in ell", IDENT, phi, S0, bad, P, nonfinite)
                    self.add(name, law, prec, f"{tag} in param", IDENT, phi, S0, 1.0, bad, nonfinite)


def exact_singular_checks(lib: LibraryPair, seed: int = 1, k_kin: int = 3, k_alg: int = 2) -> list[Check]:
    """The checks of the module docstring, one Check per case."""
    rng = np.random.default_rng(seed)
    pts, _, _ = singular_points(Builder(lib.model), rng, k_kin, k_alg, library_measures(lib["d"]))
    n = lib.n
    configs = [("arm straight (phi = 0)", np.zeros(n))]
    configs += [(f"{k} root #{j}", p) for j, (k, p, _) in enumerate(pts)]
    configs += [(name, p) for name, p, _ in wrist_aligned(lib.model)]
    configs += [("phi = +1e6", np.full(n, 1e6)), ("phi = -1e6", np.full(n, -1e6)),
                ("phi = 1e300", np.full(n, 1e300)), ("phi denormal", np.full(n, 5e-324)),
                ("phi = -0.0", np.full(n, -0.0))]
    checker = _Checker(lib)
    for name, phi in configs:
        checker.commands(name, phi)
        checker.parameters(name, phi)
    # quaternion rule and non-finite inputs, at phi1 of the paper and a c = 0 root
    for name, phi in (("phi1", np.array(PHI1)), ("c = 0 root", pts[-1][1])):
        checker.inputs(name, phi)
    return checker.rows


def quat_cases(prec: str) -> list[tuple[str, np.ndarray, Status]]:
    """(case, q, expected status): both sides of | |q|^2 - 1 | = SCT_QUAT_TOL, q = 0, and others."""
    # |q|^2 = s^2; s = sqrt(1 +- d)
    inside, outside = (k * QUAT_TOL for k in QUAT_SIDES[prec])
    cases = []
    for sgn in (+1, -1):
        for d, st in ((inside, Status.SCT_OK), (outside, Status.SCT_E_QUAT)):
            s = math.sqrt(1.0 + sgn * d)
            q = np.array([0.5, -0.5, 0.5, 0.5]) * s
            cases.append((f"|q|^2 - 1 = {sgn * d:+.2e}", q, st))
    cases += [("q = 0", np.zeros(4), Status.SCT_E_QUAT), ("q = 2 (w)", np.array([2.0, 0, 0, 0]), Status.SCT_E_QUAT),
              ("q = 1e-200", np.full(4, 1e-200), Status.SCT_E_QUAT), ("q = 1e200", np.full(4, 1e200), Status.SCT_E_QUAT),
              ("q = -1 (w)", np.array([-1.0, 0, 0, 0]), Status.SCT_OK)]
    return cases


def quat_normalization_check(lib: LibraryPair) -> list[str]:
    """Accepted non-unit quaternions are normalized: same result as the unit one."""
    problems = []
    phi1 = np.array(PHI1)
    qu = np.array([0.5, -0.5, 0.5, 0.5])
    d = QUAT_SIDES["d"][0] * QUAT_TOL
    s = math.sqrt(1.0 + d)
    for prec in ("d", "f"):
        for law in LAW_NAMES:
            a, b = (lib[prec].call(law, q, phi1, S0, 1.0, LAW_PARAM[law]) for q in (qu, qu * s))
            pa, wa, pb, wb = (np.asarray(r[k], float) for r in (a, b) for k in ("phidot", "w0"))
            tol = 1e-12 if prec == "d" else 1e-5
            scale = max(np.abs(pa).max(), np.abs(wa).max(), 1e-30)
            if max(np.abs(pa - pb).max(), np.abs(wa - wb).max()) > tol * scale:
                problems.append(f"{law} ({prec}): a quaternion with |q|^2 = 1 + {d:.2g} is not normalized")
    return problems


def checks_table(rows: list[Check]) -> str:
    """One row per configuration: counts of checks, statuses seen, failures."""
    by: dict[str, list[Check]] = {}
    for r in rows:
        by.setdefault(r.config, []).append(r)
    lines = ["| configuration | checks | statuses seen | non-finite outputs | failures |", "|---|---:|---|---:|---:|"]
    for cfg, rs in by.items():
        sts = sorted({r.status for r in rs})
        lines.append(f"| {cfg} | {len(rs)} | {', '.join(map(str, sts))} | {sum(not r.finite for r in rs)} | "
                     f"{sum(not r.ok for r in rs)} |")
    return "\n".join(lines)
