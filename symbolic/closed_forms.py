"""Closed forms that never divide (paper eq. 12; symbolic/MATH.md section 4).

For J (m x n, n >= m; m = 6 here) and A = J J^T this module builds, with products and
sums only:

* the maximal minors of J, by Laplace expansion along rows with every lower-order minor
  computed once (dynamic programming over column subsets, sum_k C(n,k) k products
  instead of n!/(n-m)! per minor);
* the cofactor null-space vector n_k = (-1)^(k+1) det(J without column k) (n = m + 1);
* det(A) by the Cauchy-Binet formula, det(J J^T) = sum_K det(J[:, K])^2 over the
  m-column subsets K (for n = m + 1 this is |n|^2): a sum of squares, never negative;
* adj(A) by the generalized Cauchy-Binet formula for the (m-1)-minors of a product,
  minor_{-j,-i}(J J^T) = sum_K minor_{-j,K}(J) minor_{-i,K}(J) over the (m-1)-column
  subsets K, so adj(A)_{ij} = (-1)^(i+j) minor_{-j,-i}(A) = (W W^T)_{ij} with
  W[i, K] = (-1)^i minor_{-i,K}(J). adj(A) is thereby symmetric positive semidefinite
  by construction. The (m-1)-minors of J with row j deleted come from the
  complementary-minor Laplace expansion (rows above j times rows below j).

The functions work on nested lists of scalars of any ring (CasADi SX, float, SymPy), so
the same construction is proven identically in ``tests/test_closed_forms_sympy.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import combinations
from typing import Any

#: a matrix of scalars (CasADi SX entries, floats or sympy expressions) as rows
Rows = Sequence[Sequence[Any]]
#: minors by their sorted column tuple
Minors = dict[tuple[int, ...], Any]
#: (sqrt, fmax, fabs, ge) of the scalar type
Ops = tuple[Callable[..., Any], Callable[..., Any], Callable[..., Any], Callable[..., Any]]


def _sgn(k: int) -> int:
    return -1 if k % 2 else 1


def top_minors(M: Rows, k_max: int) -> list[Minors]:
    """levels[k][C] = det(M[0:k, C]) for every sorted column tuple C with |C| = k <= k_max.

    Laplace expansion along the last row of each k x k minor:
    det(M[0:k, C]) = sum_idx (-1)^(k-1+idx) M[k-1][C_idx] det(M[0:k-1, C without C_idx]).
    """
    ncols = len(M[0])
    levels: list[Minors] = [{(): 1}]
    for k in range(1, k_max + 1):
        row = M[k - 1]
        cur = {}
        for C in combinations(range(ncols), k):
            acc = 0
            for idx, c in enumerate(C):
                sub = levels[k - 1][C[:idx] + C[idx + 1:]]
                term = row[c] * sub
                acc = acc + term if _sgn(k - 1 + idx) > 0 else acc - term
            cur[C] = acc
        levels.append(cur)
    return levels


def bottom_minors(M: Rows, k_max: int) -> list[Minors]:
    """levels[k][C] = det(M[m-k:m, C]) (the last k rows), expanding along the first row."""
    m, ncols = len(M), len(M[0])
    levels: list[Minors] = [{(): 1}]
    for k in range(1, k_max + 1):
        row = M[m - k]
        cur = {}
        for C in combinations(range(ncols), k):
            acc = 0
            for idx, c in enumerate(C):
                term = row[c] * levels[k - 1][C[:idx] + C[idx + 1:]]
                acc = acc + term if idx % 2 == 0 else acc - term
            cur[C] = acc
        levels.append(cur)
    return levels


def maximal_minors(M: Rows) -> Minors:
    """{C: det(M[:, C])} over all m-column subsets C of the m x n matrix M."""
    m = len(M)
    return top_minors(M, m)[m]


def cofactor_vector(M: Rows) -> list[Any]:
    """n_k = (-1)^(k+1) det(M without column k), k = 1..m+1, for an m x (m+1) matrix.

    M n = 0 identically (each row i of M n is the determinant of M with row i repeated),
    |n|^2 = det(M M^T) (Cauchy-Binet), and n = 0 exactly when rank M < m.
    """
    m, ncols = len(M), len(M[0])
    if ncols != m + 1:
        raise ValueError(f"the cofactor null-space vector needs an m x (m+1) matrix, got {m} x {ncols}")
    mins = maximal_minors(M)
    out = []
    for k in range(ncols):
        C = tuple(c for c in range(ncols) if c != k)
        out.append(mins[C] if k % 2 == 0 else -mins[C])
    return out


def det_gram(M: Rows, minors: Minors | None = None) -> Any:
    """det(M M^T) = sum_C det(M[:, C])^2 (Cauchy-Binet)."""
    minors = maximal_minors(M) if minors is None else minors
    acc = 0
    for v in minors.values():
        acc = acc + v * v
    return acc


def deleted_row_minors(M: Rows) -> list[Minors]:
    """W[j][K] = (-1)^j det(M with row j deleted, columns K), |K| = m-1, j = 0..m-1.

    Complementary-minor Laplace expansion along the j rows above the deleted row:
    det(M[R_j, K]) = sum_{T subset K, |T| = j} (-1)^(j(j+1)/2 + sum pos_K(T))
                     det(M[0:j, T]) det(M[j+1:m, K \\ T]),  pos 1-based.
    """
    m, ncols = len(M), len(M[0])
    top = top_minors(M, m - 1)
    bot = bottom_minors(M, m - 1)
    W = []
    for j in range(m):
        row_sign = j * (j + 1) // 2
        Wj = {}
        for K in combinations(range(ncols), m - 1):
            acc = 0
            for pos in combinations(range(m - 1), j):
                T = tuple(K[p] for p in pos)
                rest = tuple(K[p] for p in range(m - 1) if p not in pos)
                term = top[j][T] * bot[m - 1 - j][rest]
                s = row_sign + sum(p + 1 for p in pos) + j   # + j: the (-1)^j of W
                acc = acc + term if s % 2 == 0 else acc - term
            Wj[K] = acc
        W.append(Wj)
    return W


def adj_gram(M: Rows, W: list[Minors] | None = None) -> list[list[Any]]:
    """adj(M M^T) = W W^T (generalized Cauchy-Binet; see the module docstring)."""
    W = deleted_row_minors(M) if W is None else W
    m = len(M)
    keys = list(W[0])
    out = [[0] * m for _ in range(m)]
    for i in range(m):
        for j in range(i, m):
            acc = 0
            for K in keys:
                acc = acc + W[i][K] * W[j][K]
            out[i][j] = acc
            out[j][i] = acc
    return out




def cramer_null_and_sc(M: Rows, b: Sequence[Any]) -> tuple[list[Any], list[Any]]:
    """For an m x (m+1) matrix J (= M) and a vector b (m): the cofactor vector n and
    x = J^T adj(J J^T) b, from the m x m minors of the augmented matrix [b | J] only.

    Identity (division-free Cramer's rule on the square matrix Mx = [J; n^T]): n is
    orthogonal to the rows of J, so Mx (det(A) J^+ b) = det(A) [b; 0], and
    det(Mx) = (-1)^m |n|^2 = (-1)^m det(A). Cramer gives
    x_k = (det(A) J^+ b)_k = (-1)^m det(Mx with column k replaced by [b; 0]); expanding
    that determinant along its last row (n with n_k removed),
    x_k = (-1)^m sum_{l != k} n_l (-1)^(m+1+l) (-1)^(p-1) det([b, J_K]),
    K = columns without k and l, p the position of k among the columns without l
    (1-based k, l). All needed minors -- the m+1 cofactors (subsets without b) and the
    C(m+1, 2) minors det([b, J_K]) -- come out of one Laplace dynamic program over the
    column subsets of [b | J]: sum_k C(m+2, k) k products, about half of forming
    W = (m-1)-minors of J and J^T W W^T b.
    """
    m, ncols = len(M), len(M[0])
    if ncols != m + 1:
        raise ValueError(f"needs an m x (m+1) matrix, got {m} x {ncols}")
    aug = [[b[i]] + list(M[i]) for i in range(m)]            # column 0 is b, k >= 1 is J's k
    mins = top_minors(aug, m)[m]
    cols = tuple(range(1, ncols + 1))
    n = []
    for k in cols:
        v = mins[tuple(c for c in cols if c != k)]
        n.append(v if (k + 1) % 2 == 0 else -v)
    x = []
    for k in cols:
        acc = 0
        for l in cols:
            if l == k:
                continue
            K = tuple(c for c in cols if c not in (k, l))
            p = k if k < l else k - 1
            s = m + (m + 1 + l) + (p - 1)
            term = n[l - 1] * mins[(0,) + K]
            acc = acc + term if s % 2 == 0 else acc - term
        x.append(acc)
    return n, x


#: Floor of the Householder reflector's scale (see ``householder_steps``): a remaining
#: column shorter than this (in J's units, m/s or rad/s per rad/s) is reflected as if it
#: were that long. It changes a result only when a column is below 1e-18, far below double
#: precision relative to J, and keeps v^T v >= HOUSEHOLDER_FLOOR^2 (1e-36, a normal float).
HOUSEHOLDER_FLOOR = 1e-18


def tree_sum(terms: Sequence[Any]) -> Any:
    """sum(terms) as a balanced binary tree: the same value up to rounding, with a
    dependency chain of log2(len) additions instead of len - 1 (latency in the C)."""
    terms = list(terms)
    if not terms:
        return 0
    while len(terms) > 1:
        nxt = [terms[i] + terms[i + 1] for i in range(0, len(terms) - 1, 2)]
        if len(terms) % 2:
            nxt.append(terms[-1])
        terms = nxt
    return terms[0]


def householder_steps(ops: Ops, M: Rows, k_max: int) -> tuple[list[list[Any]], list[list[Any]], list[Any]]:
    """k_max Householder reflections of J^T (M = rows of J, m x nc, nc >= m):
    J^T = Q' [R11 R12; 0 B], Q' = H_0 ... H_{k_max-1}.

    Reflector of the remaining part a of column k: v = a + sigma max(|a|, f) e_1
    (sigma = +1 if a_1 >= 0 else -1, f = HOUSEHOLDER_FLOOR), H = E - beta v v^T with
    beta = 2 / (v^T v) and v^T v = a^T a + 2 max(|a|, f) |a_1| + max(|a|, f)^2 >= f^2 > 0:
    the only divisor never vanishes, every H is an exact reflection (det -1, norm 1), so
    nothing grows. R_kk = -sigma |a| (exact whenever |a| >= f; 0 exactly when a = 0);
    below f the neglected part of H a is shorter than f. A column part of length 1 is
    not reflected (R_kk = a_1).

    ``ops`` = (sqrt, fmax, fabs, ge) for the scalar type (CasADi SX, float). Returns
    (R, cols, refl): R[k][j] for k < k_max (the rows of [R11 R12]); cols[j][k_max:] the
    block B (column j of the reflected J^T below row k_max); refl = [(k, v_k, beta_k)].
    """
    sqrt, fmax, fabs, ge = ops
    m, nc = len(M), len(M[0])
    if nc < m:
        raise ValueError(f"needs nc >= m columns, got {m} x {nc}")
    cols = [list(row) for row in M]              # columns of J^T
    R = [[0] * m for _ in range(m)]
    refl = []
    for k in range(k_max):
        a = cols[k][k:]
        if len(a) == 1:
            R[k][k] = a[0]
            for j in range(k + 1, m):
                R[k][j] = cols[j][k]
            continue
        s = tree_sum([ai * ai for ai in a])
        nrm = sqrt(s)
        sig = 2 * ge(a[0], 0) - 1
        mk = fmax(nrm, HOUSEHOLDER_FLOOR)
        v = [a[0] + sig * mk] + a[1:]
        beta = 2 / (s + 2 * mk * fabs(a[0]) + mk * mk)
        R[k][k] = -sig * nrm
        for j in range(k + 1, m):
            col = cols[j][k:]
            w = beta * tree_sum([vi * ci for vi, ci in zip(v, col, strict=True)])
            new = [ci - w * vi for ci, vi in zip(col, v, strict=True)]
            cols[j] = cols[j][:k] + new
            R[k][j] = new[0]
        refl.append((k, v, beta))
    return R, cols, refl


def apply_reflections(refl: Sequence[Any], y: Sequence[Any]) -> list[Any]:
    """Q' y = H_0 H_1 ... y for the reflectors of ``householder_steps``."""
    y = list(y)
    for k, v, beta in reversed(refl):
        w = beta * tree_sum([vi * y[k + i] for i, vi in enumerate(v)])
        for i, vi in enumerate(v):
            y[k + i] = y[k + i] - w * vi
    return y


def adj_lower_times(R: Rows, k: int, b: Sequence[Any]) -> tuple[list[Any], Any]:
    """(adj(L) b, det(L)) for L = R[0:k][0:k]^T (lower triangular, L_ij = R_ji).

    Forward substitution L y = b carried with the running product of the pivots instead
    of dividing by them: t_j = (prod_{l <= i} L_ll) y_j after step i, so at the end
    t = det(L) L^{-1} b = adj(L) b. Products and sums only."""
    t: list[Any] = []
    P: Any = 1
    for i in range(k):
        z = P * b[i]
        if i:
            z = z - tree_sum([R[j][i] * t[j] for j in range(i)])
        t = [tj * R[i][i] for tj in t] + [z]
        P = P * R[i][i]
    return t, P


def householder_sc(ops: Ops, M: Rows, b: Sequence[Any], with_null: bool,
                   k_refl: int | None = None) -> tuple[list[Any], Any, list[Any] | None]:
    """x = J^T adj(J J^T) b, det(J J^T) and (for an m x (m+1) J) the cofactor vector n, by
    k Householder reflections of J^T (``householder_steps``) and, for the rest, the
    division-free minors of ``cramer_null_and_sc``.

    Write J' = J Q' = [L11 0; L21 Bt] (L11 = R11^T, k x k lower triangular; L21 = R12^T;
    Bt = B^T, (m-k) x (nc-k)). With T = [L11 0; L21 E] and K = diag(E_k, Bt), J' = T K and,
    from adj(X Y) = adj(Y) adj(X) and T^T adj(T^T) = det(T) E,
        J'^T adj(J' J'^T) = det(T) K^T adj(K K^T) adj(T),
        adj(K K^T) = diag(det(G) E_k, adj(G)),  G = Bt Bt^T,
        adj(T) b = [u1; det(L11) b2 - L21 u1],  u1 = adj(L11) b1,
    so x = Q' x' with x' = det(L11) [det(G) u1; Bt^T adj(G) u2]. For nc = m + 1 the
    cofactor vector obeys n(T K) = det(T) n(K), n(K) = (-1)^k [0; n(Bt)] and
    n(J) = det(Q') Q' n(J Q') (from det([J; y^T]) = n^T y), det(Q') = (-1)^k, so
    n = det(L11) Q' [0; n(Bt)]; det(J J^T) = det(L11)^2 det(G) with det(G) = |n(Bt)|^2
    (Cauchy-Binet). The Bt part, x_B = Bt^T adj(G) u2 and n(Bt), is
    ``cramer_null_and_sc(Bt, u2)`` (needs nc = m + 1); for k = m (the default unless
    nc = m + 1) the whole factorization is Householder: x = det(R1) Q1 adj(R1^T) b.

    Few reflections keep the sequential square roots and divisions short; the minors of
    the small Bt are independent products (instruction-level parallel). Returns
    (x, det_A, n) with n None unless ``with_null``.
    """
    m, nc = len(M), len(M[0])
    if with_null and nc != m + 1:
        raise ValueError(f"the cofactor null-space vector needs an m x (m+1) matrix, got {m} x {nc}")
    k = m if k_refl is None else k_refl
    if k < m and nc != m + 1:
        raise ValueError(f"a partial factorization (k = {k} < m) needs an m x (m+1) matrix")
    R, cols, refl = householder_steps(ops, M, k)
    u1, det_L = adj_lower_times(R, k, b[:k])
    if k == m:
        y = apply_reflections(refl, [det_L * ui for ui in u1] + [0] * (nc - m))
        n = None
        if with_null:
            sgn = -1 if len(refl) % 2 else 1     # det(Q') = (-1)^(number of reflections)
            q = apply_reflections(refl, [0] * (nc - 1) + [1])
            n = [sgn * det_L * qi for qi in q]
        return y, det_L * det_L, n
    u2 = [det_L * b[i] - tree_sum([R[j][i] * u1[j] for j in range(k)]) for i in range(k, m)]
    Bt = [[cols[i][j] for j in range(k, nc)] for i in range(k, m)]
    nB, xB = cramer_null_and_sc(Bt, u2)
    det_G = tree_sum([v * v for v in nB])
    y = apply_reflections(refl, [det_L * det_G * ui for ui in u1] + [det_L * v for v in xB])
    n = apply_reflections(refl, [0] * k + [det_L * v for v in nB]) if with_null else None
    return y, det_L * det_L * det_G, n
