"""Cross builds of the generated library: ARM Cortex-M4F (bare metal, arm-none-eabi) and
the Linux targets run under qemu-user (``LINUX_TARGETS``: armhf, aarch64, riscv64,
big-endian powerpc and sparc; static builds of sct_harness with Debian's cross compilers).

Everything is computed from whatever ``generated/`` holds (function names from the
header, sources from ``sources.txt``); nothing about the functions is hard-coded here.

Cortex-M4F analysis, per function and optimization level:

* every float source is compiled alone (``-ffunction-sections -fstack-usage``), so each
  function of the generated code is one section and one ``.su`` line;
* instructions are the lines of ``arm-none-eabi-objdump -d`` inside a symbol, literal
  pools (``.word``/``.short``/``.byte``) excluded; the *body* is CasADi's evaluation
  function (``sct_f_<fn>_f0``, possibly ``.constprop``-cloned; ``sct_f_<fn>_raw`` when GCC
  inlined it there), the entry point is the checked wrapper ``sct_f_<fn>`` in sct_f_api.c;
* stack is the worst call chain from the wrapper, frames from ``-fstack-usage``; the
  single-precision libm functions the chain calls are measured in the linked image
  (newlib, Debian's libnewlib-arm-none-eabi) from their prologues (push, vpush, sub sp);
  tail calls are counted as calls (an upper bound);
* flash is text + data of the function's object (``arm-none-eabi-size``) and, closer to
  what a firmware pays, of a ``--gc-sections`` link rooted at the wrapper with newlib's
  libm and libc_nano (the generated code plus the libm code it pulls in);
* forbidden: any double-precision helper (``__aeabi_d*``, ``__aeabi_f2d`` ...), any
  double math call (``sin``, ``sqrt``, ``fmax`` ...), ``.f64`` instructions, and any
  allocation or stdio symbol, in the objects or in the linked closure.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from sc_teleop.harness.paths import C_SOURCES, SHIPPED_GENERATED, cache_root

M4_TRIPLE = "arm-none-eabi"
M4_CPU = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
#: -std=c99 (not gnu99) also means -ffp-contract=off: no fused multiply-add is formed,
#: so the M4 and the armhf code round like the x86-64 build (checked: FUSED count)
M4_COMMON = ["-std=c99", "-ffreestanding", "-ffunction-sections", "-fdata-sections", "-fstack-usage",
             "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wdouble-promotion", "-Wfloat-conversion"]
OPT_LEVELS = ("-O2", "-Os")
APT_M4 = "gcc-arm-none-eabi libnewlib-arm-none-eabi"
#: what the armhf sct_harness is built from besides the generated library (the cache key
#: hashes all of them)
HARNESS_C = ("sct_harness.c", "sct_parse.c", "sct_parse.h")

#: the only math the float library may call (sin and cos are arithmetic: symbolic/trig.py;
#: both are exact or correctly rounded on every IEEE FPU)
SINGLE_MATH = frozenset({"sqrtf", "fabsf"})
DOUBLE_MATH = frozenset({
    "sin", "cos", "tan", "sqrt", "fabs", "fmax", "fmin", "pow", "exp", "log", "log10", "atan",
    "atan2", "asin", "acos", "floor", "ceil", "fmod", "hypot", "sincos", "round", "trunc",
})
#: RTABI double helpers (__aeabi_dadd, __aeabi_cdcmple, __aeabi_d2f, __aeabi_f2d, __aeabi_i2d
#: ...) and their libgcc names (__adddf3, __extendsfdf2, __truncdfsf2, __fixdfsi, __floatsidf)
_DOUBLE_HELPER = re.compile(r"^__aeabi_(d\w+|cd\w+|f2d|i2d|ui2d|l2d|ul2d)$"
                            r"|^__(\w*df\d|fix\w*df\w*|float\w*df)$")
FORBIDDEN = frozenset({
    "malloc", "calloc", "realloc", "free", "_malloc_r", "_free_r", "_sbrk", "sbrk",
    "printf", "fprintf", "sprintf", "snprintf", "vprintf", "vfprintf", "puts", "putchar", "fputs",
    "fwrite", "fputc", "_printf_r", "_vfprintf_r", "_svfprintf_r", "_puts_r", "__swsetup_r",
    "_write", "_read", "abort", "exit", "_exit",
})
#: how isfinite() could turn into a call (it must be a builtin compare)
ISFINITE_CALLS = frozenset({"__isfinite", "__isfinitef", "__finite", "__finitef", "finite", "finitef",
                            "__fpclassifyd", "__fpclassifyf", "__fpclassify", "isfinite"})
FUSED = re.compile(r"^v(fma|fms|fnma|fnms)\.")


class CrossError(RuntimeError):
    pass


def is_double_helper(sym: str) -> bool:
    return bool(_DOUBLE_HELPER.match(sym))


def is_double_math(sym: str) -> bool:
    if sym in DOUBLE_MATH:
        return True
    # newlib's internals of the double functions: __ieee754_sqrt, __kernel_sin (not ...f)
    return sym.startswith(("__ieee754_", "__kernel_")) and not sym.endswith("f")


def tool(triple: str, name: str) -> str:
    path = shutil.which(f"{triple}-{name}")
    if path is None:
        pkgs = APT_M4 if triple == M4_TRIPLE else LINUX_APT.get(triple, "")
        raise CrossError(f"{triple}-{name} not found on PATH (Debian: apt-get install {pkgs})")
    return path


def have_m4() -> bool:
    return all(shutil.which(f"{M4_TRIPLE}-{t}") for t in ("gcc", "objdump", "nm", "size"))


def _run(cmd: list[str], cwd: Path | None = None) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd)
    if r.returncode != 0:
        raise CrossError(f"{' '.join(Path(c).name if i == 0 else c for i, c in enumerate(cmd))} failed "
                         f"(exit {r.returncode}):\n{(r.stdout + r.stderr)[-4000:]}")
    return r.stdout


# --- the generated folder ---------------------------------------------------------------

def function_names(generated: Path) -> list[str]:
    """Function names in table order, from the header (``#define SCT_FN_<NAME> <i>``)."""
    text = (generated / "sc_teleop.h").read_text()
    found = sorted((int(i), n.lower()) for n, i in re.findall(r"#define SCT_FN_(\w+) (\d+)", text))
    if not found:
        raise CrossError(f"{generated}/sc_teleop.h: no SCT_FN_<name> definitions")
    return [n for _, n in found]


def sources(generated: Path) -> list[str]:
    listing = generated / "sources.txt"
    if not listing.exists():
        raise CrossError(f"{generated}: no sources.txt (run `sc-teleop generate`)")
    return [l.strip() for l in listing.read_text().splitlines() if l.strip() and not l.startswith("#")]


def _digest(generated: Path, files: list[str], extra: list[str]) -> str:
    h = hashlib.sha256("\0".join(extra).encode())
    for f in sorted(files):
        h.update(f.encode() + b"\0" + (generated / f).read_bytes())
    return h.hexdigest()[:16]


# --- objdump / nm / size / .su parsing -------------------------------------------------------

_FUNC_HEAD = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_INSN = re.compile(r"^\s+([0-9a-f]+):\t([0-9a-f]{4}(?: [0-9a-f]{4})?|[0-9a-f]{8})\s+\t?(\S+)\s*(.*)$")
_RELOC = re.compile(r"^\s+[0-9a-f]+: (R_ARM_THM_CALL|R_ARM_THM_JUMP24|R_ARM_THM_JUMP19|R_ARM_CALL|R_ARM_JUMP24)\s+(\S+)")
_BL_LINKED = re.compile(r"^(bl|blx|b|b\.w)$")
_DATA = (".word", ".short", ".byte")


@dataclass
class Disasm:
    insns: int = 0
    calls: set = field(default_factory=set)
    tail_calls: set = field(default_factory=set)
    fused: int = 0
    f64: int = 0
    #: every stack-reserving instruction summed: the frame when there is one prologue,
    #: an upper bound when shrink-wrapping duplicated it on several paths
    frame: int = 0


def _strip_section(sym: str) -> str:
    sym = re.sub(r"[+-]0x[0-9a-f]+$", "", sym)
    return sym[len(".text."):] if sym.startswith(".text.") else sym


def parse_objdump(text: str, linked: bool = False) -> dict[str, Disasm]:
    funcs: dict[str, Disasm] = {}
    cur = None
    for line in text.splitlines():
        m = _FUNC_HEAD.match(line)
        if m:
            cur = funcs.setdefault(m.group(2), Disasm())
            continue
        if cur is None:
            continue
        r = _RELOC.match(line)
        if r:
            (cur.calls if r.group(1) in ("R_ARM_THM_CALL", "R_ARM_CALL") else cur.tail_calls).add(_strip_section(r.group(2)))
            continue
        m = _INSN.match(line)
        if not m:
            continue
        mnem, ops = m.group(3), m.group(4)
        if mnem in _DATA:
            continue
        cur.insns += 1
        if FUSED.match(mnem):
            cur.fused += 1
        if ".f64" in mnem:
            cur.f64 += 1
        cur.frame += stack_adjust(mnem, ops)
        if linked and _BL_LINKED.match(mnem):
            t = re.search(r"<([^>+]+)(\+0x[0-9a-f]+)?>", ops)
            if t and not t.group(2):
                (cur.calls if mnem.startswith("bl") else cur.tail_calls).add(t.group(1))
    return funcs


def stack_adjust(mnem: str, ops: str) -> int:
    """Bytes one instruction pushes onto the stack (push, stmdb sp!, vpush, sub sp, #)."""
    regs = re.search(r"\{([^}]*)\}", ops)
    if mnem in ("push", "push.w") or (mnem.startswith("stmdb") and ops.startswith("sp!")):
        return 4 * _count_regs(regs.group(1)) if regs else 0
    if (mnem == "vpush" or (mnem.startswith("vstmdb") and ops.startswith("sp!"))) and regs:
        return _count_regs(regs.group(1), vfp=True)
    if mnem in ("sub", "sub.w", "subw") and re.match(r"sp,\s*(sp,\s*)?#", ops):
        return int(re.search(r"#(\d+)", ops).group(1))
    m = re.match(r"(str|str\.w|vstr)$", mnem) and re.search(r"\[sp, #-(\d+)\]!", ops)
    return int(m.group(1)) if m else 0


def _count_regs(text: str, vfp: bool = False) -> int:
    n = 0
    for part in text.split(","):
        part = part.strip()
        m = re.match(r"([rsd])(\d+)-[rsd](\d+)$", part)
        size = 8 if part.startswith("d") else 4
        if m:
            n += (int(m.group(3)) - int(m.group(2)) + 1) * (size if vfp else 1)
        elif part:
            n += size if vfp else 1
    return n


def parse_su(path: Path) -> dict[str, tuple[int, str]]:
    out = {}
    for line in path.read_text().splitlines():
        loc, nbytes, qual = line.rsplit("\t", 2)
        out[loc.rsplit(":", 1)[-1]] = (int(nbytes), qual)
    return out


def _su_entry(su: dict, sym: str):
    """The .su line of a symbol; GCC writes clones as ``f.constprop`` for ``f.constprop.0``."""
    return su.get(sym) or su.get(re.sub(r"\.\d+$", "", sym))


def parse_size(text: str) -> tuple[int, int, int]:
    """Berkeley ``size`` output of one file: text, data, bss."""
    row = text.strip().splitlines()[-1].split()
    return int(row[0]), int(row[1]), int(row[2])


def undefined_symbols(nm: str, obj: Path) -> set[str]:
    return {l.split()[-1] for l in _run([nm, "-u", str(obj)]).splitlines() if l.strip()}


def defined_symbols(nm: str, elf: Path) -> set[str]:
    out = set()
    for l in _run([nm, str(elf)]).splitlines():
        parts = l.split()
        if len(parts) == 3 and parts[1] in "TtWw":
            out.add(parts[2])
    return out


# --- Cortex-M4F ----------------------------------------------------------------------------

@dataclass
class FnReport:
    name: str
    opt: str
    body_symbol: str
    body_insns: int
    raw_insns: int
    wrapper_insns: int
    obj_text: int
    obj_data: int
    obj_bss: int
    linked_text: int
    linked_data: int
    linked_bss: int
    stack_body: int
    stack_wrapper: int
    stack_call: int              # wrapper + raw + body chain (generated code only)
    stack_worst: int             # the worst chain including libm callees
    worst_chain: list
    stack_qualifiers: set
    math_calls: list             # single-precision libm functions called
    double_helpers: list
    double_math: list
    forbidden: list
    other_calls: list
    fused: int
    f64: int
    linked_double: list          # double helpers / double math in the linked closure

    @property
    def obj_flash(self) -> int:
        return self.obj_text + self.obj_data

    @property
    def linked_flash(self) -> int:
        return self.linked_text + self.linked_data

    @property
    def clean(self) -> bool:
        return not (self.double_helpers or self.double_math or self.forbidden or self.f64 or self.linked_double)


@dataclass
class M4Report:
    gcc_version: str
    newlib: str
    flags: list
    opts: list
    functions: list                # FnReport
    api_undefined: list
    api_isfinite_calls: list
    api_double: list
    info_flash: int
    library_flash: dict            # opt -> text+data of all float objects + sct_info.o
    problems: list

    def by(self, name: str, opt: str) -> FnReport:
        for f in self.functions:
            if f.name == name and f.opt == opt:
                return f
        raise KeyError((name, opt))

    @property
    def ok(self) -> bool:
        return not self.problems


def _newlib_version() -> str:
    try:
        r = subprocess.run(["dpkg-query", "-W", "-f", "${Version}", "libnewlib-arm-none-eabi"],
                           capture_output=True, text=True)
        return f"libnewlib-arm-none-eabi {r.stdout.strip()}" if r.returncode == 0 and r.stdout.strip() else "newlib"
    except OSError:
        return "newlib"


def _stack_chain(root: str, frames: dict[str, int], graph: dict[str, set]) -> tuple[int, list]:
    memo: dict[str, tuple[int, list]] = {}

    def walk(f: str, seen: tuple) -> tuple[int, list]:
        if f in memo:
            return memo[f]
        best, chain = 0, []
        for g in sorted(graph.get(f, ())):
            if g in seen:
                raise CrossError(f"recursion through {g} in the call graph of {root}")
            s, c = walk(g, seen + (g,))
            if s > best:
                best, chain = s, c
        memo[f] = (frames.get(f, 0) + best, [f] + chain)
        return memo[f]

    return walk(root, (root,))


def build_m4(generated: str | Path | None = None, opts=OPT_LEVELS, jobs: int | None = None,
             progress=None) -> M4Report:
    gen = Path(generated).resolve() if generated is not None else SHIPPED_GENERATED
    gcc, objdump, nm, size = (tool(M4_TRIPLE, t) for t in ("gcc", "objdump", "nm", "size"))
    names = function_names(gen)
    srcs = [s for s in sources(gen) if s.startswith("sct_f_") or not s.startswith("sct_d_")]
    missing = [f"sct_f_{n}.c" for n in names if f"sct_f_{n}.c" not in srcs] + \
        ([] if "sct_f_api.c" in srcs else ["sct_f_api.c"])
    if missing:
        raise CrossError(f"{gen}: missing float sources {', '.join(missing)}")
    version = _run([gcc, "--version"]).splitlines()[0]
    jobs = jobs or os.cpu_count() or 2
    problems: list[str] = []
    reports: list[FnReport] = []
    lib_flash: dict[str, int] = {}
    api_undef: set = set()
    info_flash = 0
    for opt in opts:
        flags = M4_CPU + [opt] + M4_COMMON
        # objects are cached by (flags, compiler, header, source) and the links by all objects
        cdir = cache_root() / "embedded" / f"cortex-m4{opt}-{_digest(gen, ['sc_teleop.h'], flags + [version])}"
        odir = cdir / f"link-{_digest(gen, srcs, [])}"
        odir.mkdir(parents=True, exist_ok=True)

        def compile_one(src: str) -> Path:
            stem = f"{src[:-2]}.{_digest(gen, [src], [])[:12]}"
            obj, su_file = cdir / (stem + ".o"), cdir / (stem + ".su")
            if not (obj.exists() and su_file.exists()):
                tmp = cdir / f"tmp-{os.getpid()}-{stem}"
                _run([gcc, *flags, "-I", str(gen), "-c", str(gen / src), "-o", str(tmp) + ".o"], cwd=cdir)
                Path(str(tmp) + ".su").replace(su_file)
                Path(str(tmp) + ".o").replace(obj)
            return obj

        if progress:
            progress(f"cortex-m4 {opt}: compiling {len(srcs)} float sources in {odir}")
        with ThreadPoolExecutor(max_workers=jobs) as ex:
            objs = dict(zip(srcs, ex.map(compile_one, srcs), strict=True))
        api_obj = objs["sct_f_api.c"]
        su = {}
        for src in srcs:
            su.update(parse_su(objs[src].with_suffix(".su")))
        api_dis = parse_objdump(_run([objdump, "-dr", str(api_obj)]))
        undef_api = undefined_symbols(nm, api_obj)
        api_undef |= {s for s in undef_api if not s.startswith("sct_f_")}
        lib_flash[opt] = sum(sum(parse_size(_run([size, str(o)]))[:2]) for o in objs.values())
        if "sct_info.c" in objs:
            info_flash = sum(parse_size(_run([size, str(objs["sct_info.c"])]))[:2])

        def analyse(name: str) -> FnReport:
            obj = objs[f"sct_f_{name}.c"]
            dis = parse_objdump(_run([objdump, "-dr", str(obj)]))
            undef = undefined_symbols(nm, obj)
            text, data, bss = parse_size(_run([size, str(obj)]))
            raw, wrapper = f"sct_f_{name}_raw", f"sct_f_{name}"
            bodies = sorted(s for s in dis if re.fullmatch(rf"sct_f_{re.escape(name)}_f0(\..+)?", s))
            body = max(bodies, key=lambda s: dis[s].insns) if bodies else raw
            if raw not in dis or wrapper not in api_dis:
                raise CrossError(f"cortex-m4 {opt}: {raw} or {wrapper} not found in the disassembly")
            # the linked closure: wrapper as the entry, unreferenced sections collected
            elf = odir / f"{name}.elf"
            if not elf.exists():
                _run([gcc, *M4_CPU, opt, "--specs=nano.specs", "-nostartfiles", "-Wl,--gc-sections",
                      f"-Wl,-e,{wrapper}", f"-Wl,-Map,{odir / (name + '.map')}", str(api_obj),
                      *(str(objs[f'sct_f_{n}.c']) for n in names), "-lm", "-o", str(elf)], cwd=odir)
            ltext, ldata, lbss = parse_size(_run([size, str(elf)]))
            linked_syms = defined_symbols(nm, elf)
            linked = parse_objdump(_run([objdump, "-d", str(elf)]), linked=True)
            # call graph: generated code from the relocations, libm from the linked image
            graph = {s: d.calls | d.tail_calls for s, d in linked.items()}
            for s, d in list(dis.items()) + list(api_dis.items()):
                graph[s] = d.calls | d.tail_calls
            frames = {s: d.frame for s, d in linked.items()}
            for s in list(dis) + list(api_dis):
                if _su_entry(su, s) is not None:
                    frames[s] = _su_entry(su, s)[0]
            worst, chain = _stack_chain(wrapper, frames, graph)
            local = set(dis) | set(api_dis)       # the generated code (static helpers included)
            call, _ = _stack_chain(wrapper, frames, {s: {t for t in graph.get(s, ()) if t in local} for s in local})
            quals = {_su_entry(su, s)[1] for s in [wrapper, raw, body] if _su_entry(su, s) is not None}
            # external callees reachable from the wrapper through the generated code
            ext, todo, seen = set(), [wrapper], {wrapper}
            while todo:
                f = todo.pop()
                for g in graph.get(f, ()):
                    if g not in local:
                        ext.add(g)
                    elif g not in seen:
                        seen.add(g)
                        todo.append(g)
            ext |= {s for s in undef if not s.startswith("sct_f_")}
            fused = sum(d.fused for d in dis.values()) + api_dis[wrapper].fused
            f64 = sum(d.f64 for d in dis.values()) + api_dis[wrapper].f64
            return FnReport(
                name=name, opt=opt, body_symbol=body, body_insns=dis[body].insns,
                raw_insns=dis[raw].insns if body != raw else 0, wrapper_insns=api_dis[wrapper].insns,
                obj_text=text, obj_data=data, obj_bss=bss,
                linked_text=ltext, linked_data=ldata, linked_bss=lbss,
                stack_body=frames.get(body, 0), stack_wrapper=frames.get(wrapper, 0),
                stack_call=call, stack_worst=worst, worst_chain=chain, stack_qualifiers=quals,
                math_calls=sorted(s for s in ext if s in SINGLE_MATH),
                double_helpers=sorted(s for s in ext if is_double_helper(s)),
                double_math=sorted(s for s in ext if is_double_math(s)),
                forbidden=sorted(s for s in ext | linked_syms if s in FORBIDDEN),
                other_calls=sorted(s for s in ext if s not in SINGLE_MATH and not is_double_helper(s)
                                   and not is_double_math(s) and s not in FORBIDDEN),
                fused=fused, f64=f64,
                linked_double=sorted(s for s in linked_syms if is_double_helper(s) or is_double_math(s)),
            )

        if progress:
            progress(f"cortex-m4 {opt}: analysing {len(names)} functions (objdump, nm, size, .su, gc-sections link)")
        with ThreadPoolExecutor(max_workers=jobs) as ex:
            rs = list(ex.map(analyse, names))
        for r in rs:
            if r.double_helpers:
                problems.append(f"{opt} {r.name}: double-precision helpers {', '.join(r.double_helpers)}")
            if r.double_math:
                problems.append(f"{opt} {r.name}: double math calls {', '.join(r.double_math)}")
            if r.f64:
                problems.append(f"{opt} {r.name}: {r.f64} double-precision (.f64) instructions")
            if r.forbidden:
                problems.append(f"{opt} {r.name}: allocation/stdio/exit symbols {', '.join(r.forbidden)}")
            if r.linked_double:
                problems.append(f"{opt} {r.name}: the linked closure (with newlib libm) contains "
                                f"{', '.join(r.linked_double)}")
            if r.stack_qualifiers - {"static"}:
                problems.append(f"{opt} {r.name}: stack usage not static ({', '.join(sorted(r.stack_qualifiers))})")
        reports += rs
    isfinite_calls = sorted(api_undef & ISFINITE_CALLS)
    api_double = sorted(s for s in api_undef if is_double_helper(s) or is_double_math(s))
    if isfinite_calls:
        problems.append(f"sct_f_api.c: isfinite() compiles to calls {', '.join(isfinite_calls)}")
    if api_double:
        problems.append(f"sct_f_api.c: double-precision calls {', '.join(api_double)}")
    return M4Report(gcc_version=version, newlib=_newlib_version(), flags=M4_CPU + M4_COMMON, opts=list(opts),
                    functions=reports, api_undefined=sorted(api_undef), api_isfinite_calls=isfinite_calls,
                    api_double=api_double, info_flash=info_flash, library_flash=lib_flash, problems=problems)


# --- Linux targets under qemu-user ---------------------------------------------------------------

@dataclass(frozen=True)
class LinuxTarget:
    """A Linux ISA the harness is cross built for (static, Debian's cross gcc) and run on
    under qemu-user. ``fused`` matches the fused multiply-add mnemonics of the ISA in
    ``objdump -d``; ``fma_probe`` are the flags that let GCC emit them (to show the count
    can see them: the FPU of the default ``-m`` choice may have none)."""

    name: str                 # the key: "powerpc", "sparc", ...
    triple: str               # GCC triple of Debian's cross compiler
    mflags: tuple             # -m flags of the ABI (e.g. -m32 on the sparc64 compiler)
    qemu: str                 # qemu-user binary
    endianness: str           # "big" or "little"
    isa: str                  # the ISA as the matrix names it
    apt: str                  # Debian packages of the compiler, its libc and qemu
    fused: re.Pattern
    fma_probe: tuple = ()
    why: str = ""             # why this choice of triple/flags (the report's note)

    @property
    def label(self) -> str:
        return f"{self.name} ({self.qemu})"

    def tool(self, name: str) -> str:
        path = shutil.which(f"{self.triple}-{name}")
        if path is None:
            raise CrossError(f"{self.triple}-{name} not found on PATH (Debian: apt-get install {self.apt})")
        return path

    def qemu_path(self) -> str:
        q = shutil.which(self.qemu)
        if q is None:
            raise CrossError(f"{self.qemu} not found on PATH (Debian: apt-get install {self.apt})")
        return q

    def missing(self) -> list[str]:
        """The programs of this target that are not on PATH."""
        progs = [f"{self.triple}-{t}" for t in ("gcc", "objdump", "size")] + [self.qemu]
        return [p for p in progs if shutil.which(p) is None]

    def available(self) -> bool:
        return not self.missing()


_QEMU = "qemu-user"
#: every Linux target: one table, in the matrix's order
LINUX_TARGETS = (
    LinuxTarget("armhf", "arm-linux-gnueabihf", (), "qemu-arm", "little", "ARMv7-A, VFPv3-D16 (hard float)",
                f"gcc-arm-linux-gnueabihf libc6-dev-armhf-cross {_QEMU}", re.compile(r"^v(fma|fms|fnma|fnms)\."),
                ("-mfpu=vfpv4",)),
    LinuxTarget("aarch64", "aarch64-linux-gnu", (), "qemu-aarch64", "little", "ARMv8-A AArch64",
                f"gcc-aarch64-linux-gnu libc6-dev-arm64-cross {_QEMU}", re.compile(r"^(fn?madd|fn?msub|fmla|fmls)$")),
    LinuxTarget("riscv64", "riscv64-linux-gnu", (), "qemu-riscv64", "little", "RV64GC (LP64D)",
                f"gcc-riscv64-linux-gnu libc6-dev-riscv64-cross {_QEMU}", re.compile(r"^fn?m(add|sub)\.[sdq]$")),
    LinuxTarget("powerpc", "powerpc-linux-gnu", (), "qemu-ppc", "big", "PowerPC 32 (classic FPU)",
                f"gcc-powerpc-linux-gnu libc6-dev-powerpc-cross {_QEMU}", re.compile(r"^fn?m(add|sub)s?\.?$")),
    LinuxTarget("sparc", "sparc64-linux-gnu", ("-m32", "-mcpu=leon3"), "qemu-sparc32plus", "big",
                "SPARC V8 (LEON3 code, 32-bit ABI)",
                f"gcc-sparc64-linux-gnu libc6-dev-sparc-sparc64-cross lib32gcc-12-dev-sparc64-cross {_QEMU}",
                re.compile(r"^fn?m(add|sub)[sd]$"), ("-mcpu=niagara3",),
                why="Debian has no 32-bit sparc-linux-gnu compiler: the sparc64 one with -m32 -mcpu=leon3 compiles "
                    "SPARC V8 code for the LEON3, linked with Debian's 32-bit glibc and libgcc (V8+ ELF, which "
                    "qemu-sparc32plus runs; qemu-sparc rejects V8+ images)"),
)
LINUX = {t.name: t for t in LINUX_TARGETS}
LINUX_APT = {t.triple: t.apt for t in LINUX_TARGETS}
ARMHF = LINUX["armhf"]
LINUX_TRIPLE = ARMHF.triple
APT_LINUX = ARMHF.apt
#: the C of a Linux build: -std=c99 (not gnu99) also means -ffp-contract=off, so no fused
#: multiply-add is formed (checked per build: fused_count)
LINUX_CFLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")


@dataclass
class LinuxBuild:
    target: LinuxTarget
    exe: Path
    objects: dict             # generated source -> its object
    gcc_version: str


def build_linux_harness(target: LinuxTarget, generated: str | Path | None = None, progress=None,
                        jobs: int | None = None) -> LinuxBuild:
    """sct_harness for ``target``, static, ``-O2 -std=c99`` and the target's -m flags, in
    the cache (keyed by every source, the flags and the compiler's version)."""
    gen = Path(generated).resolve() if generated is not None else SHIPPED_GENERATED
    gcc = target.tool("gcc")
    srcs = sources(gen)
    flags = [*target.mflags, *LINUX_CFLAGS]
    version = _run([gcc, "--version"]).splitlines()[0]
    harness_srcs = [C_SOURCES / f for f in HARNESS_C if f.endswith(".c")]
    h = _digest(gen, srcs, flags + [version] + [(C_SOURCES / f).read_text() for f in HARNESS_C])
    odir = cache_root() / target.name / h
    exe = odir / "sct_harness"
    objects = {s: odir / (Path(s).stem + ".o") for s in srcs}
    if exe.exists() and all(o.exists() for o in objects.values()):
        return LinuxBuild(target, exe, objects, version)
    odir.mkdir(parents=True, exist_ok=True)
    if progress:
        progress(f"{' '.join([target.triple, *target.mflags])}: building {exe}")

    def cc(src: Path) -> Path:
        obj = odir / (src.stem + ".o")
        tmp = odir / f"{src.stem}.{os.getpid()}.tmp.o"
        _run([gcc, *flags, "-I", str(gen), "-I", str(C_SOURCES), "-c", str(src), "-o", str(tmp)])
        tmp.replace(obj)
        return obj

    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 2) as ex:
        objs = list(ex.map(cc, harness_srcs + [gen / s for s in srcs]))
    tmp = odir / f"sct_harness.{os.getpid()}.tmp"
    _run([gcc, *target.mflags, "-static", *map(str, objs), "-lm", "-o", str(tmp)])
    tmp.replace(exe)
    return LinuxBuild(target, exe, objects, version)


