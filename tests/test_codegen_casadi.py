"""The emitter parses CasADi's C text, so it runs only with the CasADi releases it is tested
with (codegen.CASADI_TESTED): another release is refused in one line before any C is written,
and the package's dependency bound admits exactly the tested releases."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import casadi as ca
import pytest

from sc_teleop.codegen import CASADI_TESTED
from sc_teleop.codegen.emit import UntestedCasadi, check_casadi, emit
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.errors import UsageError

REPO = Path(__file__).resolve().parents[1]


def test_installed_casadi_is_a_tested_release():
    check_casadi()
    assert ".".join(ca.__version__.split(".")[:2]) in CASADI_TESTED


@pytest.mark.parametrize("version", ["3.9.0", "3.7.2", "4.0.0", "3.80.1"])
def test_untested_release_is_refused_before_anything_is_written(version, monkeypatch, tmp_path):
    with pytest.raises(UntestedCasadi, match=rf"casadi {version} is not a release the emitter is tested with"):
        check_casadi(version)
    assert issubclass(UntestedCasadi, UsageError)
    monkeypatch.setattr(ca, "__version__", version)
    with pytest.raises(UntestedCasadi):
        emit(load_model(), tmp_path / "g")
    assert not (tmp_path / "g").exists()


def test_untested_release_is_one_line_and_exit_2_on_the_command_line(tmp_path):
    code = ("import sys, casadi; casadi.__version__ = '3.9.0'; from sc_teleop.harness.cli import main; "
            f"sys.exit(main(['generate', '--out', {str(tmp_path / 'g')!r}, '--quiet']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().count("\n") == 0 and "casadi 3.9.0 is not a release the emitter is tested with" in r.stderr


def test_dependency_bound_admits_exactly_the_tested_releases():
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    (casadi,) = [d for d in deps if d.startswith("casadi")]
    low, high = CASADI_TESTED[0], CASADI_TESTED[-1].split(".")
    assert casadi == f"casadi>={low},<{high[0]}.{int(high[1]) + 1}", casadi
