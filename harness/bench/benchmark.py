"""``sc-teleop bench``: how fast the generated C is, against the baselines.

Everything is measured from what ``generated/`` and ``symbolic/`` hold when it runs:

* **C** (double): every function of the generated library, built twice by
  generated/Makefile (``-O2`` generic x86-64 and ``-O2 -march=native``, folders
  ``build/bench-generic``, ``build/bench-native``), timed by harness/bench/sct_bench.c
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
  the per-call C loop of sct_bench in the same run.
* **SX instructions** per function (codegen.emit.instruction_counts).
* **Regenerate + compile**: ``codegen.emit.emit`` into a temporary folder (in-process,
  model load and symbolic build included) plus ``make -j`` of all generated sources
  (both precisions, -O2) there.

The table goes to stdout and, with the machine's CPU model, compiler and versions, to
./out/reports/bench.md (``--out``). ``--quick`` is the smoke mode (few inputs, few
iterations, the Pinocchio baseline with native flags only); it writes a report only when
``--out`` is given. Benchmarks are not unit tests: CI runs only the smoke mode.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import gc
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi
import numpy as np

from sc_teleop.codegen.emit import emit, flat_functions, instruction_counts, tree_digest
from sc_teleop.harness import reference as ref
from sc_teleop.harness.build import GeneratedMismatch, check_generated
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.compare import TOL_REF
from sc_teleop.harness.configs import random_phi, random_quat
from sc_teleop.harness.paths import BENCH_SOURCES as BENCH_SRC
from sc_teleop.harness.paths import SHIPPED_GENERATED as GENERATED
from sc_teleop.harness.paths import build_lock, cache_root, output_file, write_atomic
from sc_teleop.harness.progress import progress
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import LAW_PARAM, NULLSPACE_JOINTS, has_nullspace

#: Eigen's headers: Debian's libeigen3-dev, or the cmeel-eigen wheel (the test extra)
EIGEN_DIRS = (Path("/usr/include/eigen3"),)
EIGEN_INSTALL = "pip install cmeel-eigen (or apt-get install libeigen3-dev)"

#: (tag, flags, label); "native" is "ours" in the ratios
FLAG_SETS = (("native", "-O2 -march=native", "C -O2 -march=native"), ("generic", "-O2", "C -O2"))
N_INPUTS, N_INPUTS_QUICK = 1024, 64
REPEATS, REPEATS_QUICK = 21, 3
MIN_MS, MIN_MS_QUICK = 20.0, 0.0
PY_CALLS, PY_CALLS_QUICK = 300, 5       # per Python repeat
PY_REPEATS = 5
#: evaluations per batch call of the Python API (harness.clib)
N_BATCH, N_BATCH_QUICK = 100_000, 10_000
#: Pinocchio + Eigen phidot vs the generated C's, in units of phidot's typical size
CHECK_TOL = 1e-9
#: the performance targets (speed-up over Pinocchio, SX instructions, regenerate + compile)
TARGET_SPEEDUP = 10.0
TARGET_SX = 4000
TARGET_REGEN_S = 20.0


class BenchError(RuntimeError):
    pass


# --------------------------------------------------------------------------- environment


def _run(cmd: list[str], what: str, **kw) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        raise BenchError(f"{what} failed (exit {r.returncode}): {' '.join(cmd[:4])} ...\n"
                         f"{r.stdout[-2000:]}{r.stderr[-3000:]}")
    return r


def pinocchio_prefix() -> Path:
    """The cmeel prefix of the `pin` wheel: include/pinocchio, lib/libpinocchio_default.so."""
    candidates = []
    try:
        import cmeel  # noqa: F401, PLC0415

        candidates += [Path(p).parent / "cmeel.prefix" for p in cmeel.__path__]
    except ImportError:
        pass
    try:
        import pinocchio  # noqa: PLC0415 (optional dependency)

        candidates.append(Path(pinocchio.__file__).resolve().parents[4])
    except ImportError:
        pass
    for c in candidates:
        if (c / "include" / "pinocchio" / "algorithm" / "centroidal.hpp").exists():
            return c
    raise BenchError("Pinocchio's C++ headers not found: install the `pin` wheel (pip install pin)")


def eigen_include(given: str | Path | None = None) -> Path:
    """The folder holding ``Eigen/Core``: ``given`` (``bench --eigen DIR``), else the cmeel
    prefix of the pip wheels (cmeel-eigen, the test extra), else Debian's."""
    if given is not None:
        if not (Path(given) / "Eigen" / "Core").exists():
            raise BenchError(f"--eigen {given}: no Eigen/Core there")
        return Path(given)
    candidates = []
    try:
        import cmeel  # noqa: F401, PLC0415

        candidates += [Path(p).parent / "cmeel.prefix" / "include" / "eigen3" for p in cmeel.__path__]
    except ImportError:
        pass
    for c in candidates + list(EIGEN_DIRS):
        if (c / "Eigen" / "Core").exists():
            return c
    raise BenchError(f"Eigen's headers not found: {EIGEN_INSTALL}")


