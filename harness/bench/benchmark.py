"""``sc-teleop bench``: how fast the generated C is, against the baselines.

Everything is measured from what ``generated/`` and ``symbolic/`` hold when it runs:

* **C** (double): every function of the generated library, built twice by
  generated/Makefile (``-O2`` generic x86-64 and ``-O2 -march=native``, folders
  ``bench-generic``, ``bench-native`` of the build cache), timed by harness/bench/sct_bench.c
  through ``sct_d_call`` (the public generic entry point: a switch to the checked wrapper
  ``sct_d_<fn>``, validation and normalization included) over N_INPUTS precomputed random
  inputs (uniform unit quaternion, phi ~ U[-pi, pi], unit S, ell ~ U[0.5, 3], the law's
  param), cycled. Each repeat is whole passes over the inputs lasting at least MIN_MS;
  repeats of the functions are interleaved. Median ns/call and min-max over the repeats.
* **Pinocchio + Eigen** (C++, harness/bench/pin_baseline.cpp): the same sc_nullspace law
  computed numerically (computeCentroidalMap, the end-effector frame Jacobian, Eigen LU
  for J_GJ, adj(A) = det(A) A^{-1}, 7 determinants for n, the law), from (quat, phi, S,
  l, eps) to phidot, with the same flags; timed in one process interleaved with
  ``sct_d_sc_nullspace`` called directly, so the ratio does not drift with machine load.
  Before timing, its phidot is checked against the generated C on every benchmark input
  (CHECK_TOL, errors relative to the output's typical size as in harness/compare.py),
  and the C against the numpy reference: a baseline that computes something else proves
  nothing. Header-only: Pinocchio's templates are compiled with the bench flags (the
  wheel's precompiled instantiations crash with -march=native, see harness/bench/Makefile).
* **Python**: per call of the numpy reference (harness/reference) and of the CasADi
  Function (symbolic/functions.py), a few hundred calls.
* **Python API** (harness/clib.py over libsct_shared, the harness's CMake build of the same
  generated sources): ns per evaluation of one batch call of every function on N_BATCH
  inputs (the benchmark inputs cycled; looped in C), and for sc_nullspace also one
  evaluation per call (``lib.sc_nullspace(...)``) and per ``Evaluator`` call; each against
  the per-call C loop of sct_bench in the same run; the law's batch also into output arrays
  every call reuses (``out=``).
* **SX instructions** per function (codegen.emit.instruction_counts).
* **Regenerate + compile**: ``codegen.emit.emit`` into a temporary folder (in-process,
  model load and symbolic build included) plus ``make -j`` of all generated sources
  (both precisions, -O2) there.

The table goes to stdout and, with the machine's CPU model, compiler and versions, to
./out/reports/bench.md (``--out``). The parts: probe.py (the machine), settings.py (what is
measured with), builds.py, measure.py (inputs, timing loops, results), report.py; this
module runs them (``run_bench``) and holds the command. ``--quick`` is the smoke mode (few inputs, few
iterations, the native flag set only: no -O2 column); it writes a report only when
``--out`` is given. Benchmarks are not unit tests: CI runs only the smoke mode.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sc_teleop.codegen.emit import FunctionSpec, flat_functions, instruction_counts
from sc_teleop.harness import reference as ref
from sc_teleop.harness.bench.builds import build, list_functions, regen_compile, release_flags, run
from sc_teleop.harness.bench.flops import lane_ops, peak
from sc_teleop.harness.bench.measure import (
    Results,
    batch_columns,
    check_pinocchio,
    make_inputs,
    parse_timings,
    split_args,
    time_api,
    time_api_batch,
    time_evaluator_batch,
    time_paired,
    time_python,
    typical_error,
    write_model,
)
from sc_teleop.harness.bench.probe import BenchError, eigen_include, loadavg, machine_info, pinocchio_prefix
from sc_teleop.harness.bench.report import render, render_report
from sc_teleop.harness.bench.settings import (
    FLAG_SETS,
    MIN_MS,
    MIN_MS_QUICK,
    N_BATCH,
    N_BATCH_QUICK,
    N_INPUTS,
    N_INPUTS_QUICK,
    PY_CALLS,
    PY_CALLS_QUICK,
    PY_REPEATS,
    REGEN_RUNS,
    REGEN_RUNS_QUICK,
    REPEATS,
    REPEATS_QUICK,
)
from sc_teleop.harness.build import GeneratedMismatch, check_generated
from sc_teleop.harness.cli import MODEL_HELP
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.compare import TOL_REF
from sc_teleop.harness.paths import SHIPPED_GENERATED as GENERATED
from sc_teleop.harness.paths import build_lock, cache_root, output_file, write_atomic
from sc_teleop.harness.progress import progress as show
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import NULLSPACE_JOINTS, has_nullspace
from sc_teleop.symbolic.model import Model

Progress = Callable[[str], None]
#: flag-set tag -> (build folder, the programs built there)
Builds = dict[str, tuple[Path, list[str]]]


def _build_all(gen: Path, model_file: str | Path | None, model: Model, with_pin: bool,
               flag_sets: tuple[tuple[str, str, str], ...], jobs: int,
               eigen: Path, progress: Progress) -> Builds:
    """The C timing program and the Pinocchio baseline with each of ``flag_sets`` (quick: the
    native set only; each takes tens of seconds to compile)."""
    tag_prefix = "" if model_file is None else f"{model.name}-"
    builds = {}
    for tag, flags, _ in flag_sets:
        targets = ["sct_bench"] + (["sct_pin_bench", "libsct_percall.so"] if with_pin else [])
        progress(f"building {cache_root() / ('bench-' + tag_prefix + tag)} ({flags}): {', '.join(targets)}")
        t0 = time.perf_counter()
        with build_lock(cache_root() / f"bench-{tag_prefix}{tag}", cache_root() / f"bench-pin-{tag}"):
            builds[tag] = (build(tag, flags, targets, jobs, gen, tag_prefix, eigen), targets)
        progress(f"  ({time.perf_counter() - t0:.0f} s)")
    return builds


def _check_outputs(res: Results, builds: Builds, model: Model, spec: FunctionSpec, inputs: dict[str, np.ndarray],
                   work: Path, model_file: Path) -> None:
    """Correctness first: the generated C against the numpy reference, the Pinocchio
    baseline against the C (every benchmark input)."""
    law, n_inputs = spec.name, res.n_inputs
    sd = model.to_spacedyn()
    for tag, _, label in res.flag_sets:
        dump = work / f"c_{tag}.bin"
        run([str(builds[tag][0] / "sct_bench"), "--dump", str(work), law, str(dump)], "sct_bench --dump")
        c_out = np.fromfile(dump, dtype="<f8").reshape(n_inputs, spec.out_total + 1)
        if np.any(c_out[:, -1] != 0):
            raise BenchError(f"{label}: sct_d_{law} returned a nonzero status on a benchmark input")
        phidot = c_out[:, :model.n]
        if tag == "native":
            rf = getattr(ref, law)
            ref_phidot = np.array([rf(sd, *a)["phidot"] for a in split_args(spec, inputs[law])])
            err = typical_error(phidot, ref_phidot)
            if not err <= TOL_REF:
                raise BenchError(f"generated C {law} vs numpy reference: error {err:.3g} > {TOL_REF:g}")
            res.checks.append(f"{label}: generated C sct_d_{law} vs numpy reference, {n_inputs} "
                              f"inputs: max error {err:.2g} (tolerance {TOL_REF:g})")
        if "sct_pin_bench" in builds[tag][1]:
            res.checks.append(check_pinocchio(builds[tag][0] / "sct_pin_bench", model_file,
                                              work / f"{law}.bin", phidot, label, work))


def _time_c(res: Results, builds: Builds, specs: list[FunctionSpec], law: str, work: Path, model_file: Path,
            progress: Progress) -> None:
    """The generated C's timings (sct_bench), then Pinocchio + Eigen against sct_d_<law>."""
    for tag, _flags, label in res.flag_sets:
        progress(f"timing the generated C ({label}): {len(specs)} functions x {res.repeats} repeats")
        out = run([str(builds[tag][0] / "sct_bench"), str(work), str(res.repeats), str(res.min_ms)], "sct_bench")
        timings = parse_timings(out)
        res.c[tag] = {k: v for k, v in timings.items() if not k.startswith("batch:")}
        res.c_batch[tag] = {k.removeprefix("batch:"): v for k, v in timings.items() if k.startswith("batch:")}
    for tag, _flags, label in res.flag_sets:
        if "sct_pin_bench" in builds[tag][1]:
            progress(f"timing Pinocchio + Eigen ({label}) against sct_d_sc_nullspace")
            out = run([str(builds[tag][0] / "sct_pin_bench"), str(model_file), str(work / f"{law}.bin"),
                       str(res.repeats), str(res.min_ms)], "sct_pin_bench")
            res.pin[tag] = parse_timings(out)


