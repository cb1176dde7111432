"""The table and the report of ``sc-teleop bench`` (harness/reports/bench.md)."""

from __future__ import annotations

import statistics
from typing import Any

from sc_teleop.harness.bench.measure import Results, Timing
from sc_teleop.harness.bench.settings import (
    FLAG_SETS,
    REGEN_RUNS,
    REGEN_RUNS_QUICK,
    TARGET_BATCH,
    TARGET_REGEN_S,
    TARGET_SPEEDUP,
    TARGET_SX,
)


def _ns(t: Timing) -> str:
    def f(x: float) -> str:
        return f"{x:.0f}" if x >= 100 else f"{x:.1f}"
    return f"{f(t.median)} [{f(t.lo)}-{f(t.hi)}]"


def _us(t: Timing) -> str:
    return f"{t.median / 1e3:.1f} [{t.lo / 1e3:.1f}-{t.hi / 1e3:.1f}]"


def _regen_line(rg: dict[str, Any]) -> str:
    if not rg:
        return "regenerate + compile: not measured in this run"
    runs = rg.get("runs", [rg["total"]])
    of = f", the median of {len(runs)} runs ({', '.join(f'{t:.1f}' for t in runs)} s)" if len(runs) > 1 else ""
    return (f"regenerate + compile: {rg['total']:.1f} s{of} (emit {rg['emit']:.1f} s in-process, "
            f"make -j{rg['jobs']} of all generated sources at -O2 {rg['compile']:.1f} s)")


def api_table(res: Results) -> list[str]:
    """The Python API's sc_nullspace (or sc_pinv) paths against the per-call C loop."""
    law = "sc_nullspace" if "sc_nullspace" in res.api else "sc_pinv"
    per_call = {tag: res.c[tag][law] for tag, _, _ in res.flag_sets}
    lines = [f"{law} through the Python API (harness.clib; libsct_shared built {res.api_flags}) against the "
             f"per-call C loop of sct_bench above (same run); (Nx) = ns per evaluation / C's:", "",
             "| path | ns per evaluation | evaluations/s | " + " | ".join(f"/ {lbl} per call" for _, _, lbl in res.flag_sets)
             + " |", "|---|---:|---:|" + "---:|" * len(res.flag_sets)]
    paths = [(f"one batch call of N = {res.api_batch} (`lib.{law}(quat=Q, phi=PHI, ...)`, the batch entry)",
              res.api[law]),
             (f"one evaluation per call (`lib.{law}(quat, phi, S, ell, param)`)", res.api_single["call"]),
             ("one evaluation per `Evaluator` call (preallocated buffers)", res.api_single["evaluator"])]
    for label, t in paths:
        lines.append(f"| {label} | {_ns(t)} | {1e9 / t.median:.3g} | "
                     + " | ".join(f"{t.median / c.median:.2f}x" for c in per_call.values()) + " |")
    lines.append("")
    return lines


def paired_table(res: Results) -> list[str]:
    """The batch target's two timings, taken in alternation in one process (measure.time_paired)."""
    if res.paired is None:
        return []
    one, many = res.paired
    flags = res.flag_sets[0][1]
    per_pair = sorted(b / a for a, b in zip(one.samples, many.samples, strict=True))
    mid = statistics.median(per_pair)
    return [f"The batch target, timed in pairs: in one process, {len(one.samples)} repeats of the per-call loop, "
            "each followed by one Python API batch call, so that both timings of a pair see the machine in the same "
            "state (harness/bench/measure.py time_paired):", "",
            "| path | ns per evaluation |", "|---|---:|",
            f"| per-call C, `sct_d_sc_nullspace` called directly ({flags}, libsct_percall.so, {res.n_inputs} rows "
            f"cycled, {one.calls} calls per repeat) | {_ns(one)} |",
            f"| Python API batch, 1 thread (`lib.sc_nullspace(quat=Q, phi=PHI, ...)`, N = {many.calls}, new output "
            f"arrays) | {_ns(many)} |",
            f"| batch / per call: of the medians; per pair, median [min-max] | {many.median / one.median:.3f} x; "
            f"{mid:.3f} [{per_pair[0]:.3f}-{per_pair[-1]:.3f}] x |", ""]


