"""The command line: every command registered once (harness.cli.COMMANDS) and imported
only when it runs; every user error one stderr line ``sc-teleop: error: ...`` and exit
status 2, turned into that line in one place (harness.cli.main)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sc_teleop.harness.cli import COMMANDS, main

REPO = Path(__file__).resolve().parents[1]
#: the packages of the command modules that `info` must not load
COMMAND_PACKAGES = ("bench", "targets", "paper", "checks", "console")


def _modules_after(code: str) -> list[str]:
    """The sc_teleop modules a fresh interpreter has loaded after running ``code``."""
    probe = (f"import sys, json\n{code}\n"
             "print(json.dumps(sorted(m for m in sys.modules if m.startswith('sc_teleop'))))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, cwd=REPO)
    assert r.returncode == 0, r.stderr
    return list(json.loads(r.stdout.splitlines()[-1]))


def test_info_loads_no_other_command_module():
    mods = _modules_after("from sc_teleop.harness.cli import main\nassert main(['info']) == 0")
    bad = [m for m in mods if m.split(".")[2:3] and m.split(".")[2] in COMMAND_PACKAGES]
    assert "sc_teleop.harness.cli" in mods and not bad, bad


def test_help_lists_every_command_with_its_help_and_loads_none():
    code = ("from sc_teleop.harness.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit as e:\n    assert e.code == 0\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=REPO)
    text = " ".join(r.stdout.split())
    for c in COMMANDS:
        assert f"{c.name} {c.help}" in text, c.name
    mods = _modules_after(code)
    assert not [m for m in mods if m.split(".")[2:3] and m.split(".")[2] in COMMAND_PACKAGES]


def test_command_help_shows_its_options(capsys):
    with pytest.raises(SystemExit) as e:
        main(["embedded", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "--require-targets" in out and "Cortex-M4F" in out


def test_every_command_module_registers_its_command():
    for c in COMMANDS:
        assert callable(getattr(c.load(), c.register)), c.name


@pytest.mark.parametrize("argv, words", [
    (["compare", "--samples", "0"], "--samples must be at least 1"),
    (["all", "--samples", "0"], "--samples must be at least 1"),
    (["reproduce", "--dt", "0"], "--dt and --t-max must be positive"),
    (["console", "--port", "70000"], "--port must be 0..65535"),
    (["float-accuracy", "--per-bin", "0"], "--per-bin must be at least 1"),
    (["identify", "--signs", "+-"], "--signs: expected patterns of 6"),
    (["identify", "--top", "0"], "--top >= 1"),
    (["bench", "--repeats", "0"], "--repeats must be at least 1"),
    (["robustness", "--samples", "10"], "--samples must be at least 1000"),
    (["embedded", "--samples", "0"], "--samples must be at least 1"),
    (["targets", "--samples", "0"], "--samples must be at least 1"),
    (["build", "--generated", "/nonexistent/generated"], "no such folder"),
])
def test_bad_option_value_is_one_line_exit_2(argv, words, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("sc-teleop: error: ") and words in err[0], err


def test_only_main_turns_errors_into_exit_status():
    """No command module prints its own error line or returns 2 by hand."""
    offenders = []
    for p in sorted((REPO / "harness").rglob("*.py")):
        if p.name == "cli.py" and p.parent.name == "harness":
            continue
        for k, line in enumerate(p.read_text().splitlines(), start=1):
            if "sc-teleop: error" in line or re.search(r"\breturn 2\b", line):
                offenders.append(f"{p.relative_to(REPO)}:{k}")
    assert not offenders, offenders
