"""Generalized Jacobian (Yoshida & Umetani 1989; paper eq. 4; symbolic/MATH.md section 3)."""

from __future__ import annotations

from typing import Any

import casadi as ca

from .kinematics import Chain
from .model import Model
from .momentum import Momentum, inv3_spd


def generalized_jacobian(model: Model, ch: Chain, mom: Momentum) -> ca.SX:
    """J_GJ = J_m - J_b H_b^{-1} H_bphi, rows [v_e; w_e], in the base frame.

    With J_b = [E, -S(p_e - r_0); 0, E] and [v0; w0] = [V; G] phidot (G = -Ht_w^{-1} Ht_wphi,
    V = S(r_0g) G - H_vphi / M),
        J_GJ = [J_Te - H_vphi / M - S(p_e - r_0g) G;  J_Re + G]      (r_0 = 0).
    The linear rows are evaluated relative to the end effector, not the base centroid, so
    no position measured from the base centroid (2 m away for rrc7) has to cancel: with
    e_j = p_e - p_j, d_i = r_i - p_e accumulated from the tip (kinematics.tip_vectors) and
    the suffix sums M_j = sum_{i>=j} m_i, s_j = sum_{i>=j} m_i d_i (momentum.CentroidTerms,
    shared with Ht_w and Ht_wphi),
        J_Te[:, j] - H_vphi[:, j] / M = z_j x (e_j (1 - M_j / M) - s_j / M),
    and p_e - r_0g = -u, u = r_g - p_e = (sum_i m_i d_i - m0 (c0 + e_1)) / M. Identical in
    exact arithmetic; in float it halves the direction error of the SC laws near
    singularities (harness/checks/float_accuracy.py). In the inertial frame J = diag(R_0, R_0) J_GJ^B.
    """
    n = model.n
    M = model.total_mass
    t = mom.terms
    e = ch.e
    # -G = Ht_w^{-1} Ht_wphi and p_e - r_0g = -u, written without negations
    minus_G = ca.mtimes(inv3_spd(mom.Ht_w), mom.Ht_wphi)
    cols: list[Any] = [None] * n
    for j in range(n):
        w = e[j] * (1.0 - t.M_j[j] / M) - t.s_j[j] * (1.0 / M)
        cols[j] = ca.cross(ch.z[j], w) - ca.cross(t.u, minus_G[:, j])
    return ca.vertcat(ca.horzcat(*cols), ca.horzcat(*ch.z) - minus_G)
