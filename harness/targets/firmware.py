"""Bare-metal firmware on qemu-system-arm: the generated library on an emulated Cortex-M4F
(``mps2-an386``, float) and Cortex-M7 (``mps2-an500``, double and float), compared bit for
bit with the x86-64 build of the same ``generated/`` on the same inputs.

The image (sources in harness/targets/firmware/): a vector table and reset handler
(fw_startup.c: FPU enabled through CPACR, .data copied, .bss zeroed), a linker script for the
MPS2 boards (mps2.ld: SSRAM1 at 0 as flash, SSRAM2 at 0x20000000 as RAM and stack),
semihosting output and exit (fw_semihost.c), and an evaluation loop (fw_main.c) that calls
every function of the library through ``sct_<p>_call(index, in, out)`` and the
``sct_functions`` table. The input rows are harness.compare.make_samples's random and
near-singular configurations (``Samples.rows``), embedded as the IEEE bits of the
precision's type in a C file written per build into the build cache (fw_inputs.c). The
image prints every output row as hex of its bits; every value is compared with
``harness.clib.load_library(generated, precision).call_rows`` on the same rows.

Built with ``arm-none-eabi-gcc -O2 -std=c99`` (``-std=c99`` implies ``-ffp-contract=off``:
no fused multiply-add is formed, as on x86-64), newlib-nano (``--specs=nano.specs``, libm),
``-ffunction-sections -fdata-sections -Wl,--gc-sections``, no OS, for

* ``mps2-an386``: ``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard``, the float
  library (FPv4-SP has no double precision);
* ``mps2-an500``: ``-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard``, the double
  library and the float library (the emulated FPv5 executes double-precision VFP).

Run with ``qemu-system-arm -M <board> -nographic -monitor none -serial none -chardev
stdio,id=sh -semihosting-config enable=on,target=native,chardev=sh -kernel fw.elf`` (the
semihosting console on stdout; SYS_EXIT with ADP_Stopped_ApplicationExit exits 0).

Measured per image:

* identical / total: output values (rows x out_total of every function) whose bits equal
  the x86-64 build's; status codes must agree too (a differing status counts all the row's
  outputs as different); ``max_rel_err`` harness.compare's error measure (per output,
  max|a - b| / max(max|b|, typical), typical = the median of max|b| over the random rows).
* executed instructions per call: a second image (fw_main.c built with -DFW_COUNT=K) calls
  each function on the first K rows, each call between two calls of the empty, non-inlined
  ``fw_mark``, and runs under ``qemu-system-arm -singlestep -d exec,nochain -D log``:
  with one guest instruction per translation block and no block chaining, qemu logs one
  ``Trace`` line per executed instruction, with its PC. The count of a call is the number of
  lines between two marks whose PC lies outside ``main`` and ``fw_mark`` (addresses from
  ``arm-none-eabi-nm -S``): exactly the instructions of ``sct_<p>_call``, the checked
  wrapper, CasADi's body and the libm and libc code they call, none of the loop's own (the
  argument set-up, the branch to the call, the marks). The same bracket around a call with
  the out-of-range index SCT_N_FUNCTIONS gives the cost of the dispatch alone
  (``extra["dispatch_insns"]``).
* stack: the worst call chain from ``sct_<p>_call`` in the linked image, frames of the
  library from ``-fstack-usage`` and of the libm/libc functions from their prologues
  (harness.targets.m4f's analysis with harness.targets.binutils; tail calls counted as calls, an upper bound), and,
  measured, the deepest stack any call used (the image paints the stack below the call
  site with a pattern before each function's rows and finds the lowest overwritten word):
  ``extra["stack_measured"]`` per function, which the static bound must cover.
* flash: text + data of the linked image (``arm-none-eabi-size -A``) without the embedded
  input rows (section ``.fw_inputs``): the library, the libm and libc code it pulls in, the
  startup, semihosting and evaluation loop; ``extra["flash_library"]`` is text + data of the
  library's objects alone.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sc_teleop.codegen.emit import flat_functions
from sc_teleop.harness import compare as hc
from sc_teleop.harness import process
from sc_teleop.harness.build import check_generated, generated_dir
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.paths import PACKAGE, cache_root, in_use, prune
from sc_teleop.harness.targets import binutils, tools
from sc_teleop.harness.targets.result import TargetResult, max_rel_err
from sc_teleop.symbolic.model import Model, load_model

BOARDS = ("mps2-an386", "mps2-an500")
FIRMWARE_SOURCES = PACKAGE / "harness" / "targets" / "firmware"
#: the firmware's own C (the cache key hashes all of them and the linker script)
FW_C = ("fw_startup.c", "fw_semihost.c", "fw_main.c")
FW_FILES = FW_C + ("fw_semihost.h", "fw_inputs.h", "mps2.ld")
TRIPLE = tools.M4_TRIPLE
APT = "qemu-system-arm gcc-arm-none-eabi libnewlib-arm-none-eabi"
INSTALL = f"apt-get install {APT}"
CFLAGS = ["-O2", "-std=c99", "-ffunction-sections", "-fdata-sections", "-fstack-usage",
          "-Wall", "-Wextra", "-Werror"]
LDFLAGS = ["--specs=nano.specs", "-nostartfiles", "-Wl,--gc-sections"]
#: rows of each function whose executed instructions are counted
COUNT_ROWS = 5
#: seconds a qemu run may take (the traced run is the slow one)
QEMU_TIMEOUT = 600
_PRECISION_PREFIX = {"double": "d", "float": "f"}
_BITS = {"double": np.uint64, "float": np.uint32}


@dataclass(frozen=True)
class Board:
    name: str
    target: str
    isa: str
    cpu: tuple[str, ...]
    precisions: tuple[str, ...]


BOARD = {
    "mps2-an386": Board("mps2-an386", "mps2-an386 (Cortex-M4F)", "ARMv7E-M Thumb-2, FPv4-SP",
                        ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"), ("float",)),
    "mps2-an500": Board("mps2-an500", "mps2-an500 (Cortex-M7)", "ARMv7E-M Thumb-2, FPv5-D16",
                        ("-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16", "-mfloat-abi=hard"), ("double", "float")),
}


class FirmwareError(RuntimeError):
    pass


def have_tools() -> bool:
    return tools.have_m4() and shutil.which("qemu-system-arm") is not None


def _run(cmd: list[str], cwd: Path | None = None, timeout: float | None = None) -> str:
    return process.run(cmd, FirmwareError, cwd=cwd, timeout=timeout)


def _hash(*parts: str | bytes) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update((p.encode() if isinstance(p, str) else p) + b"\0")
    return h.hexdigest()[:16]


# --- building --------------------------------------------------------------------------------

def library_sources(generated: Path, precision: str) -> list[str]:
    """The generated sources of one precision (sct_<p>_*.c) and the shared ones (sct_info.c)."""
    other = "sct_f_" if precision == "double" else "sct_d_"
    return [s for s in tools.sources(generated) if not s.startswith(other)]


def _defines(precision: str) -> list[str]:
    return ["-DSCT_FLOAT"] if precision == "float" else []


@dataclass
class Objects:
    folder: Path
    library: list[Path]
    firmware: dict[str, Path]         # fw_startup, fw_semihost, fw_main, fw_main_count
    gcc: str


def build_objects(gen: Path, board: Board, precision: str, count_rows: int = COUNT_ROWS) -> Objects:
    """The library's objects and the firmware's for one board and precision, compiled into
    the build cache (keyed by the sources, the flags and the compiler) unless cached."""
    gcc = tools.tool(TRIPLE, "gcc")
    version = _run([gcc, "--version"]).splitlines()[0]
    srcs = library_sources(gen, precision)
    flags = [*board.cpu, *CFLAGS, *_defines(precision)]
    key = _hash(version, *flags, str(count_rows), (gen / "sc_teleop.h").read_bytes(),
                *(s.encode() + b"\0" + (gen / s).read_bytes() for s in srcs),
                *((FIRMWARE_SOURCES / f).read_bytes() for f in FW_FILES))
    folder = in_use(cache_root() / "firmware" / f"{board.name}-{precision}-{key}")
    objs = folder / "obj"
    done = folder / "objects.done"
    lib = [objs / (Path(s).stem + ".o") for s in srcs]
    fw = {Path(f).stem: objs / (Path(f).stem + ".o") for f in FW_C}
    fw["fw_main_count"] = objs / "fw_main_count.o"
    if not done.exists():
        objs.mkdir(parents=True, exist_ok=True)
        jobs: list[tuple[Path, Path, list[str]]] = [(gen / s, o, []) for s, o in zip(srcs, lib, strict=True)]
        jobs += [(FIRMWARE_SOURCES / f, fw[Path(f).stem], []) for f in FW_C]
        jobs.append((FIRMWARE_SOURCES / "fw_main.c", fw["fw_main_count"], [f"-DFW_COUNT={count_rows}"]))

        def cc(job: tuple[Path, Path, list[str]]) -> None:
            src, obj, extra = job
            tmp = obj.with_name(f"{obj.stem}.tmp{os.getpid()}.o")     # its .su: <stem>.tmp<pid>.su
            _run([gcc, *flags, *extra, "-I", str(gen), "-I", str(FIRMWARE_SOURCES), "-c", str(src), "-o", str(tmp)],
                 cwd=objs)
            tmp.with_suffix(".su").replace(obj.with_suffix(".su"))
            tmp.replace(obj)

        with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as ex:
            list(ex.map(cc, jobs))
        done.write_text(version + "\n")
    os.utime(folder)
    return Objects(folder, lib, fw, version)


def inputs_source(rows: dict[int, np.ndarray], precision: str) -> str:
    """fw_inputs.c: the rows of every function (table index -> (N, in_total)) as the IEEE
    bits of the precision's type."""
    dt = np.float64 if precision == "double" else np.float32
    digits, suffix = (16, "ull") if precision == "double" else (8, "u")
    n_rows = {len(r) for r in rows.values()}
    if len(n_rows) != 1:
        raise FirmwareError("every function needs the same number of input rows")
    lines = ['#include "fw_inputs.h"', "", f"const unsigned fw_n_functions = {len(rows)};",
             f"const unsigned fw_n_rows = {n_rows.pop()};",
             f"const unsigned fw_in_total[] = {{{', '.join(str(rows[i].shape[1]) for i in sorted(rows))}}};", ""]
    for i in sorted(rows):
        bits = np.ascontiguousarray(rows[i], dtype=dt).view(_BITS[precision]).reshape(-1)
        body = ",\n".join("    " + ", ".join(f"0x{int(b):0{digits}x}{suffix}" for b in bits[k:k + 6])
                          for k in range(0, len(bits), 6))
        lines += [f'__attribute__((section(".fw_inputs"))) static const fw_bits in_{i}[] = {{', body, "};", ""]
    lines.append(f"const fw_bits *const fw_inputs[] = {{{', '.join(f'in_{i}' for i in sorted(rows))}}};")
    return "\n".join(lines) + "\n"


