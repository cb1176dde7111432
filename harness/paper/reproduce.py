"""``sc-teleop reproduce``: the paper's runs (symbolic/MATH.md section 6), Figures 1-6 and claims C1-C8.

Writes into DIR (default ``out/reproduce/``): ``runs/<run>.csv`` (t, phi, phidot, p_e,
base rotation vector, det(A), c^T c and helpers), ``figures/figure1..6.png`` and
``reproduce.md`` (the runs and the claims table); prints the claims table.
Runs 3 and 4 (and C3, C4, C8) are also evaluated with the unit null-vector reading of
sc_nullspace (symbolic/MATH.md section 5, open question), which exists in the CasADi back end only.

``--engine mujoco`` runs the paper's runs in the closed loop around MuJoCo's free-floating
dynamics instead (harness/dynamics/engine.py): the CSVs, Figures 1-6 (with the kinematic
engine's trajectory overlaid, dashed) and claims C1-C8 (the default reading: the unit
reading is not in the generated C) are those of the MuJoCo runs, and the report adds a
table of each run beside its kinematic twin. C2's bound on the line holds there the hand's
distance beyond the set-up's share (engine.setup_error: the servo, the held command, the
model's agreement with MuJoCo), the law's own motion.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from sc_teleop.harness.cli import MODEL_HELP
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.dynamics import engine as eng
from sc_teleop.harness.paper import claims as cl
from sc_teleop.harness.paper import figures
from sc_teleop.harness.paper.simulate import SimulationError, Trajectory, make_backend, simulate
from sc_teleop.harness.paths import make_folder, output_folder, write_atomic
from sc_teleop.harness.progress import Progress, reporter
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.defaults import DEFAULT_DT
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import NULLSPACE_JOINTS, has_nullspace
from sc_teleop.symbolic.model import Model

OUT_SUB = "reproduce"
REPORT = "reproduce.md"


Runs = tuple[dict[str, Trajectory], dict[str, Trajectory]]


def simulate_all(model: Model, backend: str = "casadi", dt: float = DEFAULT_DT, t_max: float = cl.T_MAX,
                 progress: Progress | None = None, unit_reading: bool = True) -> Runs:
    """(runs of the default reading, runs 3 and 4 of the unit null-vector reading, empty
    without ``unit_reading``)."""
    lib = load_library(model=model) if backend == "c" else None
    out, unit = {}, {}
    for key, spec in cl.paper_runs(t_max).items():
        t0 = time.perf_counter()
        be = make_backend(backend, model, spec.law, spec.variant, **({"lib": lib} if lib else {}))
        out[key] = tr = simulate(model, spec, dt, be)
        if progress:
            progress(f"  {key} {spec.law:<12} {backend:<6} stop: {tr.stop:<10} t = {tr.t[-1]:8.3f} s  "
                     f"travel {tr.travel[-1]:.5f} m  ({time.perf_counter() - t0:.1f} s)")
    for key, spec in (cl.paper_runs(t_max, "unit") if unit_reading else {}).items():
        t0 = time.perf_counter()
        unit[key] = tr = simulate(model, spec, dt, "casadi")
        if progress:
            progress(f"  {key} {spec.law:<12} unit n (casadi) stop: {tr.stop:<10} t = {tr.t[-1]:8.3f} s  "
                     f"travel {tr.travel[-1]:.5f} m  ({time.perf_counter() - t0:.1f} s)")
    return out, unit


def closed_loop_all(model: Model, setup: eng.LoopSetup, t_max: float = cl.T_MAX,
                    progress: Progress | None = None) -> dict[str, Trajectory]:
    """The paper's runs (default reading) in the closed loop around MuJoCo."""
    lib = load_library(model=model)
    out: dict[str, Trajectory] = {}
    for key, spec in cl.paper_runs(t_max).items():
        out[key] = tr = eng.closed_loop(model, spec, setup, lib)
        if progress:
            progress(f"  {key} {spec.law:<12} mujoco stop: {tr.stop:<10} t = {tr.t[-1]:8.3f} s  "
                     f"travel {tr.travel[-1]:.5f} m  ({tr.wall:.1f} s)")
    return out


