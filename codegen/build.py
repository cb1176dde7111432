"""Build the harness (and the generated library it links) with CMake, out of tree."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HARNESS_SRC = ROOT / "harness"
GENERATED = ROOT / "generated"
BUILD_ROOT = ROOT / "build"


class BuildError(RuntimeError):
    pass


def build_dir(sanitize: bool = False, generated: str | Path | None = None) -> Path:
    name = "harness-asan" if sanitize else "harness"
    if generated is not None and Path(generated).resolve() != GENERATED.resolve():
        import hashlib

        name += "-" + hashlib.sha1(str(Path(generated).resolve()).encode()).hexdigest()[:8]
    return BUILD_ROOT / name


def harness_path(sanitize: bool = False, generated: str | Path | None = None) -> Path:
    return build_dir(sanitize, generated) / "sct_harness"


def build(sanitize: bool = False, generated: str | Path | None = None, quiet: bool = True,
          jobs: int | None = None) -> Path:
    """Configure and build ``sct_harness`` against ``generated`` (default: generated/)."""
    if shutil.which("cmake") is None:
        raise BuildError("cmake not found on PATH")
    gen = Path(generated).resolve() if generated is not None else GENERATED
    if not (gen / "CMakeLists.txt").exists():
        raise BuildError(f"{gen}: no generated sources (run `sc-teleop generate` first)")
    bdir = build_dir(sanitize, generated)
    cfg = [
        "cmake", "-S", str(HARNESS_SRC), "-B", str(bdir),
        f"-DCMAKE_BUILD_TYPE={'RelWithDebInfo' if sanitize else 'Release'}",
        f"-DSCT_SANITIZE={'ON' if sanitize else 'OFF'}",
        f"-DSCT_GENERATED_DIR={gen}",
    ]
    jobs = jobs or os.cpu_count() or 2
    for cmd in (cfg, ["cmake", "--build", str(bdir), "-j", str(jobs)]):
        r = subprocess.run(cmd, capture_output=quiet, text=True)
        if r.returncode != 0:
            detail = (r.stdout or "")[-3000:] + (r.stderr or "")[-3000:] if quiet else ""
            raise BuildError(f"{' '.join(cmd[:3])} failed (exit {r.returncode})\n{detail}")
    exe = bdir / "sct_harness"
    if not exe.exists():
        raise BuildError(f"{exe} was not produced")
    return exe


def needs_build(sanitize: bool = False, generated: str | Path | None = None) -> bool:
    exe = harness_path(sanitize, generated)
    if not exe.exists():
        return True
    gen = Path(generated) if generated is not None else GENERATED
    newest = max(p.stat().st_mtime for p in list(gen.iterdir()) + list(HARNESS_SRC.glob("*.[ch]")) if p.is_file())
    return newest > exe.stat().st_mtime


def ensure_built(sanitize: bool = False, generated: str | Path | None = None) -> Path:
    if needs_build(sanitize, generated):
        print(f"building {harness_path(sanitize, generated)} ...", file=sys.stderr)
        return build(sanitize, generated)
    return harness_path(sanitize, generated)
