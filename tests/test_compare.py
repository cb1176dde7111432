"""The verdict C == CasADi == reference (harness/compare.py) reports FAIL on an injected
discrepancy: for every row of the verdict (each function, each output, each check, both
precisions) one value corrupted where that check looks makes exactly that row fail, with the
discrepancy printed in the table; compare() and main_compare() report it end to end.

An injected discrepancy is INJECT times the tolerance the check holds that sample to, in the
units of the check's relative error (module docstring of harness/compare.py: relative to
max(max|b|, typical), typical computed here independently as the median over the random
samples of the CasADi output's size), or a NaN for the near-singular finiteness checks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sc_teleop.codegen.emit import flat_functions
from sc_teleop.codegen.spec import Status
from sc_teleop.harness import compare as cmp
from sc_teleop.harness.build import ensure_built
from sc_teleop.harness.compare import (
    FLOAT_NEAR_TOL,
    ILL_CONDITIONED,
    TOL_C_CASADI,
    TOL_COND2,
    TOL_REF,
    Evaluations,
    Report,
    Row,
    away_mask,
    check,
    evaluate,
    float_tol,
    make_samples,
)

N_RANDOM, N_NEAR, SEED = 40, 20, 1
PRECISIONS = ("double", "float")
#: an injected discrepancy is this many times the tolerance of the check it targets
INJECT = 10.0


@pytest.fixture(scope="module")
def samples(model):
    return make_samples(model, N_RANDOM, N_NEAR, seed=SEED)


@pytest.fixture(scope="module")
def evaluations(model, samples) -> dict[tuple[str, str], Evaluations]:
    """{(precision, function): the C, CasADi and reference outputs on the samples}."""
    exe = ensure_built()
    specs, flat = flat_functions(model)
    return {(p, s.name): evaluate(model, exe, s, flat[s.name], p, samples) for p in PRECISIONS for s in specs}


@pytest.fixture(scope="module")
def clean_rows(model, samples, evaluations) -> dict[tuple[str, str], list[Row]]:
    return {key: check(ev, samples, model.n) for key, ev in evaluations.items()}


def copy(ev: Evaluations) -> Evaluations:
    return dataclasses.replace(ev, c=ev.c.copy(), status=ev.status.copy(), casadi=ev.casadi.copy(),
                               reference=None if ev.reference is None else ev.reference.copy())


def block(ev: Evaluations, output: str) -> slice:
    """The columns of ``output`` in the concatenated outputs."""
    return dict(ev.spec.out_slices)[output]


def typical(ev: Evaluations, smp, output: str) -> float:
    return float(np.median(np.abs(ev.casadi[~smp.near, block(ev, output)]).max(axis=1)))


def key(row: Row) -> tuple[str, str, str]:
    return row.function, row.output, row.check


@dataclasses.dataclass
class Injection:
    """Where one corrupted value goes: ``source`` ("c", "casadi", "reference"), the sample,
    and the relative discrepancy (NaN: the value becomes NaN)."""

    source: str
    sample: int
    rel: float

    def apply(self, ev: Evaluations, smp, output: str, against: str) -> Evaluations:
        """A copy of ev with the last element of ``output`` at the sample corrupted; the
        discrepancy is rel times max(max|``against`` output|, typical) at that sample."""
        bad = copy(ev)
        cols = block(ev, output)
        target = getattr(bad, self.source)
        j = cols.stop - 1
        if math.isnan(self.rel):
            target[self.sample, j] = np.nan
        else:
            ref = getattr(ev, against)
            size = max(float(np.abs(ref[self.sample, cols]).max()), typical(ev, smp, output))
            target[self.sample, j] += self.rel * size
        return bad


def last(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[-1])


def injections(row: Row, ev: Evaluations, smp, n_joints: int) -> list[tuple[Injection, str]]:
    """The corruptions that must fail ``row`` alone: (where, the output compared against)."""
    near, rand = smp.near, ~smp.near
    if row.check == "C vs CasADi, all":
        return [(Injection("casadi", last(sel), INJECT * TOL_C_CASADI), "casadi") for sel in (rand, near)]
    if row.check.startswith("C vs reference, "):
        sel = rand if row.check.endswith("random") else near
        if row.function in ILL_CONDITIONED:       # per sample: the sample held to the widest bound
            bound = np.maximum(TOL_REF, TOL_COND2 * smp.cond(row.function) ** 2)
            k = int(np.flatnonzero(sel)[np.argmax(bound[sel])])
            return [(Injection("reference", k, INJECT * float(bound[k])), "reference")]
        return [(Injection("reference", last(sel), INJECT * TOL_REF), "reference")]
    if row.check == "float vs double, away":
        return [(Injection("c", last(away_mask(smp, n_joints)), INJECT * float_tol(row.output)), "casadi")]
    if row.check == "near-singular: finite":
        return [(Injection("c", last(near), math.nan), "casadi")]
    if row.check == "near-singular: finite, bounded":
        return [(Injection("c", last(near), math.nan), "casadi"),
                (Injection("c", last(near), INJECT * FLOAT_NEAR_TOL), "casadi")]
    raise AssertionError(f"no injection for the check {row.check!r}: add one")


def table_line(rows: list[Row], row: Row, precision: str) -> str:
    text = Report(precision, N_RANDOM, N_NEAR, rows).table()
    assert text.splitlines()[-1] == f"{len(rows) - 1} passed, 1 failed"
    (line,) = [ln for ln in text.splitlines() if ln.split()[:2] == [row.function, row.output] and row.check in ln]
    return line


def test_clean_evaluations_pass_every_check_of_both_precisions(clean_rows, samples, model):
    """The injections below start from a verdict that passes on every row."""
    rows = [r for rs in clean_rows.values() for r in rs]
    assert all(r.ok for r in rows), [key(r) for r in rows if not r.ok]
    specs, _ = flat_functions(model)
    for spec in specs:
        for precision in PRECISIONS:
            checks = {key(r)[1:] for r in clean_rows[precision, spec.name]}
            assert ("-", "status == SCT_OK on all samples") in checks
            for output, _, _ in spec.outputs:       # every output is checked on the near-singular samples too
                assert any(o == output and "near-singular" in c for o, c in checks), (precision, spec.name, output)
    assert samples.near.sum() == N_NEAR and np.all((samples.det_ratio[samples.near] >= 1e-10)
                                                   & (samples.det_ratio[samples.near] <= 1e-8))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_a_nonzero_status_on_one_sample_fails_the_status_check_alone(clean_rows, evaluations, samples, model,
                                                                      precision):
    for (p, name), ev in evaluations.items():
        if p != precision:
            continue
        bad = copy(ev)
        bad.status[last(~samples.near)] = Status.SCT_E_NONFINITE
        rows = check(bad, samples, model.n)
        failed = [r for r in rows if not r.ok]
        assert [key(r) for r in failed] == [(name, "-", "status == SCT_OK on all samples")]
        assert failed[0].abs_err == 1.0                  # the count of nonzero statuses
        assert "1.000e+00" in table_line(rows, failed[0], precision) and "FAIL" in table_line(rows, failed[0], precision)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_one_corrupted_value_fails_exactly_the_check_that_looks_at_it(clean_rows, evaluations, samples, model,
                                                                      precision):
    """Every output row of the verdict: the discrepancy it is built to catch fails it and no
    other row, and the table prints FAIL with the injected relative error."""
    n_checked = 0
    for (p, name), ev in evaluations.items():
        if p != precision:
            continue
        for row in clean_rows[p, name]:
            if row.output == "-":
                continue
            for inj, against in injections(row, ev, samples, model.n):
                rows = check(inj.apply(ev, samples, row.output, against), samples, model.n)
                failed = [r for r in rows if not r.ok]
                assert [key(r) for r in failed] == [key(row)], (key(row), inj, [key(r) for r in failed])
                got = failed[0]
                line = table_line(rows, got, precision)
                assert line.endswith("FAIL"), line
                if math.isnan(inj.rel):
                    assert math.isnan(got.rel_err) and " nan " in line, line
                else:
                    # the injected error dominates: the others are within the tolerance, INJECT times less
                    assert (INJECT - 1) / INJECT * inj.rel <= got.rel_err <= (INJECT + 1) / INJECT * inj.rel, (key(row), got)
                    assert f"{got.rel_err:.3e}" in line, line
                n_checked += 1
    assert n_checked >= 60


def test_a_corrupted_double_c_output_fails_its_casadi_and_its_reference_check(evaluations, samples, model):
    """The C is the left side of both double comparisons: one corrupted C value fails both,
    and nothing else."""
    for (p, name), ev in evaluations.items():
        if p != "double":
            continue
        k = last(~samples.near)
        tol = TOL_REF
        if name in ILL_CONDITIONED:
            tol = max(tol, TOL_COND2 * float(samples.cond(name)[k]) ** 2)
        for output, _, _ in ev.spec.outputs:
            bad = Injection("c", k, INJECT * tol).apply(ev, samples, output, "casadi")
            failed = {key(r) for r in check(bad, samples, model.n) if not r.ok}
            assert failed == {(name, output, "C vs CasADi, all"), (name, output, "C vs reference, random")}, failed


def test_compare_and_main_compare_report_an_injected_discrepancy(evaluations, model, monkeypatch, capsys):
    """End to end: compare() checks every function's evaluations (one corrupted CasADi value
    of sc_nullspace's w0 fails that row alone), and main_compare prints FAIL and answers False."""
    samples = make_samples(model, N_RANDOM, N_NEAR, seed=SEED)
    corrupt = {"on": False}

    def evaluate_cached(model, exe, spec, f, precision, smp):
        ev = evaluations[precision, spec.name]
        if corrupt["on"] and (precision, spec.name) == ("double", "sc_nullspace"):
            return Injection("casadi", 0, INJECT * TOL_C_CASADI).apply(ev, smp, "w0", "casadi")
        return ev

    monkeypatch.setattr(cmp, "evaluate", evaluate_cached)
    clean = {p: cmp.compare(model, None, N_RANDOM, p, samples=samples) for p in PRECISIONS}
    assert all(rep.ok for rep in clean.values())
    assert cmp.main_compare(model, None, N_RANDOM, list(PRECISIONS), seed=SEED, quiet=True)
    assert capsys.readouterr().out.count(" 0 failed") == 2
    corrupt["on"] = True
    rep = cmp.compare(model, None, N_RANDOM, "double", samples=samples)
    assert not rep.ok and [key(r) for r in rep.rows if not r.ok] == [("sc_nullspace", "w0", "C vs CasADi, all")]
    assert not cmp.main_compare(model, None, N_RANDOM, list(PRECISIONS), seed=SEED, quiet=True)
    out = capsys.readouterr().out
    assert out.count("FAIL") == 1 and out.count(" 1 failed") == 1 and out.count(" 0 failed") == 1, out
