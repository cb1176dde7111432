"""The generated C on other Linux ISAs under qemu-user, bit for bit against x86-64.

For every target of ``linux.LINUX_TARGETS`` (armhf, aarch64, riscv64 and the big-endian
powerpc and sparc) sct_harness is built static with Debian's cross compiler (``-O2
-std=c99``: no contraction, and the fused multiply-add instructions of the generated code
in the linked image are counted, which must be 0), run under the target's qemu-user on the
compare's input sets (``harness.compare.make_samples``: random and near-singular
configurations, S, ell and the law parameter), and its output compared with the x86-64
build of the same generated/ on the same input text.

The batch entries: the same rows through ``sct_harness --batch`` (``sct_<p>_call_batch``, all
rows of a function in one call; the batch files with the generated Makefile's own flags),
compared with the same target's per-call output.

Bit comparison: sct_harness prints round-trip decimals (%.17g double, %.9g float), so two
outputs are the same bits exactly when they are the same text. An output value counts as
identical when its text and the status of its row are equal to x86-64's. ``max_rel_err``
is harness.compare's measure (difference over the larger of the x86-64 output's size and
its typical size, the median over the random samples) of the values that differ.
"""

from __future__ import annotations

import os
import subprocess
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sc_teleop.codegen.emit import FunctionSpec
from sc_teleop.harness import compare as hc
from sc_teleop.harness.build import check_generated, ensure_built
from sc_teleop.harness.targets import linux, tools
from sc_teleop.harness.targets.embedded import specs_from_harness
from sc_teleop.harness.targets.result import TargetResult, max_rel_err
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.model import Model

PRECISIONS = ("double", "float")
#: the source prefix of each precision's library objects (flash column)
PREFIX = {"double": "sct_d_", "float": "sct_f_"}


@dataclass
class Output:
    """One run of sct_harness on the input rows: output texts (rows x values) and statuses."""

    text: np.ndarray          # str, N x outputs
    status: np.ndarray        # str, N

    @property
    def values(self) -> np.ndarray:
        return self.text.astype(float)


def input_text(rows: np.ndarray) -> str:
    return "\n".join(" ".join(repr(float(x)) for x in r) for r in rows) + "\n"


def run_harness(cmd: list[str], name: str, precision: str, text: str, n: int, batch: bool = False) -> Output:
    """sct_harness on the rows ``text`` (``batch``: through the batch entry, --batch)."""
    r = subprocess.run([*cmd, "--precision", precision, *(["--batch"] if batch else []), name], input=text,
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise tools.CrossError(f"{Path(cmd[0]).name} sct_harness {name} --precision {precision} failed "
                               f"(exit {r.returncode}): {r.stderr.strip()[-500:]}")
    lines = [line.split() for line in r.stdout.splitlines()]
    if len(lines) != n or len({len(t) for t in lines}) != 1:
        raise tools.CrossError(f"{Path(cmd[0]).name} sct_harness {name}: {len(lines)} output lines "
                               f"of unequal length for {n} inputs")
    tokens = np.array(lines, dtype=object)
    return Output(tokens[:, :-1].astype(str), tokens[:, -1].astype(str))


def compare_outputs(got: Output, ref: Output, spec: FunctionSpec, random: np.ndarray) -> tuple[int, int, float]:
    """(identical values, all values, max relative error) of ``got`` against ``ref``."""
    same = (got.text == ref.text) & (got.status == ref.status)[:, None]
    ident, total = int(same.sum()), int(same.size)
    if ident == total:
        return ident, total, 0.0
    return ident, total, max_rel_err(got.values, ref.values, spec, random)


def _version(cmd: list[str]) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True)
    return (r.stdout or r.stderr).splitlines()[0] if r.returncode == 0 and (r.stdout or r.stderr) else "?"


def not_run(target: linux.LinuxTarget, functions: tuple[str, ...], note: str) -> list[TargetResult]:
    return [TargetResult(target=target.label, isa=target.isa, endianness=target.endianness, precision=p,
                         functions=functions, identical=0, total=0, max_rel_err=0.0, note=note, ran=False,
                         extra={"why": target.why})
            for p in PRECISIONS]


