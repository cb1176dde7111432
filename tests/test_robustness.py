"""The SC laws' output is bounded for a unit command and pinv / nullspace are not; no law
returns NaN or Inf for a finite input, exactly singular configurations included, in both
precisions; the harness parser survives 1e5 fuzzed lines under ASan + UBSan and rejects every
malformed line by its number (harness/checks/robustness.py).

The bounds. For a unit command (ell = 1, |S|_2 = 1) and eps = 0.01, `sc-teleop robustness
--report` (1e6 CasADi samples, 1e5 of them through the C in double and float, IPOPT ascent
from the worst samples and from root-found singular points; seed 0) found

    sup |phidot|_2:  sc_pinv 0.7838 rad/s, sc_nullspace 129.8 rad/s (double; float within 1e-4)

(harness/reports/robustness.md; sc_nullspace's maximum lies on the clamp surface c^T c = eps).
The CI run below (2e4 samples, 3 starts of at most 150 IPOPT iterations, the same seed) must
stay under BOUND = 1.25 x those: a search only finds a lower estimate of the supremum, and a
smaller search finds less (it finds 0.7838 and 121.8); 25 % headroom over the best value found keeps
the test independent of which local maximum the ascent lands on, while a change of the laws
or the model that raised the gain materially fails it. A regression of the clamp
(sbar = 1/max(c^T c, eps)) would give unbounded values near c = 0, far above it.
"""

from __future__ import annotations

import math
import platform
from itertools import pairwise

import numpy as np
import pytest

from sc_teleop.codegen.spec import Status
from sc_teleop.harness.build import ensure_built
from sc_teleop.harness.checks import bound as bd
from sc_teleop.harness.checks import fuzz, nonfinite
from sc_teleop.harness.checks import robustness as rb
from sc_teleop.harness.checks.pair import LibraryPair
from sc_teleop.harness.cli import build_parser
from sc_teleop.harness.compare import TOL_C_CASADI
from sc_teleop.symbolic.laws import LAW_NAMES, LAW_PARAM, SC_LAWS

#: committed report values (double, 2-norm) and the asserted bounds (see the module docstring)
REPORT_SUP = {"sc_pinv": 0.7838, "sc_nullspace": 129.8}
MARGIN = 1.25
BOUND = {law: MARGIN * v for law, v in REPORT_SUP.items()}
#: pinv / nullspace at their singular points exceed the SC bound by this factor (or are SCT_E_SINGULAR)
BLOWUP = 1e3


@pytest.fixture(scope="module")
def lib():
    ensure_built()
    return LibraryPair.load()


@pytest.fixture(scope="module")
def asan_exe():
    return ensure_built(sanitize=True)


@pytest.fixture(scope="module")
def bound(lib):
    return bd.search_bound(samples=20_000, c_samples=2_000, seed=0, starts=3, max_iter=150, lib=lib)


@pytest.mark.parametrize("precision", ["d", "f"])
@pytest.mark.parametrize("law", SC_LAWS)
def test_sc_law_bounded_for_unit_command(bound, law, precision):
    b = bound.best[precision, law]
    assert math.isfinite(b["g2"]) and math.isfinite(b["ginf"])
    assert b["g2"] <= BOUND[law], (law, precision, b["g2"], b["phi2"])
    assert b["ginf"] <= b["g2"] * (1 + 1e-12)      # |v|_inf <= |v|_2


def test_c_matches_casadi_on_the_worst_sample(bound, lib, builder):
    """At the maximum found, the double C's gain matrix (columns phidot(e_k), ell = 1) is
    CasADi's law bit for bit (the same expression graph; README: bit for bit in double on
    x86-64, else within TOL_C_CASADI), and the reported gain is its sigma_max to 1e-9 (the
    reported phi is wrapped into [-pi, pi): the angle rounds, the gain moves by ~cond 1e-16)."""
    for law in SC_LAWS:
        best = bound.best["d", law]
        M_c, st = bd.gain_matrix(lib, "d", law, best["phi2"])
        f = builder.law(law)
        M_cas = np.column_stack([np.array(f(bd.IDENT, best["phi2"], np.eye(6)[k], 1.0, LAW_PARAM[law])[0]).ravel()
                                 for k in range(6)])
        assert st == Status.SCT_OK and M_c.shape == M_cas.shape == (lib.n, 6), (law, st)
        if platform.machine() in ("x86_64", "AMD64"):
            assert np.array_equal(M_c.view(np.uint64), M_cas.view(np.uint64)), (law, np.abs(M_c - M_cas).max())
        else:
            assert np.abs(M_c - M_cas).max() <= TOL_C_CASADI * np.abs(M_cas).max(), law
        g_cas = bd.gains(M_cas)[0]
        assert abs(g_cas - best["g2"]) <= 1e-9 * best["g2"], (law, g_cas, best["g2"])
        assert bound.screen[law][0] <= best["g2"] * (1 + 1e-12)     # the ascent never loses the best sample


