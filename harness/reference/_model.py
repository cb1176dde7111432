"""Input validation and conversion for the reference implementation.

The robot model arrives as a plain dict in SpaceDyn notation (symbolic/MATH.md section 1,
symbolic/MODEL.md). Everything is converted to float numpy arrays here once, so the
numeric modules can assume clean shapes and only ever raise on bad input here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Arrays", "Model", "SpaceDyn", "as_model", "as_phi", "as_quat", "as_scalar", "as_vector"]

#: a model as the caller gives it: a dict in SpaceDyn notation (the keys of _KEYS)
SpaceDyn = Mapping[str, Any]
#: a validated model: those keys as float arrays (m0 a float) plus ``n``, the number of joints
Model = dict[str, Any]
#: named arrays: frames, momentum matrices, the outputs of a function by name
Arrays = dict[str, np.ndarray]

_KEYS = ("m0", "I0", "m", "I", "c0", "cc_own", "cc_next", "Qi", "ce", "Qe")

# Tolerance on |quat| - 1. Looser than round-off so integrators that renormalize
# only now and then still pass, tight enough that a non-quaternion is rejected
# rather than silently turned into a scaled "rotation".
_QUAT_NORM_TOL = 1e-6


def _array(value: ArrayLike, name: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not numeric ({exc})") from None
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains non-finite values")
    return arr


def as_model(model: object) -> Model:
    """Validate a SpaceDyn-notation model dict and return numpy arrays.

    Returned keys: the input keys as arrays plus ``n`` (number of joints).
    A ``ValueError`` names the offending key.
    """
    if not isinstance(model, dict):
        raise ValueError(f"model: expected a dict, got {type(model).__name__}")
    missing = [k for k in _KEYS if k not in model]
    if missing:
        raise ValueError(f"model: missing keys {missing}")
    m = np.asarray(model["m"], dtype=float)
    if m.ndim != 1 or m.size < 1:
        raise ValueError(f"model['m']: expected a list of n >= 1 masses, got shape {m.shape}")
    n = m.size
    out: Model = {"n": n}
    out["m0"] = float(_array(model["m0"], "model['m0']", ()))
    out["I0"] = _array(model["I0"], "model['I0']", (3, 3))
    out["m"] = _array(m, "model['m']", (n,))
    out["I"] = _array(model["I"], "model['I']", (n, 3, 3))
    out["c0"] = _array(model["c0"], "model['c0']", (3,))
    out["cc_own"] = _array(model["cc_own"], "model['cc_own']", (n, 3))
    cc_next = np.asarray(model["cc_next"], dtype=float)
    if n == 1 and cc_next.size == 0:
        # A one-link arm has no joint 2; accept [] as well as an empty (0, 3).
        cc_next = np.zeros((0, 3))
    out["cc_next"] = _array(cc_next, "model['cc_next']", (n - 1, 3))
    out["Qi"] = _array(model["Qi"], "model['Qi']", (n, 3))
    out["ce"] = _array(model["ce"], "model['ce']", (3,))
    out["Qe"] = _array(model["Qe"], "model['Qe']", (3,))
    if out["m0"] <= 0 or np.any(out["m"] <= 0):
        raise ValueError("model['m0'] / model['m']: masses must be positive")
    return out


def as_quat(quat: ArrayLike) -> np.ndarray:
    """Validate a [w, x, y, z] unit quaternion (base -> inertial)."""
    q = _array(quat, "quat", (4,))
    norm = np.linalg.norm(q)
    if abs(norm - 1.0) > _QUAT_NORM_TOL:
        raise ValueError(f"quat: expected a unit quaternion, |quat| = {norm!r}")
    # Remove the admitted round-off so R_0 is orthogonal to machine precision.
    return q / norm


def as_phi(phi: ArrayLike, n: int) -> np.ndarray:
    return _array(phi, "phi", (n,))


def as_vector(value: ArrayLike, name: str, size: int) -> np.ndarray:
    return _array(value, name, (size,))


def as_scalar(value: ArrayLike, name: str) -> float:
    return float(_array(value, name, ()))