def _time_python(res: Results, model: Model, gen: Path, specs: list[FunctionSpec], inputs: dict[str, np.ndarray],
                 progress: Progress) -> None:
    """Per call of CasADi and of the numpy reference; the Python API's batches and single calls."""
    funcs = Builder(model).functions()
    sd = model.to_spacedyn()
    calls = PY_CALLS_QUICK if res.quick else PY_CALLS
    py_repeats = min(res.repeats, PY_REPEATS)
    for spec in specs:
        progress(f"timing CasADi and the numpy reference: {spec.name}")
        args = split_args(spec, inputs[spec.name][: max(calls, 8)])
        res.casadi[spec.name] = time_python(funcs[spec.name], args, calls, py_repeats)
        rf = getattr(ref, spec.name)
        res.numpy[spec.name] = time_python(lambda *a, rf=rf: rf(sd, *a), args, calls, py_repeats)
    lib = load_library(gen, model=model)
    res.api_batch = N_BATCH_QUICK if res.quick else N_BATCH
    res.api_flags = release_flags(lib.path.parent)
    progress(f"timing the Python API (harness.clib, {lib.path.name}): batches of {res.api_batch}")
    res.api, res.api_single = time_api(lib, specs, inputs, res.api_batch, min(res.repeats, PY_REPEATS),
                                       PY_CALLS_QUICK if res.quick else 20 * PY_CALLS)
    law = "sc_nullspace" if "sc_nullspace" in inputs else "sc_pinv"
    res.flops, res.peak = lane_ops(gen / f"sct_d_{law}_batch.c", model.n), peak()
    for threads in sorted({1, os.cpu_count() or 1}):
        progress(f"timing the batch entry of {law} ({threads} thread{'s' if threads > 1 else ''}, Evaluator)")
        res.api_threads[threads] = time_evaluator_batch(lib, law, inputs[law], res.api_batch, threads,
                                                        min(res.repeats, PY_REPEATS))


