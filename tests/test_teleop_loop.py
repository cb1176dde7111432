"""The operator loop (harness/c/teleop_loop.c over harness/c/sct_loop.c): commands, safe
stops, timing, and the limits: joint rates scaled uniformly to the rate limits (the end
effector keeps its line, slower), a stop before a joint leaves its range, and a stop where
a non-SC law asks for more than 1/SCT_LOOP_MIN_SCALE times the limits (its singularity)."""

from __future__ import annotations

import ctypes
import math
import re
import subprocess

import numpy as np
import pytest

from sc_teleop.codegen.spec import Status
from sc_teleop.harness.build import build, shared_library_path

PRECISIONS = ("double", "float")
#: the command of a new user's first try: 3 m/s along x from the default start, 50 s
RUN_AWAY = "1 0 0 0 0 0 3 5000\n"


@pytest.fixture(scope="module")
def loop():
    exe = build().parent / "teleop_loop"
    assert exe.exists(), "harness/c/CMakeLists.txt builds teleop_loop"
    return exe


def run_loop(exe, args, text, timeout=120):
    return subprocess.run([str(exe), *args], input=text, capture_output=True, text=True, timeout=timeout)


def states(stdout: str) -> list[list[str]]:
    return [line.split() for line in stdout.splitlines() if line and not line.startswith("#")]


class Rows:
    """The state lines of a run as arrays: t, phi, quat, phidot, state."""

    def __init__(self, stdout: str, n: int):
        rows = states(stdout)
        v = np.array([r[:-1] for r in rows], float)
        self.t, self.phi, self.quat, self.phidot = v[:, 0], v[:, 1:1 + n], v[:, 1 + n:5 + n], v[:, 5 + n:]
        self.state = [r[-1] for r in rows]


def ee_path(builder, rows: Rows) -> np.ndarray:
    """End-effector point relative to the fixed system centroid, inertial frame."""
    kin = builder.kinematics()
    out = []
    for q, phi in zip(rows.quat, rows.phi, strict=True):
        p_e, _, r_0g = (np.array(v).ravel() for v in kin(q, phi))
        out.append(p_e - r_0g)
    return np.array(out)


def off_line(path: np.ndarray, u: np.ndarray) -> tuple[float, float]:
    """(largest distance of the path from the line through its start along u, travel along u)."""
    d = path - path[0]
    along = d @ u
    return float(np.max(np.linalg.norm(d - np.outer(along, u), axis=1))), float(along[-1])


def csv(values) -> str:
    return ",".join(repr(float(v)) for v in values)


def test_loop_times_every_step(loop):
    """The timing table covers every step run (10 commanded + 1e4 repeats of the last command)
    and reports a measured time for each statistic (positive and finite: a step that was not
    timed reads 0 or nan). How fast the loop runs is the benchmark's question, not a test's."""
    r = run_loop(loop, ["--repeat-last", "10000", "--no-state", "--integrator", "euler"],
                 "0 0 1 0 0 0 0.5 10\n")
    assert r.returncode == 0, r.stderr
    m = re.search(r"dt = ([\d.e+-]+) s: per-step execution time over (\d+) steps", r.stderr)
    assert m and int(m.group(2)) == 10 + 10000, r.stderr
    row = re.search(r"^\| ([\d.]+) us \| ([\d.]+) us \| ([\d.]+) us \| ([\d.]+) us \| ([\d.]+) us", r.stderr, re.M)
    assert row, r.stderr
    values = [float(v) for v in row.groups()]
    assert all(math.isfinite(v) and v > 0 for v in values), values


@pytest.mark.parametrize("bad, why", [
    ("1 0 0 nan 0 0 0.5", "non-finite"),
    ("1 0 0 0 0 0 inf", "non-finite"),
    ("1 0 0 0 0 0 abc", "not a number: 'abc'"),
    ("1 0 0", "expected 7 or 8 numbers"),
    ("1 0 0 0 0 0 0.5 0", "steps must be a positive integer"),
    ("1 0 0 0 0 0 0.5 2.5", "steps must be a positive integer"),
    ("1 0 0 0 0 0 0.5\x00 9", "contains a NUL byte"),
    ("1 " * 3000, "longer than 4096 characters"),
])
def test_loop_safe_stop_on_a_bad_command(loop, bad, why):
    r = run_loop(loop, [], f"# header\n1 0 0 0 0 0 0.5 3\n{bad}\n1 0 0 0 0 0 0.5 5\n")
    assert r.returncode == 3
    assert "line 3:" in r.stderr and why in r.stderr and "safe stop" in r.stderr
    rows = states(r.stdout)
    assert rows[-1][-1] == "SAFE_STOP" and len(rows) == 1 + 3 + 1     # start, 3 steps, stop
    n = (len(rows[-1]) - 1 - 4 - 1) // 2
    assert all(float(v) == 0.0 for v in rows[-1][1 + n + 4:1 + 2 * n + 4]), "joint rates must be zero"
    assert rows[-1][:1 + n + 4] == rows[-2][:1 + n + 4], "the state holds"