def link_images(objs: Objects, board: Board, precision: str, source: str) -> tuple[Path, Path]:
    """The value image and the counting image for these inputs (cached by their hash)."""
    gcc = tools.tool(TRIPLE, "gcc")
    run = in_use(objs.folder / "runs" / f"inputs-{_hash(source)}")
    elf, count_elf = run / "fw.elf", run / "fw_count.elf"
    if elf.exists() and count_elf.exists():
        os.utime(run)
        return elf, count_elf
    run.mkdir(parents=True, exist_ok=True)
    src = run / f"fw_inputs.{os.getpid()}.c"
    src.write_text(source)
    inputs_o = src.with_suffix(".o")
    _run([gcc, *board.cpu, *CFLAGS, *_defines(precision), "-I", str(FIRMWARE_SOURCES), "-c", str(src),
          "-o", str(inputs_o)], cwd=run)
    src.replace(run / "fw_inputs.c")
    common = [str(objs.firmware["fw_startup"]), str(objs.firmware["fw_semihost"]), str(inputs_o), *map(str, objs.library)]
    for out, main in ((elf, "fw_main"), (count_elf, "fw_main_count")):
        tmp = out.with_suffix(f".tmp{os.getpid()}")
        _run([gcc, *board.cpu, "-O2", *LDFLAGS, "-T", str(FIRMWARE_SOURCES / "mps2.ld"), f"-Wl,-Map,{out.with_suffix('.map')}",
              str(objs.firmware[main]), *common, "-lm", "-o", str(tmp)], cwd=run)
        tmp.replace(out)
    inputs_o.unlink()
    for f in run.glob("*.su"):
        f.unlink()
    prune(f"firmware/{objs.folder.name}/runs")
    return elf, count_elf