def _time_batch_out(res: Results, spec: FunctionSpec, gen: Path, model: Model, inputs: dict[str, np.ndarray],
                    progress: Progress) -> None:
    """The law's Python API batch of N_BATCH into output arrays that every call reuses
    (``out=``, as a study's loop over chunks calls it): no first touch of new pages."""
    law, n = spec.name, res.api_batch
    lib = load_library(gen, model=model)
    info = lib.info(law)
    out = {name: np.empty((n,) + info.output_shape(name)) for name, _, _ in info.outputs}
    out["status"] = np.empty(n, np.intc)
    fn = getattr(lib, law)

    def batch(**columns: np.ndarray) -> object:
        return fn(out=out, **columns)

    progress(f"timing the Python API batch of {law} into reused output arrays")
    res.api_out = time_api_batch(batch, batch_columns(spec, inputs[law], n), n, min(res.repeats, PY_REPEATS))


def _time_paired(res: Results, builds: Builds, spec: FunctionSpec, gen: Path, model: Model,
                 inputs: dict[str, np.ndarray], progress: Progress) -> None:
    """The batch target's pairs (measure.time_paired): sct_d_sc_nullspace per call with the
    first flag set, each repeat followed by one Python API batch of N_BATCH (new output
    arrays, as the batch row above)."""
    law, n = spec.name, res.api_batch
    tag = res.flag_sets[0][0]
    lib = load_library(gen, model=model)
    progress(f"timing the batch target: sct_d_{law} per call and the Python API batch of {n}, alternating")
    res.paired = time_paired(builds[tag][0] / "libsct_percall.so", inputs[law], getattr(lib, law),
                             batch_columns(spec, inputs[law], n), n, res.repeats, res.min_ms)


