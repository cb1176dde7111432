"""Proof of the division-free closed forms of symbolic/closed_forms.py (symbolic/MATH.md section 4).

The functions in ``symbolic.closed_forms`` only add, subtract and multiply, so they can be
run on matrices whose entries are independent symbols. An identity that then holds as a
polynomial identity (every coefficient cancels) holds for *every* matrix of that size,
singular or not. Two SymPy backends are used:

* ``expr``: entries ``sympy.Symbol``; an identity is proven by ``sympy.expand(lhs - rhs) == 0``.
  References: ``Matrix.det(method="berkowitz")``, ``Matrix.adjugate()``.
* ``ZZ[J]``: entries the generators of SymPy's sparse polynomial ring ZZ[j_0, ..., j_mn-1]
  (``ZZ.poly_ring``). Ring elements are kept in expanded canonical form, so ``x == 0`` is the
  same test as ``expand(x) == 0``, only much faster; it makes 4 x 5 and 4 x 6 affordable
  (``expr`` needs ~15 s for the 4 x 5 A adj(A) check alone). References:
  ``DomainMatrix.adj_det()`` (charpoly based) and the Leibniz formula.

At the real size (6 x 7, 6 x 8) the building blocks are proven symbolically in ZZ[J]
(cofactor null vector, maximal minors, row-deleted minors); the assembled Gram
adjugate/determinant are checked numerically with numpy on random full-rank and rank-5
matrices.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np
import pytest
import sympy as sp
from sympy.combinatorics import Permutation
from sympy.polys.domains import ZZ
from sympy.polys.matrices import DomainMatrix

from sc_teleop.symbolic.closed_forms import (
    adj_gram,
    cofactor_vector,
    cramer_null_and_sc,
    deleted_row_minors,
    det_gram,
    maximal_minors,
    top_minors,
)

# ----------------------------------------------------------------------------- generic matrices


class Generic:
    """A generic m x n matrix J (independent symbolic entries) with independent references."""

    def __init__(self, m: int, n: int, backend: str):
        self.m, self.n, self.backend = m, n, backend
        syms = [sp.Symbol(f"j_{i}_{k}") for i in range(m) for k in range(n)]
        if backend == "expr":
            self.J = sp.Matrix(m, n, syms)
            self.L = self.J.tolist()
            self.A_mat = self.J * self.J.T
            self.A = self.A_mat.tolist()
        elif backend == "ZZ[J]":
            self.K = ZZ.poly_ring(*syms)
            g = self.K.ring.gens
            self.L = [[g[i * n + k] for k in range(n)] for i in range(m)]
            self.J = DomainMatrix(self.L, (m, n), self.K)
            self.A_mat = self.J * self.J.transpose()
            self.A = self.A_mat.to_list()
        else:  # pragma: no cover
            raise ValueError(backend)

    def is_zero(self, x) -> bool:
        return sp.expand(x) == 0 if self.backend == "expr" else x == 0

    @functools.cached_property
    def _adj_det(self):
        if self.backend == "expr":
            return self.A_mat.adjugate().tolist(), self.A_mat.det(method="berkowitz")
        adj, det = self.A_mat.adj_det()
        return adj.to_list(), det

    @property
    def sympy_adjugate(self) -> list[list]:
        return self._adj_det[0]

    @property
    def sympy_det(self):
        return self._adj_det[1]

    def sympy_minor(self, rows, cols):
        if self.backend == "expr":
            return self.J.extract(list(rows), list(cols)).det(method="berkowitz")
        return leibniz_det([[self.L[r][c] for c in cols] for r in rows], self.K.ring)


@functools.cache
def _signed_perms(k: int):
    return [(Permutation(list(p)).signature(), p) for p in itertools.permutations(range(k))]


def leibniz_det(M: list[list], ring):
    """det M = sum_p sign(p) prod_r M[r][p(r)] (the definition; SymPy supplies the signs)."""
    acc = ring.zero
    for s, p in _signed_perms(len(M)):
        t = ring.one
        for r, c in enumerate(p):
            t = t * M[r][c]
        acc = acc + t if s > 0 else acc - t
    return acc


@functools.cache
def generic(m: int, n: int, backend: str) -> Generic:
    return Generic(m, n, backend)


def _case(m, n, backend):
    return pytest.param((m, n, backend), id=f"{backend}-{m}x{n}")


# square, wide (n = m + 1 and more), and the degenerate n = m - 1 (rank J J^T = m - 1)
GRAM_CASES = [
    _case(1, 1, "expr"),
    _case(2, 2, "expr"),
    _case(3, 3, "expr"),
    _case(2, 3, "expr"),
    _case(3, 4, "expr"),
    _case(3, 5, "expr"),
    _case(3, 2, "expr"),
    _case(4, 4, "ZZ[J]"),
    _case(4, 5, "ZZ[J]"),
    _case(4, 6, "ZZ[J]"),
]
COFACTOR_CASES = [
    _case(1, 2, "expr"),
    _case(2, 3, "expr"),
    _case(3, 4, "expr"),
    _case(4, 5, "ZZ[J]"),
]


def _first_nonzero(G: Generic, lhs, rhs):
    for i, (rl, rr) in enumerate(zip(lhs, rhs, strict=True)):
        for j, (a, b) in enumerate(zip(rl, rr, strict=True)):
            if not G.is_zero(a - b):
                return (i, j)
    return None


def _matmul(X, Y, zero=0):
    return [[functools.reduce(lambda a, b: a + b, (X[i][k] * Y[k][j] for k in range(len(Y))), zero)
             for j in range(len(Y[0]))] for i in range(len(X))]


# ----------------------------------------------------------------------------- symbolic proofs


@pytest.mark.parametrize("size", GRAM_CASES)
def test_gram_times_adj_gram_is_det_times_identity(size):
    """A adj(A) = det(A) E with A = J J^T, adj = adj_gram(J), det = SymPy's det(A)."""
    G = generic(*size)
    adj = adj_gram(G.L)
    zero = 0 if G.backend == "expr" else G.K.ring.zero
    lhs = _matmul(G.A, adj, zero)
    d = G.sympy_det
    rhs = [[d if i == j else zero for j in range(G.m)] for i in range(G.m)]
    assert _first_nonzero(G, lhs, rhs) is None
    lhs_t = _matmul(adj, G.A, zero)  # adj(A) A = det(A) E as well
    assert _first_nonzero(G, lhs_t, rhs) is None


