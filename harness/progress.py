"""Progress messages of the commands: one line each on stderr, flushed at once, so that a
user sees what a long command is doing while its results go to stdout."""

from __future__ import annotations

import sys
from collections.abc import Callable

Progress = Callable[[str], None]


def progress(msg: str) -> None:
    """Print ``msg`` as one progress line on stderr."""
    print(msg, file=sys.stderr, flush=True)


def reporter(quiet: bool) -> Progress | None:
    """``progress``, or None (no messages) when the user asked for ``--quiet``."""
    return None if quiet else progress