def batch_table(res: Results) -> list[str]:
    """The batch table: the law per call and through its batch entry, ns per evaluation, one run."""
    law = "sc_nullspace" if "sc_nullspace" in res.api else "sc_pinv"
    tag, flags, label = FLAG_SETS[0]
    per_call = res.c[tag][law]
    rows: list[tuple[str, Timing | None]] = [(f"per-call C, `sct_d_{law}` ({flags}, sct_bench, {res.n_inputs} rows cycled)", per_call),
            (f"C batch entry `sct_d_{law}_batch`, 1 thread ({flags}, sct_bench, {res.n_inputs} rows per call)",
             res.c_batch.get(tag, {}).get(law))]
    for threads, t in sorted(res.api_threads.items()):
        rows.append((f"C batch entry, {threads} thread{'s' if threads > 1 else ''} (libsct_shared, "
                     f"`lib.evaluator('{law}', n={res.api_batch}, threads={threads})`: preallocated arrays)", t))
    rows.append((f"Python API batch, 1 thread (`lib.{law}(quat=Q, phi=PHI, ...)`, N = {res.api_batch}, new output arrays)",
                 res.api.get(law)))
    if res.api_out is not None:
        rows.append((f"Python API batch, 1 thread, into reused output arrays (`lib.{law}(..., out=OUT)`, N = "
                     f"{res.api_batch})", res.api_out))
    if law in ("sc_nullspace",) and res.pin.get(tag):
        rows.append((f"Pinocchio + Eigen per call ({flags})", res.pin[tag]["pinocchio"]))
    lines = [f"{law}: per call and through the batch entries (codegen/batch.py), ns per evaluation, median "
             "[min-max over repeats], one run; (Nx) = per-call C / this:", "",
             "| path | ns per evaluation | per-call C / this |", "|---|---:|---:|"]
    for lbl, tm in rows:
        if tm is not None:
            lines.append(f"| {lbl} | {_ns(tm)} | {per_call.median / tm.median:.2f}x |")
    lines.append("")
    if res.flops is not None and res.peak[0] > 0:
        f, (ops_ns, how) = res.flops, res.peak
        lines.append(f"FP operations per evaluation of {law}, counted in the emitted lane loops "
                     f"(generated/sct_d_{law}_batch.c, harness/bench/flops.py; the per-call function performs the "
                     f"same): {f.total} ({f.add_sub} add/sub, {f.mul} mul, {f.div} div, {f.sqrt} sqrt, {f.select} "
                     f"selects). Peak: {how}.")
        lines.append("")
        lines.append("| path | FP operations/ns | of the peak |")
        lines.append("|---|---:|---:|")
        python = [r for r in rows if r[1] is not None and any(r[1] is t for t in (res.api.get(law), res.api_out))]
        for lbl, tm in rows[:2] + python:
            if tm is not None:
                rate = f.total / tm.median
                lines.append(f"| {lbl.split(' (')[0]} | {rate:.2f} | {rate / ops_ns:.1%} |")
        lines.append("")
    return lines