@pytest.mark.parametrize("size", GRAM_CASES)
def test_adj_gram_equals_sympy_adjugate(size):
    G = generic(*size)
    adj = adj_gram(G.L)
    assert _first_nonzero(G, adj, G.sympy_adjugate) is None


@pytest.mark.parametrize("size", GRAM_CASES)
def test_adj_gram_is_symmetric(size):
    G = generic(*size)
    adj = adj_gram(G.L)
    assert _first_nonzero(G, adj, [list(r) for r in zip(*adj, strict=True)]) is None


@pytest.mark.parametrize("size", GRAM_CASES)
def test_det_gram_equals_det_of_gram(size):
    """Cauchy-Binet: det(J J^T) = sum of squared maximal minors (0 when n < m)."""
    G = generic(*size)
    assert G.is_zero(det_gram(G.L) - G.sympy_det)


@pytest.mark.parametrize("size", GRAM_CASES)
def test_maximal_minors_equal_det_of_column_submatrices(size):
    G = generic(*size)
    mins = maximal_minors(G.L)
    expected_keys = set(itertools.combinations(range(G.n), G.m))
    assert set(mins) == expected_keys
    for C, v in mins.items():
        assert G.is_zero(v - G.sympy_minor(range(G.m), C)), C


@pytest.mark.parametrize("size", GRAM_CASES)
def test_top_minors_equal_det_of_leading_rows(size):
    """Every level k of the DP table: det(J[0:k, C]) for all k-column subsets C."""
    G = generic(*size)
    levels = top_minors(G.L, G.m)
    for k in range(1, G.m + 1):
        for C, v in levels[k].items():
            assert G.is_zero(v - G.sympy_minor(range(k), C)), (k, C)


