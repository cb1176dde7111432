"""The cross toolchains' programs and the generated folder as the cross builds take it:
finding a program on PATH (with the Debian packages that provide it), running it, the
generated sources (``sources.txt``), the function table's order (harness.header) and the
cache key of a set of generated files."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from sc_teleop.harness import process
from sc_teleop.harness.header import read_header
from sc_teleop.symbolic.errors import UsageError

#: the bare-metal Arm toolchain (the Cortex-M4F analysis and the firmware)
M4_TRIPLE = "arm-none-eabi"
APT_M4 = "gcc-arm-none-eabi libnewlib-arm-none-eabi"


class CrossError(UsageError, RuntimeError):
    """A cross build or run that cannot be made with the tools here (a missing compiler or
    emulator, a failed build): one line and exit 2 on the command line."""


def find(program: str, apt: str) -> str:
    """The path of ``program``; CrossError naming the Debian packages ``apt`` without it."""
    path = shutil.which(program)
    if path is None:
        raise CrossError(f"{program} not found on PATH (Debian: apt-get install {apt})")
    return path


def tool(triple: str, name: str, apt: str = APT_M4) -> str:
    """The path of ``<triple>-<name>`` (gcc, objdump, nm, size)."""
    return find(f"{triple}-{name}", apt)


def have_m4() -> bool:
    return all(shutil.which(f"{M4_TRIPLE}-{t}") for t in ("gcc", "objdump", "nm", "size"))


def run(cmd: list[str], cwd: Path | None = None) -> str:
    """The standard output of a toolchain program; CrossError when it fails."""
    return process.run(cmd, CrossError, cwd=cwd)


# --- the generated folder ---------------------------------------------------------------

def function_names(generated: Path) -> list[str]:
    """Function names in table order, from the header (``#define SCT_FN_<NAME> <i>``)."""
    names = read_header(generated).functions
    if not names:
        raise CrossError(f"{generated}/sc_teleop.h: no SCT_FN_<name> definitions")
    return list(names)


def sources(generated: Path) -> list[str]:
    listing = generated / "sources.txt"
    if not listing.exists():
        raise CrossError(f"{generated}: no sources.txt (run `sc-teleop generate`)")
    return [ln.strip() for ln in listing.read_text().splitlines() if ln.strip() and not ln.startswith("#")]


def digest(generated: Path, files: list[str], extra: list[str]) -> str:
    """A cache key of ``files`` of the generated folder (names and contents) and ``extra``."""
    h = hashlib.sha256("\0".join(extra).encode())
    for f in sorted(files):
        h.update(f.encode() + b"\0" + (generated / f).read_bytes())
    return h.hexdigest()[:16]