# --- running ---------------------------------------------------------------------------------

def qemu_command(board: Board, elf: Path, trace: Path | None = None) -> list[str]:
    q = shutil.which("qemu-system-arm")
    if q is None:
        raise FirmwareError(f"qemu-system-arm not found on PATH (Debian: {INSTALL})")
    cmd = [q, "-M", board.name, "-nographic", "-monitor", "none", "-serial", "none",
           "-chardev", "stdio,id=sh", "-semihosting-config", "enable=on,target=native,chardev=sh",
           "-kernel", str(elf)]
    if trace is not None:
        cmd += ["-singlestep", "-d", "exec,nochain", "-D", str(trace)]
    return cmd


@dataclass
class Output:
    rows: dict[int, np.ndarray]        # table index -> (N, out_total) bits
    status: dict[int, np.ndarray]      # table index -> (N,)
    stack: dict[int, int]              # table index -> deepest stack of its calls, bytes
    batch_differ: dict[int, int]       # table index -> values of the batch entry that differ from per-call


def parse_output(text: str, precision: str, out_total: dict[int, int], n_rows: int) -> Output:
    """The value image's output (fw_main.c's format)."""
    lines = text.splitlines()
    if "E" not in lines:
        tail = "\n".join(lines[-5:])
        raise FirmwareError(f"the firmware stopped before its end marker; last output:\n{tail}")
    rows: dict[int, list] = {}
    stack: dict[int, int] = {}
    batch: dict[int, int] = {}
    cur = None
    for line in lines:
        if line.startswith("F "):
            cur = int(line[2:], 16)
            rows[cur] = []
        elif line.startswith("S "):
            idx, nbytes = line[2:].split()
            stack[int(idx, 16)] = int(nbytes, 16)
        elif line.startswith("B "):
            idx, count = line[2:].split()
            batch[int(idx, 16)] = int(count, 16)
        elif line == "E":
            break
        elif line.startswith(("ERROR", "FAULT")):
            raise FirmwareError(f"the firmware reported: {line}")
        elif cur is not None:
            rows[cur].append([int(t, 16) for t in line.split()])
    out: dict[int, np.ndarray] = {}
    status: dict[int, np.ndarray] = {}
    for i, k in out_total.items():
        a = np.array(rows.get(i, []), dtype=np.uint64)
        if a.shape != (n_rows, k + 1):
            raise FirmwareError(f"function {i}: the firmware printed {a.shape} values, expected ({n_rows}, {k + 1})")
        status[i] = a[:, 0].astype(int)
        out[i] = a[:, 1:].astype(_BITS[precision])
        if i not in batch:
            raise FirmwareError(f"function {i}: the firmware printed no batch line")
    return Output(out, status, stack, batch)


