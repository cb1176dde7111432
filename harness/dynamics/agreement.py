"""MuJoCo's equations in our terms: from MuJoCo's joint-space mass matrix, site Jacobians and
subtree centroids (an independent multibody code), the quantities the generated C computes
at a configuration (quat, phi): the base momentum matrices H_b, H_bphi of eq. (1), the system
centroid r_0g, and the generalized Jacobian J of section 3 (symbolic/MATH.md), plus the
total momentum MuJoCo assigns to a velocity.

Velocities. Ours are nu = [v0; w0; phidot] (symbolic/MATH.md section 2: base centroid
velocity and base angular velocity, both in the inertial frame, joint rates); MuJoCo's
free joint has qvel = [v0 (world); R0^T w0 (base frame); phidot], since the base body's
origin is the base centroid (harness/dynamics/mjcf.py). So qvel = T nu with
T = blockdiag(E, R0^T, E_n), and every MuJoCo matrix acting on qvel is taken to ours by T.

Momentum. With MuJoCo's mass matrix M_q (kinetic energy 1/2 qvel^T M_q qvel),
M_nu = T^T M_q T is the mass matrix in nu, and its first six rows are the partial
derivatives of the kinetic energy with respect to v0 and w0: the linear momentum P and the
angular momentum L_0 about the base centroid (v_i = v0 + w0 x (r_i - r_0) + J_Ti phidot,
omega_i = w0 + J_Ri phidot). That is eq. (1), [P; L_0] = H_b [v0; w0] + H_bphi phidot, hence
H_b = M_nu[0:6, 0:6] and H_bphi = M_nu[0:6, 6:].

Generalized Jacobian. MuJoCo's site Jacobian [jacp; jacr] (world frame, on qvel) times T is
[J_b, J_m] of section 3 (end-effector twist xdot = J_b [v0; w0] + J_m phidot), and with zero
momentum J = J_m - J_b H_b^{-1} H_bphi.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sc_teleop.harness.dynamics.backend import load_mjcf, mujoco
from sc_teleop.harness.dynamics.mjcf import BASE_BODY, EE_SITE, mjcf
from sc_teleop.symbolic.model import Model

Array = NDArray[np.float64]

#: free-joint coordinates: qpos [x y z qw qx qy qz], qvel [v (world) w (body)]
FREE_QPOS, FREE_QVEL = 7, 6


@dataclass
class Scene:
    """A model loaded in MuJoCo (no actuators) with the workspace of one evaluation
    (Pinocchio's Model/Data split): ``mj`` the MjModel, ``data`` its MjData, ``base`` and
    ``site`` the ids of the base body and the end-effector site, ``n`` the joint count."""

    mj: Any
    data: Any
    base: int
    site: int
    n: int


@dataclass(frozen=True)
class Physics:
    """MuJoCo's values at one configuration, in our frames and velocities (module docstring):
    H_b (6 x 6) and H_bphi (6 x n) of eq. (1), the system centroid r_0g relative to the base
    centroid (inertial frame), J_b (6 x 6) and J_m (6 x n) of the end effector, and the
    generalized Jacobian J (6 x n, section 3)."""

    H_b: Array
    H_bphi: Array
    r_0g: Array
    J_b: Array
    J_m: Array
    J: Array


def scene(model: Model) -> Scene:
    """``model`` as MJCF (harness/dynamics/mjcf.py, without actuators) loaded in MuJoCo."""
    mj = mujoco()
    m = load_mjcf(mjcf(model, actuators="none"), model.name)
    base = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, BASE_BODY)
    site = mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, EE_SITE)
    return Scene(mj=m, data=mj.MjData(m), base=base, site=site, n=model.n)


def velocity_map(quat: ArrayLike, n: int) -> Array:
    """T = blockdiag(E, R0^T, E_n): MuJoCo's qvel = T [v0; w0; phidot] (module docstring)."""
    T = np.eye(FREE_QVEL + n)
    T[3:6, 3:6] = base_rotation(quat).T
    return T


def base_rotation(quat: ArrayLike) -> Array:
    """R0 (base -> inertial) of the unit quaternion [w, x, y, z], as MuJoCo computes it."""
    R = np.empty(9)
    mujoco().mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)


