"""Constant rotations of the model (numpy, float): the elementary rotations, the two
roll-pitch-yaw conventions (SpaceDyn's and URDF's), the decomposition back to SpaceDyn's,
the alignment of z with a joint axis, and the snapping of rounding residues
(symbolic/MATH.md section 1: R_i = R_{i-1} Rx(Qi_1) Ry(Qi_2) Rz(Qi_3 + phi_i)).

The joint rotation Rz(phi_i) is symbolic and lives in kinematics.py; harness/reference/
keeps its own rotations on purpose (an independent derivation)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Matrix = NDArray[np.float64]

#: entries within this of 0, +1 or -1 are rounding residues (cos(pi/2) = 6.1e-17)
ENTRY_SNAP = 4.0 * np.finfo(float).eps
#: angles within this of a multiple of pi/2 are that multiple
ANGLE_SNAP = 1e-12


def snap(R: ArrayLike) -> Matrix:
    """Fold the rounding of cos(pi/2) etc. to exact 0 and +-1 (model constants only).

    cos(pi/2) evaluates to 6.1e-17, a rounding of the angle, not a geometric offset;
    keeping it would put dense, physically meaningless terms into the generated code.
    The change is below 1e-15 absolute, far inside every tolerance of the project.
    """
    a = np.array(R, dtype=float)
    for target in (0.0, 1.0, -1.0):
        a[np.abs(a - target) < ENTRY_SNAP] = target
    return np.asarray(a + 0.0, dtype=np.float64)     # -0.0 -> 0.0


def rot_x(t: float) -> Matrix:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(t: float) -> Matrix:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(t: float) -> Matrix:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy(Q: ArrayLike) -> Matrix:
    """SpaceDyn roll-pitch-yaw as an active rotation: Rx(Q1) Ry(Q2) Rz(Q3)."""
    q = np.asarray(Q, dtype=float)
    return rot_x(float(q[0])) @ rot_y(float(q[1])) @ rot_z(float(q[2]))


def urdf_rpy(rpy_: ArrayLike) -> Matrix:
    """URDF ``<origin rpy="r p y">``: fixed-axis roll, pitch, yaw, R = Rz(y) Ry(p) Rx(r)."""
    q = np.asarray(rpy_, dtype=float)
    return snap(rot_z(float(q[2])) @ rot_y(float(q[1])) @ rot_x(float(q[0])))


def snap_angle(t: float) -> float:
    """t, or the multiple of pi/2 within ANGLE_SNAP of it (0, +-pi/2, pi)."""
    k = round(t / (math.pi / 2))
    if abs(t - k * (math.pi / 2)) <= ANGLE_SNAP:
        if k % 4 == 0:
            return 0.0
        if k % 4 == 2:
            return math.pi
        return math.pi / 2 if k % 4 == 1 else -math.pi / 2
    return t + 0.0


def matrix_to_rpy(R: ArrayLike) -> Matrix:
    """Q with Rx(Q1) Ry(Q2) Rz(Q3) = R (a rotation matrix), the inverse of ``rpy``.

    Q2 = atan2(R02, hypot(R00, R01)) and Q1 = atan2(-R12, R22) (any value at gimbal lock);
    Q3 is then read from Ry(Q2)^T Rx(Q1)^T R, which compensates the error of Q1 so the
    product reproduces R to rounding even near Q2 = +-pi/2.
    """
    R = np.asarray(R, dtype=float)
    b = math.atan2(R[0, 2], math.hypot(R[0, 0], R[0, 1]))
    a = math.atan2(-R[1, 2], R[2, 2]) if abs(R[1, 2]) + abs(R[2, 2]) > 0.0 else 0.0
    a, b = snap_angle(a), snap_angle(b)
    M = rot_y(b).T @ rot_x(a).T @ R
    c = snap_angle(math.atan2(M[1, 0], M[0, 0]))
    return np.array([a, b, c], dtype=np.float64)


def axis_alignment(axis: ArrayLike) -> Matrix:
    """A constant rotation A with A e_z = axis (unit): E for +z, the smallest rotation for
    axis . e_z >= 0, else (smallest rotation onto -axis) Rx(pi). Exact for +-x, +-y, +-z."""
    a = np.asarray(axis, dtype=float)

    def smallest(u: Matrix) -> Matrix:               # e_z -> u, u_z >= 0 (Rodrigues)
        K = np.array([[0.0, 0.0, u[0]], [0.0, 0.0, u[1]], [-u[0], -u[1], 0.0]])  # S(e_z x u)
        return np.asarray(np.eye(3) + K + (K @ K) / (1.0 + u[2]), dtype=np.float64)

    if a[2] >= 0.0:
        return snap(smallest(a))
    return snap(smallest(-a) @ np.diag([1.0, -1.0, -1.0]))
