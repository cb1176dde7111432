"""Momentum matrices built by summing body contributions (symbolic/MATH.md section 2).

Each body k = 0..n gets a 6 x (6+n) velocity map G_k with
[v_k; omega_k] = G_k [v0; w0; phidot] (inertial frame). The momentum matrices are
then sums of per-body momenta. H_b/H_bphi (eq. (1), about the base centroid) and
Ht_w/Ht_wphi (eq. (2), about the system centroid) are accumulated separately on
purpose: deriving one pair from the other would hide an error common to both.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._model import Arrays, Model, SpaceDyn, as_model, as_phi, as_quat
from .kinematics import _frames, _system_centroid, skew

__all__ = ["body_velocity_maps", "momentum"]


def _velocity_maps(mdl: Model, f: Arrays) -> np.ndarray:
    """G (n+1, 6, 6+n): rows 0..2 map to v_k, rows 3..5 to omega_k."""
    n = mdl["n"]
    r, p, z = f["r"], f["p"], f["z"]
    G = np.zeros((n + 1, 6, 6 + n))
    E = np.eye(3)
    # z_j x (r_k - p_j) for every body k and joint j at once (row by row the same products)
    z_x_rp = np.cross(z[None, :, :], r[:, None, :] - p[None, :, :])      # (n+1, n, 3)
    for k in range(n + 1):
        r_0k = r[k] - r[0]
        # Base motion moves every body rigidly: v = v0 + w0 x r_0k, omega = w0.
        G[k, 0:3, 0:3] = E
        G[k, 0:3, 3:6] = -skew(r_0k)
        G[k, 3:6, 3:6] = E
        # Joint j (1-based) moves body k only if it lies between the base and k:
        # J_Tk column j = z_j x (r_k - p_j), J_Rk column j = z_j.
        G[k, 0:3, 6:6 + k] = z_x_rp[k, :k].T
        G[k, 3:6, 6:6 + k] = z[:k].T
    return G


def body_velocity_maps(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike) -> np.ndarray:
    """Per-body velocity maps G (n+1, 6, 6+n) with [v_k; omega_k] = G[k] [v0; w0; phidot].

    Body 0 is the base. Velocities are of the body centroids, inertial frame
    (symbolic/MATH.md section 2: omega_i = w0 + J_Ri phidot, v_i = v0 + w0 x (r_i - r_0) + J_Ti phidot).
    """
    mdl = as_model(model)
    f = _frames(mdl, as_quat(quat), as_phi(phi, mdl["n"]))
    return _velocity_maps(mdl, f)


def _inertias_world(mdl: Model, R: np.ndarray) -> list[np.ndarray]:
    # I_k' = R_k I_k R_k^T: the body-frame inertia expressed in inertial axes.
    I_body = [mdl["I0"]] + list(mdl["I"])
    return [R[k] @ I_body[k] @ R[k].T for k in range(mdl["n"] + 1)]


def _momentum(mdl: Model, f: Arrays) -> Arrays:
    n = mdl["n"]
    r, R = f["r"], f["R"]
    G = _velocity_maps(mdl, f)
    masses = np.concatenate(([mdl["m0"]], mdl["m"]))
    I_w = _inertias_world(mdl, R)

    # Eq. (1): [P; L_0] = sum_k [m_k v_k; I_k' omega_k + m_k (r_k - r_0) x v_k].
    H = np.zeros((6, 6 + n))
    for k in range(n + 1):
        Gv, Gw = G[k, 0:3], G[k, 3:6]
        H[0:3] += masses[k] * Gv
        H[3:6] += I_w[k] @ Gw + masses[k] * skew(r[k] - r[0]) @ Gv
    H_b, H_bphi = H[:, 0:6], H[:, 6:]

    # Eq. (2) as stated in symbolic/MATH.md: composite inertia and coupling momentum about r_g.
    r_g = _system_centroid(mdl, r)
    Ht_w = np.zeros((3, 3))
    Ht_wphi = np.zeros((3, n))
    for k in range(n + 1):
        S_gk = skew(r[k] - r_g)
        J_Tk, J_Rk = G[k, 0:3, 6:], G[k, 3:6, 6:]
        Ht_w += I_w[k] - masses[k] * S_gk @ S_gk
        Ht_wphi += I_w[k] @ J_Rk + masses[k] * S_gk @ J_Tk
    return {"H_b": H_b, "H_bphi": H_bphi, "Ht_w": Ht_w, "Ht_wphi": Ht_wphi}


def momentum(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike) -> Arrays:
    """H_b (6,6), H_bphi (6,n) per symbolic/MATH.md eq. (1) (SpaceDyn calc_hh, angular
    momentum about the base centroid) and Ht_w (3,3), Ht_wphi (3,n) per symbolic/MATH.md
    eq. (2) (about the system centroid; paper eq. (2))."""
    mdl = as_model(model)
    f = _frames(mdl, as_quat(quat), as_phi(phi, mdl["n"]))
    return _momentum(mdl, f)
