"""The operator console's WebAssembly module under node, bit for bit against x86-64.

The module is the one ``sc-teleop console`` writes (harness/console/build.py: the generated
C of the model for wasm32, clang + lld, nothing imported); harness/console/node_run.js
loads it from the built page's own files (model.js, sct_module.js, sim.js) and calls
``sct_d_call`` on every row of the compare's input sets (``harness.compare.make_samples``,
as the other targets), writing the outputs as float64. They are compared bit for bit, with
the status of every row, with the x86-64 build of the same generated/ (libsct_shared
through the Python API); the same rows through the module's batch entry (sct_d_call_batch,
``node_run.js batch``) are compared with its per-call outputs. One row of the target matrix: double, the precision the console
runs (the module carries the float library for sct_loop's float mode, which the page does
not use).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sc_teleop.harness import compare as hc
from sc_teleop.harness.build import check_generated, ensure_built
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.console.build import CLANG_FLAGS, INSTALL, ConsoleError, build_console, missing_toolchain
from sc_teleop.harness.paths import CONSOLE_SOURCES
from sc_teleop.harness.targets.embedded import specs_from_harness
from sc_teleop.harness.targets.result import TargetResult, max_rel_err
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.model import Model

TARGET = "wasm32 (node)"
ISA = "WebAssembly 1.0, clang wasm32-wasi"
NODE_INSTALL = "apt-get install nodejs"
NODE_RUN = CONSOLE_SOURCES / "node_run.js"


def missing() -> list[str]:
    """Install commands of what the row needs and this machine lacks."""
    out = []
    if missing_toolchain():
        out.append(INSTALL)
    if shutil.which("node") is None:
        out.append(NODE_INSTALL)
    return out


def node_eval(page: Path, index: int, rows: np.ndarray, n_out: int, work: Path,
              mode: str = "eval") -> tuple[np.ndarray, np.ndarray]:
    """sct_d_call(index) of the page's module on every row (``mode`` "batch": its batch
    entry, sct_d_call_batch): (outputs (N, n_out), status (N,))."""
    src, dst = work / "in.bin", work / "out.bin"
    np.ascontiguousarray(rows, dtype="<f8").tofile(src)
    r = subprocess.run(["node", str(NODE_RUN), str(page), mode, str(index), str(rows.shape[1]), str(n_out),
                        str(src), str(dst)], capture_output=True, text=True)
    if r.returncode != 0:
        raise ConsoleError(f"node {NODE_RUN.name} {mode} failed (exit {r.returncode}): {r.stderr.strip()[-300:]}")
    got = np.fromfile(dst, dtype="<f8").reshape(len(rows), n_out + 1)
    return got[:, :n_out], got[:, n_out].astype(np.intc)


def wasm_rows(generated: str | Path | None = None, model: Model | None = None, samples: int = 200, near: int = 20,
              seed: int = 0, progress: Callable[[str], None] | None = None) -> list[TargetResult]:
    """The console module's row of the target matrix (module docstring)."""
    model = load_model() if model is None else model
    gen = check_generated(model, generated)
    lib = load_library(gen, model=model)
    specs = specs_from_harness([str(ensure_built(generated=gen))])
    functions = tuple(s.name for s in specs)
    need = missing()
    if need:
        return [TargetResult(target=TARGET, isa=ISA, endianness="little", precision="double", functions=functions,
                             identical=0, total=0, max_rel_err=0.0, ran=False,
                             note=f"not run: {'; '.join(need)}")]
    smp = hc.make_samples(model, samples, near, seed)
    random = ~smp.near
    ident = total = batch_ident = 0
    worst = 0.0
    per_fn = {}
    with tempfile.TemporaryDirectory(prefix="sct-wasm-") as tmp:
        work = Path(tmp)
        if progress:
            progress(f"{TARGET}: building the console's module")
        try:
            build_console(model, gen, work / "page")
        except ConsoleError as e:
            return [TargetResult(target=TARGET, isa=ISA, endianness="little", precision="double",
                                 functions=functions, identical=0, total=0, max_rel_err=0.0, ran=False,
                                 note=f"failed: {e}")]
        size = (work / "page" / "sct_console.wasm").stat().st_size
        if progress:
            progress(f"{TARGET}: {len(functions)} functions, double, {len(smp)} samples")
        for spec in specs:
            info = lib.info(spec.name)
            rows = smp.rows(spec)
            ref, ref_st = lib.call_rows(spec.name, rows)
            got, got_st = node_eval(work / "page", info.index, rows, info.out_total, work)
            same = (got.view(np.uint64) == ref.view(np.uint64)) & (got_st == ref_st)[:, None]
            i, t = int(same.sum()), int(same.size)
            err = max_rel_err(got, ref, spec, random) if i != t else 0.0
            per_fn[spec.name] = (i, t, err)
            ident, total, worst = ident + i, total + t, max(worst, err)
            b, b_st = node_eval(work / "page", info.index, rows, info.out_total, work, "batch")
            batch_ident += int(((b.view(np.uint64) == got.view(np.uint64)) & (b_st == got_st)[:, None]).sum())
    node = subprocess.run(["node", "--version"], capture_output=True, text=True).stdout.strip()
    cc = subprocess.run(["clang", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return [TargetResult(target=TARGET, isa=ISA, endianness="little", precision="double", functions=functions,
                         identical=ident, total=total, max_rel_err=worst, batch_identical=batch_ident, flash=size,
                         note=f"node {node}; {cc}, `{' '.join(CLANG_FLAGS[:4])}`, wasi-libc; the console's module "
                              f"(both precisions' code)",
                         extra={"per_function": per_fn})]