@pytest.mark.parametrize("size", GRAM_CASES)
def test_deleted_row_minors_equal_signed_row_deleted_dets(size):
    """W[j][K] = (-1)^j det(J without row j, columns K), |K| = m - 1."""
    G = generic(*size)
    W = deleted_row_minors(G.L)
    assert len(W) == G.m
    for j, Wj in enumerate(W):
        rows = [r for r in range(G.m) if r != j]
        assert set(Wj) == set(itertools.combinations(range(G.n), G.m - 1))
        for K, v in Wj.items():
            assert G.is_zero(v - (-1) ** j * G.sympy_minor(rows, K)), (j, K)


@pytest.mark.parametrize("size", COFACTOR_CASES)
def test_cofactor_vector_is_in_null_space(size):
    """J n = 0 identically, n = cofactor_vector(J)."""
    G = generic(*size)
    nv = cofactor_vector(G.L)
    assert len(nv) == G.n
    for i in range(G.m):
        assert G.is_zero(sum((G.L[i][k] * nv[k] for k in range(G.n)), 0 * nv[0])), i


@pytest.mark.parametrize("size", COFACTOR_CASES)
def test_cofactor_vector_norm_squared_equals_gram_det(size):
    """|n|^2 = det(J J^T) (SymPy's determinant of the Gram matrix)."""
    G = generic(*size)
    nv = cofactor_vector(G.L)
    assert G.is_zero(sum((x * x for x in nv), 0 * nv[0]) - G.sympy_det)


@pytest.mark.parametrize("size", COFACTOR_CASES)
def test_cofactor_vector_entries_are_signed_column_deleted_dets(size):
    """n_k = (-1)^(k+1) det(J without column k), k = 1..m+1 (symbolic/MATH.md section 4)."""
    G = generic(*size)
    nv = cofactor_vector(G.L)
    for k in range(1, G.n + 1):
        cols = [c for c in range(G.n) if c != k - 1]
        assert G.is_zero(nv[k - 1] - (-1) ** (k + 1) * G.sympy_minor(range(G.m), cols)), k


