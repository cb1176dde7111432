"""closed_forms.householder_sc, the laws' route to x = J^T adj(J J^T) b, n and det(A):
against the polynomial closed forms and numpy for every number of reflections, at exact
rank deficiency, with zero columns (the reflector floor), and in float32."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sc_teleop.symbolic import closed_forms as cf
from sc_teleop.symbolic.laws import has_nullspace

FLOAT_OPS = (math.sqrt, max, abs, lambda a, b: 1 if a >= b else 0)


def _np_ops(dtype):
    return (lambda x: dtype(np.sqrt(x)), lambda a, b: dtype(max(a, b)), lambda x: dtype(abs(x)),
            lambda a, b: dtype(1) if a >= b else dtype(0))


def _reference(J, b):
    A = J @ J.T
    adj = np.linalg.det(A) * np.linalg.inv(A)
    n = None
    if J.shape[1] == J.shape[0] + 1:
        n = np.array([(-1) ** k * np.linalg.det(np.delete(J, k, 1)) for k in range(J.shape[1])])
    return J.T @ adj @ b, np.linalg.det(A), n


@pytest.mark.parametrize("k", [None, 0, 1, 2, 3, 4, 5, 6])
def test_matches_numpy_for_every_number_of_reflections(k):
    rng = np.random.default_rng(11)
    for _ in range(200):
        J = rng.standard_normal((6, 7)) * rng.uniform(0.01, 3.0)
        b = rng.standard_normal(6)
        x, det_A, n = cf.householder_sc(FLOAT_OPS, J.tolist(), b.tolist(), True, k)
        xr, dr, nr = _reference(J, b)
        cond = np.linalg.cond(J)
        tol = 1e-13 * cond ** 2
        assert np.linalg.norm(np.array(x) - xr) <= tol * np.linalg.norm(xr)
        assert abs(det_A - dr) <= tol * dr
        assert np.linalg.norm(np.array(n) - nr) <= tol * np.linalg.norm(nr)


@pytest.mark.parametrize("nc", [6, 7, 8, 9])
def test_full_factorization_any_number_of_columns(nc):
    rng = np.random.default_rng(nc)
    for _ in range(100):
        J = rng.standard_normal((6, nc))
        b = rng.standard_normal(6)
        x, det_A, n = cf.householder_sc(FLOAT_OPS, J.tolist(), b.tolist(), has_nullspace(nc))
        xr, dr, _ = _reference(J, b)
        tol = 1e-13 * np.linalg.cond(J) ** 2
        assert np.linalg.norm(np.array(x) - xr) <= tol * np.linalg.norm(xr)
        assert abs(det_A - dr) <= tol * dr


def test_equals_the_cramer_route_on_integer_matrices():
    """Small integer matrices: the Householder route equals the division-free Cramer route
    (exact integers) to rounding."""
    rng = np.random.default_rng(5)
    for _ in range(100):
        J = rng.integers(-4, 5, (6, 7)).astype(float)
        b = rng.integers(-4, 5, 6).astype(float)
        n_c, x_c = cf.cramer_null_and_sc(J.tolist(), b.tolist())
        x, det_A, n = cf.householder_sc(FLOAT_OPS, J.tolist(), b.tolist(), True, 2)
        scale = max(1.0, float(np.max(np.abs(x_c))))
        assert np.max(np.abs(np.array(x) - x_c)) <= 1e-9 * scale
        assert np.max(np.abs(np.array(n) - n_c)) <= 1e-9 * max(1.0, float(np.max(np.abs(n_c))))
        assert abs(det_A - float(np.dot(n_c, n_c))) <= 1e-9 * max(1.0, float(np.dot(n_c, n_c)))


@pytest.mark.parametrize("k", [None, 2])
def test_rank_deficient_gives_n_zero_and_finite_x(k):
    """rank J = 5: n = 0, det(A) = 0 and x = J^T adj(A) b = 0 (adj(A) = p u u^T with
    J^T u = 0), all to rounding, nothing blows up."""
    rng = np.random.default_rng(2)
    for _ in range(100):
        U = rng.standard_normal((6, 5))
        J = U @ rng.standard_normal((5, 7))
        b = rng.standard_normal(6)
        x, det_A, n = cf.householder_sc(FLOAT_OPS, J.tolist(), b.tolist(), True, k)
        s = np.linalg.norm(J)
        assert np.all(np.isfinite(x)) and np.all(np.isfinite(n))
        assert abs(det_A) <= 1e-24 * s ** 12
        assert np.linalg.norm(n) <= 1e-12 * s ** 6
        assert np.linalg.norm(x) <= 1e-12 * s ** 11 * np.linalg.norm(b)


def test_zero_columns_use_the_floor_and_stay_exact():
    """A zero row of J (a zero column of J^T): the reflector's divisor is floored at
    HOUSEHOLDER_FLOOR^2, nothing divides by zero, det(A) = 0 and n = 0 exactly."""
    rng = np.random.default_rng(4)
    for row in range(6):
        J = rng.standard_normal((6, 7))
        J[row] = 0.0
        b = rng.standard_normal(6)
        x, det_A, n = cf.householder_sc(FLOAT_OPS, J.tolist(), b.tolist(), True, 2)
        assert det_A == 0.0
        assert all(v == 0.0 for v in n)
        assert np.all(np.isfinite(x))
    J = np.zeros((6, 7))
    x, det_A, n = cf.householder_sc(FLOAT_OPS, J.tolist(), [1.0] * 6, True, 2)
    assert det_A == 0.0 and all(v == 0.0 for v in x) and all(v == 0.0 for v in n)


def test_float32_evaluation_is_bounded_and_close():
    """The same construction in float32 arithmetic: finite, and within float accuracy of
    double for well-conditioned J."""
    ops = _np_ops(np.float32)
    rng = np.random.default_rng(8)
    for _ in range(100):
        J = rng.standard_normal((6, 7))
        b = rng.standard_normal(6)
        J32 = [[np.float32(v) for v in r] for r in J]
        b32 = [np.float32(v) for v in b]
        x, det_A, n = cf.householder_sc(ops, J32, b32, True, 2)
        assert all(isinstance(v, np.float32) for v in list(x) + list(n))
        xr, dr, nr = _reference(J.astype(np.float32).astype(float), np.array(b32, float))
        tol = 1e-5 * np.linalg.cond(J) ** 2
        assert np.linalg.norm(np.array(x, float) - xr) <= tol * np.linalg.norm(xr)
        assert np.linalg.norm(np.array(n, float) - nr) <= tol * np.linalg.norm(nr)


def test_bad_shapes_are_refused():
    J = np.ones((6, 8)).tolist()
    with pytest.raises(ValueError, match="m x \\(m\\+1\\)"):
        cf.householder_sc(FLOAT_OPS, J, [1.0] * 6, True)
    with pytest.raises(ValueError, match="partial factorization"):
        cf.householder_sc(FLOAT_OPS, J, [1.0] * 6, False, 2)
    with pytest.raises(ValueError, match="nc >= m"):
        cf.householder_sc(FLOAT_OPS, np.ones((6, 5)).tolist(), [1.0] * 6, False)