def engine_table(runs: dict[str, Trajectory], kin: dict[str, Trajectory]) -> list[str]:
    """Each closed-loop run beside its kinematic twin."""
    lines = ["| run | law | stop mujoco / kinematic | t end [s] mujoco / kinematic | travel [m] mujoco / kinematic | "
             "max distance from the line [mm] mujoco / kinematic | peak joint speed [rad/s] mujoco / kinematic | "
             "base angle end [deg] mujoco / kinematic | linear momentum drift / (M x peak hand speed) | "
             "wall [s] |",
             "|---|---|---|---|---|---|---|---|---|---:|"]
    for k, tr in runs.items():
        kt = kin[k]
        drift = tr.momentum_drift if isinstance(tr, eng.LoopTrajectory) else float("nan")
        wall = tr.wall if isinstance(tr, eng.LoopTrajectory) else float("nan")
        lines.append(f"| {k} | {tr.spec.law} | {tr.stop} / {kt.stop} | {tr.t[-1]:.3f} / {kt.t[-1]:.3f} | "
                     f"{tr.travel[-1]:.5f} / {kt.travel[-1]:.5f} | {1e3 * tr.off_line.max():.4g} / "
                     f"{1e3 * kt.off_line.max():.3g} | {tr.joint_speed.max():.4g} / {kt.joint_speed.max():.4g} | "
                     f"{math.degrees(tr.base_angle[-1]):.4f} / {math.degrees(kt.base_angle[-1]):.4f} | "
                     f"{drift:.3g} | {wall:.1f} |")
    return lines


_CACHE: dict[tuple[str, str, float, float], Runs] = {}


def cached_runs(model: Model, backend: str = "casadi", dt: float = DEFAULT_DT, t_max: float = cl.T_MAX) -> Runs:
    """``simulate_all`` memoized per (model file, back end, step, time limit): the tests of
    the claims, the step-halving check and the back-end comparison share the same runs."""
    key = (model.sha256, backend, dt, t_max)
    if key not in _CACHE:
        _CACHE[key] = simulate_all(model, backend, dt, t_max)
    return _CACHE[key]


def measure_all(model: Model, runs: dict[str, Trajectory], unit: dict[str, Trajectory]) -> list[cl.Claim]:
    """C1-C8 for the cofactor reading, then C3, C4, C8 for the unit null-vector reading
    (none where ``unit`` is empty)."""

    poses = Builder(model).body_poses()
    claims = cl.measure(runs, poses)
    if not unit:
        return claims
    u = dict(runs, run3=unit["run3"], run4=unit["run4"])
    claims += cl.measure_nullspace(u)
    c8 = cl.Claim("C8", "conclusions", "nullspace destabilizes at algorithmic singularities, sc_nullspace does not",
                  variant="unit")
    c8.quantities += cl.c8_quantities(runs["run8"], unit["run3"])
    claims.append(c8)
    return claims


def speedup_answer(claims: list[cl.Claim]) -> str:
    """Which null-vector reading reproduces the late speed-up of Figure 3 (C3, C4)."""
    res = {}
    if not any(c.variant == "unit" for c in claims):
        return "the unit null-vector reading is not in the generated C: not evaluated by the MuJoCo engine."
    for c in claims:
        if c.id in ("C3", "C4"):
            q = next(q for q in c.quantities if q.name == "late joint-speed rebound")
            m = next(q for q in c.quantities if q.name == "late min of the clamp measure")
            res[(c.id, c.variant)] = (q, m)
    parts, winners = [], []
    for var in ("cofactor", "unit"):
        (q3, m3), (q4, m4) = res[("C3", var)], res[("C4", var)]
        parts.append(f"{var}: late rebound run 3 {q3.value:.3g}, run 4 {q4.value:.3g} (needs >= {cl.LATE_RISE:g}); "
                     f"late min clamp measure run 3 {m3.value:.3g}, run 4 {m4.value:.3g} (needs < eps)")
        if q3.ok and m3.ok:
            winners.append(var)
    verdict = ("neither reading reproduces the late speed-up" if not winners else
               f"the late speed-up is reproduced by: {', '.join(winners)}")
    return verdict + ". " + "; ".join(parts) + "."


