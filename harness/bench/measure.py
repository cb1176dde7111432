"""The measurements of ``sc-teleop bench``: the benchmark inputs, the timing loops of the
Python paths, the reading of the C programs' timings, the check of the Pinocchio baseline,
and what a run collects (``Results``)."""

from __future__ import annotations

import ctypes
import gc
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sc_teleop.codegen.emit import FunctionSpec
from sc_teleop.harness.bench.builds import run
from sc_teleop.harness.bench.flops import OpCount
from sc_teleop.harness.bench.probe import BenchError
from sc_teleop.harness.bench.settings import CHECK_TOL, FLAG_SETS
from sc_teleop.harness.clib import Library
from sc_teleop.harness.configs import random_phi, random_quat
from sc_teleop.symbolic.laws import LAW_PARAM
from sc_teleop.symbolic.model import Model


def make_inputs(model: Model, specs: list[FunctionSpec], n: int, seed: int) -> dict[str, np.ndarray]:
    """Rows of every function's inputs concatenated in declared order (one shared set of
    configurations; laws get their param)."""

    rng = np.random.default_rng(seed)
    quat, phi = random_quat(rng, n), random_phi(rng, n, model.n)
    S = rng.standard_normal((n, 6))
    S /= np.linalg.norm(S, axis=1, keepdims=True)
    ell = rng.uniform(0.5, 3.0, n)
    cols = {"quat": quat, "phi": phi, "S": S, "ell": ell[:, None]}
    out = {}
    for spec in specs:
        parts = []
        for name, size in spec.inputs:
            parts.append(cols[name] if name != "param" else np.full((n, 1), LAW_PARAM[spec.name]))
            assert parts[-1].shape[1] == size, (spec.name, name)
        out[spec.name] = np.ascontiguousarray(np.hstack(parts), dtype="<f8")
    return out


def write_model(model: Model, path: Path) -> None:
    """The robot in SpaceDyn notation for pin_baseline.cpp (read_model there)."""
    f = lambda v: " ".join(repr(float(x)) for x in np.asarray(v, float).ravel())  # noqa: E731
    lines = [f"# sc-teleop bench: model '{model.name}' (sha256 {model.sha256}), SpaceDyn notation, SI",
             f"n {model.n}", f"m0 {model.m0!r}", f"I0 {f(model.I0)}", f"c0 {f(model.c0)}",
             "# link: mass, inertia (3x3 row-major), cc(:,i,i), cc(:,i,i+1) (zeros on the last link), Qi"]
    for link in model.links:
        nxt = link.cc_next if link.cc_next is not None else np.zeros(3)
        lines.append(f"link {link.mass!r} {f(link.inertia)} {f(link.cc_own)} {f(nxt)} {f(link.Qi)}")
    lines += [f"ce {f(model.ce)}", f"Qe {f(model.Qe)}"]
    path.write_text("\n".join(lines) + "\n")


@dataclass
class Timing:
    """ns per call over repeats."""

    samples: list[float]
    calls: int = 0

    @property
    def median(self) -> float:
        return statistics.median(self.samples)

    @property
    def lo(self) -> float:
        return min(self.samples)

    @property
    def hi(self) -> float:
        return max(self.samples)


def parse_timings(text: str) -> dict[str, Timing]:
    """The timing programs' output: one line per function, name, calls, ns of each repeat."""
    out = {}
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        name, calls, *ns = line.split()
        out[name] = Timing([float(x) for x in ns], int(calls))
    return out


def typical_error(a: np.ndarray, b: np.ndarray) -> float:
    """max over samples of max|a - b| / max(max|b|, typical), typical = median max|b|
    (harness/compare.py)."""
    size = np.max(np.abs(b), axis=1)
    typical = float(np.median(size))
    return float(np.max(np.max(np.abs(a - b), axis=1) / np.maximum(size, typical)))


