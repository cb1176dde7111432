"""``sc-teleop runs``: reproduce-style runs of the laws for any model.

The paper's runs (``sc-teleop reproduce``) start from its arm's configurations phi1, phi2
with its command S; for another arm they mean nothing. This command builds the same
experiment for any model, from the model alone:

* start phi0: the configuration of largest det(J J^T) among START_SAMPLES uniformly random
  ones (fixed seed) within the joints' angle ranges (each intersected with [-pi, pi]), i.e.
  well away from every kinematic singularity and inside the model's limits (``--phi0``
  overrides);
* command S: the pure translation from joint 1 towards the end effector at phi0 (base
  attitude E): the arm stretches out until it reaches the boundary of its workspace, a
  kinematic singularity, as the paper's runs do;
* magnitude l and eps scaled from the paper's runs 2 and 3 on the default arm: l gives
  the SC laws the initial end-effector speed of run 2 (l det(A(phi0)) = 3 det(A(phi1)) of
  rrc7), eps the ratio eps / c^T c(phi0) of run 3 (0.01 / c^T c(phi1) of rrc7); pinv gets
  l det(A(phi0)), the same initial end-effector speed (which it then keeps: J phidot = l S);
* laws: pinv, sc_pinv and (n = 7) sc_nullspace, RK4 with the simulator's stop rules
  (harness/simulate.py): stalled, unstable (|phidot| > 100 rad/s), time limit.

Measured assertions per model (the generic content of the paper's claims C1, C2, C5; each
is printed with its value and bound, the tests hold them):

* R1 pinv is unstable at the singularity: it stops ``unstable`` (|phidot| > 100 rad/s) with
  det(A) <= 0.02 det(A(phi0)), within 1 % of the travel at which sc_pinv comes to rest;
* R2 each SC law keeps the commanded direction: the end effector's distance from the
  commanded line stays <= 1e-6 of its travel (J phidot = l det(A) S, up to integration);
* R3 each SC law comes to rest at the singularity: it stops ``stalled`` with
  det(A) <= 0.02 det(A(phi0)) and a bounded joint speed (peak <= 10x initial);
* R4 the C in the loop (libsct_shared built from the model's generated folder) gives the
  CasADi back end's trajectory: joint angles within 1e-9 rad over the whole run.

The report (``--out DIR``/runs_<model>.md and a figure) lists the runs and R1-R4.

``--engine mujoco`` runs the three laws in the closed loop around MuJoCo's free-floating
dynamics (harness/dynamics/engine.py) and holds R1-R3 on those runs (R4 compares two
kinematic back ends and is not measured); R2 there holds the hand's distance from the line
beyond the set-up's share of it (the servo, the held command, the model's agreement with
MuJoCo: engine.setup_error) to the same bound, so a FAILS is the law's. The report puts
each run beside its kinematic twin and the figure overlays the kinematic runs, dashed.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from sc_teleop.harness.build import check_generated
from sc_teleop.harness.cli import MODEL_HELP
from sc_teleop.harness.clib import Library, load_library
from sc_teleop.harness.dynamics import engine as eng
from sc_teleop.harness.paper.figures import save_figure
from sc_teleop.harness.paper.simulate import (
    EPS_PAPER,
    PHI1,
    STOP_STALLED,
    STOP_UNSTABLE,
    RunSpec,
    SimulationError,
    make_backend,
    simulate,
)
from sc_teleop.harness.paths import make_folder, output_folder, write_atomic
from sc_teleop.harness.progress import Progress, progress
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.defaults import DEFAULT_DT, ELL_PAPER
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import NULLSPACE_JOINTS, has_nullspace
from sc_teleop.symbolic.model import Model

START_SAMPLES = 400
START_SEED = 0
#: time limit of a run [s]: the SC laws slow down exponentially near the singularity, so the
#: stall (|v_e| < STALL_RATIO v0) can take several hundred seconds (Panda: sc_nullspace at 691 s)
T_MAX = 1000.0
#: pinv's step relative to the SC laws': its joint rates grow like 1/det(A) towards the stop
#: (rrc7: travel at the stop 0.28847 m at 0.1 dt, 0.276778 m at 0.03 dt and 0.01 dt)
PINV_STEP = 0.03
#: sc_nullspace's step relative to sc_pinv's: its projection makes a fast start-up transient
#: (Panda: 13 rad/s at t = 0.05 s) that the simulator's 0.01 s RK4 step does not resolve: the
#: end effector's distance from the commanded line is 8.7e-5, 3.9e-6, 2.1e-7 of the travel at
#: steps 0.01, 0.005, 0.0025 s (RK4's h^4: integration error, not the law's)
SC_NULLSPACE_STEP = 0.25
R1_TRAVEL = 0.01
R2_OFF_LINE = 1e-6
R3_DET = 0.02
R3_SPEED = 10.0
R4_PHI = 1e-9


@dataclass
class Check:
    id: str
    what: str
    value: float
    bound: str
    ok: bool

    def line(self) -> str:
        return f"| {self.id} | {self.what} | {self.value:.4g} | {self.bound} | {'holds' if self.ok else 'FAILS'} |"


@dataclass
class ModelRuns:
    model_name: str
    n: int
    phi0: np.ndarray
    S: tuple
    ell: float
    eps: float
    det0: float
    runs: dict = field(default_factory=dict)        # law -> Trajectory (CasADi back end, or the closed loop)
    kin_runs: dict = field(default_factory=dict)    # law -> Trajectory of the kinematic engine (with --engine mujoco)
    c_runs: dict = field(default_factory=dict)      # law -> Trajectory (C back end)
    checks: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)


def _closed_forms_at(builder: Builder) -> Callable[[np.ndarray], tuple[float, float]]:
    """phi -> (det(A), c^T c) (c^T c nan without the null-space vector), one CasADi Function
    for all calls."""
    f = builder.closed_forms()
    with_null = has_nullspace(builder.model.n)

    def at(phi: np.ndarray) -> tuple[float, float]:
        out = f([1, 0, 0, 0], phi)
        return float(out[0]), (float(out[4]) if with_null else float("nan"))
    return at


def experiment(model: Model, phi0: ArrayLike | None = None) -> tuple[np.ndarray, tuple[float, ...], float, float, float]:
    """(phi0, S, l, eps, det(A(phi0))) for ``model`` (module docstring)."""

    b = Builder(model)
    cf_at = _closed_forms_at(b)
    if phi0 is None:
        rng = np.random.default_rng(START_SEED)
        lo, hi = np.maximum(model.phi_min, -np.pi), np.minimum(model.phi_max, np.pi)
        P = rng.uniform(lo, hi, (START_SAMPLES, model.n))
        dets = [cf_at(p)[0] for p in P]
        phi0 = P[int(np.argmax(dets))]
    phi0 = np.asarray(phi0, float)
    if phi0.shape != (model.n,):
        raise SimulationError(f"phi0 needs {model.n} angles, got {phi0.size}")
    det0, cTc0 = cf_at(phi0)
    p_e = np.array(b.kinematics()([1, 0, 0, 0], phi0)[0]).ravel()
    u = p_e - np.asarray(model.c0, float)               # joint 1 -> end effector (R_0 = E, r_0 = 0)
    u /= np.linalg.norm(u)
    S = tuple(float(v) for v in u) + (0.0, 0.0, 0.0)
    det_p, cTc_p = _closed_forms_at(Builder(load_model()))(np.array(PHI1))
    ell = ELL_PAPER * det_p / det0
    eps = EPS_PAPER * cTc0 / cTc_p if has_nullspace(model.n) else 0.0
    return phi0, S, ell, eps, det0


def run_model(model: Model, phi0: ArrayLike | None = None, lib: Library | None = None, dt: float = DEFAULT_DT,
              t_max: float = T_MAX, progress: Progress | None = None, setup: eng.LoopSetup | None = None) -> ModelRuns:
    """The experiment's runs of every law; with ``setup`` the closed loop around MuJoCo
    through ``lib`` (default: the shipped generated C), the kinematic runs beside them."""
    phi0, S, ell, eps, det0 = experiment(model, phi0)
    res = ModelRuns(model.name, model.n, phi0, S, ell, eps, det0)
    laws = ["pinv", "sc_pinv"] + (["sc_nullspace"] if has_nullspace(model.n) else [])
    specs = {
        law: RunSpec(law, law, tuple(phi0), t_max, S=S, ell=ell * det0 if law == "pinv" else ell,
                     param=eps if law == "sc_nullspace" else 0.0,
                     title=f"{model.name}: {law}",
                     step_scale={"pinv": PINV_STEP, "sc_nullspace": SC_NULLSPACE_STEP}.get(law, 1.0))
        for law in laws
    }
    for law, spec in specs.items():
        t0 = time.perf_counter()
        res.runs[law] = tr = simulate(model, spec, dt, "casadi")
        if progress:
            progress(f"  {law:<12} casadi stop: {tr.stop:<10} t = {tr.t[-1]:8.3f} s  travel {tr.travel[-1]:.5f} m  "
                     f"({time.perf_counter() - t0:.1f} s)")
        if setup is not None:
            res.kin_runs[law] = tr
            res.runs[law] = tm = eng.closed_loop(model, spec, setup, lib)
            if progress:
                progress(f"  {law:<12} mujoco stop: {tm.stop:<10} t = {tm.t[-1]:8.3f} s  travel {tm.travel[-1]:.5f} m  "
                         f"({tm.wall:.1f} s)")
        elif lib is not None:
            t0 = time.perf_counter()
            res.c_runs[law] = tc = simulate(model, spec, dt, make_backend("c", model, law, lib=lib))
            if progress:
                progress(f"  {law:<12} c      stop: {tc.stop:<10} t = {tc.t[-1]:8.3f} s  ({time.perf_counter() - t0:.1f} s)")
    res.checks = measure(res)
    return res


def measure(res: ModelRuns) -> list[Check]:
    out = []
    p, s = res.runs["pinv"], res.runs["sc_pinv"]
    det_p = float(p.det_A[-1] / p.det_A[0])
    out.append(Check("R1", f"pinv: det(A) at stop / initial (stop: {p.stop})", det_p,
                     f"unstable and <= {R3_DET:g}", p.stop == STOP_UNSTABLE and det_p <= R3_DET))
    dtr = float(abs(p.travel[-1] - s.travel[-1]) / abs(s.travel[-1]))
    out.append(Check("R1", "pinv's travel at its stop vs sc_pinv's at rest, abs difference / sc_pinv's", dtr,
                     f"<= {R1_TRAVEL:g}", dtr <= R1_TRAVEL))
    for law in ("sc_pinv", "sc_nullspace"):
        tr = res.runs.get(law)
        if tr is None:
            continue
        off = float(tr.law_off_line.max() / max(abs(tr.travel[-1]), 1e-300))
        what = tr.OFF_LINE_WHAT.replace("the line", "the commanded line")
        out.append(Check("R2", f"{law}: {what} / travel", off,
                         f"<= {R2_OFF_LINE:g}", off <= R2_OFF_LINE))
        det_ratio = float(tr.det_A[-1] / tr.det_A[0])
        out.append(Check("R3", f"{law}: det(A) at stop / initial (stop: {tr.stop})", det_ratio,
                         f"stalled and <= {R3_DET:g}", tr.stop == STOP_STALLED and det_ratio <= R3_DET))
        sp = float(tr.joint_speed.max() / tr.joint_speed[0])
        out.append(Check("R3", f"{law}: peak joint speed / initial", sp, f"<= {R3_SPEED:g}", sp <= R3_SPEED))
    for law, tc in res.c_runs.items():
        tr = res.runs[law]
        k = min(len(tr.t), len(tc.t))
        err = float(np.max(np.abs(tr.phi[:k] - tc.phi[:k]))) if k else float("nan")
        same_stop = tc.stop == tr.stop and len(tc.t) == len(tr.t)
        out.append(Check("R4", f"{law}: C back end vs CasADi, max abs difference of phi (same stop and length: "
                               f"{'yes' if same_stop else 'no'})", err, f"<= {R4_PHI:g}, same stop",
                         err <= R4_PHI and same_stop))
    return out


def render(res: ModelRuns, command: str) -> str:
    lines = [f"# Reproduce-style runs: model {res.model_name} (n = {res.n})", "",
             f"Written by `{command}` (harness/paper/runs.py); regenerate with that command, do not edit.", "",
             "Experiment (module docstring of harness/paper/runs.py):", "",
             f"- phi0 = [{', '.join(f'{v:.4f}' for v in res.phi0)}] rad (largest det(A) of {START_SAMPLES} "
             f"random configurations within the angle ranges, seed {START_SEED}), det(A(phi0)) = {res.det0:.4g}",
             f"- S = [{', '.join(f'{v:.4f}' for v in res.S)}] (joint 1 -> end effector), l = {res.ell:.4g}, "
             f"eps = {res.eps:.4g}" + ("" if has_nullspace(res.n) else f" (no sc_nullspace: n != {NULLSPACE_JOINTS})"), "",
             "| law | stop | t [s] | travel [m] | peak joint speed [rad/s] | det(A) stop / initial | "
             "base rotation [deg] |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for law, tr in res.runs.items():
        lines.append(f"| {law} | {tr.stop} | {tr.t[-1]:.3f} | {tr.travel[-1]:.5f} | {tr.joint_speed.max():.4g} | "
                     f"{tr.det_A[-1] / tr.det_A[0]:.3g} | {math.degrees(tr.base_angle[-1]):.4f} |")
    if res.kin_runs:
        lines += ["", "Each run in the closed loop around MuJoCo beside the kinematic engine's (harness/dynamics/engine.py):",
                  "", "| law | stop mujoco / kinematic | travel [m] mujoco / kinematic | max distance from the line [mm] "
                  "mujoco / kinematic | linear momentum drift / (M x peak hand speed) |", "|---|---|---:|---:|---:|"]
        for law, tr in res.runs.items():
            kt = res.kin_runs[law]
            drift = tr.momentum_drift if isinstance(tr, eng.LoopTrajectory) else float("nan")
            lines.append(f"| {law} | {tr.stop} / {kt.stop} | {tr.travel[-1]:.5f} / {kt.travel[-1]:.5f} | "
                         f"{1e3 * tr.off_line.max():.4g} / {1e3 * kt.off_line.max():.3g} | {drift:.3g} |")
    lines += ["", "| id | measured | value | bound | |", "|---|---|---:|---|---|"]
    lines += [c.line() for c in res.checks]
    lines += ["", f"{sum(c.ok for c in res.checks)} of {len(res.checks)} hold."]
    return "\n".join(lines) + "\n"


def figure(res: ModelRuns, path: Path) -> None:
    import matplotlib  # noqa: PLC0415 (backend chosen first)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 (backend chosen first)

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for k, (law, tr) in enumerate(res.runs.items()):
        ax[0].plot(tr.travel, tr.joint_speed, color=f"C{k}", label=law + (" (mujoco)" if res.kin_runs else ""))
        ax[1].semilogy(tr.travel, np.maximum(tr.det_A / tr.det_A[0], 1e-300), color=f"C{k}", label=law)
        if law in res.kin_runs:
            kt = res.kin_runs[law]
            ax[0].plot(kt.travel, kt.joint_speed, "--", color=f"C{k}", lw=0.8, label=f"{law} (kinematic)")
    ax[0].set_ylim(0, 2.5 * max(tr.joint_speed.max() for law, tr in res.runs.items() if law != "pinv"))
    ax[0].set_xlabel("end-effector travel [m]")
    ax[0].set_ylabel("|phidot| [rad/s]")
    ax[1].set_xlabel("end-effector travel [m]")
    ax[1].set_ylabel("det(A) / initial")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend()
    fig.suptitle(f"{res.model_name}: stretching out to the workspace boundary")
    fig.tight_layout()
    save_figure(fig, path)


def cmd_runs(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    if args.generated is not None:
        check_generated(model, args.generated)      # before building: a mismatch is one line, exit 2
    setup = eng.setup_from(args)          # options and MuJoCo's presence checked before the runs
    out = None if args.no_report else output_folder("reports", args.out)   # before the build and the runs
    if out is not None:
        make_folder(out / "figures")
    lib = None if args.generated is None and setup is None else load_library(args.generated, model=model)
    phi0 = None if args.phi0 is None else np.array(args.phi0, float)
    t0 = time.perf_counter()
    try:
        res = run_model(model, phi0, lib, t_max=args.t_max, progress=progress, setup=setup)
    except SimulationError as e:
        raise UsageError(str(e)) from None
    command = "sc-teleop runs" + (f" --model {args.model}" if args.model else "") + \
        (f" --generated {args.generated}" if args.generated else "") + \
        (" --engine mujoco" if setup is not None else "")
    text = render(res, command)
    print(text)
    if out is not None:
        stem = model.name + ("_mujoco" if setup is not None else "")
        write_atomic(out / f"runs_{stem}.md",
                     text.replace("\n\n| law", f"\n\n![runs](figures/runs_{stem}.png)\n\n| law", 1))
        figure(res, make_folder(out / "figures") / f"runs_{stem}.png")
        print(f"wrote {out / f'runs_{stem}.md'} ({time.perf_counter() - t0:.0f} s)")
    return 0 if res.ok else 1


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=None, help=MODEL_HELP)
    p.add_argument("--generated", default=None,
                   help="the model's generated folder, built by `sc-teleop build --generated DIR`: also run "
                        "the generated C in the loop (check R4)")
    p.add_argument("--phi0", type=float, nargs="+", default=None, help="start configuration [rad]")
    p.add_argument("--t-max", type=float, default=T_MAX, help=f"time limit per run [s] (default {T_MAX:g})")
    p.add_argument("--out", default=None, help="report folder (default ./out/reports): runs_<model>.md, figures/")
    p.add_argument("--no-report", action="store_true", help="print only")
    eng.add_options(p)
    p.set_defaults(func=cmd_runs)