def test_float_c_finds_the_double_sup_within_1e_3(bound):
    """The float C's largest gain found is the double C's within 1e-3 (relative): float
    rounding does not move the supremum of the SC laws."""
    for law in SC_LAWS:
        d = bound.best["d", law]["g2"]
        f = bound.best["f", law]["g2"]
        assert abs(f - d) <= 1e-3 * d, (law, d, f)


def test_pinv_and_nullspace_exceed_any_bound_at_singular_points(bound):
    kinds = {j: kind for j, (kind, _, _, _) in enumerate(bound.singular_points)}
    assert sum(k == "det(A) = 0" for k in kinds.values()) >= 3 and sum(k == "c = 0" for k in kinds.values()) >= 2
    for kind, j, prec, law, st, g in bound.blowup:
        if law == "pinv" and kind == "det(A) = 0" or law == "nullspace":
            assert st == Status.SCT_E_SINGULAR or g >= BLOWUP * BOUND["sc_nullspace" if law == "nullspace" else "sc_pinv"], \
                (kind, j, prec, law, st, g)
        if law in SC_LAWS:
            assert st == Status.SCT_OK and g <= BOUND[law], (kind, j, prec, law, st, g)


def test_pinv_and_nullspace_grow_without_bound_along_a_ray(bound):
    for rows, law in ((bound.ray, "pinv"), (bound.ray_alg, "nullspace")):
        g = [r[law] for _, r in rows]
        assert all(b >= 5 * a for a, b in pairwise(g)), (law, g)        # ~10x per decade: 1/t
        assert g[-1] >= 1e6 * BOUND["sc_pinv"]
        for _, r in rows:
            assert r["sc_pinv"] <= BOUND["sc_pinv"] and r["sc_nullspace"] <= BOUND["sc_nullspace"]


def test_no_nan_or_inf_at_exactly_singular_and_extreme_inputs(lib):
    rows = nonfinite.exact_singular_checks(lib)
    configs = {r.config for r in rows}
    assert "arm straight (phi = 0)" in configs
    assert any(c.startswith("det(A) = 0 root") for c in configs) and any(c.startswith("c = 0 root") for c in configs)
    assert any("aligned" in c for c in configs)
    assert len(rows) >= 1000
    bad = [r for r in rows if not r.ok]
    assert not bad, "\n".join(f"{r.config} {r.law} {r.precision} {r.case}: status {r.status} finite {r.finite} "
                              f"zero {r.zero_if_error}" for r in bad[:20])


@pytest.mark.parametrize("prec", ["d", "f"])
def test_quaternion_rule_both_sides_of_threshold(lib, prec):
    phi1 = np.array([0.0, -math.pi / 2, 0.0, math.pi / 2, 0.0, math.pi / 2, 0.0])
    S = np.array([-1.0, 0.0, -1.0, 0.0, 0.0, 0.0]) / math.sqrt(2.0)
    for case, q, expected in nonfinite.quat_cases(prec):
        if prec == "f" and np.abs(q).max() > 3e38:
            expected = Status.SCT_E_NONFINITE
        for law in LAW_NAMES:
            with np.errstate(over="ignore"):
                r = lib[prec].call(law, q, phi1, S, 1.0, LAW_PARAM[law])
            st, pd, w0 = r["status"], r["phidot"], r["w0"]
            assert st == expected, (case, law, st)
            assert np.all(np.isfinite(pd)) and np.all(np.isfinite(w0))
            if st != Status.SCT_OK:
                assert np.all(pd == 0) and np.all(w0 == 0)
    assert nonfinite.quat_normalization_check(lib) == []


def test_fuzz_parser_under_asan_ubsan(asan_exe):
    fz = fuzz.run_fuzz(asan_exe, n_lines=100_000, seed=0, processes=4)
    assert fz.lines >= 100_000
    assert fz.accepted >= 10_000 and fz.rejected >= 10_000
    assert not fz.problems, "\n".join(fz.problems[:20])
    assert set(fz.exit_codes) <= {0, 2}


def test_nul_byte_line_does_not_crash(asan_exe):
    r = fuzz.nul_byte_check(asan_exe)
    assert r["returncode"] == 2 and not r["sanitizer"], r


def test_nul_byte_line_is_rejected_alone_with_its_number(asan_exe):
    r = fuzz.nul_byte_check(asan_exe)
    assert r["correct"], r


def test_robustness_subcommand_is_registered():
    args = build_parser().parse_args(["robustness", "--samples", "2000", "--seed", "3"])
    assert args.func is rb.cmd_robustness and args.samples == 2000 and args.seed == 3
