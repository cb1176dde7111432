"""symbolic/MATH.md section 4-5 identities on the CasADi functions, random and near-singular."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import evaluate, unit_screws


@pytest.fixture(scope="module")
def samples(functions, random_configs, near_singular_configs):
    q1, p1 = random_configs
    q2, p2, _ = near_singular_configs
    quats = np.r_[q1[:200], q2]
    phis = np.r_[p1[:200], p2]
    out = []
    for q, p in zip(quats, phis, strict=True):
        cf = evaluate(functions["closed_forms"], [q, p])
        J = evaluate(functions["gjacobian"], [q, p])["J"]
        out.append((q, p, J, cf))
    return out


def hadamard(J):
    """Hadamard's bound on every maximal minor of J: the natural scale of the absolute
    round-off of n_cof and det(A), which near singularities are small by cancellation."""
    return float(np.prod(np.linalg.norm(J, axis=1)))


def test_cofactor_vector_spans_null_space(samples):
    for _, _, J, cf in samples:
        n = cf["n_cof"].ravel()
        assert np.abs(J @ n).max() <= 1e-14 * np.abs(J).max() * hadamard(J)


def test_cofactor_norm_squared_is_det_A(samples):
    for _, _, _, cf in samples:
        n = cf["n_cof"].ravel()
        assert abs(n @ n - cf["det_A"].item()) <= 1e-14 * (n @ n)   # same sum of squares


def test_A_adj_A_is_det_A_identity(samples):
    for _, _, J, cf in samples:
        A = J @ J.T
        lhs = A @ cf["adj_A"]
        scale = np.linalg.norm(A, 2) * np.linalg.norm(cf["adj_A"], 2)
        assert np.abs(lhs - cf["det_A"].item() * np.eye(6)).max() <= 1e-13 * scale


def test_adj_A_is_symmetric_positive_semidefinite(samples):
    for _, _, _, cf in samples:
        adj = cf["adj_A"]
        assert np.abs(adj - adj.T).max() <= 1e-15 * np.abs(adj).max()
        assert np.linalg.eigvalsh(adj).min() >= -1e-13 * np.abs(adj).max()


def test_sc_pinv_achieved_twist_is_det_A_times_command(functions, samples):
    S = unit_screws(np.random.default_rng(21), len(samples))
    for (q, p, J, cf), s in zip(samples, S, strict=True):
        phidot = evaluate(functions["sc_pinv"], [q, p, s, 3.0, 0.0])["phidot"].ravel()
        twist = J @ phidot
        expect = 3.0 * cf["det_A"].item() * s
        scale = 3.0 * np.abs(J).max() ** 2 * np.abs(cf["adj_A"]).max() * 36
        assert np.abs(twist - expect).max() <= 1e-14 * scale


def test_sc_nullspace_tracks_same_twist_as_sc_pinv(functions, samples):
    """J n = 0: the null-space term never moves the end effector (eq. 13)."""
    S = unit_screws(np.random.default_rng(22), len(samples))
    for (q, p, J, _cf), s in zip(samples, S, strict=True):
        a = evaluate(functions["sc_pinv"], [q, p, s, 3.0, 0.0])["phidot"].ravel()
        b = evaluate(functions["sc_nullspace"], [q, p, s, 3.0, 0.01])["phidot"].ravel()
        assert np.abs(J @ (b - a)).max() <= 1e-13 * np.abs(J).max() * np.abs(b - a).max() + 1e-14 * hadamard(J) ** 2


def test_sc_laws_are_det_A_times_regular_laws(functions, samples):
    S = unit_screws(np.random.default_rng(23), 200)
    for (q, p, _, cf), s in zip(samples[:200], S, strict=True):
        det = cf["det_A"].item()
        a = evaluate(functions["pinv"], [q, p, s, 3.0, 0.0])["phidot"].ravel()
        b = evaluate(functions["sc_pinv"], [q, p, s, 3.0, 0.0])["phidot"].ravel()
        assert np.abs(det * a - b).max() <= 1e-12 * np.abs(b).max()
        if cf["cTc"].item() >= 0.01:    # above the clamp, sc_nullspace = det(A) * nullspace
            a = evaluate(functions["nullspace"], [q, p, s, 3.0, 0.0])["phidot"].ravel()
            b = evaluate(functions["sc_nullspace"], [q, p, s, 3.0, 0.01])["phidot"].ravel()
            assert np.abs(det * a - b).max() <= 1e-10 * np.abs(b).max()
