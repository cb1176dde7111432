"""The whole pipeline for every shipped robot besides the default: the Franka
Panda (n = 7) and the UR5 (n = 6) from example-robot-data, on the paper's base.

For each: generate (deterministic), build the harness, compare C == CasADi == reference
in both precisions with the default model's tolerances, the reproduce-style runs of
harness/paper/runs.py (CasADi and the C in the loop), and a bench smoke run. For n = 6:
the square-Jacobian identity of sc_pinv, and the nullspace laws refused with a clear
error for those laws only.
"""

from __future__ import annotations

import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import generated_for, require

from sc_teleop.codegen.emit import emit, flat_functions, tree_digest
from sc_teleop.harness.bench import benchmark, report
from sc_teleop.harness.build import build
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.compare import Report, check, evaluate, make_samples
from sc_teleop.harness.configs import SingularSearch
from sc_teleop.harness.paper.runs import render, run_model
from sc_teleop.harness.paths import BUILT_STAMP
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.functions import Builder, UnsupportedForModel
from sc_teleop.symbolic.laws import NULLSPACE_JOINTS, has_nullspace

ROOT = Path(__file__).resolve().parent.parent
MODELS = {"panda": ROOT / "models" / "panda.toml", "ur5": ROOT / "models" / "ur5.toml"}
#: compare samples per model (the default model's test uses 2000; the tolerances are the same)
N_SAMPLES = 600


@pytest.fixture(scope="module", params=sorted(MODELS))
def pipeline(request):
    """(model, generated folder, harness executable) for one shipped model."""
    model = load_model(MODELS[request.param])
    gen = generated_for(model)
    exe = build(generated=gen)
    return model, gen, exe


def test_generate_is_deterministic(pipeline, tmp_path):
    """A fresh emission is the shared one (made by another process, perhaps another run)."""
    model, gen, _ = pipeline
    emit(model, tmp_path)
    if (gen / BUILT_STAMP).exists():            # the build cache's mark of a finished emission
        (tmp_path / BUILT_STAMP).touch()
    assert tree_digest(tmp_path) == tree_digest(gen)


def test_generated_functions_match_n(pipeline):
    model, gen, _ = pipeline
    header = (gen / "sc_teleop.h").read_text()
    assert f"#define SCT_N {model.n}" in header
    for law in ("pinv", "sc_pinv", "dls"):
        assert (gen / f"sct_d_{law}.c").exists()
    for law in ("nullspace", "sc_nullspace"):
        assert (gen / f"sct_d_{law}.c").exists() == has_nullspace(model.n)


@pytest.fixture(scope="module")
def evaluations(pipeline):
    """(samples, {precision: each function's C, CasADi and reference outputs on them})."""
    model, _, exe = pipeline
    smp = make_samples(model, N_SAMPLES, N_SAMPLES // 10, seed=0)
    specs, flat = flat_functions(model)
    return smp, {p: [evaluate(model, exe, s, flat[s.name], p, smp) for s in specs] for p in ("double", "float")}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_compare(pipeline, evaluations, precision):
    model = pipeline[0]
    smp, evs = evaluations
    rep = Report(precision, int((~smp.near).sum()), int(smp.near.sum()))
    for ev in evs[precision]:
        rep.rows += check(ev, smp, model.n)
    assert rep.ok, rep.table()


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="README: bit for bit in double on x86-64")
def test_double_c_equals_casadi_bit_for_bit(evaluations):
    """README (compare of these models): C == CasADi bit for bit in double on x86-64."""
    for ev in evaluations[1]["double"]:
        differ = ev.c.view(np.uint64) != ev.casadi.view(np.uint64)
        assert not differ.any(), (ev.spec.name, int(differ.sum()), np.abs(ev.c - ev.casadi).max())


def test_reproduce_style_runs(pipeline):
    model, gen, _ = pipeline
    res = run_model(model, lib=load_library(gen, model=model))
    assert sorted(res.runs) == sorted(["pinv", "sc_pinv"] + (["sc_nullspace"] if has_nullspace(model.n) else []))
    assert sorted(res.c_runs) == sorted(res.runs)
    failed = [c.line() for c in res.checks if not c.ok]
    assert not failed, failed
    ids = {c.id for c in res.checks}
    assert ids == {"R1", "R2", "R3", "R4"}
    _assert_report_current(res, MODELS[model.name].stem)


