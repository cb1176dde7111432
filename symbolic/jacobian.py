"""Generalized Jacobian (Yoshida & Umetani 1989; paper eq. 4; MATH.md section 3)."""

from __future__ import annotations

import casadi as ca

from .kinematics import Chain, point_jacobians, skew
from .momentum import Momentum, reaction_map


def generalized_jacobian(ch: Chain, mom: Momentum) -> ca.SX:
    """J_GJ = J_m - J_b H_b^{-1} H_bphi, rows [v_e; w_e], in the base frame.

    With J_b = [E, -S(p_e - r_0); 0, E] and [v0; w0] = [V; G] phidot (``reaction_map``),
    J_GJ = [J_Te + V - S(p_e) G; J_Re + G] (r_0 = 0 in the base frame). In the inertial
    frame J = diag(R_0, R_0) J_GJ^B.
    """
    n = len(ch.p)
    J_Te, J_Re = point_jacobians(ch, n, ch.p_e)
    V, G = reaction_map(mom)
    return ca.vertcat(J_Te + V - ca.mtimes(skew(ch.p_e), G), J_Re + G)
