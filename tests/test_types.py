"""The package passes the type checker configured in pyproject.toml ([tool.mypy]): every
definition typed, strict on symbolic/, codegen/ and the public API.

The repository is the package (its root is ``sc_teleop``), so mypy reads it through a
folder holding one link, ``sc_teleop`` -> the checkout, as an installed copy would be laid out."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import require

REPO = Path(__file__).resolve().parents[1]
#: the package's modules mypy checks: the root and its three rooms (not tests/, not generated/)
TARGETS = ["-m", "sc_teleop", "-p", "sc_teleop.symbolic", "-p", "sc_teleop.codegen", "-p", "sc_teleop.harness"]


@pytest.fixture(scope="module")
def package_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("typed")
    (root / "sc_teleop").symlink_to(REPO, target_is_directory=True)
    return root


def test_py_typed_marker_ships():
    assert (REPO / "py.typed").is_file()
    assert '"py.typed"' in (REPO / "pyproject.toml").read_text()


def test_mypy_finds_nothing(package_root):
    require("mypy")
    r = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(REPO / "pyproject.toml"),
                        "--no-incremental", "--cache-dir", str(package_root / ".mypy_cache"), *TARGETS],
                       cwd=package_root, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:]
