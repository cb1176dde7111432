"""The paper's claims C1-C8 (harness/paper/CLAIMS.md) as assertions on simulated runs.

Each test computes its quantity from the runs of ``harness.claims.paper_runs`` (RK4,
dt = 0.01 s, CasADi back end; one set of runs shared by all tests) and asserts the bound
harness/paper/CLAIMS.md states. Where the reconstructed model does not reproduce the paper the
assertion is kept and the test is a strict expected failure (of that assertion only:
``raises=AssertionError``); the value it measures is held by an ordinary test within
MEASURED_REL of MEASURED, so that a drift of it fails (`sc-teleop reproduce` prints it).
"""

from __future__ import annotations

import pytest

from sc_teleop.harness.paper import claims as cl
from sc_teleop.harness.paper.reproduce import cached_runs, measure_all
from sc_teleop.harness.paper.simulate import STOP_STALLED, STOP_UNSTABLE, UNSTABLE_SPEED
from sc_teleop.symbolic.defaults import DEFAULT_DT


@pytest.fixture(scope="session")
def runs(model):
    return cached_runs(model, "casadi", DEFAULT_DT)


@pytest.fixture(scope="session")
def claims(model, runs):
    return measure_all(model, *runs)


@pytest.fixture(scope="session")
def half_step_claims(model):
    return measure_all(model, *cached_runs(model, "casadi", DEFAULT_DT / 2))


#: the values the reconstructed model measures where it does not reproduce the paper (the
#: strict expected failures below), by their key in claims.all_quantities (RK4, dt = DEFAULT_DT,
#: CasADi back end)
MEASURED = {
    "C3/cofactor/late joint-speed rebound": 1.017828,
    "C4/cofactor/late joint-speed rebound": 1.031986,
    "C3/cofactor/travel run3 / run2": 1.001626,
    "C3/unit/travel run3 / run2": 1.001613,
    "C3/cofactor/travel run3": 0.498277,
    "C3/cofactor/travel run2": 0.497468,
    "C6/cofactor/(b) base angle sc_nullspace / sc_pinv at the largest common travel": 1.004182,
    "C6/cofactor/(b) base angle sc_nullspace": 1.345748,
    "C6/cofactor/(b) base angle sc_pinv": 1.340143,
    "C6/cofactor/(b) largest common travel": 0.361442,
    "C7/cofactor/min |wrap(phi - phi2)| over run 3": 0.132140,
    "C7/cofactor/max-norm there": 0.091526,
    "C7/cofactor/at t": 1.554905,
    "C8/unit/nullspace: c_u^T c_u = c^T c/det(A) where the joint speed reaches 10x initial": 0.232947,
    "C8/cofactor/det(A) / initial where the joint speed reaches 10x initial": 0.0034037,
}
#: the value at the nullspace blow-up that the step does not resolve, at DEFAULT_DT and at half of it
MEASURED_AT_BLOWUP = ("C8/cofactor/nullspace: c^T c where the joint speed reaches 10x initial", 3.46546e-05, 1.58710e-05)
#: the band of a measured value: 0.1 %, the step-halving tolerance of the converged quantities
#: (their changes with the step are below 1e-8 of these values but for the blow-up's, which
#: are deterministic at a given step)
MEASURED_REL = 1e-3


def _near_measured(value: float, measured: float) -> bool:
    return abs(value - measured) <= MEASURED_REL * abs(measured)


def _m(key: str) -> str:
    """A measured value (MEASURED) for a reason text."""
    return f"{MEASURED[key]:.5g}"


def _xfail(reason: str) -> pytest.MarkDecorator:
    """A strict expected failure of the test's assertion (any other error fails the test)."""
    return pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason)


def quantity(claims, cid: str, name: str, variant: str = "cofactor") -> cl.Quantity:
    c = next(c for c in claims if c.id == cid and c.variant == variant)
    return next(q for q in c.quantities + c.info if q.name.startswith(name))


# -- C1 (Figure 1) ------------------------------------------------------------------

def test_c1_pinv_peak_joint_speed_at_least_10x_initial(claims):
    """With reading B (models/rrc7_reading_b.toml) this measured 9.889: pinv started at 10.11
    rad/s there, and the 100 rad/s stop rule caps the ratio at 100/10.11."""
    q = quantity(claims, "C1", "peak joint speed / initial")
    assert q.value >= 10


def test_c1_pinv_stops_unstable_where_det_A_fell_below_2_percent(runs, claims):
    assert runs[0]["run1"].stop == STOP_UNSTABLE
    q = quantity(claims, "C1", "det(A) at stop / initial")
    assert q.value <= 0.02


# -- C2 (Figure 2) ------------------------------------------------------------------

