"""``sc-teleop mujoco-report``: the closed loop around MuJoCo measured (harness/reports/mujoco.md).

Every number of the report is measured by this command (harness/dynamics/engine.py runs
them; the kinematic engine, harness/paper/simulate.py, gives the runs beside them):

1. the paper's runs 1-5 (and C8's run 8) in the default closed loop beside the kinematic
   engine: the hand's largest distance from the commanded line, travel, base rotation,
   peak joint speed, stop;
2. the linear momentum drift of run 2 (first SWEEP_T seconds) for each servo, integrator
   and physics step tried, relative to (total mass x peak hand speed);
3. the sensitivity of runs 2 and 3 (first SWEEP_T seconds) to the servo gain, the control
   rate, the command (predicted mean rate or sampled rate), a one-period delay, sensor
   noise, torque limits, the model's rate limits and a start at rest;
4. the real-time factor of a REALTIME_T seconds run at 1 kHz physics / 100 Hz control;

and beside the report, ``figures/FIGURE_NAME``: run 3 in the closed loop with its kinematic
twin dashed (harness/paper/figures.py motion_figure).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from sc_teleop.harness.cli import MODEL_HELP
from sc_teleop.harness.clib import Library, load_library
from sc_teleop.harness.dynamics.backend import mujoco
from sc_teleop.harness.dynamics.engine import LoopSetup, LoopTrajectory, closed_loop
from sc_teleop.harness.dynamics.mjcf import mjcf
from sc_teleop.harness.dynamics.plant import physics_alone_rtf
from sc_teleop.harness.paper import claims as cl
from sc_teleop.harness.paper.figures import motion_figure
from sc_teleop.harness.paper.simulate import Trajectory, simulate
from sc_teleop.harness.paths import output_file, write_atomic
from sc_teleop.harness.progress import progress
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.defaults import DEFAULT_DT
from sc_teleop.symbolic.model import Model

REPORT_NAME = "mujoco.md"
#: run 3 closed loop vs kinematic, in ``figures/`` beside the report
FIGURE_NAME = "mujoco_run3.png"
#: the sweeps' run length [s] (run 2 has covered 99.5 % of its travel by then)
SWEEP_T = 20.0
#: the real-time factor's run length [s]
REALTIME_T = 50.0
#: the first, naive set-up: MuJoCo's velocity actuators, implicitfast, the law's sampled rate
NAIVE = LoopSetup(servo="velocity", integrator="implicitfast", command="sampled")

#: (what, set-up) of the momentum table: servos, integrators, physics steps
INTEGRATION = (
    ("velocity actuators kv 2000, implicitfast 1 ms, sampled rate (the first set-up)", NAIVE),
    ("velocity actuators kv 20000, implicitfast 1 ms, sampled rate", replace(NAIVE, kv=20000.0)),
    ("velocity actuators kv 2000, implicit 1 ms", replace(NAIVE, integrator="implicit", command="predicted")),
    ("velocity actuators kv 2000, implicitfast 0.25 ms", replace(NAIVE, physics_step=0.00025, command="predicted")),
    ("velocity actuators kv 2000, RK4 1 ms", replace(NAIVE, integrator="RK4", command="predicted")),
    ("computed torque K_v 1000, RK4 1 ms (default)", LoopSetup()),
    ("computed torque K_v 1000, RK4 0.5 ms", LoopSetup(physics_step=0.0005)),
    ("computed torque K_v 500, K_i 62500, RK4 2 ms", LoopSetup(physics_step=0.002, gain=500.0, integral=62500.0)),
    ("computed torque K_v 1000, Euler 1 ms", LoopSetup(integrator="Euler")),
    ("computed torque K_v 1000, implicitfast 1 ms", LoopSetup(integrator="implicitfast")),
    ("computed torque K_v 1000, RK4 1 ms, start at rest", LoopSetup(start="rest")),
)

#: (what, set-up) of the sensitivity table
SENSITIVITY = (
    ("default: K_v 1000 1/s, K_i 250000 1/s^2, 100 Hz, predicted rate", LoopSetup()),
    ("K_v 100 1/s, K_i 2500 1/s^2", LoopSetup(gain=100.0, integral=2500.0)),
    ("K_v 300 1/s, K_i 22500 1/s^2", LoopSetup(gain=300.0, integral=22500.0)),
    ("K_v 1500 1/s, K_i 562500 1/s^2", LoopSetup(gain=1500.0, integral=562500.0)),
    ("sampled rate (the law's at the sample instant)", LoopSetup(command="sampled")),
    ("control 1 kHz", LoopSetup(control_rate=1000.0)),
    ("control 1 kHz, sampled rate", LoopSetup(control_rate=1000.0, command="sampled")),
    ("one-period delay", LoopSetup(delay=1)),
    ("sensor noise 1e-4 rad", LoopSetup(noise=1e-4)),
    ("torque limit 200 N m", LoopSetup(torque_limit=200.0)),
    ("torque limit 50 N m", LoopSetup(torque_limit=50.0)),
    ("the model's rate and angle limits", LoopSetup(limits=True)),
    ("start at rest", LoopSetup(start="rest")),
    ("a proportional servo (K_i = 0)", LoopSetup(integral=0.0)),
    ("the first set-up (velocity actuators kv 2000, implicitfast, sampled rate)", NAIVE),
)


def _angular_drift(tr: LoopTrajectory) -> float:
    if len(tr.t) < 2:
        return math.nan
    return float(np.linalg.norm(tr.angular_momentum - tr.angular_momentum[0], axis=1).max())


#: a measure of a run that stopped before its first period ended (no motion to measure)
NO_PERIOD = "none (no period completed)"


def _g(x: float) -> str:
    """A drift as the tables print it; a run that stopped before its first period ended has none."""
    return f"{x:.3g}" if math.isfinite(x) else NO_PERIOD


def _off_mm(tr: LoopTrajectory) -> str:
    """The hand's largest distance from the line [mm], as the tables print it."""
    return f"{1e3 * tr.off_line.max():.4g}" if len(tr.t) > 1 else NO_PERIOD