def _assert_report_current(res, stem: str) -> None:
    """The table rows of harness/reports/runs_<stem>.md are what the runs print now
    (rerun `sc-teleop runs --model ... --generated ...` after a change). R2 and R4 are left
    out: their values are rounding-level (1e-12, 1e-15) and differ between libm builds."""
    committed = (ROOT / "harness" / "reports" / f"runs_{stem}.md").read_text()
    rows = [ln for ln in render(res, "-").splitlines()
            if (ln.startswith("| ") and not ln.startswith(("| R2 ", "| R4 "))) or ln.startswith("- phi0")]
    stale = [ln for ln in rows if ln not in committed]
    assert not stale, f"harness/reports/runs_{stem}.md is stale: {stale[:3]}"


def test_reproduce_style_runs_default_model():
    """The same experiment for models/rrc7.toml with generated/ in the loop."""
    model = load_model()
    build()
    res = run_model(model, lib=load_library(model=model))
    failed = [c.line() for c in res.checks if not c.ok]
    assert not failed, failed
    _assert_report_current(res, "rrc7")


def test_bench_smoke(pipeline):
    """The benchmark's builds, checks and timings for the model (the regenerate + compile
    timing is the default model's, tests/test_bench.py; this model's emission is checked by
    test_generate_is_deterministic)."""
    model, gen, _ = pipeline
    require("pinocchio", "eigen", *(["g++"] if has_nullspace(model.n) else []))
    res = benchmark.run_bench(1, True, progress=lambda m: None, model_file=MODELS[model.name], generated=gen,
                              regen=False)
    assert set(res.c["native"]) == set(Builder(model).functions())
    assert bool(res.pin) == has_nullspace(model.n)
    text = report.render(res)
    assert "sc_" in text and "regenerate + compile: not measured" in text and not res.regen


def test_square_jacobian_sc_pinv_is_det_adj():
    """n = 6: J^T adj(J J^T) = adj(J) det(J) (adj(J J^T) = adj(J^T) adj(J), J^T adj(J^T) =
    det(J) E), so sc_pinv = l det(J) adj(J) S = l det(J)^2 J^{-1} S."""
    model = load_model(MODELS["ur5"])
    b = Builder(model)
    fns = b.functions()
    rng = np.random.default_rng(3)
    for _ in range(50):
        quat = rng.standard_normal(4)
        quat /= np.linalg.norm(quat)
        phi = rng.uniform(-np.pi, np.pi, 6)
        S = rng.standard_normal(6)
        S /= np.linalg.norm(S)
        J = np.array(fns["gjacobian"](quat, phi))
        phidot = np.array(fns["sc_pinv"](quat, phi, S, 2.0, 0.0)[0]).ravel()
        d = np.linalg.det(J)
        want = 2.0 * d * d * np.linalg.solve(J, S)
        assert np.linalg.norm(phidot - want) <= 1e-10 * max(np.linalg.norm(want), 1e-300) + 1e-14


def test_square_jacobian_sc_pinv_at_a_singularity_is_finite():
    """At rank J = 5 (found by harness/configs.SingularSearch) sc_pinv = l det(J) adj(J) S
    is finite and as small as det(J) (adj(J) has rank 1 there, det(J) = 0)."""

    model = load_model(MODELS["ur5"])
    b = Builder(model)
    fns = b.functions()
    rng = np.random.default_rng(5)
    found = 0
    for _ in range(20):
        phi = SingularSearch(b).to_singular(rng.uniform(-np.pi, np.pi, 6))
        if phi is None:
            continue
        J = np.array(fns["gjacobian"]([1, 0, 0, 0], phi))
        s = np.linalg.svd(J, compute_uv=False)
        assert s[-1] / s[0] < 1e-10                               # singular indeed
        phidot = np.array(fns["sc_pinv"]([1, 0, 0, 0], phi, [1, 0, 0, 0, 0, 0], 1.0, 0.0)[0]).ravel()
        assert np.all(np.isfinite(phidot)) and np.linalg.norm(phidot) <= 1e-8
        found += 1
    assert found >= 10


def test_nullspace_laws_refused_for_n6():
    model = load_model(MODELS["ur5"])
    b = Builder(model)
    for law in ("nullspace", "sc_nullspace"):
        with pytest.raises(UnsupportedForModel, match=rf"n = {NULLSPACE_JOINTS} joints; model 'ur5' has n = 6"):
            b.law(law)
    for law in ("pinv", "sc_pinv", "dls"):
        b.law(law)                                                # the others exist


def test_cli_runs_rejects_bad_phi0():
    r = subprocess.run([sys.executable, "-m", "sc_teleop.harness.cli", "runs", "--model", str(MODELS["ur5"]),
                        "--phi0", "0", "1", "--no-report"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    assert "phi0 needs 6 angles, got 2" in r.stderr
    assert "Traceback" not in r.stderr