@dataclass
class Results:
    info: dict[str, str]
    quick: bool
    n_inputs: int
    repeats: int
    min_ms: float
    flag_sets: tuple[tuple[str, str, str], ...] = FLAG_SETS                # the C builds timed (quick: the first)
    c: dict[str, dict[str, Timing]] = field(default_factory=dict)          # tag -> fn -> t
    c_batch: dict[str, dict[str, Timing]] = field(default_factory=dict)    # tag -> fn -> batch entry, ns/evaluation
    api_threads: dict[int, Timing] = field(default_factory=dict)           # threads -> law's batch entry (Evaluator)
    flops: OpCount | None = None                                           # the law's operations per evaluation
    peak: tuple[float, str] = (0.0, "")                                    # FP operations per ns, how reckoned
    pin: dict[str, dict[str, Timing]] = field(default_factory=dict)        # tag -> {pinocchio, sc_nullspace_direct}
    casadi: dict[str, Timing] = field(default_factory=dict)
    numpy: dict[str, Timing] = field(default_factory=dict)
    api: dict[str, Timing] = field(default_factory=dict)                   # fn -> batch ns per evaluation
    api_single: dict[str, Timing] = field(default_factory=dict)            # "call", "evaluator" (sc_nullspace)
    api_out: Timing | None = None                                          # the law's API batch into reused arrays (out=)
    paired: tuple[Timing, Timing] | None = None                            # (per call, API batch), alternating (time_paired)
    api_batch: int = 0
    api_flags: str = ""
    sx: dict[str, int] = field(default_factory=dict)
    checks: list[str] = field(default_factory=list)
    regen: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    command: str = ""
    model_name: str = ""


def check_pinocchio(exe: Path, model_file: Path, inputs: Path, ours: np.ndarray, label: str,
                    work: Path) -> str:
    """The baseline's phidot against the generated C's on every input; the check's line."""
    dump = work / f"pin_{exe.parent.name}_{exe.name}.bin"
    run([str(exe), str(model_file), str(inputs), "1", "0", "--dump", str(dump)], f"{label} check run")
    theirs = np.fromfile(dump, dtype="<f8").reshape(-1, ours.shape[1])
    err = typical_error(theirs, ours)
    if not err <= CHECK_TOL:
        raise BenchError(f"{label}: Pinocchio + Eigen phidot differs from the generated C's by {err:.3g} "
                         f"(> {CHECK_TOL:g} of its typical size): the baseline computes something else")
    return f"{label}: Pinocchio + Eigen phidot vs generated C sct_d_sc_nullspace, {len(ours)} inputs: " \
           f"max error {err:.2g} (tolerance {CHECK_TOL:g})"


def time_python(fn: Callable[..., Any], arg_rows: list[tuple[Any, ...]], calls: int, repeats: int) -> Timing:
    """ns per call of ``fn`` over ``repeats`` of ``calls`` calls (the rows cycled), gc off."""
    k = len(arg_rows)
    for args in arg_rows[: min(k, 3)]:  # warm-up
        fn(*args)
    samples = []
    enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(repeats):
            rows = [arg_rows[(r * calls + i) % k] for i in range(calls)]
            t0 = time.perf_counter_ns()
            for args in rows:
                fn(*args)
            samples.append((time.perf_counter_ns() - t0) / calls)
    finally:
        if enabled:
            gc.enable()
    return Timing(samples, calls)


def time_api_batch(fn: Callable[..., Any], columns: dict[str, np.ndarray], n: int, repeats: int) -> Timing:
    """ns per evaluation of one batch call ``fn(**columns)`` of n evaluations."""
    fn(**columns)                                       # warm-up
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn(**columns)
        samples.append((time.perf_counter_ns() - t0) / n)
    return Timing(samples, n)


def time_evaluator_batch(lib: Library, law: str, rows: np.ndarray, n: int, threads: int, repeats: int) -> Timing:
    """ns per evaluation of the batch entry of ``law`` on n rows (``rows`` cycled) through a
    batch Evaluator (preallocated arrays, one foreign call per thread)."""
    info = lib.info(law)
    ev = lib.evaluator(law, n=n, threads=threads)
    rows = np.resize(rows, (n, info.in_total))
    for name, cols in info.in_slices:
        ev.inputs[name][:] = rows[:, cols]
    ev()                                                # warm-up (and the outputs' pages)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        ev()
        samples.append((time.perf_counter_ns() - t0) / n)
    return Timing(samples, n)


