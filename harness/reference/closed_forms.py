"""Division-free closed forms: det(A), adj(A), cofactor null vector, c (symbolic/MATH.md section 4).

A = J J^T is 6x6 (the paper's J^T J in eqs. (10), (13) is a dimension typo, see symbolic/MATH.md).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._model import Arrays, Model, SpaceDyn, as_model, as_phi, as_quat
from .jacobian import _gjacobian
from .kinematics import _frames
from .momentum import _momentum

__all__ = ["adjugate", "cofactor_null_vector", "closed_forms"]


def adjugate(A: np.ndarray) -> np.ndarray:
    """adj(A) via the SVD A = U diag(s) V^T: adj(A) = det(U) det(V) V diag(prod_{j!=i} s_j) U^T.

    Products over the other singular values are formed directly, never as det/s_i,
    so the result stays exact (to round-off) when A is singular (paper eq. (12)).
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A: expected a square matrix, got shape {A.shape}")
    U, s, Vt = np.linalg.svd(A)
    k = s.size
    s_other = np.array([np.prod(np.delete(s, i)) for i in range(k)])
    sign = np.linalg.det(U) * np.linalg.det(Vt)  # +-1; det(V) = det(V^T)
    return sign * (Vt.T * s_other) @ U.T


def has_cofactor_vector(n_joints: int) -> bool:
    """Whether the 6 x n_joints J has a cofactor null vector: a (k, k+1) matrix, k = 6 task rows."""
    return n_joints == 6 + 1


def cofactor_null_vector(J: np.ndarray) -> np.ndarray:
    """n_k = (-1)^(k+1) det(J with column k removed), k = 1..n, for a (n-1) x n J.

    Laplace expansion of det([J_row; J]) (a repeated row) shows J n = 0, and
    Cauchy-Binet gives |n|^2 = det(J J^T) (symbolic/MATH.md section 4).
    """
    rows, cols = J.shape
    if cols != rows + 1:
        raise ValueError(f"J: cofactor null vector needs shape (k, k+1), got {J.shape}")
    # 0-based column index i corresponds to k = i + 1, so the sign is (-1)^i.
    return np.array([(-1.0) ** i * np.linalg.det(np.delete(J, i, axis=1)) for i in range(cols)])


def _closed_forms(mdl: Model, f: Arrays) -> tuple[Arrays, np.ndarray, Arrays]:
    """(the closed forms, J, the momentum matrices) on validated inputs."""
    mom = _momentum(mdl, f)
    J = _gjacobian(mdl, f, mom)
    A = J @ J.T
    # det(J J^T) = prod sigma_i(J)^2: conditioned like J, not like A = J J^T (whose
    # condition number is squared), so near singularities it stays accurate to eps*cond(J).
    sigma = np.linalg.svd(J, compute_uv=False)
    out = {"det_A": np.array(np.prod(sigma**2)), "adj_A": adjugate(A)}
    if has_cofactor_vector(mdl["n"]):
        n_cof = cofactor_null_vector(J)
        c = mom["Ht_wphi"] @ n_cof
        out.update({"n_cof": n_cof, "c": c, "cTc": np.array(c @ c)})
    return out, J, mom


def closed_forms(model: SpaceDyn, quat: ArrayLike, phi: ArrayLike) -> Arrays:
    """det_A (), adj_A (6,6); for n = 7 also n_cof (7,), c = Ht_wphi n_cof (3,), cTc ().

    The null vector is only defined for one degree of redundancy (6 x 7 J), hence
    the n = 7 restriction on n_cof, c and cTc.
    """
    mdl = as_model(model)
    f = _frames(mdl, as_quat(quat), as_phi(phi, mdl["n"]))
    return _closed_forms(mdl, f)[0]
