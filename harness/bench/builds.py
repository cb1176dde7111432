"""The builds of ``sc-teleop bench``: the timing programs (harness/bench/Makefile) per flag
set in the build cache, the harness library's flags, and regenerate + compile."""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from sc_teleop.codegen.emit import emit, tree_digest
from sc_teleop.harness import process
from sc_teleop.harness.bench.probe import BenchError, cpu_info, eigen_include, pinocchio_prefix
from sc_teleop.harness.paths import BENCH_SOURCES as BENCH_SRC
from sc_teleop.harness.paths import SHIPPED_GENERATED as GENERATED
from sc_teleop.harness.paths import cache_root
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.model import Model


def run(cmd: list[str], what: str) -> str:
    """The standard output of a benchmark build or program; BenchError naming ``what``."""
    return process.run(cmd, BenchError, what=what)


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
          eigen: str | Path | None = None) -> Path:
    """The benchmark programs of flag set ``tag`` against ``gen`` in the build cache's bench-<prefix><tag>;
    the Pinocchio object (independent of the generated code, a minute to compile) is shared
    by every model in the build cache's bench-pin-<tag>."""
    if shutil.which("make") is None:
        raise BenchError("make not found on PATH")
    eigen = eigen_include(eigen)
    tools = (f"{flags}\n{os.environ.get('CC', 'cc')}\n{os.environ.get('CXX', 'c++')}\n{cpu_info()}\n{eigen}\n"
             + (BENCH_SRC / "Makefile").read_text())                 # the recipe: its flags too
    bdir = _fresh_dir(cache_root() / f"bench-{prefix}{tag}", tools + f"{gen}\n")
    pin_dir = _fresh_dir(cache_root() / f"bench-pin-{tag}", tools)
    cmd = ["make", "-C", str(BENCH_SRC), f"-j{jobs}", f"BUILD={bdir}", f"OPT={flags}", f"GEN={gen}",
           f"EIGEN_INC={eigen}", f"CC={os.environ.get('CC', 'cc')}", f"CXX={os.environ.get('CXX', 'c++')}",
           f"PIN_OBJ={pin_dir / 'pin_baseline.o'}"]
    if any("pin" in t for t in targets):
        cmd.append(f"PIN_PREFIX={pinocchio_prefix()}")
    run(cmd + [str(bdir / t) for t in targets], f"building the {prefix}{tag} benchmark programs")
    return bdir


def release_flags(build_dir: Path) -> str:
    """The C flags of the harness's CMake Release build (libsct_shared), from its cache."""
    try:
        text = (build_dir / "CMakeCache.txt").read_text()
    except OSError:
        return "?"
    m = re.search(r"^CMAKE_C_FLAGS_RELEASE:\w+=(.*)$", text, re.M)
    return m.group(1).strip() if m else "?"


def list_functions(exe: Path) -> list[tuple[str, int, int]]:
    """(function, inputs, outputs) of every function sct_bench times."""
    out = run([str(exe), "--list"], "sct_bench --list")
    return [(a, int(b), int(c)) for a, b, c in (ln.split() for ln in out.splitlines())]


def regen_compile(jobs: int, model: Model | None = None, gen_dir: Path = GENERATED) -> dict[str, Any]:
    """Seconds of emit and of make -j of the emitted sources, and whether the emission is ``gen_dir``."""
    model = load_model() if model is None else model
    with tempfile.TemporaryDirectory(prefix="sct-bench-regen-") as tmp:
        gen = Path(tmp) / "generated"
        t0 = time.perf_counter()
        emit(model, gen)
        t1 = time.perf_counter()
        run(["make", "-C", str(gen), f"-j{jobs}", f"OBJDIR={Path(tmp) / 'obj'}", "CFLAGS=-O2"],
             "compiling the regenerated sources")
        t2 = time.perf_counter()
        same = tree_digest(gen) == tree_digest(gen_dir)
    return {"emit": t1 - t0, "compile": t2 - t1, "total": t2 - t0, "jobs": jobs, "same": same}