def test_c2_sc_pinv_joint_speed_stays_within_3x_of_its_first_tenth(claims):
    assert quantity(claims, "C2", "max joint speed / max over first tenth").value <= 3


def test_c2_sc_pinv_motion_tends_to_zero(runs, claims):
    assert runs[0]["run2"].stop == STOP_STALLED
    assert quantity(claims, "C2", "end-effector speed at end / initial").value <= 1e-3


def test_c2_sc_pinv_end_effector_stays_on_the_commanded_line(claims):
    assert quantity(claims, "C2", "max distance from the line").value <= 1e-6


# -- C3, C4 (Figures 3, 4), both null-vector readings --------------------------------

@pytest.mark.parametrize("variant", ["cofactor", "unit"])
def test_c3_sc_nullspace_reconfigures_fast_at_the_start(claims, variant):
    assert quantity(claims, "C3", "early peak joint speed run3 / run2", variant).value >= 5


def _cofactor_no_speedup(claim: str, run: str) -> object:
    return pytest.param("cofactor", marks=_xfail(reason=(
        f"measured late rebound {_m(claim + '/cofactor/late joint-speed rebound')} in {run}: with the cofactor n, c = Ht_wphi n vanishes together "
        "with det(A) and the motion, so the joint speed decays to the stall (symbolic/MATH.md section 5); the unit "
        "null vector reproduces the speed-up")))


@pytest.mark.parametrize("variant", [_cofactor_no_speedup("C3", "run 3"), "unit"])
def test_c3_joint_speed_rises_again_as_c_vanishes(claims, variant):
    assert quantity(claims, "C3", "late joint-speed rebound", variant).value >= cl.LATE_RISE
    assert quantity(claims, "C3", "late min of the clamp measure", variant).value < cl.EPS_PAPER


@_xfail(reason=(
    f"measured travel run3/run2 = {_m('C3/cofactor/travel run3 / run2')} (cofactor), "
    f"{_m('C3/unit/travel run3 / run2')} (unit) ({_m('C3/cofactor/travel run3')} m against "
    f"{_m('C3/cofactor/travel run2')} m at their stalls): sc_nullspace travels slightly farther, not less"))
@pytest.mark.parametrize("variant", ["cofactor", "unit"])
def test_c3_sc_nullspace_travels_less_than_sc_pinv(claims, variant):
    assert quantity(claims, "C3", "travel run3 / run2", variant).value < 1


@pytest.mark.parametrize("variant", ["cofactor", "unit"])
def test_c4_no_fast_initial_motion_from_phi2(claims, variant):
    assert quantity(claims, "C4", "initial joint speed run4 / early peak run3", variant).value <= 0.2


@pytest.mark.parametrize("variant", [_cofactor_no_speedup("C4", "run 4"), "unit"])
def test_c4_joint_speed_rises_again_near_the_end(claims, variant):
    assert quantity(claims, "C4", "late joint-speed rebound", variant).value >= cl.LATE_RISE
    assert quantity(claims, "C4", "late min of the clamp measure", variant).value < cl.EPS_PAPER


# -- C5, C6 (Figures 5, 6) ------------------------------------------------------------

def test_c5_sc_pinv_from_phi2_travels_farther_than_sc_nullspace(claims):
    """Holds by 0.03% (0.36154 m vs 0.36144 m); with reading B it failed (0.9995)."""
    assert quantity(claims, "C5", "travel run5 / travel run4").value > 1


@pytest.mark.parametrize("tag", ["(a)", pytest.param("(b)", marks=_xfail(reason=(
    f"measured ratio {_m('C6/cofactor/(b) base angle sc_nullspace / sc_pinv at the largest common travel')} "
    f"({_m('C6/cofactor/(b) base angle sc_nullspace')} deg sc_nullspace vs {_m('C6/cofactor/(b) base angle sc_pinv')} "
    f"deg sc_pinv at {_m('C6/cofactor/(b) largest common travel')} m): from phi2 the two laws turn the base "
    "equally")))])
def test_c6_sc_nullspace_turns_the_base_less_at_equal_travel(claims, tag):
    assert quantity(claims, "C6", f"{tag} base angle sc_nullspace / sc_pinv").value < 1


# -- C7 (text) ----------------------------------------------------------------------

@_xfail(reason=(
    f"measured {_m('C7/cofactor/min |wrap(phi - phi2)| over run 3')} rad (max-norm {_m('C7/cofactor/max-norm there')}) "
    f"at t = {_m('C7/cofactor/at t')} s for the model identified by `sc-teleop identify`; no axis-aligned "
    "choice searched reaches 0.05 rad"))
def test_c7_run3_passes_within_0_05_rad_of_phi2(claims):
    assert quantity(claims, "C7", "min |wrap(phi - phi2)|").value <= cl.C7_BOUND