def run_bench(repeats: int | None, quick: bool, seed: int = 0, progress: Progress = print,
              model_file: str | Path | None = None, generated: str | Path | None = None,
              eigen: str | Path | None = None, regen: bool = True) -> Results:
    """The whole benchmark for ``model_file`` (default models/rrc7.toml) and the C in
    ``generated`` (default generated/; for another model the folder
    `sc-teleop generate --model ... --out DIR` wrote). The Pinocchio + Eigen baseline is
    the sc_nullspace law and runs for n = 7 models; for other n the generated sc_pinv is
    checked against the numpy reference instead. ``regen=False`` leaves out the timing of
    regenerate + compile (the report says it was not measured)."""

    gen = Path(generated).resolve() if generated is not None else GENERATED
    if not (gen / "Makefile").exists():
        raise BenchError(f"{gen}: no generated sources (run `sc-teleop generate`)")
    eigen_dir = eigen_include(eigen)
    pin_prefix = pinocchio_prefix()
    jobs = max(2, os.cpu_count() or 2)
    n_inputs = N_INPUTS_QUICK if quick else N_INPUTS
    repeats = repeats or (REPEATS_QUICK if quick else REPEATS)
    res = Results(info=machine_info(eigen_dir), quick=quick, n_inputs=n_inputs, repeats=repeats,
                  min_ms=MIN_MS_QUICK if quick else MIN_MS, flag_sets=FLAG_SETS[:1] if quick else FLAG_SETS)
    res.info["load"] = loadavg()
    res.info["pin_prefix"] = str(pin_prefix)

    model = load_model(model_file)
    try:
        check_generated(model, gen)
    except GeneratedMismatch as e:
        raise BenchError(str(e)) from None
    res.model_name = model.name
    res.info["model"] = f"{model.name} (n = {model.n}, {Path(model.path).name}, sha256 {model.sha256[:16]})"
    with_pin = has_nullspace(model.n)
    specs, _ = flat_functions(model)
    by_name = {s.name: s for s in specs}
    builds = _build_all(gen, model_file, model, with_pin, res.flag_sets, jobs, eigen_dir, progress)

    c_funcs = list_functions(builds["native"][0] / "sct_bench")
    c_names = [name for name, _, _ in c_funcs]
    if sorted(c_names) != sorted(by_name) or any(by_name[n].in_total != i for n, i, _ in c_funcs):
        raise BenchError(f"{gen} does not match symbolic/ (functions or sizes differ): "
                         "run `sc-teleop generate`")
    specs = [by_name[n] for n in c_names]
    law = "sc_nullspace" if with_pin else "sc_pinv"

    with tempfile.TemporaryDirectory(prefix="sct-bench-") as tmp:
        work = Path(tmp)
        inputs = make_inputs(model, specs, n_inputs, seed)
        for name, rows in inputs.items():
            rows.tofile(work / f"{name}.bin")
        model_txt = work / "model.txt"
        write_model(model, model_txt)
        progress("checking the baseline against the generated C and the C against the numpy reference")
        _check_outputs(res, builds, model, by_name[law], inputs, work, model_txt)
        _time_c(res, builds, specs, law, work, model_txt, progress)
        _time_python(res, model, gen, specs, inputs, progress)
        _time_batch_out(res, by_name[law], gen, model, inputs, progress)
        if with_pin:
            _time_paired(res, builds, by_name[law], gen, model, inputs, progress)

    res.info["load"] += f" at the start, {loadavg()} at the end of the timings"
    progress("SX instruction counts")
    res.sx = instruction_counts(model)
    if not regen:
        return _notes(res, model, gen, with_pin)
    progress("regenerate + compile")
    runs = sorted((regen_compile(jobs, model, gen) for _ in range(REGEN_RUNS_QUICK if quick else REGEN_RUNS)),
                  key=lambda r: r["total"])
    res.regen = dict(runs[len(runs) // 2], runs=[r["total"] for r in runs])
    return _notes(res, model, gen, with_pin)


def _notes(res: Results, model: Model, gen: Path, with_pin: bool) -> Results:
    """``res`` with the notes on what its numbers are of."""
    if res.regen and not res.regen["same"]:
        res.notes.append(f"{gen} is not what symbolic/ emits now: the C timings are of {gen}, "
                         "the SX counts and regenerate time of symbolic/")
    if not with_pin:
        res.notes.append(f"model {model.name!r} has n = {model.n}: the Pinocchio + Eigen baseline is the "
                         f"sc_nullspace law, defined for n = {NULLSPACE_JOINTS} only, so it is not run; the nullspace laws "
                         "are not generated for this model")
    return res




# --------------------------------------------------------------------------- CLI


def cmd_bench(args: argparse.Namespace) -> int:
    if args.repeats is not None and args.repeats < 1:
        raise UsageError("--repeats must be at least 1")
    model = load_model(args.model)
    check_generated(model, args.generated)
    name = "bench.md" if args.model is None else f"bench_{model.name}.md"
    out = output_file(name, args.out) if args.out or not args.quick else None    # before the timings
    t0 = time.perf_counter()
    try:
        res = run_bench(args.repeats, args.quick, seed=args.seed, progress=lambda m: show(f"  {m}"),
                        model_file=args.model, generated=args.generated, eigen=args.eigen)
    except BenchError as e:
        print(f"sc-teleop: bench: {e}", file=sys.stderr)
        return 1
    res.command = "sc-teleop bench" + (" --quick" if args.quick else "") + \
        (f" --repeats {args.repeats}" if args.repeats else "") + \
        (f" --model {args.model} --generated {args.generated}" if args.model else "") + \
        (f" --eigen {args.eigen}" if args.eigen else "")
    table = render(res)
    print(f"CPU: {res.info['cpu']}; {res.info['cc']}; {res.info['versions']}; load {res.info['load']}")
    print(table)
    for c in res.checks:
        print(f"check: {c}")
    for n in res.notes:
        print(f"note: {n}")
    if out is not None:
        write_atomic(out, render_report(res, table))
        print(f"wrote {out} ({time.perf_counter() - t0:.0f} s)")
    return 0


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--repeats", type=int, default=None,
                   help=f"timed repeats per measurement (default {REPEATS}, quick {REPEATS_QUICK})")
    p.add_argument("--quick", action="store_true",
                   help="smoke mode: few inputs and iterations, the native build only; writes a report only with --out")
    p.add_argument("--out", default=None, help="report file (default ./out/reports/bench.md, bench_<model>.md for --model)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random inputs")
    p.add_argument("--eigen", default=None, metavar="DIR",
                   help="Eigen headers for the Pinocchio baseline (default: the cmeel-eigen wheel's, else /usr/include/eigen3)")
    p.add_argument("--model", default=None,
                   help=MODEL_HELP)
    p.add_argument("--generated", default=None, help="generated folder of --model (`generate --model M --out DIR`)")
    p.set_defaults(func=cmd_bench)
