"""The default start pose and the operator loop's defaults, defined once: a model's start
(each joint's ``start``, else its range midpoint) reaches the generated code as
sct_phi_start, the law parameters (symbolic/laws.py LAW_PARAM) and the control period
(symbolic/defaults.py) as the header's constants; teleop_loop starts from them, and a
Panda build (a joint range that excludes 0.5 rad) runs with no --phi0."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import generated_for

from sc_teleop.harness.build import build
from sc_teleop.harness.console.build import model_data
from sc_teleop.symbolic import ModelError, load_model
from sc_teleop.symbolic.defaults import DEFAULT_DT, ELL_PAPER
from sc_teleop.symbolic.fields import START_WITHOUT_RANGE
from sc_teleop.symbolic.laws import LAW_PARAM

ROOT = Path(__file__).resolve().parent.parent
PANDA = ROOT / "models" / "panda.toml"
GENERATED = ROOT / "generated"
#: Panda joint 4's range (models/panda.toml, URDF <limit>): 0.5 rad lies outside it
PANDA_J4 = (-3.0718, -0.0698)


def _c_array(text: str, name: str) -> list[str]:
    m = re.search(rf"const double {name}\[\w+\] = \{{([^}}]*)\}};", text)
    assert m, f"{name} not in the generated code"
    return [v.strip() for v in m.group(1).split(",")]


def _define(header: str, name: str) -> float:
    m = re.search(rf"^#define {name} (\S+)", header, re.M)
    assert m, f"{name} not in the header"
    return float(m.group(1))


def _rows(stdout: str) -> list[list[str]]:
    return [line.split() for line in stdout.splitlines() if line and not line.startswith("#")]


@pytest.fixture(scope="module")
def panda_loop():
    """(model, teleop_loop) of a Panda build (as tests/test_shipped_models.py makes one)."""
    model = load_model(PANDA)
    return model, build(generated=generated_for(model)).parent / "teleop_loop"


def test_panda_start_is_the_midpoint_of_each_range_and_inside_joint_4s():
    m = load_model(PANDA)
    mid = (m.phi_min + m.phi_max) / 2.0
    assert np.max(np.abs(m.phi_start - mid)) == 0.0
    assert PANDA_J4[0] < m.phi_start[3] < PANDA_J4[1] and not PANDA_J4[0] <= 0.5 <= PANDA_J4[1]


def test_a_joint_without_a_range_starts_at_the_default_angle(tmp_path):
    text = (ROOT / "models" / "rrc7.toml").read_text()
    text = "".join(ln for ln in text.splitlines(keepends=True) if not ln.startswith(("angle_range =", "start =")))
    (tmp_path / "free.toml").write_text(text)
    m = load_model(tmp_path / "free.toml")
    assert m.phi_start.tolist() == [START_WITHOUT_RANGE] * m.n


@pytest.mark.parametrize("value, why", [
    ("7.0", "start angle 7.0 is outside the joint's range"),
    ('"pi/0"', "division by zero"),
    ("[0.5]", "expected a number"),
])
def test_a_bad_start_is_a_one_line_model_error_naming_the_link(tmp_path, value, why):
    text = (ROOT / "models" / "rrc7.toml").read_text()
    parts = text.split("start = 0.5\n")
    assert len(parts) == 8                             # one start per link
    sep = "start = 0.5\n"
    (tmp_path / "bad.toml").write_text(sep.join(parts[:4]) + f"start = {value}\n" + sep.join(parts[4:]))
    with pytest.raises(ModelError) as e:
        load_model(tmp_path / "bad.toml")
    msg = str(e.value)
    assert "\n" not in msg and "links[4].start" in msg and why in msg, msg


def test_the_generated_code_carries_the_start_the_params_and_the_period():
    model = load_model()
    info = (GENERATED / "sct_info.c").read_text()
    header = (GENERATED / "sc_teleop.h").read_text()
    start = np.array([float(v) for v in _c_array(info, "sct_phi_start")])
    assert np.array_equal(start, model.phi_start) and start.tolist() == [0.5] * model.n
    assert _define(header, "SCT_DT_DEFAULT") == DEFAULT_DT and _define(header, "SCT_ELL_PAPER") == ELL_PAPER
    for law, p in LAW_PARAM.items():
        assert _define(header, f"SCT_{law.upper()}_PARAM") == p
    names = re.findall(r'^    \{"(\w+)", ', info, re.M)
    params = _c_array(info, "sct_param_default")
    assert len(params) == len(names) == _define(header, "SCT_N_FUNCTIONS")
    for name, p in zip(names, params, strict=True):
        assert p == (f"SCT_{name.upper()}_PARAM" if name in LAW_PARAM else "0.0")


def test_panda_teleop_loop_runs_from_its_default_start(panda_loop):
    """No --phi0: the loop starts at sct_phi_start (inside every range) and runs."""
    model, loop = panda_loop
    r = subprocess.run([str(loop), "--law", "sc_pinv"], input="0 0 1 0 0 0 0.5 20\n", capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = _rows(r.stdout)
    assert len(rows) == 21 and rows[0][-1] == "START" and set(r[-1] for r in rows[1:]) <= {"OK", "RATE_LIMITED"}
    phi0 = np.array(rows[0][1:1 + model.n], float)
    assert np.array_equal(phi0, model.phi_start)
    moved = np.abs(np.array(rows[-1][1:1 + model.n], float) - phi0).max()
    print(f"panda teleop_loop from its default start: largest joint motion {moved:.3e} rad in 20 steps")
    assert moved > 1e-6


def test_teleop_loop_default_param_is_the_laws_and_default_dt_the_headers(panda_loop):
    _, loop = panda_loop
    cmd = "0 0 1 0 0 0 0.5 5\n"

    def run(*args: str) -> str:
        r = subprocess.run([str(loop), *args], input=cmd, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        return r.stdout

    for law in ("sc_nullspace", "dls"):
        assert run("--law", law) == run("--law", law, "--param", repr(LAW_PARAM[law]), "--dt", repr(DEFAULT_DT))
    assert run("--law", "dls") != run("--law", "dls", "--param", "0.5")


def test_console_model_data_starts_at_the_models_start():
    model = load_model(PANDA)
    starts = model_data(model)["starts"]
    first = next(iter(starts))
    assert first == "start" and starts[first] == model.phi_start.tolist()


def test_info_json_prints_the_start():
    r = subprocess.run([sys.executable, "-m", "sc_teleop.harness.cli", "info", "--model", str(PANDA), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["phi_start"] == load_model(PANDA).phi_start.tolist()
