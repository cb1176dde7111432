"""The Cortex-M4F analysis of the generated float library (bare metal, arm-none-eabi).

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

import os
import re
import subprocess
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from sc_teleop.harness.paths import SHIPPED_GENERATED, cache_root
from sc_teleop.harness.targets.binutils import (
    Disasm,
    defined_symbols,
    parse_objdump,
    parse_size,
    parse_su,
    stack_chain,
    su_entry,
    undefined_symbols,
)
from sc_teleop.harness.targets.tools import M4_TRIPLE, CrossError, digest, function_names, run, sources, tool

M4_CPU = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
#: -std=c99 (not gnu99) also means -ffp-contract=off: no fused multiply-add is formed,
#: so the M4 and the armhf code round like the x86-64 build (checked: FUSED count)
M4_COMMON = ["-std=c99", "-ffreestanding", "-ffunction-sections", "-fdata-sections", "-fstack-usage",
             "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wdouble-promotion", "-Wfloat-conversion"]
OPT_LEVELS = ("-O2", "-Os")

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

Progress = Callable[[str], None]


def is_double_helper(sym: str) -> bool:
    return bool(_DOUBLE_HELPER.match(sym))


def is_double_math(sym: str) -> bool:
    if sym in DOUBLE_MATH:
        return True
    # newlib's internals of the double functions: __ieee754_sqrt, __kernel_sin (not ...f)
    return sym.startswith(("__ieee754_", "__kernel_")) and not sym.endswith("f")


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
    worst_chain: list[str]
    stack_qualifiers: set[str]
    math_calls: list[str]        # single-precision libm functions called
    double_helpers: list[str]
    double_math: list[str]
    forbidden: list[str]
    other_calls: list[str]
    fused: int
    f64: int
    linked_double: list[str]     # double helpers / double math in the linked closure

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
    flags: list[str]
    opts: list[str]
    functions: list[FnReport]
    api_undefined: list[str]
    api_isfinite_calls: list[str]
    api_double: list[str]
    info_flash: int
    library_flash: dict[str, int]  # opt -> text+data of all float objects + sct_info.o
    problems: list[str]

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



@dataclass
class _Binutils:
    gcc: str
    objdump: str
    nm: str
    size: str


@dataclass
class _Objects:
    """The float sources of one optimization level compiled alone, and what the analysis of
    every function shares: the wrapper file's disassembly and the stack usage of all."""

    opt: str
    tools: _Binutils
    objs: dict[str, Path]          # source -> object
    link_dir: Path                 # the gc-sections links of this set of objects
    su: dict[str, tuple[int, str]]
    api_dis: dict[str, Disasm]


def _toolchain() -> tuple[_Binutils, str]:
    """The arm-none-eabi programs and the compiler's version line."""
    tools = _Binutils(*(tool(M4_TRIPLE, t) for t in ("gcc", "objdump", "nm", "size")))
    return tools, run([tools.gcc, "--version"]).splitlines()[0]


def _compile(gen: Path, tools: _Binutils, opt: str, srcs: list[str], version: str, jobs: int,
             progress: Progress | None) -> _Objects:
    """Every float source compiled alone at ``opt``; objects are cached by (flags, compiler,
    header, source) and the links by all objects."""
    flags = M4_CPU + [opt] + M4_COMMON
    cdir = cache_root() / "embedded" / f"cortex-m4{opt}-{digest(gen, ['sc_teleop.h'], flags + [version])}"
    odir = cdir / f"link-{digest(gen, srcs, [])}"
    odir.mkdir(parents=True, exist_ok=True)

    def compile_one(src: str) -> Path:
        stem = f"{src[:-2]}.{digest(gen, [src], [])[:12]}"
        obj, su_file = cdir / (stem + ".o"), cdir / (stem + ".su")
        if not (obj.exists() and su_file.exists()):
            tmp = cdir / f"tmp-{os.getpid()}-{stem}"
            run([tools.gcc, *flags, "-I", str(gen), "-c", str(gen / src), "-o", str(tmp) + ".o"], cwd=cdir)
            Path(str(tmp) + ".su").replace(su_file)
            Path(str(tmp) + ".o").replace(obj)
        return obj

    if progress:
        progress(f"cortex-m4 {opt}: compiling {len(srcs)} float sources in {odir}")
    with ThreadPoolExecutor(max_workers=jobs) as ex:
        objs = dict(zip(srcs, ex.map(compile_one, srcs), strict=True))
    su: dict[str, tuple[int, str]] = {}
    for src in srcs:
        su.update(parse_su(objs[src].with_suffix(".su")))
    api_dis = parse_objdump(run([tools.objdump, "-dr", str(objs["sct_f_api.c"])]))
    return _Objects(opt, tools, objs, odir, su, api_dis)


