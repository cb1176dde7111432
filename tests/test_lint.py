"""The code passes the linter configured in pyproject.toml ([tool.ruff])."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import require

REPO = Path(__file__).resolve().parents[1]
#: the project's Python: a venv made inside the checkout (as the README's quick start does) is not
TARGETS = ["__init__.py", "symbolic", "codegen", "harness", "tests"]


def test_ruff_finds_nothing():
    require("ruff")
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", *TARGETS], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