def test_loop_safe_stop_on_a_law_error(loop):
    r = run_loop(loop, ["--law", "dls", "--param", "0"], "1 0 0 0 0 0 0.5 3\n")
    assert r.returncode == 3 and "dls returned status 3" in r.stderr
    assert states(r.stdout)[-1][-1] == "SAFE_STOP"


def test_loop_reads_a_command_file_like_stdin(loop, tmp_path):
    cmds = "# operator\n0 0 1 0 0 0 0.5 4\n\n0 1 0 0 0 0.2 0.5 3\n"
    (tmp_path / "cmds.txt").write_text(cmds)
    a = run_loop(loop, ["--law", "sc_pinv", str(tmp_path / "cmds.txt")], "")
    b = run_loop(loop, ["--law", "sc_pinv", "-"], cmds)
    assert a.returncode == b.returncode == 0
    assert a.stdout == b.stdout and len(states(a.stdout)) == 1 + 7


@pytest.mark.parametrize("args, why", [
    (["--law", "nope"], "is not a law"), (["--dt", "0"], "--dt"), (["--precision", "half"], "--precision"),
    (["--phi0", "1,2"], "--phi0"), (["--quat0", "2,0,0,0"], "unit quaternion"), (["--bogus"], "unknown option"),
    (["--phidot-max", "1,2"], "--phidot-max needs 7"), (["--phi-min", "a,b"], "--phi-min needs 7"),
    (["--phidot-max", "1,1,1,0,1,1,1"], "rate limit of joint 4 must be positive"),
    (["--phi-min", "0,0,0,0,0,0,0", "--phi-max", "1,1,0,1,1,1,1"], "angle range of joint 3 is empty"),
    (["--phi0", "0.5,0.5,0.5,0.5,0.5,7,0.5"], "start angle of joint 6, 7, is outside its range"),
])
def test_loop_usage_errors_exit_2(loop, args, why):
    r = run_loop(loop, args, "")
    assert r.returncode == 2 and why in r.stderr.splitlines()[0], r.stderr     # the first line names it


@pytest.mark.parametrize("precision", PRECISIONS)
def test_loop_moves_the_end_effector_along_S(loop, builder, precision):
    """Zero momentum: the system centroid stays put, and the SC law's end-effector velocity is
    l det(A) S (scaled by the rate limits, along S all the same), so p_e - r_0g (inertial)
    moves along S_v and R_e stays."""
    S = np.array([0.6, -0.8, 0.0, 0.0, 0.0, 0.0])
    r = run_loop(loop, ["--precision", precision, "--dt", "0.01"], " ".join(map(str, S)) + " 2.0 200\n")
    assert r.returncode == 0, r.stderr
    rows = states(r.stdout)
    assert len(rows) == 201 and rows[-1][-1] in ("OK", "RATE_LIMITED")
    kin = builder.kinematics()
    n = builder.model.n

    def ee(row):
        phi = np.array(row[1:1 + n], float)
        q = np.array(row[1 + n:1 + n + 4], float)
        p_e, R_e, r_0g = (np.array(v) for v in kin(q, phi))
        return (p_e - r_0g).ravel(), R_e

    x0, R0 = ee(rows[0])
    x1, R1 = ee(rows[-1])
    d = x1 - x0
    tol = 1e-7 if precision == "double" else 1e-3
    assert np.linalg.norm(d) > 1e-4
    assert np.linalg.norm(d / np.linalg.norm(d) - S[:3]) < tol
    assert np.abs(R1 - R0).max() < tol * max(1.0, np.linalg.norm(d))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_pinv_into_the_singularity_ends_rate_limited_and_stalled_on_the_line(loop, builder, model, precision):
    """With the model's rate limits pinv cannot spin: its joint rates are scaled to the limits
    (every step RATE_LIMITED, the end effector on its line, slower) until the law asks for more
    than 1000x the limits, where the loop stops (STALLED, zero rates, exit 3)."""
    r = run_loop(loop, ["--law", "pinv", "--precision", precision], RUN_AWAY)
    assert r.returncode == 3, r.stderr
    assert "pinv asks for more than 1000 times the rate limits" in r.stderr and "safe stop" in r.stderr
    rows = Rows(r.stdout, model.n)
    assert rows.state[0] == "START" and rows.state[-1] == "STALLED"
    assert set(rows.state[1:-1]) == {"RATE_LIMITED"}
    assert np.all(rows.phidot[-1] == 0.0) and np.array_equal(rows.phi[-1], rows.phi[-2])
    assert np.all(np.abs(rows.phidot) <= model.phidot_max * (1 + 1e-12))
    # the scaling is uniform: the fastest joint is at its limit on every rate-limited step
    ratio = np.max(np.abs(rows.phidot[1:-1]) / model.phidot_max, axis=1)
    assert np.allclose(ratio, 1.0, rtol=1e-12, atol=0)
    dist, travel = off_line(ee_path(builder, rows), np.array([1.0, 0.0, 0.0]))
    print(f"pinv ({precision}): stalled at t = {rows.t[-1]:.2f} s after {travel:.4f} m, off the line {dist:.2e} m")
    assert travel > 0.1 and dist <= (1e-8 if precision == "double" else 1e-6) * travel
    # ...and without the limits it spins and never stops: the rates the limits refuse
    r = run_loop(loop, ["--law", "pinv", "--precision", precision, "--no-limits"], RUN_AWAY)
    assert r.returncode == 0, r.stderr
    free = Rows(r.stdout, model.n)
    assert len(free.t) == 5001 and set(free.state[1:]) == {"OK"}
    print(f"pinv ({precision}) without limits: joint rates up to {np.max(np.abs(free.phidot)):.0f} rad/s over 50 s")
    assert np.max(np.abs(free.phidot)) > 100.0 * np.max(model.phidot_max)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("law", ["sc_pinv", "sc_nullspace"])