def _flash(tools: _Binutils, obj: Path) -> int:
    return sum(parse_size(run([tools.size, str(obj)]))[:2])


def _external_callees(wrapper: str, graph: dict[str, set[str]], local: set[str]) -> set[str]:
    """The callees outside ``local`` reachable from the wrapper through ``local``."""
    ext, todo, seen = set(), [wrapper], {wrapper}
    while todo:
        f = todo.pop()
        for g in graph.get(f, ()):
            if g not in local:
                ext.add(g)
            elif g not in seen:
                seen.add(g)
                todo.append(g)
    return ext


def _analyse(b: _Objects, names: list[str], name: str) -> FnReport:
    """One function at one level: instructions, flash (object and gc-sections link), the
    stack of its worst call chain, the calls it makes (module docstring)."""
    t, objs, api_dis, su = b.tools, b.objs, b.api_dis, b.su
    obj = objs[f"sct_f_{name}.c"]
    dis = parse_objdump(run([t.objdump, "-dr", str(obj)]))
    undef = undefined_symbols(t.nm, obj)
    text, data, bss = parse_size(run([t.size, str(obj)]))
    raw, wrapper = f"sct_f_{name}_raw", f"sct_f_{name}"
    bodies = sorted(s for s in dis if re.fullmatch(rf"sct_f_{re.escape(name)}_f0(\..+)?", s))
    body = max(bodies, key=lambda s: dis[s].insns) if bodies else raw
    if raw not in dis or wrapper not in api_dis:
        raise CrossError(f"cortex-m4 {b.opt}: {raw} or {wrapper} not found in the disassembly")
    # the linked closure: wrapper as the entry, unreferenced sections collected
    elf = b.link_dir / f"{name}.elf"
    if not elf.exists():
        run([t.gcc, *M4_CPU, b.opt, "--specs=nano.specs", "-nostartfiles", "-Wl,--gc-sections",
             f"-Wl,-e,{wrapper}", f"-Wl,-Map,{b.link_dir / (name + '.map')}", str(objs["sct_f_api.c"]),
             *(str(objs[f'sct_f_{n}.c']) for n in names), "-lm", "-o", str(elf)], cwd=b.link_dir)
    ltext, ldata, lbss = parse_size(run([t.size, str(elf)]))
    linked_syms = defined_symbols(t.nm, elf)
    linked = parse_objdump(run([t.objdump, "-d", str(elf)]), linked=True)
    # call graph: generated code from the relocations, libm from the linked image
    graph = {s: d.calls | d.tail_calls for s, d in linked.items()}
    for s, d in list(dis.items()) + list(api_dis.items()):
        graph[s] = d.calls | d.tail_calls
    frames = {s: d.frame for s, d in linked.items()}
    for s in list(dis) + list(api_dis):
        entry = su_entry(su, s)
        if entry is not None:
            frames[s] = entry[0]
    worst, chain = stack_chain(wrapper, frames, graph)
    local = set(dis) | set(api_dis)       # the generated code (static helpers included)
    call, _ = stack_chain(wrapper, frames, {s: {g for g in graph.get(s, ()) if g in local} for s in local})
    quals = {e[1] for e in (su_entry(su, s) for s in [wrapper, raw, body]) if e is not None}
    ext = _external_callees(wrapper, graph, local) | {s for s in undef if not s.startswith("sct_f_")}
    return FnReport(
        name=name, opt=b.opt, body_symbol=body, body_insns=dis[body].insns,
        raw_insns=dis[raw].insns if body != raw else 0, wrapper_insns=api_dis[wrapper].insns,
        obj_text=text, obj_data=data, obj_bss=bss, linked_text=ltext, linked_data=ldata, linked_bss=lbss,
        stack_body=frames.get(body, 0), stack_wrapper=frames.get(wrapper, 0),
        stack_call=call, stack_worst=worst, worst_chain=chain, stack_qualifiers=quals,
        math_calls=sorted(s for s in ext if s in SINGLE_MATH),
        double_helpers=sorted(s for s in ext if is_double_helper(s)),
        double_math=sorted(s for s in ext if is_double_math(s)),
        forbidden=sorted(s for s in ext | linked_syms if s in FORBIDDEN),
        other_calls=sorted(s for s in ext if s not in SINGLE_MATH and not is_double_helper(s)
                           and not is_double_math(s) and s not in FORBIDDEN),
        fused=sum(d.fused for d in dis.values()) + api_dis[wrapper].fused,
        f64=sum(d.f64 for d in dis.values()) + api_dis[wrapper].f64,
        linked_double=sorted(s for s in linked_syms if is_double_helper(s) or is_double_math(s)),
    )


