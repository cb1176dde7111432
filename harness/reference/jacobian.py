"""Generalized Jacobian J_GJ (symbolic/MATH.md section 3; Yoshida & Umetani 1989, paper ref. [11])."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._model import Arrays, Model, SpaceDyn, as_model, as_phi, as_quat
from .kinematics import _frames, skew
from .momentum import _momentum

__all__ = ["gjacobian"]


def _manipulator_jacobian(f: Arrays) -> np.ndarray:
    """J_m = [J_Te; J_Re] of the end-effector point with the base held fixed."""
    p, z, p_e = f["p"], f["z"], f["p_e"]
    return np.vstack([np.cross(z, p_e - p).T, z.T])     # columns z_j x (p_e - p_j); z_j


def _gjacobian(mdl: Model, f: Arrays, mom: Arrays | None = None) -> np.ndarray:
    if mom is None:
        mom = _momentum(mdl, f)
    J_m = _manipulator_jacobian(f)
    # J_b carries base motion to the end effector: v_e = v0 + w0 x (p_e - r_0).
    J_b = np.eye(6)
    J_b[0:3, 3:6] = -skew(f["p_e"] - f["r"][0])
    # Zero momentum: [v0; w0] = -H_b^{-1} H_bphi phidot. Solve rather than invert.
    return J_m - J_b @ np.linalg.solve(mom["H_b"], mom["H_bphi"])


def gjacobian(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike) -> Arrays:
    """J (6, n) = J_m - J_b H_b^{-1} H_bphi; rows [v_e; w_e], inertial frame."""
    mdl = as_model(model)
    f = _frames(mdl, as_quat(quat), as_phi(phi, mdl["n"]))
    return {"J": _gjacobian(mdl, f)}
