"""Test configurations: random, near-singular and singular (shared by tests, compare).

Singular configurations of a 6 x 7 generalized Jacobian form a set of codimension 2
(rank-5 6 x 7 matrices), so det(J J^T) = |n|^2 touches zero without changing sign and a
1-D root search does not find them. We solve n_cof(phi) = 0 by Gauss-Newton with
least-squares steps (rank-deficient at the solution), which converges to a nearby point
of the singular set, and then step back along a random direction to a chosen level
det(A)/typical. det(A) and n do not depend on the base attitude (symbolic/MATH.md section 3), so
the attitude is drawn independently.

The searches evaluate det(A) (and c^T c) at many configurations: typical_det's random
sample and near_singular's bisections, all samples' bisections in one halving loop
(bisection.bisect_many). ``library_measures`` hands them the generated C's batch entries
(harness.clib: ``closed_forms`` of many rows in one call); without it they use CasADi's
Function of the same expressions. Both give the same numbers bit for bit (the generated C is
CasADi's code of that graph), so the configurations do not depend on which is used.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from sc_teleop.harness.bisection import bisect_many
from sc_teleop.harness.clib import Library
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import NULLSPACE_JOINTS, has_nullspace

#: Gauss-Newton safeguards: singular values below RCOND * sigma_max are dropped from the
#: least-squares step (a joint that barely moves J, such as a last joint whose link is
#: nearly axisymmetric, would otherwise take steps of 1e7 rad), and a step is shortened
#: to at most MAX_STEP rad, so the search stays near its start instead of wandering to
#: huge angles.
RCOND = 1e-7
MAX_STEP = 1.0

#: (det(A), c^T c) of k joint-angle rows (k, n): two arrays of k
Measures = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def library_measures(lib: Library) -> Measures:
    """det(A) and c^T c (n = 7; zeros otherwise) of many configurations by one batch call of
    the generated C's ``closed_forms`` (det(A) and n do not depend on the attitude: unit
    quaternion)."""
    has_c = any(name == "cTc" for name, _, _ in lib.info("closed_forms").outputs)

    def measures(phis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = lib.call("closed_forms", np.array([1.0, 0.0, 0.0, 0.0]), np.atleast_2d(phis))
        det = np.asarray(r["det_A"], dtype=float).reshape(-1)
        return det, (np.asarray(r["cTc"], dtype=float).reshape(-1) if has_c else np.zeros_like(det))

    return measures


def casadi_measures(builder: Builder) -> Measures:
    """The same as ``library_measures`` from CasADi's Function, one configuration at a time."""
    phi = builder.sym.phi
    cTc = builder.cTc if has_nullspace(builder.model.n) else ca.SX(0)
    f = ca.Function("measures", [phi], [builder.det_A, cTc])

    def measures(phis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vals = [f(p) for p in np.atleast_2d(phis)]
        return np.array([float(d) for d, _ in vals]), np.array([float(c) for _, c in vals])

    return measures


def _gn_step(Jm: np.ndarray, r: np.ndarray) -> np.ndarray:
    step = np.linalg.lstsq(Jm, -r, rcond=RCOND)[0]
    norm = np.linalg.norm(step)
    return step * (MAX_STEP / norm) if norm > MAX_STEP else step


def random_quat(rng: np.random.Generator, k: int) -> np.ndarray:
    """k unit quaternions [w, x, y, z], uniform on SO(3) (normalized Gaussians)."""
    q = rng.standard_normal((k, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_phi(rng: np.random.Generator, k: int, n: int) -> np.ndarray:
    return rng.uniform(-np.pi, np.pi, (k, n))


class SingularSearch:
    """Gauss-Newton on the cofactor vector n(phi) = 0 (n = 7) or on the maximal minors."""

    def __init__(self, builder: Builder, measures: Measures | None = None):
        phi = builder.sym.phi
        self.n = builder.model.n
        # the maximal minors of J vanish together exactly when rank J < 6 (any n >= 6)
        minors = ca.vertcat(*builder.minors6.values())
        self.f = ca.Function("minors", [phi], [minors, ca.jacobian(minors, phi), builder.det_A])
        self.measures = casadi_measures(builder) if measures is None else measures

    def dets(self, phis: np.ndarray) -> np.ndarray:
        """det(A) of the rows of ``phis`` (k, n), one batch evaluation."""
        return self.measures(phis)[0]

    def det(self, phi: np.ndarray) -> float:
        return float(self.dets(np.asarray(phi, dtype=float)[None, :])[0])

    def typical_det(self, rng: np.random.Generator, k: int = 200) -> float:
        """Median det(J J^T) over uniformly random joint angles."""
        return float(np.median(self.dets(random_phi(rng, k, self.n))))

    def to_singular(self, phi0: np.ndarray, iters: int = 60, rel: float = 1e-24) -> np.ndarray | None:
        phi = np.array(phi0, dtype=float)
        scale = None
        for _ in range(iters):
            m, Jm, det = self.f(phi)
            m, Jm, det = np.array(m).ravel(), np.array(Jm), float(det)
            scale = det if scale is None else scale
            if det <= rel * scale:
                return phi
            phi = phi + _gn_step(Jm, m)
        return phi if scale is not None and self.det(phi) <= 1e3 * rel * scale else None

    def near_singular(self, rng: np.random.Generator, k: int, lo: float = 1e-12, hi: float = 1e-8,
                      typical: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """k configurations with det(A)/typical drawn log-uniformly in [lo, hi], and the
        k singular points they were stepped out from."""
        typical = self.typical_det(rng) if typical is None else typical
        near: list[np.ndarray] = []
        sing: list[np.ndarray] = []
        while len(near) < k:
            # as many candidates as configurations are missing (each gives at most one, so a
            # one-at-a-time search draws them all too: the same random numbers), then their
            # bisections together
            ps_l: list[np.ndarray] = []
            u_l: list[np.ndarray] = []
            target_l: list[float] = []
            while len(ps_l) < k - len(near):
                ps = self.to_singular(random_phi(rng, 1, self.n)[0])
                if ps is None:
                    continue
                target_l.append(typical * 10 ** rng.uniform(np.log10(lo), np.log10(hi)))
                u = rng.standard_normal(self.n)
                u_l.append(u / np.linalg.norm(u))
                ps_l.append(ps)
            PS, U, target = np.array(ps_l), np.array(u_l), np.array(target_l)
            # det grows quadratically away from the set: bisection on the distance t
            t_lo, t_hi = bisect_many(lambda t: self.dets(PS + t[:, None] * U) < target,
                                     np.zeros(len(PS)), np.full(len(PS), 1e-2), 200)
            P = PS + (0.5 * (t_lo + t_hi))[:, None] * U
            ratio = self.dets(P) / typical
            for i in range(len(P)):
                if lo / 2 <= ratio[i] <= 2 * hi and len(near) < k:
                    near.append(P[i])
                    sing.append(PS[i])
        return np.array(near), np.array(sing)


class AlgorithmicSearch:
    """Gauss-Newton on c(phi) = Ht_wphi n(phi) = 0 (3 equations in 7 unknowns, n = 7):
    algorithmic singularities of the nullspace law (eq. 11) where J keeps full rank."""

    def __init__(self, builder: Builder):
        if not has_nullspace(builder.model.n):
            raise ValueError(f"algorithmic singularities (c = Ht_wphi n) need n = {NULLSPACE_JOINTS}")
        phi = builder.sym.phi
        c = builder.c_b
        self.f = ca.Function("c", [phi], [c, ca.jacobian(c, phi), builder.det_A, builder.cTc])

    def solve(self, phi0: np.ndarray, iters: int = 60, tol: float = 1e-28) -> np.ndarray | None:
        phi = np.array(phi0, dtype=float)
        for _ in range(iters):
            c, Jc, _, cTc = (np.array(v) for v in self.f(phi))
            if cTc.item() <= tol:
                return phi
            phi = phi + _gn_step(Jc, c.ravel())
        return phi if float(self.f(phi)[3]) <= 1e3 * tol else None