def _eigen_version(eigen: Path) -> str:
    try:
        text = (eigen / "Eigen" / "src" / "Core" / "util" / "Macros.h").read_text()
        v = [re.search(rf"#define EIGEN_{k}_VERSION (\d+)", text).group(1) for k in ("WORLD", "MAJOR", "MINOR")]
        return ".".join(v)
    except (OSError, AttributeError, BenchError):
        return "?"


def _loadavg() -> str:
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "?"


def cpu_info() -> str:
    """CPU model from /proc/cpuinfo, logical CPU count, SIMD, what -march=native means."""
    cpu, ncpu = platform.processor() or "?", os.cpu_count() or 0
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        models = [ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name")]
        if models:
            cpu, ncpu = models[0], len(models)
        flags = next((ln.split(":", 1)[1].split() for ln in lines if ln.startswith("flags")), [])
        simd = [f.upper() for f in ("avx2", "avx512f") if f in flags]
    except OSError:
        simd = []
    march = "?"
    try:
        out = subprocess.run([os.environ.get("CC", "cc"), "-march=native", "-Q", "--help=target"],
                             capture_output=True, text=True).stdout
        march = re.search(r"^\s+-march=\s+(\S+)", out, re.M).group(1)
    except (OSError, AttributeError):
        pass
    return f"{cpu} ({ncpu} logical CPUs{''.join(', ' + x for x in simd)}; -march=native is {march})"


def machine_info(eigen: Path) -> dict[str, str]:
    def first_line(cmd):
        try:
            return subprocess.run(cmd, capture_output=True, text=True).stdout.splitlines()[0].strip()
        except (OSError, IndexError):
            return "?"

    try:
        import pinocchio  # noqa: PLC0415 (optional dependency)

        pin_version = pinocchio.__version__
    except ImportError:
        pin_version = "?"
    return {
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": cpu_info(),
        "cc": first_line([os.environ.get("CC", "cc"), "--version"]),
        "cxx": first_line([os.environ.get("CXX", "c++"), "--version"]),
        "versions": (f"Python {platform.python_version()}, CasADi {casadi.__version__}, numpy {np.__version__}, "
                     f"Pinocchio {pin_version}, Eigen {_eigen_version(eigen)} ({eigen})"),
    }


# --------------------------------------------------------------------------- inputs


def make_inputs(model, specs, n: int, seed: int) -> dict[str, np.ndarray]:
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


def write_model(model, path: Path) -> None:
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


# --------------------------------------------------------------------------- builds


def _fresh_dir(bdir: Path, stamp: str) -> Path:
    """``bdir``, emptied first when it was built with another stamp (make does not track
    flags, compilers or what -march=native means)."""
    stamp_file = bdir / "build-stamp.txt"
    if bdir.exists() and (not stamp_file.exists() or stamp_file.read_text() != stamp):
        shutil.rmtree(bdir)
    bdir.mkdir(parents=True, exist_ok=True)
    stamp_file.write_text(stamp)
    return bdir


def build(tag: str, flags: str, targets: list[str], jobs: int, gen: Path = GENERATED, prefix: str = "",
          eigen: Path | None = None) -> Path:
    """The benchmark programs of flag set ``tag`` against ``gen`` in build/bench-<prefix><tag>;
    the Pinocchio object (independent of the generated code, a minute to compile) is shared
    by every model in build/bench-pin-<tag>."""
    if shutil.which("make") is None:
        raise BenchError("make not found on PATH")
    eigen = eigen_include(eigen)
    tools = f"{flags}\n{os.environ.get('CC', 'cc')}\n{os.environ.get('CXX', 'c++')}\n{cpu_info()}\n{eigen}\n"
    bdir = _fresh_dir(cache_root() / f"bench-{prefix}{tag}", tools + f"{gen}\n")
    pin_dir = _fresh_dir(cache_root() / f"bench-pin-{tag}", tools)
    cmd = ["make", "-C", str(BENCH_SRC), f"-j{jobs}", f"BUILD={bdir}", f"OPT={flags}", f"GEN={gen}",
           f"EIGEN_INC={eigen}", f"CC={os.environ.get('CC', 'cc')}", f"CXX={os.environ.get('CXX', 'c++')}",
           f"PIN_OBJ={pin_dir / 'pin_baseline.o'}"]
    if any("pin" in t for t in targets):
        cmd.append(f"PIN_PREFIX={pinocchio_prefix()}")
    _run(cmd + [str(bdir / t) for t in targets], f"building the {prefix}{tag} benchmark programs")
    return bdir


def _release_flags(build_dir: Path) -> str:
    """The C flags of the harness's CMake Release build (libsct_shared), from its cache."""
    try:
        text = (build_dir / "CMakeCache.txt").read_text()
    except OSError:
        return "?"
    m = re.search(r"^CMAKE_C_FLAGS_RELEASE:\w+=(.*)$", text, re.M)
    return m.group(1).strip() if m else "?"


def list_functions(exe: Path) -> list[tuple[str, int, int]]:
    r = _run([str(exe), "--list"], "sct_bench --list")
    return [(a, int(b), int(c)) for a, b, c in (ln.split() for ln in r.stdout.splitlines())]


# --------------------------------------------------------------------------- results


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
    info: dict
    quick: bool
    n_inputs: int
    repeats: int
    min_ms: float
    c: dict[str, dict[str, Timing]] = field(default_factory=dict)          # tag -> fn -> t
    pin: dict[str, dict[str, Timing]] = field(default_factory=dict)        # tag -> {pinocchio, sc_nullspace_direct}
    casadi: dict[str, Timing] = field(default_factory=dict)
    numpy: dict[str, Timing] = field(default_factory=dict)
    api: dict[str, Timing] = field(default_factory=dict)                   # fn -> batch ns per evaluation
    api_single: dict[str, Timing] = field(default_factory=dict)            # "call", "evaluator" (sc_nullspace)
    api_batch: int = 0
    api_flags: str = ""
    sx: dict[str, int] = field(default_factory=dict)
    checks: list[str] = field(default_factory=list)
    regen: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    command: str = ""
    model_name: str = ""


# --------------------------------------------------------------------------- measurements


def check_pinocchio(exe: Path, model_file: Path, inputs: Path, ours: np.ndarray, label: str,
                    work: Path) -> str:
    dump = work / f"pin_{exe.parent.name}_{exe.name}.bin"
    _run([str(exe), str(model_file), str(inputs), "1", "0", "--dump", str(dump)], f"{label} check run")
    theirs = np.fromfile(dump, dtype="<f8").reshape(-1, ours.shape[1])
    err = typical_error(theirs, ours)
    if not err <= CHECK_TOL:
        raise BenchError(f"{label}: Pinocchio + Eigen phidot differs from the generated C's by {err:.3g} "
                         f"(> {CHECK_TOL:g} of its typical size): the baseline computes something else")
    return f"{label}: Pinocchio + Eigen phidot vs generated C sct_d_sc_nullspace, {len(ours)} inputs: " \
           f"max error {err:.2g} (tolerance {CHECK_TOL:g})"


def time_python(fn, arg_rows: list[tuple], calls: int, repeats: int) -> Timing:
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


def time_api_batch(fn, columns: dict[str, np.ndarray], n: int, repeats: int) -> Timing:
    """ns per evaluation of one batch call ``fn(**columns)`` of n evaluations."""
    fn(**{k: v[:8] for k, v in columns.items()})      # warm-up
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn(**columns)
        samples.append((time.perf_counter_ns() - t0) / n)
    return Timing(samples, n)


def time_api(lib, specs, inputs: dict[str, np.ndarray], n: int, repeats: int, calls: int) -> tuple[dict, dict]:
    """The Python API's timings: ({fn: batch Timing}, {"call", "evaluator": sc_nullspace per call})."""
    batch = {}
    for spec in specs:
        rows = np.resize(inputs[spec.name], (n, spec.in_total))       # the benchmark inputs, cycled
        cols, off = {}, 0
        for name, size in spec.inputs:
            cols[name] = rows[:, off] if size == 1 else np.ascontiguousarray(rows[:, off:off + size])
            off += size
        batch[spec.name] = time_api_batch(getattr(lib, spec.name), cols, n, repeats)
    single = {}
    law = "sc_nullspace" if "sc_nullspace" in inputs else "sc_pinv"
    spec = next(s for s in specs if s.name == law)
    args = split_args(spec, inputs[law][: max(calls, 8)])
    single["call"] = time_python(getattr(lib, law), args, calls, repeats)
    ev = lib.evaluator(law)
    ev.inp[:] = inputs[law][0]
    single["evaluator"] = time_python(ev, [()], calls, repeats)
    return batch, single


def split_args(spec, rows: np.ndarray) -> list[tuple]:
    out = []
    for r in rows:
        args, off = [], 0
        for _, s in spec.inputs:
            args.append(float(r[off]) if s == 1 else r[off:off + s].copy())
            off += s
        out.append(tuple(args))
    return out


def regen_compile(jobs: int, model=None, gen_dir: Path = GENERATED) -> dict[str, float]:
    model = load_model() if model is None else model
    with tempfile.TemporaryDirectory(prefix="sct-bench-regen-") as tmp:
        gen = Path(tmp) / "generated"
        t0 = time.perf_counter()
        emit(model, gen)
        t1 = time.perf_counter()
        _run(["make", "-C", str(gen), f"-j{jobs}", f"OBJDIR={Path(tmp) / 'obj'}", "CFLAGS=-O2"],
             "compiling the regenerated sources")
        t2 = time.perf_counter()
        same = tree_digest(gen) == tree_digest(gen_dir)
    return {"emit": t1 - t0, "compile": t2 - t1, "total": t2 - t0, "jobs": jobs, "same": same}


def run_bench(repeats: int | None, quick: bool, seed: int = 0, progress=print,
              model_file: str | Path | None = None, generated: str | Path | None = None,
              eigen: str | Path | None = None) -> Results:
    """The whole benchmark for ``model_file`` (default models/rrc7.toml) and the C in
    ``generated`` (default generated/; for another model the folder
    `sc-teleop generate --model ... --out DIR` wrote). The Pinocchio + Eigen baseline is
    the sc_nullspace law and runs for n = 7 models; for other n the generated sc_pinv is
    checked against the numpy reference instead."""

    gen = Path(generated).resolve() if generated is not None else GENERATED
    if not (gen / "Makefile").exists():
        raise BenchError(f"{gen}: no generated sources (run `sc-teleop generate`)")
    eigen = eigen_include(eigen)
    pin_prefix = pinocchio_prefix()
    jobs = max(2, os.cpu_count() or 2)
    n_inputs = N_INPUTS_QUICK if quick else N_INPUTS
    repeats = repeats or (REPEATS_QUICK if quick else REPEATS)
    min_ms = MIN_MS_QUICK if quick else MIN_MS
    res = Results(info=machine_info(eigen), quick=quick, n_inputs=n_inputs, repeats=repeats, min_ms=min_ms)
    res.info["load"] = _loadavg()
    res.info["pin_prefix"] = str(pin_prefix)

    model = load_model(model_file)
    try:
        check_generated(model, gen)
    except GeneratedMismatch as e:
        raise BenchError(str(e)) from None
    res.model_name = model.name
    res.info["model"] = f"{model.name} (n = {model.n}, {Path(model.path).name}, sha256 {model.sha256[:16]})"
    with_pin = has_nullspace(model.n)
    tag_prefix = "" if model_file is None else f"{model.name}-"
    specs, _ = flat_functions(model)
    by_name = {s.name: s for s in specs}

    # builds: the C timing program with both flag sets, the Pinocchio baseline with both
    # (quick: native only; it takes a minute to compile)
    builds = {}
    for tag, flags, _ in FLAG_SETS:
        targets = ["sct_bench"] + (["sct_pin_bench"] if with_pin and (tag == "native" or not quick) else [])
        progress(f"building {cache_root() / ('bench-' + tag_prefix + tag)} ({flags}): {', '.join(targets)}")
        t0 = time.perf_counter()
        with build_lock(cache_root() / f"bench-{tag_prefix}{tag}", cache_root() / f"bench-pin-{tag}"):
            builds[tag] = (build(tag, flags, targets, jobs, gen, tag_prefix, eigen), targets)
        progress(f"  ({time.perf_counter() - t0:.0f} s)")

    c_funcs = list_functions(builds["native"][0] / "sct_bench")
    c_names = [name for name, _, _ in c_funcs]
    if sorted(c_names) != sorted(by_name) or any(by_name[n].in_total != i for n, i, _ in c_funcs):
        raise BenchError(f"{gen} does not match symbolic/ (functions or sizes differ): "
                         "run `sc-teleop generate`")
    specs = [by_name[n] for n in c_names]

    with tempfile.TemporaryDirectory(prefix="sct-bench-") as tmp:
        work = Path(tmp)
        inputs = make_inputs(model, specs, n_inputs, seed)
        for name, rows in inputs.items():
            rows.tofile(work / f"{name}.bin")
        model_file = work / "model.txt"
        write_model(model, model_file)

        # correctness first: C vs reference, Pinocchio vs C
        progress("checking the baseline against the generated C and the C against the numpy reference")
        sd = model.to_spacedyn()
        law = "sc_nullspace" if with_pin else "sc_pinv"
        spec = by_name[law]
        for tag, _, label in FLAG_SETS:
            dump = work / f"c_{tag}.bin"
            _run([str(builds[tag][0] / "sct_bench"), "--dump", str(work), law, str(dump)], "sct_bench --dump")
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

        # the C timings
        for tag, _flags, label in FLAG_SETS:
            progress(f"timing the generated C ({label}): {len(specs)} functions x {repeats} repeats")
            r = _run([str(builds[tag][0] / "sct_bench"), str(work), str(repeats), str(min_ms)], "sct_bench")
            res.c[tag] = parse_timings(r.stdout)
        for tag, _flags, label in FLAG_SETS:
            if "sct_pin_bench" in builds[tag][1]:
                progress(f"timing Pinocchio + Eigen ({label}) against sct_d_sc_nullspace")
                r = _run([str(builds[tag][0] / "sct_pin_bench"), str(model_file), str(work / f"{law}.bin"),
                          str(repeats), str(min_ms)], "sct_pin_bench")
                res.pin[tag] = parse_timings(r.stdout)

        # Python per-call timings
        funcs = Builder(model).functions()
        calls = PY_CALLS_QUICK if quick else PY_CALLS
        py_repeats = min(repeats, PY_REPEATS)
        for spec in specs:
            progress(f"timing CasADi and the numpy reference: {spec.name}")
            args = split_args(spec, inputs[spec.name][: max(calls, 8)])
            f = funcs[spec.name]
            res.casadi[spec.name] = time_python(f, args, calls, py_repeats)
            rf = getattr(ref, spec.name)
            res.numpy[spec.name] = time_python(lambda *a, rf=rf: rf(sd, *a), args, calls, py_repeats)

        # the Python API (harness.clib): batches looped in C, and single calls

        lib = load_library(gen, model=model)
        res.api_batch = N_BATCH_QUICK if quick else N_BATCH
        res.api_flags = _release_flags(lib.path.parent)
        progress(f"timing the Python API (harness.clib, {lib.path.name}): batches of {res.api_batch}")
        res.api, res.api_single = time_api(lib, specs, inputs, res.api_batch, min(repeats, PY_REPEATS),
                                           PY_CALLS_QUICK if quick else 20 * PY_CALLS)

    res.info["load"] += f" at the start, {_loadavg()} at the end of the timings"
    progress("SX instruction counts")
    res.sx = instruction_counts(model)
    progress("regenerate + compile")
    res.regen = regen_compile(jobs, model, gen)
    if not res.regen["same"]:
        res.notes.append(f"{gen} is not what symbolic/ emits now: the C timings are of {gen}, "
                         "the SX counts and regenerate time of symbolic/")
    if not with_pin:
        res.notes.append(f"model {model.name!r} has n = {model.n}: the Pinocchio + Eigen baseline is the "
                         f"sc_nullspace law, defined for n = {NULLSPACE_JOINTS} only, so it is not run; the nullspace laws "
                         "are not generated for this model")
    return res


# --------------------------------------------------------------------------- report


def _ns(t: Timing) -> str:
    def f(x):
        return f"{x:.0f}" if x >= 100 else f"{x:.1f}"
    return f"{f(t.median)} [{f(t.lo)}-{f(t.hi)}]"


def _us(t: Timing) -> str:
    return f"{t.median / 1e3:.1f} [{t.lo / 1e3:.1f}-{t.hi / 1e3:.1f}]"


def api_table(res: Results) -> list[str]:
    """The Python API's sc_nullspace (or sc_pinv) paths against the per-call C loop."""
    law = "sc_nullspace" if "sc_nullspace" in res.api else "sc_pinv"
    per_call = {tag: res.c[tag][law] for tag, _, _ in FLAG_SETS}
    lines = [f"{law} through the Python API (harness.clib; libsct_shared built {res.api_flags}) against the "
             f"per-call C loop of sct_bench above (same run); (Nx) = ns per evaluation / C's:", "",
             "| path | ns per evaluation | evaluations/s | " + " | ".join(f"/ {lbl} per call" for _, _, lbl in FLAG_SETS)
             + " |", "|---|---:|---:|" + "---:|" * len(FLAG_SETS)]
    paths = [(f"one batch call of N = {res.api_batch} (`lib.{law}(quat=Q, phi=PHI, ...)`, looped in C)", res.api[law]),
             (f"one evaluation per call (`lib.{law}(quat, phi, S, ell, param)`)", res.api_single["call"]),
             ("one evaluation per `Evaluator` call (preallocated buffers)", res.api_single["evaluator"])]
    for label, t in paths:
        lines.append(f"| {label} | {_ns(t)} | {1e9 / t.median:.3g} | "
                     + " | ".join(f"{t.median / c.median:.2f}x" for c in per_call.values()) + " |")
    lines.append("")
    return lines


def render(res: Results) -> str:
    ours_tag, ours_label = FLAG_SETS[0][0], FLAG_SETS[0][2]
    ours = res.c[ours_tag]
    lines = []
    mode = "QUICK (smoke) run, numbers not meaningful; " if res.quick else ""
    lines.append(f"{mode}{res.n_inputs} random inputs, {res.repeats} repeats (each >= {res.min_ms:g} ms); "
                 f"median per call [min-max over repeats]; (Nx) = time / ours, ours = {ours_label}")
    lines.append("")
    head = ["function", "SX instr", f"{ours_label} ns"]
    head += [f"{lbl} ns" for _, _, lbl in FLAG_SETS[1:]]
    head += ["CasADi call us", "numpy reference us"]
    if res.api:
        head += [f"Python API batch ns (N = {res.api_batch})"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|")
    for name, t in ours.items():
        row = [name, str(res.sx.get(name, "?")), _ns(t)]
        for tag, _, _ in FLAG_SETS[1:]:
            o = res.c[tag][name]
            row.append(f"{_ns(o)} ({o.median / t.median:.2f}x)")
        for py in (res.casadi, res.numpy):
            row.append(f"{_us(py[name])} ({py[name].median / t.median:.0f}x)")
        if res.api:
            row.append(f"{_ns(res.api[name])} ({res.api[name].median / t.median:.2f}x)")
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    if res.api:
        lines += api_table(res)
    if not res.pin:
        rg = res.regen
        lines.append(f"regenerate + compile: {rg['total']:.1f} s (emit {rg['emit']:.1f} s in-process, "
                     f"make -j{rg['jobs']} of all generated sources at -O2 {rg['compile']:.1f} s)")
        return "\n".join(lines)
    lines.append("sc_nullspace against Pinocchio + Eigen (C++), the same law from (quat, phi, S, l, eps) to phidot; "
                 "one process, repeats interleaved with sct_d_sc_nullspace called directly:")
    lines.append("")
    lines.append("| build | sct_d_sc_nullspace ns | Pinocchio + Eigen ns | Pinocchio / ours (medians) | "
                 "(minima) | of which Pinocchio's centroidal map + frame Jacobian ns |")
    lines.append("|---|---:|---:|---:|---:|---:|")
    labels = {tag: flags for tag, flags, _ in FLAG_SETS}
    for tag, t in res.pin.items():
        o, p = t["sc_nullspace_direct"], t["pinocchio"]
        rb = t.get("pinocchio_rigid_body")
        lines.append(f"| {labels[tag]} | {_ns(o)} | {_ns(p)} | {p.median / o.median:.2f}x | {p.lo / o.lo:.2f}x | "
                     f"{_ns(rb) if rb else '?'} |")
    lines.append("")
    rg = res.regen
    lines.append(f"regenerate + compile: {rg['total']:.1f} s (emit {rg['emit']:.1f} s in-process, "
                 f"make -j{rg['jobs']} of all generated sources at -O2 {rg['compile']:.1f} s)")
    lines.append("")
    # targets; the speed-up against the baseline with the same flags, same run
    native = res.pin.get(ours_tag)
    speedup = native["pinocchio"].median / native["sc_nullspace_direct"].median if native else float("nan")
    sx = res.sx.get("sc_nullspace", 0)
    ok = lambda c: "met" if c else "NOT met"  # noqa: E731
    lines.append("targets:")
    lines.append("")
    lines.append("| target | measured | |")
    lines.append("|---|---:|---|")
    lines.append(f"| sc_nullspace >= {TARGET_SPEEDUP:g}x faster than Pinocchio + Eigen ({FLAG_SETS[0][1]}) | "
                 f"{speedup:.2f}x | {ok(speedup >= TARGET_SPEEDUP)} |")
    lines.append(f"| sc_nullspace <= {TARGET_SX} SX instructions | {sx} | {ok(sx <= TARGET_SX)} |")
    lines.append(f"| regenerate + compile <= {TARGET_REGEN_S:g} s | {rg['total']:.1f} s | "
                 f"{ok(rg['total'] <= TARGET_REGEN_S)} |")
    if res.quick:
        lines.append("")
        lines.append("(quick mode: too few iterations for the timings to mean anything)")
    return "\n".join(lines)


def render_report(res: Results, table: str) -> str:
    i = res.info
    out = [
        "# sc-teleop bench",
        "",
        "Written by `sc-teleop bench` (harness/bench/benchmark.py); regenerate with that command, do not edit.",
        "",
        f"- date: {i['date']}",
        f"- CPU: {i['cpu']}",
        f"- C compiler: {i['cc']}",
        f"- C++ compiler: {i['cxx']}",
        f"- {i['versions']}",
        f"- load average (1/5/15 min): {i['load']} (other work on the machine inflates medians and maxima; "
        "the minima are the least disturbed)",
        f"- model: {i.get('model', '?')}",
        f"- command: `{res.command}`",
        "",
        "## Results",
        "",
        table,
        "",
        "## Checks before timing",
        "",
    ]
    out += [f"- {c}" for c in res.checks]
    out += [
        "",
        "## Method",
        "",
        "- Inputs: uniform random unit quaternions, phi ~ U[-pi, pi], unit S, ell ~ U[0.5, 3], param eps = 0.01 "
        "(sc_nullspace) / lambda = 0.05 (dls), precomputed; the loops cycle over them.",
        "- C: the generated library (double) built by generated/Makefile with each flag set; "
        "harness/bench/sct_bench.c calls every function through `sct_d_call` (a switch to the checked "
        "wrapper `sct_d_<fn>`, input validation and quaternion normalization included), "
        "clock_gettime(CLOCK_MONOTONIC) around whole passes; an accumulator of the outputs keeps the calls. "
        "Repeats of the functions are interleaved.",
        "- Pinocchio + Eigen: harness/bench/pin_baseline.cpp, the robot built from the parsed model as in "
        "tests/test_pinocchio_crosscheck.py; per call computeCentroidalMap, getFrameJacobian "
        "(LOCAL_WORLD_ALIGNED), conversion to base-centroid momentum and [v0; w0] coordinates, "
        "J = J_m - J_b H_b^-1 H_bphi (PartialPivLU), A = J J^T, adj(A) = det(A) A^-1 (PartialPivLU), "
        "n by 7 determinants, c = Ht_wphi n, phidot = l (x - sbar n c^T Ht_wphi x), x = J^T adj(A) S. "
        "It does not compute w0 (ours does). Compiled with -std=c++17 -DNDEBUG and the row's flags, "
        "header-only (Pinocchio's templates compiled with those flags; the `pin` wheel's precompiled "
        "instantiations crash when mixed with -march=native code, Eigen's alignment ABI differing). "
        "Timed in the same process as a direct `sct_d_sc_nullspace` loop, repeats interleaved.",
        "- CasADi: the `casadi.Function` of symbolic/functions.py called from Python with numpy arguments; "
        "numpy reference: harness/reference, per call.",
        "- Python API: harness/clib.py over libsct_shared.so (the harness's CMake Release build of the same "
        "generated sources); a batch is one call with N inputs per input name (the benchmark inputs cycled), "
        "packed into one array and evaluated by a C loop over `sct_d_call` (sct_shared_batch_d); the time "
        "includes the packing and the output arrays. Single calls: the same inputs, one evaluation per call, "
        "through `lib.<fn>(...)` and through `Library.evaluator` (preallocated buffers, no conversion).",
        "- SX instructions: `codegen.emit.instruction_counts` (the flattened function that is emitted).",
        "- Regenerate + compile: `codegen.emit.emit` into a temporary folder (in-process: model load, "
        "symbolic build, code generation) plus `make -j` of all generated sources (double and float, -O2).",
    ]
    if res.notes:
        out += ["", "## Notes", ""] + [f"- {n}" for n in res.notes]
    return "\n".join(out) + "\n"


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
        res = run_bench(args.repeats, args.quick, seed=args.seed, progress=lambda m: progress(f"  {m}"),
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
                   help="smoke mode: few inputs and iterations; writes a report only with --out")
    p.add_argument("--out", default=None, help="report file (default ./out/reports/bench.md, bench_<model>.md for --model)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random inputs")
    p.add_argument("--eigen", default=None, metavar="DIR",
                   help="Eigen headers for the Pinocchio baseline (default: the cmeel-eigen wheel's, else /usr/include/eigen3)")
    p.add_argument("--model", default=None,
                   help="TOML model file (default: models/rrc7.toml)")
    p.add_argument("--generated", default=None, help="generated folder of --model (`generate --model M --out DIR`)")
    p.set_defaults(func=cmd_bench)