def runs_section(model: Model, lib: Library) -> tuple[list[str], dict[str, tuple[LoopTrajectory, Trajectory]]]:
    """The runs table, and each run's (closed loop, kinematic) trajectories."""
    lines = ["## The paper's runs: closed loop (default set-up) beside the kinematic engine", "",
             f"Closed loop: {LoopSetup().describe()}. Kinematic: the zero-momentum simulator, C back end, RK4 "
             f"step {DEFAULT_DT:g} s times the run's step scale. Each cell: mujoco / kinematic. The set-up's share: "
             "the part of the closed loop's distance from the line that the servo, the held command, the model's "
             "agreement with MuJoCo and the integrator made (harness/dynamics/engine.py, setup_error), summed over "
             "the periods; the rest is the law's own motion, which `reproduce` (C2) and `runs` (R2) hold to the "
             "kinematic engine's bound with `--engine mujoco`.", "",
             "| run | law | stop | t end [s] | travel [m] | max distance from the line [mm] | the set-up's share, "
             "closed loop [mm] | base rotation end [deg] | peak joint speed [rad/s] | det(A) end / initial | "
             "P drift / (M x peak hand speed) | wall [s] |",
             "|---|---|---|---|---|---|---:|---|---|---|---:|---:|"]
    out = {}
    for key, spec in cl.paper_runs().items():
        kt: Trajectory = simulate(model, spec, DEFAULT_DT, "c")
        tr = closed_loop(model, spec, LoopSetup(), lib)
        out[key] = (tr, kt)
        progress(f"  {key} {spec.law:<12} mujoco {tr.stop} t = {tr.t[-1]:.2f} s ({tr.wall:.1f} s)")
        lines.append(f"| {key} | {spec.law} | {tr.stop} / {kt.stop} | {tr.t[-1]:.3f} / {kt.t[-1]:.3f} | "
                     f"{tr.travel[-1]:.5f} / {kt.travel[-1]:.5f} | {1e3 * tr.off_line.max():.4g} / "
                     f"{1e3 * kt.off_line.max():.3g} | {1e3 * tr.setup_off_line.max():.4g} | "
                     f"{math.degrees(tr.base_angle[-1]):.4f} / "
                     f"{math.degrees(kt.base_angle[-1]):.4f} | {tr.joint_speed.max():.4g} / "
                     f"{kt.joint_speed.max():.4g} | {tr.det_A[-1] / tr.det_A[0]:.3g} / "
                     f"{kt.det_A[-1] / kt.det_A[0]:.3g} | {_g(tr.momentum_drift)} | {tr.wall:.1f} |")
    return lines, out


