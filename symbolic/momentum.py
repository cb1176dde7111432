"""Momentum equations of the free-flying robot (paper eqs. 1-2, MATH.md section 2).

Computed in the base frame (R_0 = E, r_0 = 0) and rotated into the inertial frame by the
caller where needed: with D = diag(R_0, R_0), H_b = D H_b^B D^T, H_bphi = D H_bphi^B,
Ht_w = R_0 Ht_w^B R_0^T, Ht_wphi = R_0 Ht_wphi^B (every term is a sum of rigidly rotated
body contributions).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .kinematics import Chain, centroid, point_jacobians, skew
from .model import Model


@dataclass
class Momentum:
    """Base-frame momentum blocks (MATH.md section 2)."""

    M: float
    r_0g: ca.SX      # system centroid relative to base centroid
    H_v: ca.SX       # M E                      (3x3)
    H_vw: ca.SX      # -M S(r_0g)               (3x3)
    H_w: ca.SX       # I0' + sum (I_i' - m_i S(r_0i)^2)
    H_vphi: ca.SX    # sum m_i J_Ti             (3xn)
    H_wphi: ca.SX    # sum (I_i' J_Ri + m_i S(r_0i) J_Ti)
    Ht_w: ca.SX      # eq. (2): H_w + M S(r_0g)^2
    Ht_wphi: ca.SX   # eq. (2): H_wphi - S(r_0g) H_vphi

    @property
    def H_b(self) -> ca.SX:
        """Eq. (1): [M E, -M S(r_0g); M S(r_0g), H_w]."""
        return ca.vertcat(ca.horzcat(self.H_v, self.H_vw), ca.horzcat(self.H_vw.T, self.H_w))

    @property
    def H_bphi(self) -> ca.SX:
        return ca.vertcat(self.H_vphi, self.H_wphi)


def momentum(model: Model, ch: Chain) -> Momentum:
    """H_b, H_bphi (eq. 1, SpaceDyn ``calc_hh``: angular momentum about the base centroid)
    and Ht_w, Ht_wphi (eq. 2, about the system centroid, P = 0 eliminated).

    Identity used (MATH.md section 2): Ht_w = H_w + M S(r_0g)^2 and
    Ht_wphi = H_wphi - S(r_0g) H_vphi, i.e. the parallel-axis shift of the angular momentum
    from the base centroid to the system centroid, L_g = L_0 - r_0g x P.
    """
    n = model.n
    M = model.total_mass
    H_w = ca.SX(model.I0)
    H_vphi = ca.SX.zeros(3, n)
    H_wphi = ca.SX.zeros(3, n)
    for i, link in enumerate(model.links, start=1):
        R_i, r_i = ch.R[i], ch.r[i]
        I_w = ca.mtimes(ca.mtimes(R_i, ca.SX(link.inertia)), R_i.T)   # I_i'
        S_r = skew(r_i)                                                # S(r_0i), r_0 = 0
        JT, JR = point_jacobians(ch, i, r_i)
        H_w = H_w + I_w - link.mass * ca.mtimes(S_r, S_r)
        H_vphi = H_vphi + link.mass * JT
        H_wphi = H_wphi + ca.mtimes(I_w, JR) + link.mass * ca.mtimes(S_r, JT)
    r_0g = centroid(model, ch)
    S_g = skew(r_0g)
    return Momentum(
        M=M,
        r_0g=r_0g,
        H_v=M * ca.SX.eye(3),
        H_vw=-M * S_g,
        H_w=H_w,
        H_vphi=H_vphi,
        H_wphi=H_wphi,
        Ht_w=H_w + M * ca.mtimes(S_g, S_g),
        Ht_wphi=H_wphi - ca.mtimes(S_g, H_vphi),
    )


def inv3_spd(A: ca.SX) -> ca.SX:
    """Inverse of a 3x3 symmetric positive-definite matrix, adj(A)/det(A).

    Only used for Ht_w, the composite inertia about the system centroid: positive
    definite for every configuration (it contains I0 > 0), so det(Ht_w) > 0 never vanishes.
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
    adj = ca.vertcat(ca.horzcat(C00, C01, C02), ca.horzcat(C01, C11, C12), ca.horzcat(C02, C12, C22))
    return adj / det


def reaction_map(mom: Momentum) -> tuple[ca.SX, ca.SX]:
    """Zero-momentum base velocity per unit joint rate (MATH.md section 2):
    w0 = G phidot with G = -Ht_w^{-1} Ht_wphi, v0 = V phidot with V = S(r_0g) G - H_vphi / M.
    Equal to [V; G] = -H_b^{-1} H_bphi by block elimination of P = 0.
    """
    G = -ca.mtimes(inv3_spd(mom.Ht_w), mom.Ht_wphi)
    V = ca.mtimes(skew(mom.r_0g), G) - mom.H_vphi / mom.M
    return V, G
