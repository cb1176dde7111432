"""What ``sc-teleop bench`` finds on the machine: Pinocchio's and Eigen's headers, the CPU
and what -march=native means there, the compilers and the library versions of the report."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import re
import subprocess
from pathlib import Path

import casadi
import numpy as np

#: Eigen's headers: Debian's libeigen3-dev, or the cmeel-eigen wheel (the test extra)
EIGEN_DIRS = (Path("/usr/include/eigen3"),)
EIGEN_INSTALL = "pip install cmeel-eigen (or apt-get install libeigen3-dev)"


class BenchError(RuntimeError):
    pass


def pinocchio_prefix() -> Path:
    """The cmeel prefix of the `pin` wheel: include/pinocchio, lib/libpinocchio_default.so."""
    candidates: list[Path] = []
    try:
        import cmeel  # noqa: F401, PLC0415 (optional: the pip wheels' prefix)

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
    candidates: list[Path] = []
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
        found = [re.search(rf"#define EIGEN_{k}_VERSION (\d+)", text) for k in ("WORLD", "MAJOR", "MINOR")]
        return ".".join(m.group(1) if m else "?" for m in found)
    except (OSError, AttributeError, BenchError):
        return "?"


def loadavg() -> str:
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
        found = re.search(r"^\s+-march=\s+(\S+)", out, re.M)
        march = found.group(1) if found else "?"
    except (OSError, AttributeError):
        pass
    return f"{cpu} ({ncpu} logical CPUs{''.join(', ' + x for x in simd)}; -march=native is {march})"


def machine_info(eigen: Path) -> dict[str, str]:
    """The report's header lines: date, CPU, compilers, versions."""
    def first_line(cmd: list[str]) -> str:
        try:
            return subprocess.run(cmd, capture_output=True, text=True).stdout.splitlines()[0].strip()
        except (OSError, IndexError):
            return "?"

    try:
        import pinocchio  # noqa: PLC0415 (optional dependency)

        pin_version = str(getattr(pinocchio, "__version__", "?"))
    except ImportError:
        pin_version = "?"
    return {
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": cpu_info(),
        "cc": first_line([os.environ.get("CC", "cc"), "--version"]),
        "cxx": first_line([os.environ.get("CXX", "c++"), "--version"]),
        "versions": (f"Python {platform.python_version()}, CasADi {getattr(casadi, '__version__', '?')}, numpy {np.__version__}, "
                     f"Pinocchio {pin_version}, Eigen {_eigen_version(eigen)} ({eigen})"),
    }