def run_target(target: linux.LinuxTarget, gen: Path, specs: list[FunctionSpec], inputs: dict[str, str],
               x86: dict[tuple[str, str], Output], random: np.ndarray,
               progress: Callable[[str], None] | None = None) -> list[TargetResult]:
    """Build ``target``'s harness, run every function in both precisions, compare with ``x86``."""
    functions = tuple(s.name for s in specs)
    missing = target.missing()
    if missing:
        return not_run(target, functions, f"not run: {', '.join(missing)} missing: apt-get install {target.apt}")
    try:
        build = linux.build_linux_harness(target, gen, progress=progress, jobs=1)
        cmd = [target.qemu_path(), str(build.exe)]
        listed = tuple(s.name for s in specs_from_harness(cmd))
        if listed != functions:
            raise tools.CrossError(f"{target.name} sct_harness lists {listed}, x86-64 {functions}")
        fused, insns = linux.fused_count(build)
        meta = {"gcc": build.gcc_version, "qemu": _version([cmd[0], "--version"]), "fused": fused,
                "insns_checked": insns, "flags": " ".join([*target.mflags, *linux.LINUX_CFLAGS, "-static"]),
                "why": target.why, "exe": str(build.exe)}
        rows = []
        for precision in PRECISIONS:
            if progress:
                progress(f"{target.label}: {len(specs)} functions, {precision}, {len(random)} samples")
            ident = total = batch_ident = 0
            worst = 0.0
            per_fn = {}
            for spec in specs:
                got = run_harness(cmd, spec.name, precision, inputs[spec.name], len(random))
                i, t, e = compare_outputs(got, x86[spec.name, precision], spec, random)
                per_fn[spec.name] = (i, t, e)
                ident, total, worst = ident + i, total + t, max(worst, e)
                batch = run_harness(cmd, spec.name, precision, inputs[spec.name], len(random), batch=True)
                batch_ident += compare_outputs(batch, got, spec, random)[0]
            note = f"{fused} fused multiply-add instructions in the generated code" if fused else ""
            rows.append(TargetResult(
                target=target.label, isa=target.isa, endianness=target.endianness, precision=precision,
                functions=functions, identical=ident, total=total, max_rel_err=worst, batch_identical=batch_ident,
                flash=linux.library_flash(build, PREFIX[precision]), note=note,
                extra={**meta, "per_function": per_fn}))
        return rows
    except (tools.CrossError, OSError) as e:
        return not_run(target, functions, f"failed: {str(e).splitlines()[0]}")


def run_isas(generated: str | Path | None = None, model: Model | None = None, samples: int = 200, near: int = 20,
             seed: int = 0, progress: Callable[[str], None] | None = None, targets: list[str] | None = None,
             jobs: int | None = None) -> list[TargetResult]:
    """Two rows (double, float) per Linux target (``targets``: names of linux.LINUX_TARGETS,
    default all) on ``samples`` random + ``near`` near-singular configurations of ``model``
    (default: the default model), which ``generated`` must be emitted from. A target whose
    compiler or qemu is missing gives rows with ran=False and the install command."""
    model = load_model() if model is None else model
    gen = check_generated(model, generated)
    chosen = [linux.LINUX[t] for t in targets] if targets is not None else list(linux.LINUX_TARGETS)
    x86_cmd = [str(ensure_built(generated=gen))]
    specs = specs_from_harness(x86_cmd)
    if progress:
        progress(f"sampling {samples} random + {near} near-singular configurations")
    smp = hc.make_samples(model, samples, near, seed)
    random = ~smp.near
    inputs = {s.name: input_text(smp.rows(s)) for s in specs}
    x86: dict = {}
    for spec in specs:
        for precision in PRECISIONS:
            x86[spec.name, precision] = run_harness(x86_cmd, spec.name, precision, inputs[spec.name], len(smp))
    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 2) as ex:
        done = list(ex.map(lambda t: run_target(t, gen, specs, inputs, x86, random, progress), chosen))
    return [r for rows in done for r in rows]