@pytest.mark.parametrize("shape", [(2, 2), (2, 4), (3, 5), (6, 6), (6, 8)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_cofactor_vector_rejects_non_m_by_m_plus_1(shape):
    m, n = shape
    with pytest.raises(ValueError, match=f"{m} x {n}"):
        cofactor_vector([[1.0] * n for _ in range(m)])


# ------------------------------------------------- the real size, symbolically (ZZ[J], building blocks)


@pytest.mark.parametrize("n", [7, 8], ids=lambda n: f"6x{n}")
def test_real_size_maximal_and_row_deleted_minors_equal_leibniz_dets(n):
    """6 x 7 and 6 x 8: every maximal minor and every W[j][K] equals the Leibniz determinant.

    With W proven, adj_gram = W W^T is adj(J J^T) by the generalized Cauchy-Binet formula,
    and det_gram = sum of squared maximal minors is det(J J^T) by Cauchy-Binet.
    """
    G = generic(6, n, "ZZ[J]")
    ring = G.K.ring
    for C, v in maximal_minors(G.L).items():
        assert v == leibniz_det([[G.L[r][c] for c in C] for r in range(6)], ring), C
    for j, Wj in enumerate(deleted_row_minors(G.L)):
        for K, v in Wj.items():
            ref = leibniz_det([[G.L[r][c] for c in K] for r in range(6) if r != j], ring)
            assert v == (ref if j % 2 == 0 else -ref), (j, K)


def test_real_size_cofactor_vector_is_in_null_space_6x7():
    G = generic(6, 7, "ZZ[J]")
    nv = cofactor_vector(G.L)
    for i in range(6):
        assert sum((G.L[i][k] * nv[k] for k in range(7)), G.K.ring.zero) == 0, i


# ----------------------------------------------------------------------------- numeric, 6 x n

SEEDS = range(8)
RTOL = 1e-12


def _random(n: int, seed: int, rank: int = 6, scale: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(1000 * n + 10 * rank + seed)
    if rank == 6:
        return scale * rng.standard_normal((6, n))
    return scale * rng.standard_normal((6, rank)) @ rng.standard_normal((rank, n))


def adj_via_svd(J: np.ndarray) -> np.ndarray:
    """adj(J J^T) from the SVD J = U S V^T: J J^T = U S^2 U^T, adj = U diag(prod_{j!=i} s_j^2) U^T.

    (adj(U D U^T) = adj(U^T) adj(D) adj(U) = U adj(D) U^T for orthogonal U; valid when
    singular, and more accurate than the SVD of J J^T, whose small singular values lose
    half the digits.)
    """
    U, s, _ = np.linalg.svd(J, full_matrices=False)
    s2 = s**2
    c = np.array([np.prod(np.delete(s2, i)) for i in range(len(s2))])
    return (U * c) @ U.T


def _hadamard(J: np.ndarray) -> float:
    """prod of row norms: bounds |every maximal minor| (Hadamard), so it is the minors' scale."""
    return float(np.prod(np.linalg.norm(J, axis=1)))


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / np.abs(b).max())


NUM_SHAPES = [pytest.param(n, id=f"6x{n}") for n in (6, 7, 8)]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("n", NUM_SHAPES)
def test_numeric_adj_gram_equals_det_times_inverse_and_svd_adjugate(n, seed):
    J = _random(n, seed, scale=[1.0, 1e-3, 1e3][seed % 3])
    A = J @ J.T
    adj = np.array(adj_gram(J.tolist()))
    assert _rel(adj, adj_via_svd(J)) < RTOL
    assert _rel(adj, np.linalg.det(A) * np.linalg.inv(A)) < 1e-10  # det * inv: cond(A) amplifies
    np.testing.assert_array_equal(adj, adj.T)
    # A adj(A) = det(A) E, residual relative to |A| |adj(A)| (backward-error scale)
    res = A @ adj - det_gram(J.tolist()) * np.eye(6)
    assert np.abs(res).max() <= RTOL * np.abs(A).max() * np.abs(adj).max()


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("n", NUM_SHAPES)
def test_numeric_det_gram_and_maximal_minors_equal_numpy(n, seed):
    J = _random(n, seed)
    L = J.tolist()
    det_svd = float(np.prod(np.linalg.svd(J, compute_uv=False) ** 2))
    assert abs(det_gram(L) - det_svd) <= RTOL * det_svd
    assert abs(det_gram(L) - np.linalg.det(J @ J.T)) <= 1e-10 * det_svd
    for C, v in maximal_minors(L).items():
        assert abs(v - np.linalg.det(J[:, list(C)])) <= RTOL * _hadamard(J), C


@pytest.mark.parametrize("seed", SEEDS)
def test_numeric_cofactor_vector_null_space_and_norm_6x7(seed):
    J = _random(7, seed)
    nv = np.array(cofactor_vector(J.tolist()))
    assert np.abs(J @ nv).max() <= RTOL * np.abs(J).max() * np.abs(nv).max()
    det_svd = float(np.prod(np.linalg.svd(J, compute_uv=False) ** 2))
    assert abs(nv @ nv - det_svd) <= RTOL * det_svd
    assert abs(nv @ nv - det_gram(J.tolist())) <= RTOL * det_svd
    # n spans the null space: it is parallel to the last right singular vector
    v7 = np.linalg.svd(J)[2][-1]
    assert abs(abs(v7 @ nv) - np.linalg.norm(nv)) <= RTOL * np.linalg.norm(nv)


@pytest.mark.parametrize("seed", SEEDS)
def test_numeric_rank5_cofactor_vector_vanishes_6x7(seed):
    """n = 0 exactly when rank J < 6 (here to roundoff, relative to the minors' scale)."""
    J = _random(7, seed, rank=5, scale=[1.0, 1e-3, 1e3][seed % 3])
    nv = np.array(cofactor_vector(J.tolist()))
    assert np.abs(nv).max() <= 1e-14 * _hadamard(J)
    # a rank-6 matrix has n != 0 at the same scale
    J6 = _random(7, seed)
    assert np.abs(cofactor_vector(J6.tolist())).max() > 1e-3 * _hadamard(J6)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("n", NUM_SHAPES)
def test_numeric_rank5_det_gram_vanishes_and_adj_gram_equals_svd_adjugate(n, seed):
    J = _random(n, seed, rank=5, scale=[1.0, 1e-3, 1e3][seed % 3])
    L = J.tolist()
    h = _hadamard(J)
    assert max(abs(v) for v in maximal_minors(L).values()) <= 1e-14 * h
    assert 0.0 <= det_gram(L) <= (1e-14 * h) ** 2 * len(maximal_minors(L))
    adj = np.array(adj_gram(L))
    ref = adj_via_svd(J)
    assert _rel(adj, ref) < RTOL
    # adj of a rank-5 Gram matrix is rank 1 and PSD: adj = (prod of nonzero eigenvalues) u u^T
    A = J @ J.T
    assert np.abs(A @ adj).max() <= RTOL * np.abs(A).max() * np.abs(adj).max()
    lam = np.linalg.eigvalsh(adj)
    assert lam[-1] > 0 and np.all(np.abs(lam[:-1]) <= RTOL * lam[-1])


# ------------------------------------------- the Cramer route used by the laws (n = m + 1)


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_cramer_route_equals_transposed_jacobian_times_adjugate_identically(m):
    """closed_forms.cramer_null_and_sc: x == J^T adj(J J^T) b and n == cofactor vector, as
    polynomial identities in the entries of a generic m x (m+1) J and a generic b
    (ZZ[J, b]; m = 4 is the 4 x 5 case)."""

    syms = [sp.Symbol(f"j_{i}_{k}") for i in range(m) for k in range(m + 1)]
    bsyms = [sp.Symbol(f"b_{i}") for i in range(m)]
    ring = ZZ.poly_ring(*(syms + bsyms)).ring
    g = ring.gens
    J = [[g[i * (m + 1) + k] for k in range(m + 1)] for i in range(m)]
    b = list(g[m * (m + 1):])
    n, x = cramer_null_and_sc(J, b)
    adj = adj_gram(J)
    expect = [sum((J[i][k] * sum((adj[i][j] * b[j] for j in range(m)), ring.zero) for i in range(m)), ring.zero)
              for k in range(m + 1)]
    assert all(xi - ei == 0 for xi, ei in zip(x, expect, strict=True))
    assert all(ni - ci == 0 for ni, ci in zip(n, cofactor_vector(J), strict=True))


@pytest.mark.parametrize("seed", range(5))
def test_cramer_route_numeric_6x7_full_and_rank_deficient(seed):
    rng = np.random.default_rng(seed)
    for rank in (6, 5):
        J = rng.standard_normal((6, rank)) @ rng.standard_normal((rank, 7))
        b = rng.standard_normal(6)
        n, x = cramer_null_and_sc(J.tolist(), b.tolist())
        expect = J.T @ adj_via_svd(J) @ b
        scale = np.abs(J.T).max() * np.abs(adj_via_svd(J)).max() * np.abs(b).max() * 42
        assert np.abs(np.array(x) - expect).max() <= 1e-13 * scale