def integration_section(model: Model, lib: Library) -> list[str]:
    spec = cl.paper_runs(SWEEP_T)["run2"]
    lines = [f"## Momentum drift by servo, integrator and physics step (run 2, first {SWEEP_T:g} s)", "",
             "Joint torques are internal: the exact flow keeps the momentum at its initial value (zero); what is "
             "measured is the integrator's.", "",
             "| set-up | stop | max |P| [kg m/s] | / (M x peak hand speed) | max |L - L(0)| about the centroid "
             "[kg m^2/s] | max distance from the line [mm] | wall [s] |", "|---|---|---:|---:|---:|---:|---:|"]
    for what, setup in INTEGRATION:
        tr = closed_loop(model, spec, setup, lib)
        P = float(np.linalg.norm(tr.linear_momentum, axis=1).max()) if len(tr.t) > 1 else math.nan
        lines.append(f"| {what} | {tr.stop} at {tr.t[-1]:.3g} s | {_g(P)} | {_g(tr.momentum_drift)} | {_g(_angular_drift(tr))} | "
                     f"{_off_mm(tr)} | {tr.wall:.2f} |")
    progress("  momentum table done")
    return lines


def sensitivity_section(model: Model, lib: Library) -> list[str]:
    specs = {k: cl.paper_runs(SWEEP_T)[k] for k in ("run2", "run3")}
    lim = np.asarray(model.phidot_max)
    lines = [f"## Sensitivity (runs 2 and 3, first {SWEEP_T:g} s)", "",
             "Each cell: run 2 / run 3. Rate overshoot: the largest achieved |phidot_i| over all physics steps "
             "divided by the joint's rate limit, minus 1 (negative: below the limit).", "",
             "| set-up | max distance from the line [mm] | travel [m] | P drift / (M x peak hand speed) | "
             "peak joint speed [rad/s] | peak |tau| [N m] | rate overshoot |", "|---|---|---|---|---|---|---|"]
    for what, setup in SENSITIVITY:
        a, b = (closed_loop(model, s, setup, lib) for s in specs.values())
        over = [float((t.rate_peak / lim).max() - 1.0) for t in (a, b)]
        lines.append(f"| {what} | {1e3 * a.off_line.max():.4g} / {1e3 * b.off_line.max():.4g} | "
                     f"{a.travel[-1]:.5f} / {b.travel[-1]:.5f} | {_g(a.momentum_drift)} / {_g(b.momentum_drift)} | "
                     f"{a.joint_speed.max():.4g} / {b.joint_speed.max():.4g} | "
                     f"{a.torque_peak.max():.4g} / {b.torque_peak.max():.4g} | {over[0]:.3g} / {over[1]:.3g} |")
    progress("  sensitivity table done")
    return lines


def realtime_section(model: Model, lib: Library) -> list[str]:
    setup = LoopSetup()
    tr = closed_loop(model, cl.paper_runs(REALTIME_T)["run2"], setup, lib)
    steps = round(float(tr.t[-1]) / setup.physics_step)
    per_step = tr.wall / steps
    alone = physics_alone_rtf(mjcf(model, "torque", setup.kv, setup.physics_step, setup.integrator), model.name, steps)
    return ["## Real-time factor", "",
            f"Run 2 for {tr.t[-1]:g} s at 1 kHz physics and 100 Hz control (default set-up): {tr.wall:.2f} s of wall "
            f"time, {tr.t[-1] / tr.wall:.1f}x real time ({1e6 * per_step:.1f} us per physics step: the servo, MuJoCo's "
            f"step and the sensing in C, harness/dynamics/plant.py; {tr.law_calls} loop steps). MuJoCo's `mj_step` "
            f"alone on the same model for the same {steps} steps ({setup.integrator}, zero control): "
            f"{alone:.1f}x real time, the ceiling of any loop around it. Measured on this machine, shared with other "
            "work: ratios of one run, not bounds."]