def test_sc_laws_run_through_within_the_limits(loop, model, law, precision):
    r = run_loop(loop, ["--law", law, "--precision", precision], RUN_AWAY)
    assert r.returncode == 0, r.stderr
    rows = Rows(r.stdout, model.n)
    assert len(rows.t) == 5001 and set(rows.state[1:]) <= {"OK", "RATE_LIMITED"}
    assert np.all(np.abs(rows.phidot) <= model.phidot_max * (1 + 1e-12))
    assert np.all((rows.phi >= model.phi_min) & (rows.phi <= model.phi_max))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_a_tighter_rate_limit_slows_the_end_effector_on_its_line(loop, builder, model, precision):
    cmd = "0 0 1 0 0 0 2.0 150\n"
    free = Rows(run_loop(loop, ["--law", "sc_pinv", "--precision", precision, "--no-limits"], cmd).stdout, model.n)
    lim = 0.25 * np.max(np.abs(free.phidot), axis=0)
    r = run_loop(loop, ["--law", "sc_pinv", "--precision", precision, "--phidot-max", csv(lim)], cmd)
    assert r.returncode == 0, r.stderr
    rows = Rows(r.stdout, model.n)
    assert "RATE_LIMITED" in rows.state and "rate-limited" in r.stderr
    assert np.all(np.abs(rows.phidot) <= lim * (1 + 1e-12))
    u = np.array([0.0, 0.0, 1.0])
    d_free, t_free = off_line(ee_path(builder, free), u)
    d_lim, t_lim = off_line(ee_path(builder, rows), u)
    assert 0 < t_lim < t_free
    assert d_lim <= (1e-7 if precision == "double" else 1e-4) * t_lim


@pytest.mark.parametrize("precision", PRECISIONS)
def test_the_loop_stops_before_a_joint_leaves_its_range(loop, model, precision):
    cmd = "0 0 1 0 0 0 2.0 300\n"
    free = Rows(run_loop(loop, ["--law", "sc_pinv", "--precision", precision], cmd).stdout, model.n)
    k = int(np.argmax(np.abs(free.phi[-1] - free.phi[0])))          # the joint that moves most
    rising = free.phi[-1, k] > free.phi[0, k]
    edge = free.phi[0, k] + 0.5 * (free.phi[-1, k] - free.phi[0, k])
    lo, hi = model.phi_min.copy(), model.phi_max.copy()
    (hi if rising else lo)[k] = edge
    r = run_loop(loop, ["--law", "sc_pinv", "--precision", precision, "--phi-min", csv(lo),
                        "--phi-max", csv(hi)], cmd)
    assert r.returncode == 3, r.stderr
    assert f"joint {k + 1} would leave its range" in r.stderr and "safe stop" in r.stderr
    rows = Rows(r.stdout, model.n)
    assert rows.state[-1] == "JOINT_LIMIT" and 1 < len(rows.t) < len(free.t)
    assert np.all((rows.phi >= lo) & (rows.phi <= hi)), "no state outside the range"
    assert np.all(rows.phidot[-1] == 0.0) and np.array_equal(rows.phi[-1], rows.phi[-2])
    # the next step would have crossed the edge: the free run crosses it right there
    i = len(rows.t) - 2
    assert (free.phi[i + 1, k] > edge) if rising else (free.phi[i + 1, k] < edge)


