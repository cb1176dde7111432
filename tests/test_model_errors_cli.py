"""Model-file validation errors come out cleanly through ``generate``,
``compare`` and ``reproduce`` too (not only ``info``, tests/test_model_file.py): exit status 2,
exactly one stderr line ``sc-teleop: error: <file>: <field>: ...``, no traceback, nothing on
stdout and no output folder written.

The malformed files are a representative subset of tests/test_model_file.py's cases (one per
family: missing field, missing section, shape, mass, inertia, joint count, unknown key and
section, wrong type, angle, non-finite, TOML syntax, encoding, missing file), made by the
same text edits of the shipped model."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import cli_in_process
from test_model_file import TEXT, edit, five_joints, six_joints

REPO = Path(__file__).resolve().parents[1]
MISSING = object()

CASES = {
    "missing-links3.mass": (lambda t: edit(t, ("links", 3), "mass"), "links[3].mass"),
    "missing-section-base": (lambda t: t.replace("[base]", "[basis]", 1), "basis"),
    "vector-length-2-c0": (lambda t: edit(t, "base", "centroid_to_joint1", "[2.0, 0.0]"), "base.centroid_to_joint1"),
    "negative-mass-base": (lambda t: edit(t, "base", "mass", "-2469.0"), "base.mass"),
    "inertia-triangle-inequality": (lambda t: edit(t, ("links", 1), "inertia", "[0.1, 0.1, 0.5]"), "links[1].inertia"),
    "inertia-not-symmetric": (lambda t: edit(t, ("links", 2), "inertia",
                                             "[[0.1, 0.01, 0.0], [0.0, 1.315, 0.0], [0.0, 0.0, 1.315]]"),
                              "links[2].inertia"),
    "five-joints": (five_joints, "links"),
    "unknown-key-links6": (lambda t: edit(t, ("links", 6), "colour", '"red"'), "links[6].colour"),
    "string-mass": (lambda t: edit(t, ("links", 2), "mass", '"20.0"'), "links[2].mass"),
    "bad-angle-string": (lambda t: edit(t, ("links", 3), "joint_rpy", '["-pi/2x", 0.0, 0.0]'), "links[3].joint_rpy[0]"),
    "nan-in-inertia": (lambda t: edit(t, ("links", 7), "inertia", "[0.9652, nan, 0.185]"), "links[7].inertia[1]"),
    "unsupported-joint-type": (lambda t: edit(t, ("links", 2), "joint_type", '"prismatic"'), "links[2].joint_type"),
    "bad-toml-syntax": (lambda t: edit(t, "base", "mass", "= 2469.0"), "(toml)"),
    "non-utf8-bytes": (lambda t: t.encode("utf-8").replace(b"# sc-teleop", b"# sc-teleop \xff\xfe", 1), "(file)"),
    "missing-file": (MISSING, "(file)"),
}


def _command(cmd: str, model: Path, out: Path) -> list[str]:
    if cmd == "generate":
        return ["generate", "--model", str(model), "--out", str(out)]
    if cmd == "compare":
        return ["compare", "--model", str(model), "--generated", str(out), "--samples", "10"]
    return ["reproduce", "--model", str(model), "--out", str(out)]


COMMANDS = ("generate", "compare", "reproduce")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Every case through every command (in this process: conftest.cli_in_process; the real
    process runs below and in tests/test_model_file.py)."""
    folder = tmp_path_factory.mktemp("bad_models_cli")
    out = {}
    for cid, (make, _) in CASES.items():
        path = folder / f"{cid}.toml"
        if make is not MISSING:
            data = make(TEXT)
            assert data != TEXT, cid
            (path.write_text(data, encoding="utf-8") if isinstance(data, str) else path.write_bytes(data))
        for cmd in COMMANDS:
            dest = folder / f"out-{cid}-{cmd}"
            out[cid, cmd] = (path, dest, cli_in_process(*_command(cmd, path, dest)))
    return out


def test_enough_cases():
    assert len(CASES) >= 8


@pytest.mark.parametrize("cmd", COMMANDS)
@pytest.mark.parametrize("case", list(CASES))
def test_model_error_is_one_line_exit_2(results, case, cmd):
    path, out, r = results[case, cmd]
    field = CASES[case][1]
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("sc-teleop: error: "), lines[0]
    assert f"{path}: {field}: " in lines[0], lines[0]
    assert r.stdout == ""
    assert not out.exists(), f"{cmd} wrote {out} for an invalid model"


def test_reproduce_rejects_a_valid_six_joint_model_with_one_line(tmp_path):
    path = tmp_path / "six.toml"
    path.write_text(six_joints(TEXT), encoding="utf-8")
    r = subprocess.run([sys.executable, "-m", "sc_teleop.harness.cli", "reproduce", "--model", str(path), "--out",
                        str(tmp_path / "out"), "--quiet"], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert "Traceback" not in r.stderr and r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr[-500:]
