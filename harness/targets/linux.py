"""The Linux targets run under qemu-user (``LINUX_TARGETS``: armhf, aarch64, riscv64,
big-endian powerpc and sparc): static builds of sct_harness with Debian's cross compilers,
cached by every source, the flags and the compiler's version; the fused multiply-add count
of the generated code in the linked image and the flash of each precision's objects."""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from sc_teleop.codegen.batch import BATCH_CFLAGS, SIMD_CFLAGS
from sc_teleop.harness.paths import C_SOURCES, SHIPPED_GENERATED, cache_root
from sc_teleop.harness.targets.binutils import fused_in_objdump, parse_objdump
from sc_teleop.harness.targets.tools import digest, find, run, sources, tool

#: what the armhf sct_harness is built from besides the generated library (the cache key
#: hashes all of them)
HARNESS_C = ("sct_harness.c", "sct_parse.c", "sct_parse.h", "sct_batch_rows.c", "sct_batch_rows.h")

@dataclass(frozen=True)
class LinuxTarget:
    """A Linux ISA the harness is cross built for (static, Debian's cross gcc) and run on
    under qemu-user. ``fused`` matches the fused multiply-add mnemonics of the ISA in
    ``objdump -d``; ``fma_probe`` are the flags that let GCC emit them (to show the count
    can see them: the FPU of the default ``-m`` choice may have none)."""

    name: str                 # the key: "powerpc", "sparc", ...
    triple: str               # GCC triple of Debian's cross compiler
    mflags: tuple[str, ...]   # -m flags of the ABI (e.g. -m32 on the sparc64 compiler)
    qemu: str                 # qemu-user binary
    endianness: str           # "big" or "little"
    isa: str                  # the ISA as the matrix names it
    apt: str                  # Debian packages of the compiler, its libc and qemu
    fused: re.Pattern[str]
    fma_probe: tuple[str, ...] = ()
    why: str = ""             # why this choice of triple/flags (the report's note)

    @property
    def label(self) -> str:
        return f"{self.name} ({self.qemu})"

    def tool(self, name: str) -> str:
        return tool(self.triple, name, self.apt)

    def qemu_path(self) -> str:
        return find(self.qemu, self.apt)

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
    objects: dict[str, Path]  # generated source -> its object
    gcc_version: str


def build_linux_harness(target: LinuxTarget, generated: str | Path | None = None,
                        progress: Callable[[str], None] | None = None,
                        jobs: int | None = None) -> LinuxBuild:
    """sct_harness for ``target``, static, ``-O2 -std=c99`` and the target's -m flags, in
    the cache (keyed by every source, the flags and the compiler's version)."""
    gen = Path(generated).resolve() if generated is not None else SHIPPED_GENERATED
    gcc = target.tool("gcc")
    srcs = sources(gen)
    flags = [*target.mflags, *LINUX_CFLAGS]
    version = run([gcc, "--version"]).splitlines()[0]
    harness_srcs = [C_SOURCES / f for f in HARNESS_C if f.endswith(".c")]
    h = digest(gen, srcs, flags + [*BATCH_CFLAGS, *SIMD_CFLAGS, version] + [(C_SOURCES / f).read_text() for f in HARNESS_C])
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
        own = [*BATCH_CFLAGS, *SIMD_CFLAGS] if src.stem.endswith("_batch") else []    # as the generated Makefile
        run([gcc, *flags, *own, "-I", str(gen), "-I", str(C_SOURCES), "-c", str(src), "-o", str(tmp)])
        tmp.replace(obj)
        return obj

    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 2) as ex:
        objs = list(ex.map(cc, harness_srcs + [gen / s for s in srcs]))
    tmp = odir / f"sct_harness.{os.getpid()}.tmp"
    run([gcc, *target.mflags, "-static", *map(str, objs), "-lm", "-o", str(tmp)])
    tmp.replace(exe)
    return LinuxBuild(target, exe, objects, version)


def fused_count(build: LinuxBuild) -> tuple[int, int]:
    """(fused multiply-add, all) instructions of the generated code in the linked harness."""
    return fused_in_objdump(run([build.target.tool("objdump"), "-d", str(build.exe)]), build.target.fused)


def library_flash(build: LinuxBuild, prefix: str) -> int:
    """text + data (``size``) of the library objects of one precision (``sct_d_`` or ``sct_f_``)."""
    size = build.target.tool("size")
    objs = [str(o) for s, o in sorted(build.objects.items()) if s.startswith(prefix)]
    out = run([size, *objs]).strip().splitlines()[1:]
    return sum(int(r.split()[0]) + int(r.split()[1]) for r in out)


def build_armhf_harness(generated: str | Path | None = None, progress: Callable[[str], None] | None = None) -> Path:
    """The armhf sct_harness (the Linux table's arm-linux-gnueabihf row)."""
    return build_linux_harness(ARMHF, generated, progress).exe


def have_linux_qemu() -> bool:
    return ARMHF.available()


def fused_count_armhf(exe: Path) -> int:
    objdump = ARMHF.tool("objdump")
    dis = parse_objdump(run([objdump, "-d", str(exe)]))
    return sum(d.fused for s, d in dis.items() if s.startswith(("sct_d_", "sct_f_")))


def qemu_command(exe: Path) -> list[str]:
    return [ARMHF.qemu_path(), str(exe)]