def symbol_ranges(elf: Path) -> dict[str, tuple[int, int]]:
    """name -> [start, end) of every sized function symbol (Thumb bit cleared)."""
    nm = tools.tool(TRIPLE, "nm")
    out = {}
    for line in _run([nm, "-S", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "TtWw":
            start = int(parts[0], 16) & ~1
            out[parts[3]] = (start, start + int(parts[1], 16))
    return out


_TRACE = re.compile(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/")


def count_calls(trace: Path, ranges: dict[str, tuple[int, int]]) -> list[int]:
    """Instructions executed between consecutive pairs of fw_mark calls, those of main and
    fw_mark excluded (the module docstring)."""
    mark = ranges["fw_mark"][0]
    harness = [ranges["main"], ranges["fw_mark"]]
    counts, cur = [], None
    with trace.open() as f:
        for line in f:
            m = _TRACE.match(line)
            if not m:
                continue
            pc = int(m.group(1), 16)
            if pc == mark:
                if cur is None:
                    cur = 0
                else:
                    counts.append(cur)
                    cur = None
                continue
            if cur is not None and not any(a <= pc < b for a, b in harness):
                cur += 1
    if cur is not None:
        raise FirmwareError(f"{trace}: an unmatched fw_mark")
    return counts


def static_stack(elf: Path, objs: Objects, precision: str, names: list[str]) -> dict[str, int]:
    """Worst stack of a call through sct_<p>_call: over all functions ("call"), of each
    function (the dispatch's frame, "dispatch", plus the worst chain from sct_<p>_<fn>);
    harness.targets.m4f's analysis with harness.targets.binutils: -fstack-usage frames of the library, prologues of the
    libm/libc code, tail calls counted as calls."""
    objdump = tools.tool(TRIPLE, "objdump")
    p = _PRECISION_PREFIX[precision]
    linked = binutils.parse_objdump(_run([objdump, "-d", str(elf)]), linked=True)
    graph = {s: d.calls | d.tail_calls for s, d in linked.items()}
    frames = {s: d.frame for s, d in linked.items()}
    for o in objs.library:
        for sym, (nbytes, _) in binutils.parse_su(o.with_suffix(".su")).items():
            for s in linked:
                if s == sym or re.sub(r"\.\d+$", "", s) == sym:
                    frames[s] = nbytes
    call = f"sct_{p}_call"
    out = {"call": binutils.stack_chain(call, frames, graph)[0], "dispatch": frames.get(call, 0)}
    for n in names:
        out[n] = frames.get(call, 0) + binutils.stack_chain(f"sct_{p}_{n}", frames, graph)[0]
    return out


def flash(elf: Path, objs: Objects) -> tuple[int, int]:
    """(text + data of the image without .fw_inputs, text + data of the library objects)."""
    size = tools.tool(TRIPLE, "size")
    image = 0
    for line in _run([size, "-A", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] in (".isr_vector", ".text", ".ARM.exidx", ".data"):
            image += int(parts[1])
    lib = sum(sum(binutils.parse_size(_run([size, str(o)]))[:2]) for o in objs.library)
    return image, lib


# --- one board and precision -------------------------------------------------------------------

def run_image(gen: Path, model: Model, board: Board, precision: str, smp: hc.Samples,
              count_insns: bool = True, count_rows: int = COUNT_ROWS,
              progress: Callable[[str], None] | None = None) -> TargetResult:
    """The row of one board and precision (module docstring)."""
    specs, _ = flat_functions(model)
    lib = load_library(gen, precision, model=model)
    names = [f.name for f in lib.functions]
    if names != [s.name for s in specs]:
        raise FirmwareError(f"{gen}: the function table ({', '.join(names)}) is not the model's functions")
    rows = {f.index: smp.rows(spec) for f, spec in zip(lib.functions, specs, strict=True)}
    label = f"{board.name} {precision}"
    if progress:
        progress(f"{label}: compiling the library and the firmware")
    objs = build_objects(gen, board, precision, count_rows)
    elf, count_elf = link_images(objs, board, precision, inputs_source(rows, precision))
    if progress:
        progress(f"{label}: running {elf} on {len(smp)} rows x {len(names)} functions")
    text = _run(qemu_command(board, elf), timeout=QEMU_TIMEOUT)
    fw = parse_output(text, precision, {f.index: f.out_total for f in lib.functions}, len(smp))
    identical = total = 0
    max_rel = 0.0
    per_function = {}
    rand = ~smp.near
    for f, spec in zip(lib.functions, specs, strict=True):
        ref_out, ref_status = lib.call_rows(f.name, rows[f.index])
        ref_bits = np.ascontiguousarray(ref_out).view(_BITS[precision])
        same = (fw.rows[f.index] == ref_bits) & (fw.status[f.index] == ref_status)[:, None]
        identical += int(same.sum())
        total += same.size
        values = fw.rows[f.index].view(ref_out.dtype).astype(float)
        ref = ref_out.astype(float)
        # identical non-finite values are equal, not NaN apart
        both = same & ~np.isfinite(ref)
        values[both] = ref[both] = 0.0
        worst = max_rel_err(values, ref, spec, rand)
        max_rel = max(max_rel, worst)
        per_function[f.name] = {"identical": int(same.sum()), "total": int(same.size), "max_rel_err": worst,
                                "status_differs": int((fw.status[f.index] != ref_status).sum())}
    stack = static_stack(elf, objs, precision, names)
    image_flash, lib_flash = flash(elf, objs)
    extra = {"functions": per_function, "rows": len(smp), "near_rows": int(smp.near.sum()),
             "stack_measured": {n: fw.stack[i] for i, n in enumerate(names)},
             "stack_static": {n: stack[n] for n in names}, "stack_dispatch_frame": stack["dispatch"],
             "flash_library": lib_flash,
             "gcc": objs.gcc, "cflags": [*board.cpu, *CFLAGS], "elf": str(elf)}
    insns = None
    if count_insns:
        if progress:
            progress(f"{label}: counting executed instructions on {min(count_rows, len(smp))} rows per function")
        trace = count_elf.with_suffix(f".{os.getpid()}.trace")
        try:
            _run(qemu_command(board, count_elf, trace), timeout=QEMU_TIMEOUT)
            counts = count_calls(trace, symbol_ranges(count_elf))
        finally:
            trace.unlink(missing_ok=True)
        k = min(count_rows, len(smp))
        if len(counts) != k * len(names) + 1:
            raise FirmwareError(f"{count_elf}: {len(counts)} bracketed calls, expected {k * len(names) + 1}")
        insns = {}
        per = {}
        for i, n in enumerate(names):
            c = counts[i * k:(i + 1) * k]
            insns[n] = float(np.mean(c))
            per[n] = c
        extra["insns_each"] = per
        extra["count_rows"] = k
        extra["dispatch_insns"] = counts[-1]
    return TargetResult(target=board.target, isa=board.isa, endianness="little", precision=precision,
                        functions=tuple(names), identical=identical, total=total, max_rel_err=max_rel,
                        batch_identical=total - sum(fw.batch_differ.values()), insns_per_call=insns, stack=stack["call"], flash=image_flash,
                        note=f"qemu-system-arm -M {board.name}, {objs.gcc}, newlib-nano", extra=extra)


def _not_run(board: Board, precision: str, note: str) -> TargetResult:
    return TargetResult(target=board.target, isa=board.isa, endianness="little", precision=precision,
                        functions=(), identical=0, total=0, max_rel_err=0.0, note=note, ran=False)


def run_boards(generated: Path | None = None, model: Model | str | Path | None = None, samples: int = 200,
               near: int = 20, seed: int = 0, count_insns: bool = True,
               progress: Callable[[str], None] | None = None) -> list[TargetResult]:
    """Rows for (mps2-an386, float), (mps2-an500, double), (mps2-an500, float): the firmware
    built from ``generated`` (default: the shipped generated/) run on ``samples`` random and
    ``near`` near-singular configurations of harness.compare.make_samples (``seed``).
    Without the toolchain or the emulator every row has ran=False and note = the install
    command."""
    jobs = [(BOARD[b], p) for b in BOARDS for p in BOARD[b].precisions]
    if not have_tools():
        return [_not_run(b, p, f"needs arm-none-eabi-gcc, newlib and qemu-system-arm: {INSTALL}") for b, p in jobs]
    gen = generated_dir(generated)
    m = load_model() if model is None else model if isinstance(model, Model) else load_model(model)
    check_generated(m, gen)
    for p in {p for _, p in jobs}:
        load_library(gen, p, model=m)        # the x86-64 builds, once, before the threads
    if progress:
        progress(f"sampling {samples} random + {near} near-singular configurations (seed {seed})")
    smp = hc.make_samples(m, samples, near, seed)
    with ThreadPoolExecutor(max_workers=min(len(jobs), os.cpu_count() or 2)) as ex:
        rows = list(ex.map(lambda j: run_image(gen, m, j[0], j[1], smp, count_insns, COUNT_ROWS, progress), jobs))
    prune("firmware")
    return rows
