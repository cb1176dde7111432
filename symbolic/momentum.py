"""Momentum equations of the free-flying robot (paper eqs. 1-2, symbolic/MATH.md section 2).

Computed in the base frame (R_0 = E, r_0 = 0) and rotated into the inertial frame by the
caller where needed: with D = diag(R_0, R_0), H_b = D H_b^B D^T, H_bphi = D H_bphi^B,
Ht_w = R_0 Ht_w^B R_0^T, Ht_wphi = R_0 Ht_wphi^B (every term is a sum of rigidly rotated
body contributions).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import casadi as ca
import numpy as np

from .kinematics import Chain, skew
from .model import Model


@dataclass
class Momentum:
    """Base-frame momentum blocks (symbolic/MATH.md section 2)."""

    M: float
    r_0g: ca.SX      # system centroid relative to base centroid
    H_v: ca.SX       # M E                      (3x3)
    H_vw: ca.SX      # -M S(r_0g)               (3x3)
    H_w: ca.SX       # I0' + sum (I_i' - m_i S(r_0i)^2)
    H_vphi: ca.SX    # sum m_i J_Ti             (3xn)
    H_wphi: ca.SX    # sum (I_i' J_Ri + m_i S(r_0i) J_Ti)
    Ht_w: ca.SX      # eq. (2), summed about the system centroid (_about_centroid)
    Ht_wphi: ca.SX   # eq. (2), likewise
    Ht_w_b: ca.SX     # the same Ht_w as H_w + M S(r_0g)^2 (from the base-centroid sums)
    Ht_wphi_b: ca.SX  # the same Ht_wphi as H_wphi - S(r_0g) H_vphi
    terms: CentroidTerms   # tip-relative sums of Ht_w, Ht_wphi, reused by the Jacobian

    @property
    def H_b(self) -> ca.SX:
        """Eq. (1): [M E, -M S(r_0g); M S(r_0g), H_w]."""
        return ca.vertcat(ca.horzcat(self.H_v, self.H_vw), ca.horzcat(self.H_vw.T, self.H_w))

    @property
    def H_bphi(self) -> ca.SX:
        return ca.vertcat(self.H_vphi, self.H_wphi)


def _sym3(entries: dict[tuple[int, int], Any]) -> ca.SX:
    """Symmetric 3x3 from its upper triangle {(a, b): value}, each entry one SX node."""
    rows = []
    for a in range(3):
        rows.append(ca.horzcat(*[entries[(min(a, b), max(a, b))] for b in range(3)]))
    return cast(ca.SX, ca.vertcat(*rows))


_UPPER = [(a, b) for a in range(3) for b in range(a, 3)]


def _rotated_inertia(R: ca.SX, I: np.ndarray) -> ca.SX:
    """I' = R I R^T.

    For a diagonal I with entries d_k: I' = d E + sum_k (d_k - d) R[:, k] R[:, k]^T for any
    d (R R^T = E); d is taken as the most frequent d_k, so an axisymmetric link
    (d_x = d_y) needs one outer product, built on its upper triangle only.
    """
    if np.count_nonzero(I - np.diag(np.diag(I))) != 0:
        return ca.mtimes(ca.mtimes(R, ca.SX(I)), R.T)
    d = [float(I[k, k]) for k in range(3)]
    base = max(d, key=d.count)
    entries: dict[tuple[int, int], Any] = {ab: (base if ab[0] == ab[1] else 0.0) for ab in _UPPER}
    for k in range(3):
        w = d[k] - base
        if w != 0.0:
            col = R[:, k]
            wc = w * col
            for a, b in _UPPER:
                entries[(a, b)] = entries[(a, b)] + wc[a] * col[b]
    return _sym3(entries)


def _neg_skew_sq(r: ca.SX, m: float = 1.0) -> ca.SX:
    """-m S(r)^2 = m ((r.r) E - r r^T), on the upper triangle: the diagonal entry a is
    m (r_b^2 + r_c^2) over the two other axes (no r_a^2 added and taken away again)."""
    mr = m * r
    sq = [mr[a] * r[a] for a in range(3)]
    return _sym3({(a, b): (sq[(a + 1) % 3] + sq[(a + 2) % 3]) if a == b else -mr[a] * r[b]
                  for a, b in _UPPER})


def momentum(model: Model, ch: Chain) -> Momentum:
    """H_b, H_bphi (eq. 1, SpaceDyn ``calc_hh``: angular momentum about the base centroid)
    and Ht_w, Ht_wphi (eq. 2, about the system centroid, P = 0 eliminated).

    Composite-body form of the sums in symbolic/MATH.md section 2 (r_0 = 0 in the base frame).
    With the suffix sums over the links i >= j carried by joint j,
    M_j = sum m_i, c_j = sum m_i r_i, K_j = sum (I_i' - m_i S(r_i)^2),
    and J_Ti[:, j] = z_j x (r_i - p_j), J_Ri[:, j] = z_j, the columns are
        H_vphi[:, j] = sum_i m_i z_j x (r_i - p_j)              = z_j x (c_j - M_j p_j),
        H_wphi[:, j] = sum_i I_i' z_j + m_i r_i x (z_j x (r_i - p_j))
                     = K_j z_j - c_j x (z_j x p_j)        (r x (z x r) = -S(r)^2 z),
    and H_w = I0 + K_1. The shift to the system centroid (L_g = L_0 - r_0g x P) gives
    Ht_w = H_w + M S(r_0g)^2 and Ht_wphi = H_wphi - S(r_0g) H_vphi (``Ht_w_b``,
    ``Ht_wphi_b``, what the momentum Function outputs); the laws use the equal sums taken
    about the system centroid directly (``_about_centroid``), which need no H_vphi. O(n) instead of the
    O(n^2) body-by-body sums (which the numpy reference keeps, as an independent check).
    """
    n = model.n
    M = model.total_mass
    M_j = 0.0
    c_j: Any = None
    K_j: Any = None
    cols_v: list[Any] = [None] * n
    cols_w: list[Any] = [None] * n
    for j in reversed(range(n)):
        link = model.links[j]
        R_i, r_i = ch.R[j + 1], ch.r[j + 1]
        body = _rotated_inertia(R_i, link.inertia) + _neg_skew_sq(r_i, link.mass)
        M_j = M_j + link.mass
        c_j = link.mass * r_i if c_j is None else c_j + link.mass * r_i
        K_j = body if K_j is None else K_j + body
        z, p = ch.z[j], ch.p[j]
        cols_v[j] = ca.cross(z, c_j - M_j * p)
        cols_w[j] = ca.mtimes(K_j, z) - ca.cross(c_j, ca.cross(z, p))
    H_vphi = ca.horzcat(*cols_v)
    H_wphi = ca.horzcat(*cols_w)
    H_w = ca.SX(model.I0) + K_j
    r_0g = c_j * (1.0 / M)
    S_g = skew(r_0g)
    Ht_w, Ht_wphi, terms = _about_centroid(model, ch)
    return Momentum(
        M=M,
        r_0g=r_0g,
        H_v=M * ca.SX.eye(3),
        H_vw=-M * S_g,
        H_w=H_w,
        H_vphi=H_vphi,
        H_wphi=H_wphi,
        Ht_w=Ht_w,
        Ht_wphi=Ht_wphi,
        Ht_w_b=H_w - _neg_skew_sq(r_0g, M),
        Ht_wphi_b=H_wphi - ca.mtimes(S_g, H_vphi),
        terms=terms,
    )


@dataclass
class CentroidTerms:
    """Tip-relative sums shared by Ht_w, Ht_wphi and the generalized Jacobian
    (``_about_centroid``; e_j = p_e - p_j, d_i = r_i - p_e from kinematics.tip_vectors):
    M_j = sum_{i>=j} m_i, s_j = sum_{i>=j} m_i d_i, u = r_g - p_e."""

    M_j: list[float]
    s_j: list[ca.SX]
    u: ca.SX


def _about_centroid(model: Model, ch: Chain) -> tuple[ca.SX, ca.SX, CentroidTerms]:
    """Ht_w and Ht_wphi of eq. (2) directly about the system centroid r_g.

    With rho_i = r_i - r_g, q_j = p_j - r_g and the suffix sums over the links i >= j
    cg_j = sum m_i rho_i, Kg_j = sum (I_i' - m_i S(rho_i)^2),
        Ht_wphi[:, j] = sum_i I_i' z_j + m_i rho_i x (z_j x (rho_i - q_j)) = Kg_j z_j - cg_j x (z_j x q_j),
        Ht_w = I0 - m0 S(rho_0)^2 + Kg_1,
    the same values as H_w + M S(r_0g)^2 and H_wphi - S(r_0g) H_vphi (sum_i m_i rho_i over
    all bodies vanishes), without forming H_vphi and the 3 x n product S(r_0g) H_vphi.
    Every vector is measured from the end effector: with u = r_g - p_e =
    (sum_i m_i d_i - m0 (c0 + e_1)) / M (the base centroid is the origin, p_e = c0 + e_1),
        rho_i = d_i - u,  q_j = -(e_j + u),  rho_0 = -(c0 + e_1 + u);
    no base-centroid position of the chain enters.
    """
    n = model.n
    M = model.total_mass
    M_j: list[float] = [0.0] * n
    s_j: list[Any] = [None] * n
    acc_m = 0.0
    acc_s: Any = None
    for j in reversed(range(n)):
        m = model.links[j].mass
        acc_m += m
        acc_s = m * ch.d[j] if acc_s is None else acc_s + m * ch.d[j]
        M_j[j], s_j[j] = acc_m, acc_s
    pe = ca.SX(np.asarray(model.c0, dtype=float).reshape(3, 1)) + ch.e[0]     # p_e - r_0
    u = (s_j[0] - model.m0 * pe) * (1.0 / M)
    cg: Any = None
    Kg: Any = None
    cols: list[Any] = [None] * n
    for j in reversed(range(n)):
        link = model.links[j]
        rho = ch.d[j] - u
        body = _rotated_inertia(ch.R[j + 1], link.inertia) + _neg_skew_sq(rho, link.mass)
        cg = link.mass * rho if cg is None else cg + link.mass * rho
        Kg = body if Kg is None else Kg + body
        z = ch.z[j]
        cols[j] = ca.mtimes(Kg, z) + ca.cross(cg, ca.cross(z, ch.e[j] + u))   # q_j = -(e_j + u)
    Ht_w = ca.SX(model.I0) + _neg_skew_sq(pe + u, model.m0) + Kg           # S(-r)^2 = S(r)^2
    return Ht_w, ca.horzcat(*cols), CentroidTerms(M_j=M_j, s_j=s_j, u=u)


def inv3_spd(A: ca.SX) -> ca.SX:
    """Inverse of a 3x3 symmetric positive-definite matrix, adj(A)/det(A).

    Only used for Ht_w, the composite inertia about the system centroid: positive
    definite for every configuration (it contains I0 > 0), so det(Ht_w) > 0 never vanishes.

    1/det is written 0.5 (2/det), the same number (scaling by 2 commutes with rounding for
    every det whose inverse is a normal number): CasADi rewrites x (1/det) as x / det, which
    would make six divisions of the one.
    """
    a, b, c = A[0, 0], A[0, 1], A[0, 2]
    d, e, f = A[1, 1], A[1, 2], A[2, 2]
    C00 = d * f - e * e
    C01 = c * e - b * f
    C02 = b * e - c * d
    C11 = a * f - c * c
    C12 = b * c - a * e
    C22 = a * d - b * b
    det = a * C00 + b * C01 + c * C02
    inv_det = 0.5 * (2.0 / det)      # 1/det, kept one division (docstring)
    v = [C00 * inv_det, C01 * inv_det, C02 * inv_det, C11 * inv_det, C12 * inv_det, C22 * inv_det]
    return ca.vertcat(ca.horzcat(v[0], v[1], v[2]), ca.horzcat(v[1], v[3], v[4]), ca.horzcat(v[2], v[4], v[5]))