# --- sct_loop_step itself (through libsct_shared): bad input is a safe stop that names it ----------

class _Config(ctypes.Structure):
    """sct_loop_config (harness/c/sct_loop.h)."""


class _State(ctypes.Structure):
    pass


class _Result(ctypes.Structure):
    pass


def _structs(n: int) -> None:
    if hasattr(_State, "_fields_"):
        return
    D, P = ctypes.c_double, ctypes.POINTER(ctypes.c_double)
    _Config._fields_ = [("law", ctypes.c_int), ("use_float", ctypes.c_int), ("rk4", ctypes.c_int), ("dt", D),
                        ("S", D * 6), ("ell", D), ("param", D), ("phidot_max", P), ("phi_min", P), ("phi_max", P)]
    _State._fields_ = [("quat", D * 4), ("phi", D * n)]
    _Result._fields_ = [("phidot", D * n), ("w0", D * 3), ("scale", D), ("law_status", ctypes.c_int),
                        ("joint", ctypes.c_int)]


@pytest.fixture(scope="module")
def step_fn(model):
    lib = ctypes.CDLL(str(build().parent / shared_library_path().name))
    _structs(model.n)
    lib.sct_loop_step.argtypes = [ctypes.POINTER(_Config), ctypes.POINTER(_State), ctypes.POINTER(_Result)]
    lib.sct_loop_find_law.argtypes = [ctypes.c_char_p]
    lib.sct_loop_state_name.restype = ctypes.c_char_p
    return lib


def _arr(values):
    return (ctypes.c_double * len(values))(*values)


@pytest.mark.parametrize("case, status", [
    ({}, None),
    ({"quat": [2.0, 0, 0, 0]}, Status.SCT_E_QUAT),
    ({"quat": [1e-200, 0, 0, 0]}, Status.SCT_E_QUAT),
    ({"quat": [math.nan, 0, 0, 0]}, Status.SCT_E_NONFINITE),
    ({"quat": [math.inf, 0, 0, 0]}, Status.SCT_E_NONFINITE),
    ({"phi3": math.nan}, Status.SCT_E_NONFINITE),
    ({"rate": 0.0}, Status.SCT_E_PARAM),
    ({"rate": -1.0}, Status.SCT_E_PARAM),
    ({"rate": math.nan}, Status.SCT_E_PARAM),
    ({"lo": math.nan}, Status.SCT_E_PARAM),
    ({"lo": 1.0, "hi": 0.0}, Status.SCT_E_PARAM),
    ({"dt": 0.0}, Status.SCT_E_PARAM),
    ({"dt": math.inf}, Status.SCT_E_PARAM),
    ({"law": -1}, Status.SCT_E_INDEX),
    ({"S0": math.nan}, Status.SCT_E_NONFINITE),
])
def test_the_step_answers_bad_input_with_a_safe_stop_naming_it(step_fn, model, case, status):
    n = model.n
    rate = [case.get("rate", 1.0)] + [1.0] * (n - 1)
    lo = [case.get("lo", -4.0)] + [-4.0] * (n - 1)
    hi = [case.get("hi", 4.0)] + [4.0] * (n - 1)
    cfg = _Config(law=case.get("law", step_fn.sct_loop_find_law(b"sc_pinv")), use_float=0, rk4=1,
                  dt=case.get("dt", 0.01), S=(ctypes.c_double * 6)(case.get("S0", 1.0), 0, 0, 0, 0, 0), ell=1.0,
                  param=0.0, phidot_max=_arr(rate), phi_min=_arr(lo), phi_max=_arr(hi))
    phi = [0.5] * n
    phi[3] = case.get("phi3", 0.5)
    x = _State(quat=(ctypes.c_double * 4)(*case.get("quat", [1.0, 0, 0, 0])), phi=_arr(phi))
    before = list(x.quat) + list(x.phi)
    res = _Result()
    res.phidot = _arr([7.0] * n)
    st = step_fn.sct_loop_step(ctypes.byref(cfg), ctypes.byref(x), ctypes.byref(res))
    name = step_fn.sct_loop_state_name(st).decode()
    if status is None:
        assert name in ("OK", "RATE_LIMITED") and res.law_status == Status.SCT_OK
        assert list(x.phi) != phi[:]
        return
    assert name == "SAFE_STOP" and res.law_status == status
    assert list(res.phidot) == [0.0] * n and list(res.w0) == [0.0] * 3
    after = list(x.quat) + list(x.phi)
    assert all((a == b) or (a != a and b != b) for a, b in zip(after, before, strict=True)), "the state holds"
