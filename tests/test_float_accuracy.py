"""Float accuracy of the SC laws (harness/float_accuracy.py, `sc-teleop float-accuracy`):
the precision the README states, on a small fixed-seed run, and the committed table."""

from __future__ import annotations

import re
from itertools import pairwise

import casadi as ca
import numpy as np
import pytest
from conftest import REPORTS

from sc_teleop.harness.checks import float_accuracy as fa
from sc_teleop.symbolic.laws import SC_LAWS

#: a few bins of each group: the shallowest, the edges of the stated bounds, the deepest
DET_SEL = (0, 5, 7, 11)          # [1, 1e-1), [1e-5, 1e-6), [1e-7, 1e-8), [1e-11, 1e-12]
CTC_SEL = (0, 2, 7)              # >= 1, [1e-1, 1e-2), [1e-6, 1e-8]
PER_BIN = 30


@pytest.fixture(scope="module")
def small_run():
    return fa.run(PER_BIN, seed=11, det_bins=[fa.DET_BINS[i] for i in DET_SEL],
                  ctc_bins=[fa.CTC_BINS[i] for i in CTC_SEL])


def test_bins_cover_twelve_decades_of_det_and_the_ctc_range():
    assert len(fa.DET_BINS) == 12
    assert fa.DET_BINS[0] == (1.0, 0.1)
    assert fa.DET_BINS[-1][1] == pytest.approx(1e-12)
    for (hi, lo), (hi2, _) in pairwise(fa.DET_BINS):
        assert lo == pytest.approx(hi2) and hi / lo == pytest.approx(10.0)
    assert np.isinf(fa.CTC_BINS[0][0]) and fa.CTC_BINS[0][1] == 1.0
    assert fa.CTC_BINS[-1] == (1e-6, 1e-8)


def test_samples_in_their_bins(small_run):
    for s in small_run.samples:
        hi, lo = (small_run.det_bins if s.group == "det" else small_run.ctc_bins)[s.bin]
        v = s.det_ratio if s.group == "det" else s.ctc
        assert lo <= v <= hi
        if s.group == "cTc":
            assert s.det_ratio >= 1e-2
    for g, bins in (("det", small_run.det_bins), ("cTc", small_run.ctc_bins)):
        for b in range(len(bins)):
            assert small_run.select(g, b).sum() == PER_BIN


def test_stated_precision_holds(small_run):
    rows = small_run.check()
    assert len(rows) == sum(len(g[2]) for g in fa.GUARANTEES)
    bad = [r for r in rows if not r[-1]]
    assert not bad, bad


def test_deep_bins_finite_and_median_bounded(small_run):
    for law in SC_LAWS:
        d, m = small_run.errors[law]
        assert np.all(np.isfinite(d)) and np.all(np.isfinite(m))
        n, (med, _, _), _ = small_run.stats(law, "det", len(DET_SEL) - 1)
        assert n == PER_BIN and med <= fa.DEEP_MEDIAN_DEG


def test_table_has_all_bins(small_run):
    text = fa.render(small_run, ["sc-teleop", "float-accuracy"], 0.0)
    for hi, lo in small_run.det_bins + small_run.ctc_bins:
        assert f"| {fa._bin_label(hi, lo, '')} | {PER_BIN} |" in text


def test_committed_report_has_every_bin_and_holds():
    text = (REPORTS / fa.REPORT_NAME).read_text()
    m = re.search(r"seed (\d+); (\d+) configurations per bin", text)
    assert m, "report header"
    n = int(m.group(2))
    for hi, lo in fa.DET_BINS + fa.CTC_BINS:
        assert f"| {fa._bin_label(hi, lo, '')} | {n} |" in text
    assert "FAILS" not in text and text.count("| holds |") == sum(len(g[2]) for g in fa.GUARANTEES)


def test_alt_jacobian_is_J(builder):
    """The base-centroid form of J's linear rows (float_accuracy.alt_jacobian) is J."""

    f = ca.Function("d", [builder.sym.phi], [fa.alt_jacobian(builder) - builder.J_b, builder.J_b])
    rng = np.random.default_rng(3)
    for phi in rng.uniform(-np.pi, np.pi, (20, builder.model.n)):
        d, J = (np.array(v) for v in f(phi))
        assert np.abs(d).max() <= 1e-13 * np.abs(J).max()