def run_table(runs: dict[str, Trajectory]) -> list[str]:
    lines = ["| run | law | reading | l | RK4 step [s] | stop | t end [s] | travel [m] | peak joint speed [rad/s] | "
             "det(A) start -> end | c^T c start -> end | base angle end [deg] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for k, tr in runs.items():
        lines.append(f"| {k} | {tr.spec.law} | {tr.spec.variant if tr.spec.law == 'sc_nullspace' else '-'} | "
                     f"{tr.spec.ell:g} | {tr.dt:g} | {tr.stop} | {tr.t[-1]:.3f} | {tr.travel[-1]:.5f} | "
                     f"{tr.joint_speed.max():.4g} | {tr.det_A[0]:.3g} -> {tr.det_A[-1]:.3g} | "
                     f"{tr.cTc[0]:.3g} -> {tr.cTc[-1]:.3g} | {math.degrees(tr.base_angle[-1]):.4f} |")
    return lines


def claims_markdown(claims: list[cl.Claim]) -> list[str]:
    lines = ["| claim | figure | reading | verdict | measured (bound) |", "|---|---|---|---|---|"]
    for c in claims:
        meas = "<br>".join(q.text() + ("" if q.ok else " **fails**") for q in c.quantities)
        info = "<br>".join(f"{q.name} = {q.value:.4g}{(' ' + q.unit) if q.unit else ''}" for q in c.info)
        lines.append(f"| {c.id} | {c.figure} | {c.variant} | {c.verdict} | {meas}"
                     f"{'<br>*' + info + '*' if info else ''} |")
    return lines


def write_report(path: Path, model: Model, backend: str, dt: float, t_max: float, runs: dict[str, Trajectory],
                 unit: dict[str, Trajectory],
                 claims: list[cl.Claim], elapsed: float, figs_rel: str = "figures",
                 setup: eng.LoopSetup | None = None, kin: dict[str, Trajectory] | None = None) -> None:
    closed = [] if setup is None or kin is None else [
        "## Engine: closed loop around MuJoCo",
        "",
        f"{setup.describe()} (harness/dynamics/engine.py). The runs, claims and figures below are the MuJoCo runs; "
        f"the kinematic engine's runs (back end `{backend}`, RK4 step {dt:g} s) are beside them here and dashed "
        "in the figures. The unit null-vector reading (runs 3u, 4u) is not in the generated C and not run.",
        "",
        *engine_table(runs, kin),
        "",
    ]
    lines = [
        "# Reproduction of Nenchev & Yoshida: runs, Figures 1-6, claims C1-C8",
        "",
        f"Written by `sc-teleop reproduce` (model `{model.name}`, file sha256 `{model.sha256[:16]}`, "
        f"back end `{backend}`, RK4 step {dt:g} s, time limit {t_max:g} s, {elapsed:.1f} s). "
        "S = [-1/sqrt2, 0, -1/sqrt2, 0, 0, 0], l = 3, eps = 0.01 (symbolic/MATH.md section 6); "
        f"the C8 run uses l = {cl.ELL_C8:g} (same joint path, symbolic/MATH.md section 6). "
        "Stop rules: end-effector speed < 1e-6 of initial (stalled), joint speed > 100 rad/s "
        "(unstable), time limit.",
        "",
        *closed,
        "## Runs",
        "",
        *run_table(dict(runs, **{f"{k}_unit": v for k, v in unit.items()})),
        "",
        "## Claims",
        "",
        "Definitions: `harness/paper/claims.py`; a claim that fails is kept as harness/paper/CLAIMS.md states it "
        "and its test is an expected failure (`tests/test_paper_claims.py`).",
        "",
        *claims_markdown(claims),
        "",
        "**Open question (symbolic/MATH.md section 5), the null-vector reading:** " + speedup_answer(claims),
        "",
        "## Figures",
        "",
    ]
    for k in range(1, 7):
        lines += [f"![Figure {k}]({figs_rel}/figure{k}.png)", ""]
    if unit:
        lines += ["Figures 3 and 4 with the unit null vector n/|n| (symbolic/MATH.md section 5):", ""]
    for k in (3, 4) if unit else ():
        lines += [f"![Figure {k}, unit null vector]({figs_rel}/figure{k}_unit.png)", ""]
    write_atomic(path, "\n".join(lines) + "\n")


def reproduce(out: Path, backend: str = "casadi", dt: float = DEFAULT_DT, t_max: float = cl.T_MAX,
              model_path: str | Path | None = None, csv: bool = True, quiet: bool = False,
              setup: eng.LoopSetup | None = None) -> list[cl.Claim]:
    """The runs, figures, claims and report into ``out``; ``setup``: the closed loop around
    MuJoCo (None: the kinematic engine)."""
    progress = reporter(quiet)
    t0 = time.perf_counter()
    model = load_model(model_path)
    if progress:
        progress(f"simulating the paper's runs ({backend}, dt = {dt:g} s, t <= {t_max:g} s)")
    make_folder(out)
    runs, unit = simulate_all(model, backend, dt, t_max, progress, unit_reading=setup is None)
    kin = None
    if setup is not None:
        if progress:
            progress(f"the paper's runs in the closed loop: {setup.describe()}")
        kin, runs = runs, closed_loop_all(model, setup, t_max, progress)
    if csv:
        make_folder(out / "runs")
        for k, tr in list(runs.items()) + [(f"{k}_unit", v) for k, v in unit.items()]:
            tr.write_csv(out / "runs" / f"{k}.csv")
    if progress:
        progress("drawing Figures 1-6")
    figures.all_figures(runs, out / "figures", unit, overlay=kin)
    claims = measure_all(model, runs, unit)
    write_report(out / REPORT, model, backend, dt, t_max, runs, unit, claims, time.perf_counter() - t0,
                 setup=setup, kin=kin)
    print(cl.table(claims))
    print(speedup_answer(claims))
    print(f"wrote {out / REPORT}, {out / 'figures'}" + (f", {out / 'runs'}" if csv else "")
          + f" ({time.perf_counter() - t0:.1f} s)")
    return claims


def cmd_reproduce(args: argparse.Namespace) -> int:
    if not (args.dt > 0) or not (args.t_max > 0):
        raise UsageError("--dt and --t-max must be positive")
    model = load_model(args.model)
    if not has_nullspace(model.n):
        raise UsageError(f"{model.path}: links: reproduce needs n = {NULLSPACE_JOINTS} joints (the paper's runs use "
                         f"the nullspace laws); model has n = {model.n}")
    setup = eng.setup_from(args)           # options and MuJoCo's presence checked before the runs
    out = output_folder(OUT_SUB, args.out)     # before the runs: a folder that cannot be written is one line
    make_folder(out / "figures")               # and so are the ones inside it
    if not args.no_csv:
        make_folder(out / "runs")
    if args.backend == "c" or setup is not None:
        load_library(model=model)          # built first: a build error before the runs
    try:
        reproduce(out, args.backend, args.dt, args.t_max, args.model, not args.no_csv, args.quiet, setup)
    except SimulationError as e:
        raise UsageError(str(e)) from None
    return 0


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=None, help=f"output folder (default: ./out/{OUT_SUB}/)")
    p.add_argument("--backend", choices=["casadi", "c"], default="casadi",
                   help="CasADi Functions or the generated C in the loop (libsct_shared of the shipped generated/)")
    p.add_argument("--dt", type=float, default=DEFAULT_DT, help=f"RK4 step [s] (default {DEFAULT_DT:g})")
    p.add_argument("--t-max", type=float, default=cl.T_MAX, help=f"time limit per run [s] (default {cl.T_MAX:g})")
    p.add_argument("--model", default=None, help=MODEL_HELP)
    p.add_argument("--no-csv", action="store_true", help="skip the CSV files")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    eng.add_options(p)
    p.set_defaults(func=cmd_reproduce)


def main_job_step() -> int:
    """`sc-teleop all`: reproduce with the defaults into ./out/reproduce/ (prints the claims table)."""
    return cmd_reproduce(argparse.Namespace(out=None, backend="casadi", dt=DEFAULT_DT,
                                            t_max=cl.T_MAX, model=None, no_csv=False, quiet=False, engine="kinematic"))
