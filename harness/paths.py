"""Where sc-teleop reads its own files and where it writes: the one place for paths.

Read (package data of ``sc_teleop``, found with importlib.resources, so a checkout and an
installed wheel look the same):

* ``SHIPPED_GENERATED``: the emitted C of the default model (``generated/``);
* ``C_SOURCES``: the harness's C (``harness/c/``: sct_harness, sct_shared, sct_loop, teleop_loop);
* ``BENCH_SOURCES``: the benchmark's C and C++ (``harness/bench/``);
* ``CONSOLE_SOURCES``: the operator console's page and its C entry points (``harness/console/``).

Written, never into the package:

* ``out_dir(sub)``: command outputs, ``./out/<sub>`` of the current folder unless the user
  names a folder;
* ``cache_dir(kind)``: build folders, under ``$SC_TELEOP_CACHE`` (default
  ``$XDG_CACHE_HOME/sc-teleop``, else ``~/.cache/sc-teleop``), one folder per build keyed
  by the hash of what it is built from, so a build is reused until its sources change;
  ``prune`` keeps the newest few of each kind.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from importlib import resources
from pathlib import Path

PACKAGE = Path(str(resources.files("sc_teleop"))).resolve()
SHIPPED_GENERATED = PACKAGE / "generated"
C_SOURCES = PACKAGE / "harness" / "c"
BENCH_SOURCES = PACKAGE / "harness" / "bench"
CONSOLE_SOURCES = PACKAGE / "harness" / "console"

#: environment variable naming the build cache folder
CACHE_ENV = "SC_TELEOP_CACHE"
#: build folders kept per kind (harness, shared library, cross targets ...)
CACHE_KEEP = 6


def out_dir(sub: str, given: str | Path | None = None) -> Path:
    """``given`` if the user named a folder, else ``./out/<sub>`` of the current folder."""
    return Path(given) if given is not None else Path.cwd() / "out" / sub


def cache_root() -> Path:
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser().resolve()      # absolute: builds run in other folders
    xdg = os.environ.get("XDG_CACHE_HOME")
    return ((Path(xdg) if xdg else Path.home() / ".cache") / "sc-teleop").resolve()


def tree_hash(*parts: str | bytes | Path) -> str:
    """sha256 over text, bytes, files and folders (file names and contents, sorted)."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, Path):
            files = sorted(p for p in part.rglob("*") if p.is_file()) if part.is_dir() else [part]
            for f in files:
                h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
        else:
            h.update((part.encode() if isinstance(part, str) else part) + b"\0")
    return h.hexdigest()


def cache_dir(kind: str, key: str) -> Path:
    """The build folder of ``kind`` for sources hashing to ``key`` (not created)."""
    return cache_root() / kind / key[:16]


def prune(kind: str, keep: int = CACHE_KEEP) -> None:
    """Remove all but the ``keep`` most recently used build folders of ``kind``."""
    base = cache_root() / kind
    if not base.is_dir():
        return
    dirs = sorted((d for d in base.iterdir() if d.is_dir()), key=lambda d: d.stat().st_mtime, reverse=True)
    for d in dirs[keep:]:
        shutil.rmtree(d, ignore_errors=True)


def report_path(name: str, given: str | Path | None = None) -> Path:
    """A report file: ``given``, else ``./out/reports/<name>`` of the current folder."""
    return Path(given) if given is not None else out_dir("reports") / name
