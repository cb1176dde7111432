"""SC laws stay finite and bounded at singular configurations; the non-SC laws fail there
(symbolic/MATH.md section 5: pinv and nullspace signal a singularity by a non-finite result at
det(A) = 0, resp. c^T c = 0, and by a magnitude growing like 1/det(A) near it)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import evaluate, unit_screws

from sc_teleop.harness.configs import AlgorithmicSearch, random_phi
from sc_teleop.symbolic import closed_forms as cf
from sc_teleop.symbolic import laws
from sc_teleop.symbolic.laws import SC_LAWS


@pytest.fixture(scope="module")
def random_speed(functions, random_configs):
    """Largest and median |phidot|_inf of each law over 1000 random configurations
    (unit command): {law: (max, median)}."""
    quats, phis = random_configs
    S = unit_screws(np.random.default_rng(31), len(phis))
    out = {}
    for law in ("pinv", "nullspace", "sc_pinv", "sc_nullspace"):
        v = [np.abs(evaluate(functions[law], [q, p, s, 1.0, 0.01])["phidot"]).max()
             for q, p, s in zip(quats, phis, S, strict=True)]
        out[law] = (max(v), float(np.median(v)))
    return out


@pytest.fixture(scope="module")
def kinematic_singular(search, near_singular_configs):
    """Root-found points of det(A) = 0 (Gauss-Newton on the maximal minors)."""
    _, _, sing = near_singular_configs
    return sing[:40]


STRETCHED = np.zeros(7)   # rrc7 at phi = 0: arm straight out (det(A) ~ 2e-13 of typical; reading B: 6e-11)


@pytest.fixture(scope="module")
def algorithmic_singular(builder, search, typical_det):
    alg = AlgorithmicSearch(builder)
    rng = np.random.default_rng(77)
    pts = []
    while len(pts) < 10:
        p = alg.solve(random_phi(rng, 1, 7)[0])
        if p is not None and search.det(p) >= 1e-3 * typical_det:   # J regular there
            pts.append(p)
    return np.array(pts)


def test_singular_points_are_singular(kinematic_singular, search, typical_det):
    ratios = np.array([search.det(p) for p in kinematic_singular]) / typical_det
    assert ratios.max() <= 1e-20, ratios.max()
    assert search.det(STRETCHED) / typical_det <= 1e-9


@pytest.mark.parametrize("law", SC_LAWS)
def test_sc_law_output_bounded_at_kinematic_singularity(law, functions, kinematic_singular, random_speed):
    S = unit_screws(np.random.default_rng(32), len(kinematic_singular))
    q = [1.0, 0.0, 0.0, 0.0]
    for p, s in zip(kinematic_singular, S, strict=True):
        out = evaluate(functions[law], [q, p, s, 1.0, 0.01])
        assert np.all(np.isfinite(out["phidot"])) and np.all(np.isfinite(out["w0"]))
        # the SC laws slow down at the singularity: below the random-configuration maximum
        assert np.abs(out["phidot"]).max() <= random_speed[law][0]
    out = evaluate(functions[law], [q, STRETCHED, S[0], 1.0, 0.01])
    assert np.all(np.isfinite(out["phidot"])) and np.abs(out["phidot"]).max() <= random_speed[law][0]


@pytest.mark.parametrize("law", ("pinv", "nullspace"))
def test_non_sc_law_fails_at_kinematic_singularity(law, functions, kinematic_singular, random_speed):
    S = unit_screws(np.random.default_rng(33), len(kinematic_singular))
    q = [1.0, 0.0, 0.0, 0.0]
    for p, s in zip(kinematic_singular, S, strict=True):
        phidot = evaluate(functions[law], [q, p, s, 1.0, 0.0])["phidot"]
        assert not np.all(np.isfinite(phidot)) or np.abs(phidot).max() >= 1e6 * random_speed[law][1]
    phidot = evaluate(functions[law], [q, STRETCHED, S[0], 1.0, 0.0])["phidot"]
    assert np.abs(phidot).max() >= 100 * random_speed[law][1]


def test_sc_nullspace_bounded_at_algorithmic_singularity(functions, algorithmic_singular, random_speed):
    S = unit_screws(np.random.default_rng(34), len(algorithmic_singular))
    q = [1.0, 0.0, 0.0, 0.0]
    for p, s in zip(algorithmic_singular, S, strict=True):
        cf = evaluate(functions["closed_forms"], [q, p])
        assert cf["cTc"].item() <= 1e-26
        sc = evaluate(functions["sc_nullspace"], [q, p, s, 1.0, 0.01])["phidot"]
        assert np.all(np.isfinite(sc)) and np.abs(sc).max() <= 2 * random_speed["sc_nullspace"][0]
        ns = evaluate(functions["nullspace"], [q, p, s, 1.0, 0.0])["phidot"]
        assert not np.all(np.isfinite(ns)) or np.abs(ns).max() >= 1e6 * random_speed["nullspace"][1]


def test_non_sc_laws_non_finite_where_det_A_is_exactly_zero():
    """Where det(A) evaluates to exactly 0 the literal formulas return inf/nan and the SC
    laws return finite zeros. A Jacobian whose last row is exactly zero (rank 5) makes
    every Laplace expansion along that row, hence n, det(A) = |n|^2 and x = J^T adj(A) S,
    exactly 0 in floating point (no float joint angle gives an exactly singular J, so the
    closed forms are evaluated on such a J directly)."""

    rng = np.random.default_rng(3)
    J = rng.standard_normal((6, 7))
    J[5] = 0.0
    S = (np.array([-1.0, 0.0, -1.0, 0.0, 0.0, 0.0]) / np.sqrt(2)).tolist()
    n, x = cf.cramer_null_and_sc(J.tolist(), S)
    n, x = ca.DM(n), ca.DM(x)
    det = ca.dot(n, n)
    assert float(det) == 0.0 and np.all(np.array(x) == 0.0)
    X, d = ca.SX.sym("x", 7), ca.SX.sym("det")   # symbolic, as in the generated code
    pinv = np.array(ca.Function("p", [X, d], [laws.pinv(X, d, 1.0)])(x, det))
    sc = np.array(ca.Function("s", [X], [laws.sc_pinv(X, 1.0)])(x))
    assert not np.all(np.isfinite(pinv))
    assert np.all(sc == 0.0)
