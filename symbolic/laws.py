"""The five velocity laws (symbolic/MATH.md section 5; paper eqs. 6-14).

Command xdot = ell S (S a unit screw [v; w] in the inertial frame, ell a scalar).
All laws are evaluated in the base frame: with D = diag(R_0, R_0) orthogonal,
J = D J^B, A = D A^B D^T, adj(A) = D adj(A^B) D^T, hence
J^T adj(A) S = J^B^T adj(A^B) (D^T S), J^T A^{-1} S = J^B^T (A^B)^{-1} (D^T S), and the
projector E - n c^T Ht_wphi / (c^T c) is attitude-free (c^T Ht_wphi = c^B^T Ht_wphi^B).
Only S is rotated; joint rates need no rotation, w0 is rotated back by R_0.

Singularity signalling of the non-SC laws (pinv, nullspace): they are the literal
formulas with A^{-1} = adj(A)/det(A) and c^+ = c^T/(c^T c). At det(A) = 0 (resp.
c^T c = 0) they return IEEE non-finite values; near it their magnitude grows like
1/det(A) (resp. 1/(c^T c)). They exist as baselines to show that failure. The SC laws
(sc_pinv, sc_nullspace) divide by nothing that can vanish: the only clamp is
sbar = 1/max(c^T c, eps) with eps > 0 supplied by the caller (x, n and det(A) come from
closed_forms.householder_sc, whose only divisors are v^T v >= 1e-36, and w0 divides by
det(Ht_w) > 0). dls divides only by the
pivots of A + lambda^2 E, which are >= lambda^2 > 0 for lambda != 0.
"""

from __future__ import annotations

from typing import Any, cast

import casadi as ca

LAW_NAMES = ("pinv", "nullspace", "sc_pinv", "sc_nullspace", "dls")
#: the singularity-consistent laws (eqs. 13, 14): bounded everywhere, they divide by nothing
#: that can vanish
SC_LAWS = ("sc_pinv", "sc_nullspace")
#: the laws built on the cofactor null-space vector n (eqs. 9, 11, 13)
NULLSPACE_LAWS = ("nullspace", "sc_nullspace")
#: the joint count for which n exists: J is 6 x n and n_k = (-1)^(k+1) det(J without column k)
#: spans its null space only when that is one line, n = 6 + 1 (MATH.md section 4)
NULLSPACE_JOINTS = 7
#: the parameter each law is evaluated with unless a caller picks one: eps of sc_nullspace's
#: clamp sbar = 1/max(c^T c, eps) (the paper's value), lambda of dls; the others take none
LAW_PARAM = {"pinv": 0.0, "nullspace": 0.0, "sc_pinv": 0.0, "sc_nullspace": 0.01, "dls": 0.05}


def has_nullspace(n: int) -> bool:
    """Whether an arm of n joints has the cofactor null-space vector n, c = Ht_wphi n and
    the NULLSPACE_LAWS."""
    return n == NULLSPACE_JOINTS


def ldl_solve_spd(A: ca.SX, b: ca.SX) -> ca.SX:
    """Solve A x = b for symmetric positive-definite A by an unrolled LDL^T factorization.

    Used for dls only, with A + lambda^2 E: every pivot d_k is >= the smallest
    eigenvalue >= lambda^2, so no pivot vanishes for lambda != 0.
    """
    m = A.shape[0]
    L: list[list[Any]] = [[None] * m for _ in range(m)]
    d: list[Any] = [None] * m
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s = s - L[j][k] * L[j][k] * d[k]
        d[j] = s
        for i in range(j + 1, m):
            t = A[i, j]
            for k in range(j):
                t = t - L[i][k] * L[j][k] * d[k]
            L[i][j] = t / d[j]
    y: list[Any] = [None] * m
    for i in range(m):
        t = b[i]
        for k in range(i):
            t = t - L[i][k] * y[k]
        y[i] = t
    x: list[Any] = [None] * m
    for i in reversed(range(m)):
        t = y[i] / d[i]
        for k in range(i + 1, m):
            t = t - L[k][i] * x[k]
        x[i] = t
    return cast(ca.SX, ca.vertcat(*x))


def pinv(x: ca.SX, det_A: ca.SX, ell: ca.SX) -> ca.SX:
    """Eqs. (6) with gamma = 0, (10): phidot = J^T A^{-1} (ell S) = ell x / det(A),
    x = J^T adj(A) S (eq. 12: A^{-1} = adj(A) / det(A))."""
    return x * (ell / det_A)


def sc_pinv(x: ca.SX, ell: ca.SX) -> ca.SX:
    """Eq. (14) (typo fixed, symbolic/MATH.md section 5): phidot = ell J^T adj(J J^T) S = ell x."""
    return ell * x


def project(v: ca.SX, n_cof: ca.SX, c: ca.SX, Ht_wphi: ca.SX, sigma: ca.SX | float) -> tuple[ca.SX, ca.SX]:
    """(E - sigma n c^T Ht_wphi) v = v - n (sigma c^T (Ht_wphi v)), eqs. (9), (13).

    Returns (phidot, Ht_wphi phidot); the second, the coupling momentum of the result
    that eq. (2) turns into w0, is h - c k with h = Ht_wphi v, k = sigma c^T h and
    c = Ht_wphi n, so it needs no second product with Ht_wphi."""
    h = ca.mtimes(Ht_wphi, v)
    k = sigma * ca.dot(c, h)
    return v - n_cof * k, h - c * k


def nullspace(x: ca.SX, det_A: ca.SX, n_cof: ca.SX, c: ca.SX, cTc: ca.SX, Ht_wphi: ca.SX,
              ell: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Eqs. (9), (11): phidot = (E - n c^T Ht_wphi / (c^T c)) J^T A^{-1} (ell S).
    Returns (phidot, Ht_wphi phidot)."""
    return project(pinv(x, det_A, ell), n_cof, c, Ht_wphi, 1.0 / cTc)


def sc_nullspace(x: ca.SX, n_cof: ca.SX, c: ca.SX, cTc: ca.SX, Ht_wphi: ca.SX, ell: ca.SX,
                 eps: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Eq. (13): phidot = ell (E - sbar n c^T Ht_wphi) J^T adj(A) S, sbar = 1/max(c^T c, eps).
    Returns (phidot, Ht_wphi phidot)."""
    sbar = 1.0 / ca.fmax(cTc, eps)
    return project(sc_pinv(x, ell), n_cof, c, Ht_wphi, sbar)


def dls(J: ca.SX, A: ca.SX, S_b: ca.SX, ell: ca.SX, lam: ca.SX) -> ca.SX:
    """Damped least squares (refs [8, 9]): phidot = J^T (A + lambda^2 E)^{-1} (ell S)."""
    m = A.shape[0]
    return ca.mtimes(J.T, ldl_solve_spd(A + lam * lam * ca.SX.eye(m), ell * S_b))