def render(res: Results) -> str:
    """The results table (stdout and the report)."""
    ours_tag, ours_label = FLAG_SETS[0][0], FLAG_SETS[0][2]
    ours = res.c[ours_tag]
    lines = []
    mode = "QUICK (smoke) run, numbers not meaningful; " if res.quick else ""
    lines.append(f"{mode}{res.n_inputs} random inputs, {res.repeats} repeats (each >= {res.min_ms:g} ms); "
                 f"median per call [min-max over repeats]; (Nx) = time / ours, ours = {ours_label}")
    lines.append("")
    head = ["function", "SX instr", f"{ours_label} ns"]
    head += [f"{lbl} ns" for _, _, lbl in res.flag_sets[1:]]
    head += ["CasADi call us", "numpy reference us"]
    if res.api:
        head += [f"Python API batch ns (N = {res.api_batch})"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|")
    for name, t in ours.items():
        row = [name, str(res.sx.get(name, "?")), _ns(t)]
        for tag, _, _ in res.flag_sets[1:]:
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
        lines += batch_table(res)
        lines += paired_table(res)
    if not res.pin:
        rg = res.regen
        lines.append(_regen_line(rg))
        return "\n".join(lines)
    lines.append("sc_nullspace against Pinocchio + Eigen (C++), the same law from (quat, phi, S, l, eps) to phidot; "
                 "one process, repeats interleaved with sct_d_sc_nullspace called directly:")
    lines.append("")
    lines.append("| build | sct_d_sc_nullspace ns | Pinocchio + Eigen ns | Pinocchio / ours (medians) | "
                 "(minima) | of which Pinocchio's centroidal map + frame Jacobian ns |")
    lines.append("|---|---:|---:|---:|---:|---:|")
    labels = {tag: flags for tag, flags, _ in FLAG_SETS}
    for tag, times in res.pin.items():
        o, p = times["sc_nullspace_direct"], times["pinocchio"]
        rb = times.get("pinocchio_rigid_body")
        lines.append(f"| {labels[tag]} | {_ns(o)} | {_ns(p)} | {p.median / o.median:.2f}x | {p.lo / o.lo:.2f}x | "
                     f"{_ns(rb) if rb else '?'} |")
    lines.append("")
    rg = res.regen
    lines.append(_regen_line(rg))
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
    if rg:
        lines.append(f"| regenerate + compile <= {TARGET_REGEN_S:g} s | {rg['total']:.1f} s | "
                     f"{ok(rg['total'] <= TARGET_REGEN_S)} |")
    if "sc_nullspace" in res.api and res.paired is not None:
        ratio = res.paired[1].median / res.paired[0].median
        lines.append(f"| Python API batch of {res.api_batch} sc_nullspace (1 thread) <= {TARGET_BATCH:g} x per-call C "
                     f"({FLAG_SETS[0][1]}; timed in pairs, above) | {ratio:.3f} x ({1 / ratio:.2f}x faster) | "
                     f"{ok(ratio <= TARGET_BATCH)} |")
    if res.quick:
        lines.append("")
        lines.append("(quick mode: too few iterations for the timings to mean anything)")
    return "\n".join(lines)


def render_report(res: Results, table: str) -> str:
    """The report file: machine, results, checks, method, notes."""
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
        "- C: the generated library (double) built by generated/Makefile with each flag set plus -fPIC "
        "-fvisibility=hidden (one set of objects for sct_bench, the Pinocchio program and libsct_percall.so; "
        "with a default-PIE gcc the same instructions as without the two flags); "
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
        "generated sources, the batch files with -march=native); a batch is one call with N inputs per input name "
        "(the benchmark inputs cycled) through the batch entry `sct_d_call_batch` (codegen/batch.py); the time "
        "includes the inputs' conversion and the output arrays. Single calls: the same inputs, one evaluation per "
        "call, through `lib.<fn>(...)` and through `Library.evaluator` (preallocated buffers, no conversion).",
        "- Batch table: sct_bench times each function's batch entry on the same rows as its per-call loop (one "
        "call per pass over the rows, the inputs split into the entry's arrays beforehand), repeats interleaved "
        "with the per-call loop; the thread rows are a batch Evaluator of N rows (preallocated arrays; "
        "`threads=k`: k chunks in k Python threads, each one foreign call).",
        "- Batch target: the per-call rows above and the Python API rows are timed minutes apart in different "
        "processes, and this machine's speed changes from second to second, so their ratio is not the target's "
        "measure; the target is the pairs' table: harness/bench/percall.c (sct_d_sc_nullspace called directly, "
        "over the library of the first flag set) loaded into the bench's process with "
        "ctypes, each repeat of its loop (at least the repeat time above) followed by one Python API batch call; "
        "the ratio of the two medians.",
        "- SX instructions: `codegen.emit.instruction_counts` (the flattened function that is emitted).",
        "- Regenerate + compile: `codegen.emit.emit` into a temporary folder (in-process: model load, "
        "symbolic build, code generation) plus `make -j` of all generated sources (double and float, -O2); "
        f"{REGEN_RUNS} runs ({REGEN_RUNS_QUICK} in quick mode), the run of the median total reported.",
    ]
    if res.notes:
        out += ["", "## Notes", ""] + [f"- {n}" for n in res.notes]
    return "\n".join(out) + "\n"


