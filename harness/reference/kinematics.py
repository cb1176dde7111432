"""Recursive forward kinematics in SpaceDyn notation (symbolic/MATH.md section 1).

Positions are relative to the base centroid r_0 (taken as the origin) and are
expressed in inertial axes; R_0 is the active base -> inertial rotation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._model import Arrays, Model, SpaceDyn, as_model, as_phi, as_quat

__all__ = ["rot_x", "rot_y", "rot_z", "rpy", "quat_to_R", "skew", "body_frames", "kinematics", "joint_positions"]

E_Z = np.array([0.0, 0.0, 1.0])


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy(q: ArrayLike, extra_yaw: float = 0.0) -> np.ndarray:
    """SpaceDyn roll-pitch-yaw: Rx(q1) Ry(q2) Rz(q3 + extra_yaw) (symbolic/MATH.md section 1).

    The joint angle enters as an extra rotation about the *last* (z) axis, which is
    why it is added to the yaw rather than applied as a separate factor elsewhere.
    """
    a = np.asarray(q, dtype=float)
    return rot_x(a[0]) @ rot_y(a[1]) @ rot_z(a[2] + extra_yaw)


def quat_to_R(q: np.ndarray) -> np.ndarray:
    """Active rotation matrix of the unit quaternion q = [w, x, y, z]."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a x b (the paper's S(.) operator)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _frames(mdl: Model, q: np.ndarray, phi: np.ndarray) -> Arrays:
    """Core recursion on already-validated inputs (shared with the other modules)."""
    n = mdl["n"]
    r = np.zeros((n + 1, 3))  # r[0] = r_0 = origin by convention
    R = np.zeros((n + 1, 3, 3))
    p = np.zeros((n, 3))
    z = np.zeros((n, 3))
    R[0] = quat_to_R(q)
    # Joint 1 hangs off the base: p_1 = r_0 + R_0 c0.
    p_next = r[0] + R[0] @ mdl["c0"]
    for i in range(1, n + 1):
        k = i - 1  # 0-based index into the per-link arrays
        R[i] = R[i - 1] @ rpy(mdl["Qi"][k], phi[k])
        p[k] = p_next
        z[k] = R[i] @ E_Z
        # SpaceDyn's cc(:,i,i) points centroid -> joint, hence the minus sign.
        r[i] = p[k] - R[i] @ mdl["cc_own"][k]
        if i < n:
            p_next = r[i] + R[i] @ mdl["cc_next"][k]
    p_e = r[n] + R[n] @ mdl["ce"]
    R_e = R[n] @ rpy(mdl["Qe"])
    return {"r": r, "R": R, "p": p, "z": z, "p_e": p_e, "R_e": R_e}


def body_frames(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike) -> Arrays:
    """Centroids and frames of all bodies (symbolic/MATH.md section 1).

    Returns r (n+1, 3) centroids with the base at row 0, R (n+1, 3, 3) body
    attitudes, p (n, 3) joint positions, z (n, 3) joint axes, all inertial.
    """
    mdl = as_model(model)
    f = _frames(mdl, as_quat(quat), as_phi(phi, mdl["n"]))
    return {k: f[k] for k in ("r", "R", "p", "z")}


def _system_centroid(mdl: Model, r: np.ndarray) -> np.ndarray:
    masses = np.concatenate(([mdl["m0"]], mdl["m"]))
    return masses @ r / masses.sum()


def kinematics(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike) -> Arrays:
    """End-effector pose and system centroid (symbolic/MATH.md section 1).

    p_e = r_n + R_n ce, R_e = R_n Rx(Qe1) Ry(Qe2) Rz(Qe3), and r_0g = r_g - r_0
    (which equals r_g because r_0 is the origin).
    """
    mdl = as_model(model)
    f = _frames(mdl, as_quat(quat), as_phi(phi, mdl["n"]))
    r_0g = _system_centroid(mdl, f["r"]) - f["r"][0]
    return {"p_e": f["p_e"], "R_e": f["R_e"], "r_0g": r_0g}


def joint_positions(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike) -> Arrays:
    """Joint points p_1..p_n relative to the base centroid, inertial axes (symbolic/MATH.md
    section 1): p_j (3, n), column i = joint i."""
    mdl = as_model(model)
    f = _frames(mdl, as_quat(quat), as_phi(phi, mdl["n"]))
    return {"p_j": f["p"].T.copy()}
