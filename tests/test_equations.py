"""CasADi functions == the independent numpy reference (harness/reference).

Error measure per output and configuration: max|ours - ref| / max(max|ref|, typical),
with ``typical`` the median of max|ref| over the random set: relative where the output
is of normal size, absolute (in units of its typical size) where it is near zero
(det(A), n and the SC joint rates vanish at singularities).

pinv and nullspace divide by det(A) (resp. c^T c); near a singularity their value is
ill-conditioned, so two correct double-precision implementations differ by about
eps * cond(J)^2 there. For them the near-singular set asserts the backward error
(the achieved twist J phidot = ell S) and the forward error against eps * cond(J)^2; the random set asserts the forward error at 1e-10 like the rest.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import STATE_FUNCTIONS, evaluate, unit_screws

from sc_teleop.harness import reference as ref
from sc_teleop.harness.compare import ILL_CONDITIONED, TOL_COND2, TOL_REF
from sc_teleop.harness.reference.closed_forms import has_cofactor_vector
from sc_teleop.symbolic.laws import LAW_NAMES, LAW_PARAM, has_nullspace


def _args(name, q, p, S):
    if name in STATE_FUNCTIONS:
        return [q, p]
    return [q, p, S, 3.0, LAW_PARAM[name]]


def _errors(functions, spacedyn, quats, phis, seed, typical=None):
    """errs[(function, output)] = array of per-configuration errors; also magnitudes."""
    S = unit_screws(np.random.default_rng(seed), len(phis))
    errs, mags = {}, {}
    for k, (q, p) in enumerate(zip(quats, phis, strict=True)):
        for name, f in functions.items():
            args = _args(name, q, p, S[k])
            ours = evaluate(f, args)
            theirs = getattr(ref, name)(spacedyn, *args)
            for out, a in ours.items():
                b = np.asarray(theirs[out], dtype=float).reshape(a.shape)
                scale = np.abs(b).max()
                mags.setdefault((name, out), []).append(scale)
                floor = 0.0 if typical is None else typical[(name, out)]
                errs.setdefault((name, out), []).append(np.abs(a - b).max() / max(scale, floor, 1e-300))
    return {k: np.array(v) for k, v in errs.items()}, {k: np.median(v) for k, v in mags.items()}


@pytest.fixture(scope="module")
def random_errors(functions, spacedyn, random_configs):
    q, p = random_configs
    _, typical = _errors(functions, spacedyn, q[:200], p[:200], seed=1)
    errs, _ = _errors(functions, spacedyn, q, p, seed=2, typical=typical)
    return errs, typical


def test_casadi_equals_reference_on_1000_random_configurations(random_errors):
    errs, _ = random_errors
    assert len(next(iter(errs.values()))) == 1000
    worst = {k: float(v.max()) for k, v in errs.items()}
    bad = {k: v for k, v in worst.items() if not v <= TOL_REF}
    assert not bad, f"errors above {TOL_REF}: {bad}"


def test_near_singular_set_is_near_singular(near_singular_configs, search, typical_det):
    _, near, _ = near_singular_configs
    ratios = np.array([search.det(p) for p in near]) / typical_det
    assert len(near) >= 100
    assert ratios.max() <= 1e-8 and ratios.min() >= 1e-11


def test_casadi_equals_reference_on_100_near_singular_configurations(
    functions, spacedyn, near_singular_configs, random_errors
):
    q, near, _ = near_singular_configs
    _, typical = random_errors
    errs, _ = _errors(functions, spacedyn, q, near, seed=3, typical=typical)
    worst = {k: float(v.max()) for k, v in errs.items() if k[0] not in ILL_CONDITIONED}
    bad = {k: v for k, v in worst.items() if not v <= TOL_REF}
    assert not bad, f"errors above {TOL_REF}: {bad}"


@pytest.mark.parametrize("law", ILL_CONDITIONED)
def test_non_sc_laws_near_singular_agree_within_conditioning(
    law, functions, spacedyn, near_singular_configs
):
    quats, near, _ = near_singular_configs
    S = unit_screws(np.random.default_rng(5), len(near))
    f = functions[law]
    for q, p, s in zip(quats, near, S, strict=True):
        ours = evaluate(f, [q, p, s, 3.0, 0.0])["phidot"].ravel()
        theirs = getattr(ref, law)(spacedyn, q, p, s, 3.0, 0.0)["phidot"]
        J = ref.gjacobian(spacedyn, q, p)["J"]
        sigma = np.linalg.svd(J, compute_uv=False)
        kappa = sigma[0] / sigma[-1]
        forward = np.abs(ours - theirs).max() / np.abs(theirs).max()
        assert forward <= TOL_COND2 * kappa**2, (forward, kappa)
        if law == "pinv":
            # achieved twist J phidot = ell S. A^{-1} = adj(A)/det(A) (eq. 12) is not
            # backward stable: adj(A) S is exact to eps |adj(A)| absolute, which the
            # division by det(A) amplifies to eps cond(J)^2 in the residual.
            backward = np.abs(J @ ours - 3.0 * s).max() / 3.0
            assert backward <= TOL_COND2 * kappa**2, (backward, kappa)


def test_reference_and_symbolic_agree_where_the_nullspace_laws_exist():
    """The reference states the cofactor vector's joint count on its own (it never imports
    symbolic); both say the same for every n."""
    assert [has_cofactor_vector(n) for n in range(1, 16)] == [has_nullspace(n) for n in range(1, 16)]


def test_every_law_has_a_default_param():
    assert set(LAW_PARAM) == set(LAW_NAMES)
