"""Running the external programs of the harness's builds and measurements (compilers,
binutils, emulators, the benchmark programs): the one helper that turns a failure into the
caller's error type with the command and the tail of its output."""

from __future__ import annotations

import subprocess
from pathlib import Path

#: characters of the failed program's output kept in the error message
TAIL = 4000


def run(cmd: list[str], error: type[Exception], *, what: str | None = None, cwd: Path | None = None,
        timeout: float | None = None) -> str:
    """The standard output of ``cmd``; ``error(message)`` when it exits nonzero or does not
    finish within ``timeout`` s. The message names ``what`` (default: the program) and the
    command's first arguments."""
    name = Path(cmd[0]).name
    shown = " ".join([name, *cmd[1:4]]) + (" ..." if len(cmd) > 4 else "")
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise error(f"{what or name} did not finish within {timeout} s: {shown}") from None
    if r.returncode != 0:
        raise error(f"{what or name} failed (exit {r.returncode}): {shown}\n{(r.stdout + r.stderr)[-TAIL:]}")
    return r.stdout