def time_paired(percall_lib: Path, rows: np.ndarray, batch: Callable[..., Any], columns: dict[str, np.ndarray],
                n: int, repeats: int, min_ms: float) -> tuple[Timing, Timing]:
    """The batch target's two timings taken together: sct_d_sc_nullspace per call (the loop
    of harness/bench/percall.c, built with the flag set's flags, loaded into this process)
    and one Python API batch call ``batch(**columns)`` of n evaluations, alternating,
    ``repeats`` pairs. A machine whose speed changes between seconds (other work, a shared
    core) moves both timings of a pair alike, so their medians compare the two paths at the
    same moments; timed minutes apart, in different processes, the ratio moved by more than
    the target's margin. ``rows``: the inputs as pin_baseline.cpp reads them, (k, 12 + n)."""
    lib = ctypes.CDLL(str(percall_lib))
    lib.sctb_percall_row.restype = ctypes.c_int
    lib.sctb_percall_ns.restype = ctypes.c_double
    lib.sctb_percall_ns.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_long]
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != lib.sctb_percall_row() or rows.shape[0] < 1:
        raise BenchError(f"{percall_lib.name}: input rows of shape {rows.shape}, expected (k, {lib.sctb_percall_row()})")
    k, ptr = rows.shape[0], rows.ctypes.data

    def per_call(calls: int) -> float:
        ns = float(lib.sctb_percall_ns(ptr, k, calls))
        if not ns > 0.0:
            raise BenchError(f"{percall_lib.name}: no timing ({ns})")
        return ns

    passes = int(min_ms * 1e6 / (per_call(k) * k)) + 1 if min_ms > 0 else 1    # warm-up sizes the repeats
    calls = passes * k
    batch(**columns)                                                               # warm-up
    one, many = [], []
    for _ in range(repeats):
        one.append(per_call(calls))
        t0 = time.perf_counter_ns()
        batch(**columns)
        many.append((time.perf_counter_ns() - t0) / n)
    return Timing(one, calls), Timing(many, n)


def batch_columns(spec: FunctionSpec, rows: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """The inputs of n evaluations of ``spec`` by name, from ``rows`` (the benchmark inputs,
    cycled), as a study holds them: C-contiguous arrays (n, size), a scalar input (n,) (the
    API hands them to the batch entry as they are; a strided or single input goes through its
    staging buffers, harness.clib STAGE_ROWS)."""
    rows = np.resize(rows, (n, spec.in_total))
    return {name: np.ascontiguousarray(part) for name, part in spec.split_inputs(rows)}


def time_api(lib: Library, specs: list[FunctionSpec], inputs: dict[str, np.ndarray], n: int, repeats: int,
             calls: int) -> tuple[dict[str, Timing], dict[str, Timing]]:
    """The Python API's timings: ({fn: batch Timing}, {"call", "evaluator": sc_nullspace per call})."""
    batch = {}
    for spec in specs:
        batch[spec.name] = time_api_batch(getattr(lib, spec.name), batch_columns(spec, inputs[spec.name], n), n, repeats)
    single = {}
    law = "sc_nullspace" if "sc_nullspace" in inputs else "sc_pinv"
    spec = next(s for s in specs if s.name == law)
    args = split_args(spec, inputs[law][: max(calls, 8)])
    single["call"] = time_python(getattr(lib, law), args, calls, repeats)
    ev = lib.evaluator(law)
    ev.inp[:] = inputs[law][0]
    single["evaluator"] = time_python(ev, [()], calls, repeats)
    return batch, single


def split_args(spec: FunctionSpec, rows: np.ndarray) -> list[tuple[Any, ...]]:
    """Rows of concatenated inputs as per-call arguments (a float for a scalar input)."""
    out = []
    for r in rows:
        out.append(tuple(float(part) if np.ndim(part) == 0 else part.copy() for _, part in spec.split_inputs(r)))
    return out