def test_c7_distance_respects_the_orientation_lower_bound(claims):
    """The attitude argument of ``claims.c7_lower_bound`` is a theorem: any run-3 path is at
    least that far from phi2, so a smaller measured distance is a bug."""
    assert quantity(claims, "C7", "min |wrap(phi - phi2)|").value >= quantity(claims, "C7", "lower bound").value


# -- C8 (conclusions) -----------------------------------------------------------------

def test_c8_nullspace_joint_speed_grows_without_bound(runs, claims):
    assert runs[0]["run8"].stop == STOP_UNSTABLE
    assert quantity(claims, "C8", "nullspace: peak joint speed / initial").value >= 10


@pytest.mark.parametrize("variant", [
    "cofactor",
    pytest.param("unit", marks=_xfail(reason=(
        "measured c_u^T c_u = c^T c/det(A) = "
        f"{_m('C8/unit/nullspace: c_u^T c_u = c^T c/det(A) where the joint speed reaches 10x initial')} where "
        "nullspace reaches 10x its initial speed, above eps = 0.01: with the unit null vector c has not vanished "
        f"there, det(A) / initial is {_m('C8/cofactor/det(A) / initial where the joint speed reaches 10x initial')} "
        "and the cofactor c^T c inherits that"))),
])
def test_c8_nullspace_blows_up_as_c_vanishes(claims, variant):
    assert quantity(claims, "C8", "nullspace: c", variant).value < cl.EPS_PAPER


@pytest.mark.parametrize("variant", ["cofactor", "unit"])
def test_c8_sc_nullspace_stays_bounded(runs, claims, variant):
    run3 = runs[0]["run3"] if variant == "cofactor" else runs[1]["run3"]
    assert run3.stop != STOP_UNSTABLE
    assert quantity(claims, "C8", "sc_nullspace (run 3): max joint speed", variant).value < UNSTABLE_SPEED


# -- convergence ----------------------------------------------------------------------

def _step_changes(claims, half) -> dict[str, float]:
    """Relative change of every reported quantity when the step is halved:
    |a - b| / max(|a|, |bound|), so that a quantity far below the bound it is held to (e.g. a
    distance from the line of 1e-13 m against 1e-6 m) counts as converged when it moves by
    1e-3 of the bound."""
    a, b = cl.all_quantities(claims), cl.all_quantities(half)
    assert a.keys() == b.keys()
    out = {}
    for k, qa in a.items():
        floor = abs(qa.threshold) if qa.threshold is not None else 0.0
        out[k] = abs(qa.value - b[k].value) / max(abs(qa.value), floor, 1e-300)
    return out


def _at_nullspace_blowup(key: str) -> bool:
    return key.startswith("C8/") and ("reaches" in key or " there" in key)


@pytest.fixture(scope="session")
def step_changes(claims, half_step_claims):
    return _step_changes(claims, half_step_claims)


def test_halving_the_step_changes_no_reported_quantity_by_more_than_1e_3(step_changes):
    """harness/paper/CLAIMS.md: every reported quantity has converged in the step (C8's values at the
    nullspace blow-up are held to it separately below)."""
    bad = {k: v for k, v in step_changes.items() if not _at_nullspace_blowup(k) and not v <= 1e-3}
    assert not bad, bad
    assert len(step_changes) > 40


@_xfail(reason=(
    f"measured: c^T c where nullspace first reaches 10x its initial speed halves with the step "
    f"({MEASURED_AT_BLOWUP[1]:.4g}, then {MEASURED_AT_BLOWUP[2]:.4g} at half the step): the blow-up at the algorithmic "
    "singularity is not resolved by a fixed step; the verdict (< eps) is the same at every step"))
def test_halving_the_step_changes_c8_blowup_values_by_at_most_1e_3(step_changes):
    bad = {k: v for k, v in step_changes.items() if _at_nullspace_blowup(k) and not v <= 1e-3}
    assert not bad, bad


# -- the values measured where the paper is not reproduced ------------------------------

@pytest.mark.parametrize("key", list(MEASURED))
def test_measured_value_where_the_paper_is_not_reproduced(claims, key):
    """Each value the expected failures above measure stays within MEASURED_REL of MEASURED:
    a change of the model, the laws or the simulator that moves it fails here."""
    value = cl.all_quantities(claims)[key].value
    assert _near_measured(value, MEASURED[key]), (key, value, MEASURED[key], MEASURED_REL)


def test_measured_c8_blowup_value_at_the_step_and_half_of_it(claims, half_step_claims):
    key, at_step, at_half = MEASURED_AT_BLOWUP
    a, b = cl.all_quantities(claims)[key].value, cl.all_quantities(half_step_claims)[key].value
    assert _near_measured(a, at_step) and _near_measured(b, at_half), (key, a, b, MEASURED_AT_BLOWUP)