def explanation(naive: LoopTrajectory, best: LoopTrajectory) -> list[str]:
    return ["## Why the first set-up is off the line and drifts, and what reduces it", "",
            f"The first set-up (MuJoCo's `<velocity kv=2000>` actuators, implicitfast, the law's sampled rate) keeps "
            f"the hand of run 2 within {1e3 * naive.off_line.max():.3g} mm of its line and ends with "
            f"{np.linalg.norm(naive.linear_momentum, axis=1).max():.3g} kg m/s of linear momentum; the default "
            f"set-up: {1e3 * best.off_line.max():.3g} mm and {np.linalg.norm(best.linear_momentum, axis=1).max():.3g} "
            "kg m/s (same run, same length).", "",
            "- The hand error is the servo's lag and the command's hold. The velocity law gives no position feedback: "
            "every deviation of the achieved joint rates from the ones the law's zero-momentum path asks for stays "
            "in the hand's position. A first-order servo lags by 1/gain (kv / link inertia); the law's rate sampled at "
            "the period's start and held for 10 ms is not the mean rate of the path over the period. Commanding the "
            "loop step's RK4 prediction (phi_next - phi) / T removes the hold's error, a stiffer servo the lag "
            "(tables above: K_v and the command); a faster control rate helps only the sampled command.",
            "- The momentum drift is the integrator's: internal torques cannot change the momentum. MuJoCo's "
            "first-order integrators (Euler, implicitfast, implicit) leave the same few 1e-3 kg m/s with either "
            "servo (table above), shrinking with the step; the velocity servos are stiff (kv / link inertia), so "
            "under explicit RK4 they diverge within the first period (table: unstable). Computed torque is not "
            "stiff (K_v h = 1 < 2, the held torque's bound): explicit RK4 at 1 ms integrates it, and its momentum "
            "error is orders of magnitude below the test's 1e-12 of (total mass x peak hand speed).",
            "- Starting the joints at the law's rate with zero momentum (the kinematic engine's start) removes the "
            "start-up transient; from rest the servo's first periods dominate the torques and the drift."]


def mujoco_report(model: Model, figure: Path) -> str:
    """The report's text; ``figure`` gets run 3, closed loop vs kinematic."""
    lib = load_library(model=model)
    t0 = time.perf_counter()
    progress("the paper's runs, closed loop and kinematic")
    runs, trs = runs_section(model, lib)
    mj3, kin3 = trs["run3"]
    motion_figure(mj3, 3, figure, overlay=kin3)
    progress("momentum drift by integrator")
    integ = integration_section(model, lib)
    progress("sensitivity")
    sens = sensitivity_section(model, lib)
    rt = realtime_section(model, lib)
    spec = cl.paper_runs(SWEEP_T)["run2"]
    expl = explanation(closed_loop(model, spec, NAIVE, lib), closed_loop(model, spec, LoopSetup(), lib))
    mj = mujoco()
    head = ["# The generated laws in a closed loop around MuJoCo", "",
            f"Written by `sc-teleop mujoco-report` (harness/dynamics/report.py; model `{model.name}`, file sha256 "
            f"`{model.sha256[:16]}`, MuJoCo {mj.__version__}, {time.perf_counter() - t0:.0f} s); regenerate with that "
            "command, do not edit. The loop: harness/dynamics/engine.py (its docstring says what each option means).",
            ""]
    return "\n".join(head + runs + [""] + integ + [""] + sens + [""] + rt + [""] + expl) + "\n"


def cmd_mujoco_report(args: argparse.Namespace) -> int:
    mujoco()                                   # one line naming the install command, before anything else
    model = load_model(args.model)
    out = output_file(REPORT_NAME, args.out)   # before the runs
    figure = output_file(FIGURE_NAME, out.parent / "figures" / FIGURE_NAME)
    text = mujoco_report(model, figure)
    write_atomic(out, text)
    print(text)
    print(f"wrote {out} and {figure}")
    return 0


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=None, help=MODEL_HELP)
    p.add_argument("--out", default=None, help=f"report file (default: ./out/reports/{REPORT_NAME}; the checkout's "
                   f"is harness/reports/{REPORT_NAME})")
    p.set_defaults(func=cmd_mujoco_report)
