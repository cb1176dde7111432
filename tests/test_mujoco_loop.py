"""The generated laws in the closed loop around MuJoCo (harness/dynamics/engine.py): the
paper's run 2 conserves momentum and keeps the hand on its line, the rate limits hold up to
the servo's overshoot, the SC laws stay bounded towards the singularity where pinv fails,
the law is called through the loop step (not the per-call API), runs are deterministic, and
``--engine mujoco`` without MuJoCo is one line, exit 2."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from conftest import require

from sc_teleop.harness import cli
from sc_teleop.harness.clib import LOOP_SAFE_STOP, Library, LoopStep, load_library
from sc_teleop.harness.dynamics import backend
from sc_teleop.harness.dynamics.engine import LoopSetup, LoopTrajectory, PlantSpec, _plant, closed_loop
from sc_teleop.harness.dynamics.plant import MujocoPlant
from sc_teleop.harness.paper import claims as cl
from sc_teleop.harness.paper import runs
from sc_teleop.harness.paper.simulate import STOP_STALLED, STOP_TIME, STOP_UNSTABLE, UNSTABLE_SPEED
from sc_teleop.symbolic.laws import LAW_PARAM

#: linear momentum drift / (total mass x peak hand speed) over run 2: explicit RK4 keeps it to
#: rounding, a first-order integrator does not (test_the_bounds_fail_the_worse_designs)
MOMENTUM_DRIFT = 1e-12
#: the hand's largest distance from the commanded line over run 2 [m]: the predicted mean rate
#: meets it, the rate sampled and held over the period does not
OFF_LINE = 1e-4
#: the servo's overshoot of a joint rate limit, as a share of the limit (the PI servo at its default
#: gains in run 3's fast start with the model's limits: harness/reports/mujoco.md, the sensitivity
#: table's row of the model's limits)
RATE_OVERSHOOT = 5e-4
#: how far the SC runs 3 and 5 go towards the singularity: det(A) at the end / initial
NEAR_SINGULAR = 0.02
#: the SC runs' time limit here [s] (det(A) falls below NEAR_SINGULAR of its initial value before)
T_SC = 40.0


@pytest.fixture(scope="module")
def lib(model) -> Library:
    require("mujoco")
    return load_library(model=model)


@pytest.fixture(scope="module")
def run2(model, lib) -> LoopTrajectory:
    return closed_loop(model, cl.paper_runs()["run2"], LoopSetup(), lib)


def test_run2_conserves_momentum_within_1e12_of_mass_times_peak_hand_speed(run2):
    assert run2.stop == STOP_STALLED
    assert run2.momentum_drift <= MOMENTUM_DRIFT, run2.momentum_drift
    # angular momentum about the centroid, on the scale M x peak hand speed x the hand's largest distance from it
    dL = np.linalg.norm(run2.angular_momentum - run2.angular_momentum[0], axis=1).max()
    reach = np.linalg.norm(run2._col("p_e") - run2._col("r_0g"), axis=1).max()
    assert dL <= MOMENTUM_DRIFT * run2.total_mass * run2.hand_speed.max() * reach, dL


def test_run2_keeps_the_hand_within_0_1mm_of_the_commanded_line(run2):
    assert run2.off_line.max() <= OFF_LINE, run2.off_line.max()
    assert run2.travel[-1] > 0.49          # it went the way (the kinematic run: 0.4975 m)


def test_the_bounds_fail_the_worse_designs(model, lib):
    """The bounds above can fail: run 2's first 20 s with Euler instead of RK4 drifts beyond
    MOMENTUM_DRIFT, with the sampled instead of the predicted rate leaves OFF_LINE."""
    spec = cl.paper_runs(20.0)["run2"]
    euler = closed_loop(model, spec, LoopSetup(integrator="Euler"), lib)
    sampled = closed_loop(model, spec, LoopSetup(command="sampled"), lib)
    assert euler.momentum_drift > MOMENTUM_DRIFT, euler.momentum_drift
    assert sampled.off_line.max() > OFF_LINE, sampled.off_line.max()


class _DriftingLaw:
    """The host's loop step with its prediction of joint 1 pushed by ``drift`` rad per period:
    a law whose own motion leaves the commanded line (the servo follows its predicted rate)."""

    def __init__(self, step: LoopStep, drift: float):
        self._step, self._drift = step, drift
        self.phi_next = np.zeros(step.n)

    def step(self, quat, phi):
        state = self._step.step(quat, phi)
        self.phi_next = self._step.phi_next.copy()
        self.phi_next[0] += self._drift
        return state

    def __getattr__(self, name):
        return getattr(self._step, name)


def test_the_line_is_the_laws_beyond_the_set_ups_share(model, lib, run2):
    """The closed loop's R2 and C2 hold the law to the kinematic bound (1e-6 of the travel)
    beyond the set-up's share of the distance from the line (engine.setup_error): the
    millimetres of a sampled rate or a period's delay are the set-up's, and the share bounds
    the whole distance; a law whose own motion leaves the line fails the bound."""
    spec = cl.paper_runs(20.0)["run2"]
    bound = runs.R2_OFF_LINE
    assert run2.law_off_line.max() <= bound * run2.travel[-1]
    assert np.all(run2.off_line <= run2.setup_off_line + bound * run2.travel[-1])
    for setup in (LoopSetup(command="sampled"), LoopSetup(delay=1)):
        tr = closed_loop(model, spec, setup, lib)
        assert tr.off_line.max() > OFF_LINE, (setup, tr.off_line.max())      # off the line by the set-up ...
        assert tr.law_off_line.max() <= bound * tr.travel[-1], setup          # ... none of it the law's
    drifting = closed_loop(model, spec, LoopSetup(), lib, wrap_step=lambda s: _DriftingLaw(s, 1e-6))
    assert drifting.law_off_line.max() > bound * drifting.travel[-1], drifting.law_off_line.max()
    # runs' R2 reads the same share (its other checks need the runs to their stops)
    res = runs.ModelRuns("rrc7", model.n, np.asarray(cl.PHI1), tuple(spec.S), spec.ell, 0.0, 1.0,
                         runs={"pinv": closed_loop(model, cl.paper_runs()["run1"], LoopSetup(), lib), "sc_pinv": run2})
    [r2] = [c for c in runs.measure(res) if c.id == "R2"]
    assert r2.ok and "beyond the set-up's error" in r2.what, r2.line()


def test_a_run_that_stops_before_its_first_period_ends_has_no_drift(model, lib):
    """A run that stops at t = 0 integrated nothing: its momentum drift is not a number (never
    the 0 of a perfect result); a run that MuJoCo diverges ends at its last state before the
    divergence, not at the state MuJoCo resets to."""
    at_rest = closed_loop(model, cl.paper_runs(1.0)["run2"], LoopSetup(), lib,
                          wrap_step=lambda s: _Refusing(s))
    assert len(at_rest.t) == 1 and np.isnan(at_rest.momentum_drift)
    diverged = closed_loop(model, cl.paper_runs(1.0)["run2"], LoopSetup(servo="velocity", integrator="RK4"), lib)
    assert diverged.stop == STOP_UNSTABLE
    assert len(diverged.t) == 1 and np.isnan(diverged.momentum_drift)
    assert np.array_equal(diverged.phi[-1], np.asarray(cl.PHI1))


class _Refusing:
    """A loop step that safe-stops at once (its first control step after the start's rates)."""

    def __init__(self, step: LoopStep):
        self._step, self._calls = step, 0

    def step(self, quat, phi):
        self._calls += 1
        state = self._step.step(quat, phi)
        return state if self._calls == 1 else LOOP_SAFE_STOP

    def __getattr__(self, name):
        return getattr(self._step, name)


def test_rate_limits_hold_up_to_the_servo_overshoot(model, lib):
    spec = cl.paper_runs(2.0)["run3"]         # the fast start of run 3: the law asks for 3 rad/s
    tr = closed_loop(model, spec, LoopSetup(limits=True), lib)
    free = closed_loop(model, spec, LoopSetup(), lib)
    limit = np.asarray(model.phidot_max)
    assert (free.rate_peak > limit).any(), "without the limits the run exceeds them"
    assert np.all(np.abs(tr.phidot_cmd) <= limit * (1 + 1e-12)), "the loop step scales the command to the limits"
    overshoot = float((tr.rate_peak / limit).max() - 1.0)
    assert overshoot <= RATE_OVERSHOOT, overshoot


@pytest.mark.parametrize("run", ["run3", "run5"])
def test_sc_laws_stay_bounded_towards_the_singularity(model, lib, run):
    tr = closed_loop(model, cl.paper_runs(T_SC)[run], LoopSetup(), lib)
    assert tr.stop == STOP_TIME
    assert tr.det_A[-1] / tr.det_A[0] <= NEAR_SINGULAR
    early = tr.joint_speed[tr.t <= 1.0].max()
    late = tr.joint_speed[tr.det_A <= 0.5 * tr.det_A[0]]
    assert late.size and late.max() <= early, (late.max(), early)


def test_pinv_fails_at_the_singularity(model, lib, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    tr = closed_loop(model, cl.paper_runs()["run1"], LoopSetup(), lib)
    assert tr.stop == STOP_UNSTABLE
    assert not list(tmp_path.iterdir()), "MuJoCo's warning wrote no log file into the working folder"
    assert np.linalg.norm(tr.phidot_cmd[-1]) > UNSTABLE_SPEED or not np.all(np.isfinite(tr.phidot_cmd[-1]))
    assert tr.det_A[-1] / tr.det_A[0] <= 0.02


def test_the_law_runs_through_the_loop_step_not_the_per_call_api(model, lib, monkeypatch):
    calls = []
    step = LoopStep.step
    monkeypatch.setattr(LoopStep, "step", lambda self, q, p: calls.append(1) or step(self, q, p))

    call, run = Library.call, Library._run

    def refuse_call(self, name, *a, **k):
        if name in LAW_PARAM:
            raise AssertionError("the per-call API is not for the loop's law")
        return call(self, name, *a, **k)

    def refuse_run(self, info, *a, **k):
        if info.name in LAW_PARAM:
            raise AssertionError("the batch API is not for the loop's law")
        return run(self, info, *a, **k)

    monkeypatch.setattr(Library, "call", refuse_call)
    monkeypatch.setattr(Library, "_run", refuse_run)
    tr = closed_loop(model, cl.paper_runs(0.5)["run2"], LoopSetup(), lib)
    assert tr.law_calls == len(tr.t) - 1 == 50
    assert len(calls) == tr.law_calls + 1          # and once for the start's rates


def test_runs_are_deterministic_bit_for_bit(model, lib):
    setup = LoopSetup(noise=1e-4, delay=1)
    spec = cl.paper_runs(5.0)["run3"]
    a, b = (closed_loop(model, spec, setup, lib) for _ in range(2))
    for name in ("x", "d", "phidot_cmd", "base", "linear_momentum", "angular_momentum", "rate_peak"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize("command", ["reproduce", "runs"])
def test_engine_mujoco_without_mujoco_is_one_line_exit_2(monkeypatch, capsys, tmp_path, command):
    real = importlib.import_module

    def no_mujoco(name, *a, **k):
        if name == "mujoco":
            raise ImportError("No module named 'mujoco'")
        return real(name, *a, **k)

    monkeypatch.setattr(backend.importlib, "import_module", no_mujoco)
    rc = cli.main([command, "--engine", "mujoco", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == cli.EXIT_USAGE
    assert len(err) == 1 and backend.MUJOCO_INSTALL in err[0], err
    assert not (tmp_path / "out").exists(), "refused before any output"


def test_reproduce_engine_mujoco_writes_the_runs_figures_and_claims(lib, tmp_path, capsys):
    out = tmp_path / "rep"
    rc = cli.main(["reproduce", "--engine", "mujoco", "--t-max", "1", "--quiet", "--out", str(out)])
    assert rc == 0
    text = (out / "reproduce.md").read_text()
    assert "## Engine: closed loop around MuJoCo" in text and "| run2 | sc_pinv |" in text
    assert all((out / "figures" / f"figure{k}.png").exists() for k in range(1, 7))
    header = (out / "runs" / "run2.csv").read_text().splitlines()[1].split(",")
    assert "phidot_cmd1" in header and "P_x" in header and "L_z" in header
    assert "C8" in capsys.readouterr().out


def test_the_c_servo_is_the_computed_torque_of_the_dense_dynamics(model, lib):
    """The plant's C (harness/dynamics/c/sct_plant.c) applies, for one physics step, the torque
    of the formula in numpy from MuJoCo's dense mass matrix and bias forces at the step's state."""
    mj = importlib.import_module("mujoco")
    setup = LoopSetup()
    pl = _plant(model, setup, PlantSpec())
    rng = np.random.default_rng(4)
    pl.reset(np.asarray(cl.PHI1) + rng.normal(0, 0.2, model.n), rng.normal(0, 0.3, model.n))
    cmd = rng.normal(0, 0.3, model.n)
    mj.mj_forward(pl.m, pl.d)
    M = np.zeros((pl.m.nv, pl.m.nv))
    mj.mj_fullM(pl.m, pl.d, M)
    c, a = pl.d.qfrc_bias.copy(), setup.gain * (cmd - pl.d.qvel[6:])
    X = np.linalg.solve(M[:6, :6], M[:6, 6:] @ a + c[:6])
    tau = M[6:, 6:] @ a + c[6:] - M[6:, :6] @ X
    pl.period(cmd, cmd, 0, 1)
    assert np.allclose(pl.d.ctrl, tau, rtol=1e-11, atol=1e-11 * np.abs(tau).max())


def test_skipping_the_first_steps_forward_pass_changes_no_bit(model, lib, monkeypatch):
    """A period starts from the sensed (forwarded) state, so its first step does not repeat the
    forward pass: the same trajectory bit for bit as with it."""
    spec = cl.paper_runs(2.0)["run3"]
    setup = LoopSetup(limits=True, delay=0.35)
    a = closed_loop(model, spec, setup, lib)
    period = MujocoPlant.period

    def always_forward(self, *args):
        self._fresh = 0
        return period(self, *args)

    monkeypatch.setattr(MujocoPlant, "period", always_forward)
    b = closed_loop(model, spec, setup, lib)
    for name in ("x", "d", "phidot_cmd", "rate_peak", "torque_peak"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_a_delay_of_d_periods_applies_the_command_of_d_samples_before(model, lib):
    spec = cl.paper_runs(1.0)["run2"]
    now, late = (closed_loop(model, spec, LoopSetup(delay=d), lib) for d in (0.0, 1.0))
    step = lib.loop_step(spec.law, now.dt, spec.S, spec.ell, spec.param)

    def command(x: np.ndarray) -> np.ndarray:       # the predicted mean rate from a sensed state
        step.step(x[:4], x[4:])
        return (step.phi_next - x[4:]) / now.dt

    for k in (3, 50):
        assert np.array_equal(now.phidot_cmd[k], command(now.x[k]))
        assert np.array_equal(late.phidot_cmd[k], command(late.x[k - 1]))
    # the first period of the delayed run holds the start's rates (the command before the first sample)
    assert np.array_equal(late.phidot_cmd[0], now.d[0, :model.n])
    half = closed_loop(model, spec, LoopSetup(delay=0.5), lib)
    assert not np.array_equal(half.x[-1], now.x[-1]) and not np.array_equal(half.x[-1], late.x[-1])