def set_configuration(sc: Scene, quat: ArrayLike, phi: ArrayLike, qvel: ArrayLike | None = None) -> None:
    """qpos = [r_0 = 0, quat, phi] (and qvel, default zero), then MuJoCo's position stage
    (kinematics, centroids, mass matrix; with ``qvel`` its velocity stage too)."""
    mj = mujoco()
    d = sc.data
    d.qpos[:3] = 0.0
    d.qpos[3:FREE_QPOS] = np.asarray(quat, dtype=float)
    d.qpos[FREE_QPOS:] = np.asarray(phi, dtype=float)
    d.qvel[:] = 0.0 if qvel is None else np.asarray(qvel, dtype=float)
    mj.mj_fwdPosition(sc.mj, d)
    if qvel is not None:
        mj.mj_fwdVelocity(sc.mj, d)


def mass_matrix(sc: Scene) -> Array:
    """MuJoCo's dense joint-space mass matrix M_q (nv x nv) at the current configuration."""
    nv = sc.mj.nv
    M = np.zeros((nv, nv))
    mujoco().mj_fullM(sc.mj, sc.data, M)
    return M


def site_jacobian(sc: Scene) -> Array:
    """[jacp; jacr] (6 x nv) of the end-effector site, world frame, on MuJoCo's qvel."""
    nv = sc.mj.nv
    jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
    mujoco().mj_jacSite(sc.mj, sc.data, jacp, jacr, sc.site)
    return np.vstack([jacp, jacr])


def physics(sc: Scene, quat: ArrayLike, phi: ArrayLike) -> Physics:
    """MuJoCo's H_b, H_bphi (eq. 1), r_0g and J = J_m - J_b H_b^{-1} H_bphi (section 3) at
    (quat, phi) (module docstring)."""
    set_configuration(sc, quat, phi)
    T = velocity_map(quat, sc.n)
    M_nu = T.T @ mass_matrix(sc) @ T
    H_b, H_bphi = M_nu[:FREE_QVEL, :FREE_QVEL], M_nu[:FREE_QVEL, FREE_QVEL:]
    Jx = site_jacobian(sc) @ T
    J_b, J_m = Jx[:, :FREE_QVEL], Jx[:, FREE_QVEL:]
    r_0g = np.array(sc.data.subtree_com[sc.base]) - np.array(sc.data.xpos[sc.base])
    J = J_m - J_b @ np.linalg.solve(H_b, H_bphi)
    return Physics(H_b=H_b, H_bphi=H_bphi, r_0g=r_0g, J_b=J_b, J_m=J_m, J=J)


def total_momentum(sc: Scene, quat: ArrayLike, phi: ArrayLike, nu: ArrayLike) -> tuple[Array, Array]:
    """(P, L_g): MuJoCo's linear momentum (total mass x the system centroid's velocity,
    ``subtree_linvel``) and angular momentum about the system centroid (``subtree_angmom``)
    of the whole robot moving with our velocity nu = [v0; w0; phidot]."""
    mj = mujoco()
    set_configuration(sc, quat, phi, velocity_map(quat, sc.n) @ np.asarray(nu, dtype=float))
    mj.mj_subtreeVel(sc.mj, sc.data)
    mass = float(sc.mj.body_subtreemass[sc.base])
    return mass * np.array(sc.data.subtree_linvel[sc.base]), np.array(sc.data.subtree_angmom[sc.base])


def momentum_scale(sc: Scene) -> tuple[float, float]:
    """The size of what cancels in ``total_momentum``'s (P, L_g) at MuJoCo's current state:
    sum_k m_k |v_k| and sum_k (m_k |r_k - r_g| |v_k| + |I_k' omega_k|) over the bodies k
    (centroid velocity v_k, angular velocity omega_k, world frame): mass x speed, the bound
    of each body's share of the totals."""
    mj = mujoco()
    m, d = sc.mj, sc.data
    r_g = np.array(d.subtree_com[sc.base])
    vel = np.zeros(6)
    P_scale = L_scale = 0.0
    for k in range(sc.base, m.nbody):
        mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, k, vel, 0)     # [omega; v] at the centroid
        R = np.array(d.ximat[k]).reshape(3, 3)                        # principal axes, world frame
        I = R @ np.diag(m.body_inertia[k]) @ R.T
        mk, speed = float(m.body_mass[k]), float(np.linalg.norm(vel[3:]))
        P_scale += mk * speed
        L_scale += mk * float(np.linalg.norm(np.array(d.xipos[k]) - r_g)) * speed + float(np.linalg.norm(I @ vel[:3]))
    return P_scale, L_scale