def fused_in_objdump(text: str, fused: re.Pattern, prefixes=("sct_d_", "sct_f_")) -> tuple[int, int]:
    """(fused multiply-add instructions, all instructions) of the symbols named
    ``prefixes*`` in ``objdump -d`` output (any ISA: address, encoding, mnemonic by tabs)."""
    n_fused = n_all = 0
    inside = False
    for line in text.splitlines():
        m = _FUNC_HEAD.match(line)
        if m:
            inside = m.group(2).startswith(prefixes)
            continue
        if not inside:
            continue
        parts = line.split("\t")
        if len(parts) < 3 or not parts[0].strip().endswith(":"):
            continue
        mnem = parts[2].split()[0] if parts[2].split() else ""
        if not mnem or mnem.startswith("."):
            continue
        n_all += 1
        n_fused += bool(fused.match(mnem))
    return n_fused, n_all


def fused_count(build: LinuxBuild) -> tuple[int, int]:
    """(fused multiply-add, all) instructions of the generated code in the linked harness."""
    return fused_in_objdump(_run([build.target.tool("objdump"), "-d", str(build.exe)]), build.target.fused)


def library_flash(build: LinuxBuild, prefix: str) -> int:
    """text + data (``size``) of the library objects of one precision (``sct_d_`` or ``sct_f_``)."""
    size = build.target.tool("size")
    objs = [str(o) for s, o in sorted(build.objects.items()) if s.startswith(prefix)]
    out = _run([size, *objs]).strip().splitlines()[1:]
    return sum(int(r.split()[0]) + int(r.split()[1]) for r in out)


def build_armhf_harness(generated: str | Path | None = None, progress=None) -> Path:
    """The armhf sct_harness (the Linux table's arm-linux-gnueabihf row)."""
    return build_linux_harness(ARMHF, generated, progress).exe


def have_linux_qemu() -> bool:
    return ARMHF.available()


def fused_count_armhf(exe: Path) -> int:
    objdump = ARMHF.tool("objdump")
    dis = parse_objdump(_run([objdump, "-d", str(exe)]))
    return sum(d.fused for s, d in dis.items() if s.startswith(("sct_d_", "sct_f_")))


def qemu_command(exe: Path) -> list[str]:
    return [ARMHF.qemu_path(), str(exe)]
