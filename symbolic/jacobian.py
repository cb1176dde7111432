"""Generalized Jacobian (Yoshida & Umetani 1989; paper eq. 4; MATH.md section 3)."""

from __future__ import annotations

import casadi as ca

from .kinematics import Chain, point_jacobians, skew
from .momentum import Momentum, inv3_spd


def generalized_jacobian(ch: Chain, mom: Momentum) -> ca.SX:
    """J_GJ = J_m - J_b H_b^{-1} H_bphi, rows [v_e; w_e], in the base frame.

    With J_b = [E, -S(p_e - r_0); 0, E] and [v0; w0] = [V; G] phidot (``reaction_map``,
    V = S(r_0g) G - H_vphi / M), J_GJ = [J_Te + V - S(p_e) G; J_Re + G]
    = [J_Te - H_vphi / M - S(p_e - r_0g) G; J_Re + G] (r_0 = 0 in the base frame). In the
    inertial frame J = diag(R_0, R_0) J_GJ^B.
    """
    n = len(ch.p)
    J_Te, J_Re = point_jacobians(ch, n, ch.p_e)
    G = -ca.mtimes(inv3_spd(mom.Ht_w), mom.Ht_wphi)
    return ca.vertcat(J_Te - mom.H_vphi * (1.0 / mom.M) - ca.mtimes(skew(ch.p_e - mom.r_0g), G), J_Re + G)