def _problems(r: FnReport) -> list[str]:
    """What a function's report shows that the float library must not have."""
    out = []
    if r.double_helpers:
        out.append(f"{r.opt} {r.name}: double-precision helpers {', '.join(r.double_helpers)}")
    if r.double_math:
        out.append(f"{r.opt} {r.name}: double math calls {', '.join(r.double_math)}")
    if r.f64:
        out.append(f"{r.opt} {r.name}: {r.f64} double-precision (.f64) instructions")
    if r.forbidden:
        out.append(f"{r.opt} {r.name}: allocation/stdio/exit symbols {', '.join(r.forbidden)}")
    if r.linked_double:
        out.append(f"{r.opt} {r.name}: the linked closure (with newlib libm) contains {', '.join(r.linked_double)}")
    if r.stack_qualifiers - {"static"}:
        out.append(f"{r.opt} {r.name}: stack usage not static ({', '.join(sorted(r.stack_qualifiers))})")
    return out


def _float_sources(gen: Path, names: list[str]) -> list[str]:
    srcs = [s for s in sources(gen) if s.startswith("sct_f_") or not s.startswith("sct_d_")]
    missing = [f"sct_f_{n}.c" for n in names if f"sct_f_{n}.c" not in srcs] + \
        ([] if "sct_f_api.c" in srcs else ["sct_f_api.c"])
    if missing:
        raise CrossError(f"{gen}: missing float sources {', '.join(missing)}")
    return srcs


def float_objects(generated: str | Path | None = None, opt: str = OPT_LEVELS[0],
                  jobs: int | None = None) -> dict[str, Path]:
    """Source -> object of every float source of ``generated`` (default: the shipped
    generated/) compiled alone at ``opt`` with the flight flags: the objects build_m4
    analyses, from the same cache."""
    gen = Path(generated).resolve() if generated is not None else SHIPPED_GENERATED
    tools, version = _toolchain()
    srcs = _float_sources(gen, function_names(gen))
    return _compile(gen, tools, opt, srcs, version, jobs or os.cpu_count() or 2, None).objs


def build_m4(generated: str | Path | None = None, opts: tuple[str, ...] | list[str] = OPT_LEVELS,
             jobs: int | None = None, progress: Progress | None = None) -> M4Report:
    """The Cortex-M4F analysis of the float library of ``generated`` (default: the shipped
    generated/) at each level of ``opts`` (module docstring)."""
    gen = Path(generated).resolve() if generated is not None else SHIPPED_GENERATED
    tools, version = _toolchain()
    names = function_names(gen)
    srcs = _float_sources(gen, names)
    jobs = jobs or os.cpu_count() or 2
    problems: list[str] = []
    reports: list[FnReport] = []
    lib_flash: dict[str, int] = {}
    api_undef: set[str] = set()
    info_flash = 0
    for opt in opts:
        b = _compile(gen, tools, opt, srcs, version, jobs, progress)
        api_undef |= {s for s in undefined_symbols(tools.nm, b.objs["sct_f_api.c"]) if not s.startswith("sct_f_")}
        lib_flash[opt] = sum(_flash(tools, o) for o in b.objs.values())
        if "sct_info.c" in b.objs:
            info_flash = _flash(tools, b.objs["sct_info.c"])
        if progress:
            progress(f"cortex-m4 {opt}: analysing {len(names)} functions (objdump, nm, size, .su, gc-sections link)")
        with ThreadPoolExecutor(max_workers=jobs) as ex:
            rs = list(ex.map(lambda name, b=b: _analyse(b, names, name), names))
        for r in rs:
            problems += _problems(r)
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
