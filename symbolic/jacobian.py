"""Generalized Jacobian (Yoshida & Umetani 1989; paper eq. 4; MATH.md section 3)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from .kinematics import Chain
from .model import Model
from .momentum import Momentum, inv3_spd


def _col(v) -> ca.SX:
    return ca.SX(np.asarray(v, dtype=float).reshape(3, 1))


def generalized_jacobian(model: Model, ch: Chain, mom: Momentum) -> ca.SX:
    """J_GJ = J_m - J_b H_b^{-1} H_bphi, rows [v_e; w_e], in the base frame.

    With J_b = [E, -S(p_e - r_0); 0, E] and [v0; w0] = [V; G] phidot (G = -Ht_w^{-1} Ht_wphi,
    V = S(r_0g) G - H_vphi / M),
        J_GJ = [J_Te - H_vphi / M - S(p_e - r_0g) G;  J_Re + G]      (r_0 = 0).
    The linear rows are evaluated relative to the end effector, not the base centroid, so
    no position measured from the base centroid (2 m away for rrc7) has to cancel:
    e_j = p_e - p_j is accumulated from the tip over the constant link vectors
    l_i = cc(:,i,i+1) - cc(:,i,i) (ce - cc(:,n,n) for the last), e_n = R_n l_n,
    e_j = e_{j+1} + R_j l_j; with d_i = r_i - p_e = -e_i - R_i cc(:,i,i) and the suffix sums
    M_j = sum_{i>=j} m_i, s_j = sum_{i>=j} m_i d_i,
        J_Te[:, j] - H_vphi[:, j] / M = z_j x (e_j (1 - M_j / M) - s_j / M),
    and p_e - r_0g = (m0 (c0 + e_1) - sum_i m_i d_i) / M. Identical in exact arithmetic; in
    float it halves the direction error of the SC laws near singularities
    (harness/float_accuracy.py). In the inertial frame J = diag(R_0, R_0) J_GJ^B.
    """
    n = model.n
    M = model.total_mass
    ell = [(lk.cc_next if lk.cc_next is not None else model.ce) - lk.cc_own for lk in model.links]
    e = [None] * n
    e[n - 1] = ca.mtimes(ch.R[n], _col(ell[n - 1]))
    for j in range(n - 2, -1, -1):
        e[j] = e[j + 1] + ca.mtimes(ch.R[j + 1], _col(ell[j]))
    d = [-e[i] - ca.mtimes(ch.R[i + 1], _col(model.links[i].cc_own)) for i in range(n)]
    G = -ca.mtimes(inv3_spd(mom.Ht_w), mom.Ht_wphi)
    tot = model.m0 * (_col(model.c0) + e[0])
    for i in range(n):
        tot = tot - model.links[i].mass * d[i]
    pe_rg = tot * (1.0 / M)
    cols, s_j, M_j = [None] * n, None, 0.0
    for j in range(n - 1, -1, -1):
        mass = model.links[j].mass
        s_j = mass * d[j] if s_j is None else s_j + mass * d[j]
        M_j += mass
        cols[j] = ca.cross(ch.z[j], e[j] * (1.0 - M_j / M) - s_j * (1.0 / M)) - ca.cross(pe_rg, G[:, j])
    return ca.vertcat(ca.horzcat(*cols), ca.horzcat(*ch.z) + G)
