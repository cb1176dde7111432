"""Where sc-teleop reads its own files and where it writes: the one place for paths.

Read (package data of ``sc_teleop``, found with importlib.resources, so a checkout and an
installed wheel look the same):

* ``SHIPPED_GENERATED``: the emitted C of the default model (``generated/``);
* ``C_SOURCES``: the harness's C (``harness/c/``: sct_harness, sct_shared, sct_loop, teleop_loop);
* ``BENCH_SOURCES``: the benchmark's C and C++ (``harness/bench/``);
* ``CONSOLE_SOURCES``: the operator console's page and its C entry points (``harness/console/``).

Written, never into the package:

* ``out_dir(sub)``: command outputs, ``./out/<sub>`` of the current folder unless the user
  names a folder; ``output_folder`` and ``output_file`` check (before a command's long
  work) that it can be written, ``write_atomic`` writes a file (codegen.files): a path that
  cannot be written is a one-line ``UsageError``;
* ``cache_dir(kind)``: build folders, under ``$SC_TELEOP_CACHE`` (default
  ``$XDG_CACHE_HOME/sc-teleop``, else ``~/.cache/sc-teleop``), one folder per build keyed
  by the hash of what it is built from, so a build is reused until its sources change;
  ``prune`` keeps the newest few of each kind. ``cached_build`` makes a build folder once
  however many processes ask for it at the same time (``build_lock``: a lock file beside
  the folder, taken while building), and marks it in use by this process (a second lock
  file, held until the process ends) so that ``prune`` in another process leaves it.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

from sc_teleop.codegen.files import check_file, make_folder, write_atomic

PACKAGE = Path(str(resources.files("sc_teleop"))).resolve()
SHIPPED_GENERATED = PACKAGE / "generated"
C_SOURCES = PACKAGE / "harness" / "c"
BENCH_SOURCES = PACKAGE / "harness" / "bench"
CONSOLE_SOURCES = PACKAGE / "harness" / "console"

#: environment variable naming the build cache folder
CACHE_ENV = "SC_TELEOP_CACHE"
#: build folders kept per kind (harness, shared library, cross targets ...)
CACHE_KEEP = 6


__all__ = ["BENCH_SOURCES", "CACHE_ENV", "CACHE_KEEP", "CONSOLE_SOURCES", "C_SOURCES", "PACKAGE",
           "SHIPPED_GENERATED", "build_lock", "cache_dir", "cache_root", "cached_build", "check_file", "in_use",
           "make_folder", "out_dir", "output_file", "output_folder", "prune", "report_path", "tree_hash",
           "write_atomic"]

#: the file a completed build leaves in its folder (cached_build)
BUILT_STAMP = ".sc-teleop-built"


def out_dir(sub: str, given: str | Path | None = None) -> Path:
    """``given`` if the user named a folder, else ``./out/<sub>`` of the current folder."""
    return Path(given) if given is not None else Path.cwd() / "out" / sub


def output_folder(sub: str, given: str | Path | None = None) -> Path:
    """``out_dir(sub, given)``, created and checked to be a folder this process can write
    (a ``UsageError`` naming it otherwise): a command calls it before its long work."""
    return make_folder(out_dir(sub, given))


def output_file(name: str, given: str | Path | None = None) -> Path:
    """``report_path(name, given)``, checked to be a file that can be written (its folder
    made): a command calls it before its long work, and writes it with ``write_atomic``."""
    return check_file(report_path(name, given))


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


def _lock_file(folder: Path, role: str) -> Path:
    """The lock file of ``role`` ("build" or "use") beside ``folder``."""
    return folder.parent / f"{folder.name}.{role}.lock"


def _lock(path: Path, op: int) -> int:
    """An open descriptor of ``path`` holding the flock ``op``. A lock file that ``prune``
    removed while this process waited for it is opened anew (same inode, or retry)."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, op)
        except BaseException:
            os.close(fd)
            raise
        try:
            if os.fstat(fd).st_ino == os.stat(path).st_ino:
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


#: the "use" locks this process holds (folder -> descriptor), until it ends
_IN_USE: dict[Path, int] = {}


def in_use(folder: Path) -> Path:
    """Mark the cache folder ``folder`` in use by this process until it ends (a shared lock
    on its use lock file): ``prune`` in any process leaves it."""
    if folder not in _IN_USE:
        make_folder(folder.parent)          # a cache that cannot be written: one line
        _IN_USE[folder] = _lock(_lock_file(folder, "use"), fcntl.LOCK_SH)
    return folder


@contextmanager
def build_lock(*folders: Path) -> Iterator[None]:
    """Build ``folders`` in the body, one process at a time: an exclusive lock on each
    folder's build lock file (taken in sorted order, so two callers cannot deadlock); the
    folders are in use by this process from here until it ends, so ``prune`` leaves them."""
    fds = []
    try:
        for folder in sorted(folders):
            in_use(folder)
            fds.append(_lock(_lock_file(folder, "build"), fcntl.LOCK_EX))
        yield
    finally:
        for fd in fds:
            os.close(fd)


def cached_build(folder: Path, make: Callable[[], None], force: bool = False) -> Path:
    """``folder``, made by ``make()`` unless an earlier ``make`` completed in it (``force``:
    always). Concurrent callers in any number of processes: one makes it, the others wait
    for it (``build_lock``) and reuse it. The folder is in use by this process from here
    until it ends: ``prune`` leaves it. A ``make`` that raises leaves the folder to be made
    again."""
    in_use(folder)
    folder.mkdir(exist_ok=True)
    stamp = folder / BUILT_STAMP
    if force or not stamp.exists():
        with build_lock(folder):
            if force or not stamp.exists():
                stamp.unlink(missing_ok=True)
                make()
                stamp.touch()
    os.utime(folder)          # most recently used, for prune
    return folder


def prune(kind: str, keep: int = CACHE_KEEP) -> None:
    """Remove all but the ``keep`` most recently used build folders of ``kind``; a folder
    that a process is building or using (``cached_build``) is left."""
    base = cache_root() / kind
    if not base.is_dir():
        return
    dirs = sorted((d for d in base.iterdir() if d.is_dir()), key=lambda d: d.stat().st_mtime, reverse=True)
    for d in dirs[keep:]:
        use = _lock_file(d, "use")
        try:
            fd = _lock(use, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            continue
        try:
            shutil.rmtree(d, ignore_errors=True)
            _lock_file(d, "build").unlink(missing_ok=True)
            use.unlink(missing_ok=True)
        finally:
            os.close(fd)


def report_path(name: str, given: str | Path | None = None) -> Path:
    """A report file: ``given``, else ``./out/reports/<name>`` of the current folder."""
    return Path(given) if given is not None else out_dir("reports") / name
