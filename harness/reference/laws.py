"""The five redundancy-resolution laws (symbolic/MATH.md section 5; paper eqs. (6)-(14)).

Each law(model, quat, phi, S, ell, param) returns the joint rates phidot (n,) and
the base angular velocity w0 (3,) it causes under zero momentum,
w0 = -Ht_w^{-1} Ht_wphi phidot (paper eq. (2)).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ._model import Arrays, Model, SpaceDyn, as_model, as_phi, as_quat, as_scalar, as_vector
from .closed_forms import _closed_forms, has_cofactor_vector
from .jacobian import _gjacobian
from .kinematics import _frames
from .momentum import _momentum

__all__ = ["pinv", "nullspace", "sc_pinv", "sc_nullspace", "dls", "LAWS"]


def _setup(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike, S: ArrayLike,
           ell: ArrayLike) -> tuple[Model, Arrays, np.ndarray, float]:
    mdl = as_model(model)
    f = _frames(mdl, as_quat(quat), as_phi(phi, mdl["n"]))
    return mdl, f, as_vector(S, "S", 6), as_scalar(ell, "ell")


def _require_cofactor_vector(mdl: Model, law: str) -> None:
    # The projection uses the cofactor null vector, defined for a 6 x (6 + 1) J only.
    if not has_cofactor_vector(mdl["n"]):
        raise ValueError(f"{law} requires n = {6 + 1} joints, model has n = {mdl['n']}")


def _result(mom: Arrays, phidot: np.ndarray) -> Arrays:
    w0 = -np.linalg.solve(mom["Ht_w"], mom["Ht_wphi"] @ phidot)
    return {"phidot": phidot, "w0": w0}


def _pinv_apply(J: np.ndarray, x: np.ndarray) -> np.ndarray:
    """J^+ x = J^T (J J^T)^{-1} x for full-row-rank J, via the SVD of J (J^+ = V S^-1 U^T).

    Mathematically eq. (10); numerically conditioned like J rather than like J J^T, so
    near singularities it stays within eps*cond(J) of the exact value. At an exactly
    singular J it divides by a zero singular value and returns non-finite values, like
    the literal formula.
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        return Vt.T @ ((U.T @ x) / s)


def pinv(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike, S: ArrayLike, ell: ArrayLike,
        param: ArrayLike | None = None) -> Arrays:
    """phidot = J^T A^{-1} (ell S): paper eq. (6) with gamma = 0 and eq. (10) (typo fixed)."""
    mdl, f, S, ell = _setup(model, quat, phi, S, ell)
    mom = _momentum(mdl, f)
    J = _gjacobian(mdl, f, mom)
    phidot = _pinv_apply(J, ell * S)
    return _result(mom, phidot)


def nullspace(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike, S: ArrayLike, ell: ArrayLike,
        param: ArrayLike | None = None) -> Arrays:
    """phidot = (E - n c^T Ht_wphi / (c^T c)) J^T A^{-1} (ell S): paper eqs. (9), (11)."""
    mdl, f, S, ell = _setup(model, quat, phi, S, ell)
    _require_cofactor_vector(mdl, "nullspace")
    cf, J, mom = _closed_forms(mdl, f)
    n_cof, c = cf["n_cof"], cf["c"]
    phidot_p = _pinv_apply(J, ell * S)
    phidot = phidot_p - n_cof * (c @ (mom["Ht_wphi"] @ phidot_p)) / (c @ c)
    return _result(mom, phidot)


def sc_pinv(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike, S: ArrayLike, ell: ArrayLike,
        param: ArrayLike | None = None) -> Arrays:
    """phidot = ell J^T adj(A) S: paper eq. (14) (adj(J J^T), typo fixed)."""
    mdl, f, S, ell = _setup(model, quat, phi, S, ell)
    cf, J, mom = _closed_forms(mdl, f)
    phidot = ell * (J.T @ (cf["adj_A"] @ S))
    return _result(mom, phidot)


def sc_nullspace(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike, S: ArrayLike, ell: ArrayLike,
        param: ArrayLike) -> Arrays:
    """phidot = ell (E - sbar n c^T Ht_wphi) J^T adj(A) S, sbar = 1/max(c^T c, eps): paper eq. (13).

    param = eps. The clamp reads the paper's "restrict it when it reaches a certain
    small value eps" as bounding sbar by 1/eps (symbolic/MATH.md section 5).
    """
    mdl, f, S, ell = _setup(model, quat, phi, S, ell)
    _require_cofactor_vector(mdl, "sc_nullspace")
    eps = as_scalar(param, "param")
    if eps <= 0:
        raise ValueError(f"param: sc_nullspace needs eps > 0, got {eps!r}")
    cf, J, mom = _closed_forms(mdl, f)
    n_cof, c = cf["n_cof"], cf["c"]
    sbar = 1.0 / max(float(c @ c), eps)
    phidot_sc = J.T @ (cf["adj_A"] @ S)
    phidot = ell * (phidot_sc - sbar * n_cof * (c @ (mom["Ht_wphi"] @ phidot_sc)))
    return _result(mom, phidot)


def dls(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike, S: ArrayLike, ell: ArrayLike,
        param: ArrayLike) -> Arrays:
    """phidot = J^T (A + lambda^2 E)^{-1} (ell S), lambda = param (baseline, paper refs. [8, 9])."""
    mdl, f, S, ell = _setup(model, quat, phi, S, ell)
    lam = as_scalar(param, "param")
    mom = _momentum(mdl, f)
    J = _gjacobian(mdl, f, mom)
    phidot = J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(6), ell * S)
    return _result(mom, phidot)


#: the laws by name, each (model, quat, phi, S, ell, param) -> {phidot, w0}
LAWS: dict[str, Callable[..., Arrays]] = {
    "pinv": pinv,
    "nullspace": nullspace,
    "sc_pinv": sc_pinv,
    "sc_nullspace": sc_nullspace,
    "dls": dls,
}
