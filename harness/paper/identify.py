"""``sc-teleop identify``: search the model data the paper leaves out (symbolic/MODEL.md) for the
choice that brings the run-3 path closest to phi2 (claim C7).

The paper took phi2 "from the previous path data", a configuration attained shortly after
run 3 started (sc_nullspace from phi1, eq. 13). phi2 therefore tests the reconstruction.
Unknowns and how they are searched (symbolic/MODEL.md, "What is known about the search"):

* Qi(:,2..7): x-rotations of +-pi/2 (consecutive joint axes perpendicular, as the
  Robotics Research arm's alternating roll/pitch modules require): 2^6 sign patterns;
* Qi(:,1): the attitude of frame 1 on the base, which sets the direction of S in frame 1:
  the 24 axis-aligned rotations (roll, pitch, yaw in multiples of pi/2, deduplicated);
* c0 (arm mount on the base): direction +-x, +-y, +-z and length, searched only for the
  best sign patterns (it changes the path little);
* ce, Qe: not searched; S has no angular part, so they do not change the joint path.

Stage 0 (``--no-prune`` skips it): on a run-3 path the end-effector attitude is fixed (S has
no angular part, J n = 0), so link n's attitude relative to the mount changes only by the
base rotation; a sign pattern whose link-n attitude at phi2 differs from that at phi1 by
the angle g is at least (g - THETA_BASE_MAX)/sqrt(n) from phi2 on any path (``gap_bound``,
``claims.c7_lower_bound``). Patterns whose bound exceeds the base model's own distance
cannot win and are not simulated. Stage 1 simulates run 3 (RK4, step ``--dt``, until ``--horizon`` s at l = 3) for every
(Qi1, Qi2..7) with the base model's c0, and scores each by
d = min_t |wrap(phi(t) - phi2)| (2-norm). Stage 2 rescans c0 for the ``--top`` best and
searches c0 continuously (compass search, stage 3) from the
best, and reruns the winner at the reproduction step. Sensitivity: d for every single sign flip
of the winner and for c0 lengths around it. The other claims are secondary evidence:
the early-peak ratio of C3 is reported for every finalist.
"""

from __future__ import annotations

import argparse
import itertools
import math
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from sc_teleop.harness import reference as ref
from sc_teleop.harness.paper.simulate import EPS_PAPER, PHI1, PHI2, S_PAPER, quat_rate, rk4_step, wrap
from sc_teleop.harness.paths import check_file, write_atomic
from sc_teleop.harness.progress import reporter
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.defaults import ELL_PAPER
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.model import Model
from sc_teleop.symbolic.rotations import rot_z, rpy

HALF_PI = math.pi / 2
Progress = Callable[[str], None]
#: Qi(:,1) in multiples of pi/2 that are the 24 distinct axis-aligned rotations
_QUARTERS = (0, 1, 2, -1)


def axis_aligned_rpy() -> list[tuple[int, int, int]]:
    """The 24 axis-aligned rotations as (roll, pitch, yaw) in units of pi/2, first found."""
    seen: list[np.ndarray] = []
    out: list[tuple[int, int, int]] = []
    for r, p, y in itertools.product(_QUARTERS, repeat=3):
        R = np.round(rpy(np.array([r, p, y]) * HALF_PI), 9)
        if not any(np.array_equal(R, S) for S in seen):
            seen.append(R)
            out.append((r, p, y))
    return out


@dataclass(frozen=True)
class Candidate:
    q1: tuple[int, int, int]          # Qi(:,1) in units of pi/2
    signs: tuple[int, ...]            # sign of the x-rotation of Qi(:,2..7)
    c0: tuple[float, float, float]
    yaws: tuple[int, ...] = ()        # yaw (joint-zero offset) of Qi(:,2..7) in units of pi/2

    def yaw(self) -> tuple[int, ...]:
        return self.yaws or (0,) * len(self.signs)

    def qi(self) -> list[tuple[float, float, float]]:
        r, p, y = (v * HALF_PI for v in self.q1)
        return [(r, p, y)] + [(s * HALF_PI, 0.0, y * HALF_PI)
                                                        for s, y in zip(self.signs, self.yaw(), strict=True)]

    def text(self) -> str:
        fmt = lambda k: {0: "0", 1: "pi/2", 2: "pi", -1: "-pi/2", -2: "-pi"}[k]  # noqa: E731
        q1 = "[" + ", ".join(fmt(k) for k in self.q1) + "]"
        sg = "[" + ", ".join("+pi/2" if s > 0 else "-pi/2" for s in self.signs) + "]"
        yw = "" if not any(self.yaw()) else ", yaws [" + ", ".join(fmt(k) for k in self.yaw()) + "]"
        return f"Qi1 = {q1}, Qi2..7 x-rotations {sg}{yw}, c0 = {list(self.c0)} m"


#: assumed bound on the base rotation along run 3 for the pruning (measured ~1 deg; every
#: simulated candidate's maximum is reported so that the assumption is checked)
THETA_BASE_MAX = math.radians(10.0)


def _c0(v: Any) -> tuple[float, float, float]:
    """A mount vector as the candidate holds it."""
    x, y, z = (float(c) for c in v)
    return (x, y, z)


def link_gap(signs: tuple[int, ...], yaws: tuple[int, ...] | None = None) -> float:
    """Angle [rad] between link n's attitude at phi1 and at phi2 relative to frame 1's mount
    (independent of Qi1, c0, ce and the masses)."""

    yaws = yaws or (0,) * len(signs)
    Ra, Rb = np.eye(3), np.eye(3)
    for k in range(len(PHI1)):
        C = np.eye(3) if k == 0 else rpy(np.array([signs[k - 1], 0.0, yaws[k - 1]]) * HALF_PI)
        Ra, Rb = Ra @ C @ rot_z(PHI1[k]), Rb @ C @ rot_z(PHI2[k])
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(math.acos(max(-1.0, min(1.0, c))))


def gap_bound(gap: float, n: int) -> float:
    """Lower bound on min_t |phi(t) - phi2| for a run-3 path (claims.c7_lower_bound) with the
    base rotation at most THETA_BASE_MAX."""
    return max(0.0, gap - THETA_BASE_MAX) / math.sqrt(n)


def static_mismatch(base: Model, cand: Candidate) -> tuple[float, float]:
    """(distance of the end effector at phi2 from the commanded line through its position at
    phi1, travel along the line), positions relative to the system centroid with the base
    attitude held at E (numpy reference kinematics). On a run-3 path the first is the base
    rotation times the lever arm (~1 deg x 2.5 m), and the travel is positive."""

    sd = candidate_model(base, cand).to_spacedyn()
    k1, k2 = ref.kinematics(sd, [1, 0, 0, 0], PHI1), ref.kinematics(sd, [1, 0, 0, 0], PHI2)
    w = (k2["p_e"] - k2["r_0g"]) - (k1["p_e"] - k1["r_0g"])
    u = np.array(S_PAPER[:3])
    s = float(w @ u)
    return float(np.linalg.norm(w - s * u)), s


def candidate_model(base: Model, cand: Candidate) -> Model:
    links = tuple(replace(link, Qi=np.array(q, float)) for link, q in zip(base.links, cand.qi(), strict=True))
    return replace(base, links=links, c0=np.array(cand.c0, float), sha256="candidate", path="(candidate)")


def of_model(model: Model) -> Candidate:
    """The candidate a model file represents (its Qi must be on the search grid)."""
    r, p, y = (int(round(v / HALF_PI)) for v in model.links[0].Qi)
    signs = tuple(int(np.sign(link.Qi[0])) for link in model.links[1:])
    yaws = tuple(int(round(link.Qi[2] / HALF_PI)) for link in model.links[1:])
    return Candidate((r, p, y), signs, _c0(model.c0), yaws if any(yaws) else ())


def run3_path(model: Model, dt: float, horizon: float,
              law_fn: ca.Function | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Run 3 (sc_nullspace from phi1, l = 3, eps = 0.01) by RK4 as in harness.simulate:
    returns (t, phi rows, joint speed, max base rotation angle [rad])."""
    if law_fn is None:

        law_fn = Builder(model).law("sc_nullspace")
    S = np.array(S_PAPER)

    def rates(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = x[:4] * (1.0 / math.sqrt(float(x[:4] @ x[:4])))
        pd, w0 = law_fn(q, x[4:], S, ELL_PAPER, EPS_PAPER)
        pd, w0 = np.array(pd).ravel(), np.array(w0).ravel()
        return np.concatenate([quat_rate(w0, x[:4]), pd]), pd

    x = np.concatenate([[1.0, 0, 0, 0], PHI1])
    k = int(round(horizon / dt))
    P, V = np.zeros((k + 1, model.n)), np.zeros(k + 1)
    P[0] = x[4:]
    qw_min = 1.0
    for i in range(k):
        x, (pd,) = rk4_step(rates, x, dt)
        V[i] = np.linalg.norm(pd)
        x[:4] /= math.sqrt(float(x[:4] @ x[:4]))
        qw_min = min(qw_min, abs(float(x[0])))
        P[i + 1] = x[4:]
        if not np.all(np.isfinite(x)):
            P[i + 1:] = np.nan
            break
    V[-1] = np.linalg.norm(rates(x)[1]) if np.all(np.isfinite(x)) else np.nan
    return np.arange(k + 1) * dt, P, V, 2.0 * math.acos(min(1.0, qw_min))


def score(base: Model, cand: Candidate, dt: float, horizon: float) -> dict[str, Any]:
    model = candidate_model(base, cand)
    t, P, V, base_max = run3_path(model, dt, horizon)
    d = np.linalg.norm(wrap(P - np.array(PHI2)), axis=1)
    d = np.where(np.isfinite(d), d, np.inf)
    i = int(np.argmin(d))
    k05 = int(round(0.5 / dt))
    return {"cand": cand, "d": float(d[i]), "t": float(t[i]), "maxnorm": float(np.abs(wrap(P[i] - PHI2)).max()),
            "early_peak": float(np.nanmax(V[:k05 + 1])), "v0": float(V[0]), "base_max": base_max}


#: the arguments of one ``score``
ScoreArgs = tuple[Model, Candidate, float, float]


def _score_args(a: ScoreArgs) -> dict[str, Any]:
    return score(*a)


def _pool_map(args: list[ScoreArgs], jobs: int, progress: Progress | None = None, label: str = "") -> list[dict[str, Any]]:
    out = []
    if jobs <= 1:
        for k, a in enumerate(args):
            out.append(_score_args(a))
            if progress and (k + 1) % 50 == 0:
                progress(f"  {label}{k + 1}/{len(args)}")
        return out

    with mp.get_context("fork").Pool(jobs) as pool:
        for k, r in enumerate(pool.imap(_score_args, args, chunksize=4)):
            out.append(r)
            if progress and (k + 1) % 100 == 0:
                progress(f"  {label}{k + 1}/{len(args)}")
    return out


def pattern_search_c0(base: Model, start: dict[str, Any], dt: float, horizon: float, jobs: int, progress: Progress | None = None,
                      step: float = 0.5, min_step: float = 0.05, max_evals: int = 120) -> dict:
    """Stage 3: compass search over c0 (continuous, steps +-x, +-y, +-z halved down to
    ``min_step``) from the best grid candidate: how much the mount alone can still gain."""
    cur, evals = start, 0
    while step >= min_step and evals < max_evals:
        c = np.array(cur["cand"].c0)
        trial = []
        for ax in range(3):
            for s in (1.0, -1.0):
                v = c.copy()
                v[ax] += s * step
                trial.append((base, replace(cur["cand"], c0=_c0(v)), dt, horizon))
        res = _pool_map(trial, jobs)
        evals += len(res)
        bestr = min(res, key=lambda r: r["d"])
        if bestr["d"] < cur["d"] - 1e-6:
            cur = bestr
        else:
            step /= 2
    if progress:
        progress(f"stage 3: c0 compass search, {evals} runs: d = {cur['d']:.4f} rad at c0 = {list(cur['cand'].c0)}")
    cur = dict(cur, evals=evals)
    return cur


def c0_grid(lengths: tuple[float, ...]) -> list[tuple[float, float, float]]:
    out = [(0.0, 0.0, 0.0)]
    for L in lengths:
        for ax in range(3):
            for s in (1.0, -1.0):
                v = [0.0, 0.0, 0.0]
                v[ax] = s * L
                out.append(_c0(v))
    return out


def identify(base: Model, qi1: str = "all", dt: float = 0.02, horizon: float = 5.0, top: int = 8,
             c0_lengths: tuple[float, ...] = (0.5, 1.0, 2.0), final_dt: float = 0.01, jobs: int | None = None,
             signs: list[tuple[int, ...]] | None = None, yaw_offsets: tuple[int, ...] = (0, 2), prune: bool = True,
             qi1_keep: int | None = 2, refine_c0: bool = True, progress: Progress | None = None) -> dict[str, Any]:
    """The search of the module docstring; returns the ranked results and the winner.

    Sign/yaw patterns of Qi(:,2..7) whose link attitude gap gives a lower bound (``gap_bound``)
    above the base model's own distance cannot win and are not simulated (``prune``)."""
    jobs = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    ref = of_model(base)
    q1s = axis_aligned_rpy() if qi1 == "all" else [ref.q1]
    sign_set = signs if signs is not None else list(itertools.product((1, -1), repeat=base.n - 1))
    yaw_set = list(itertools.product(tuple(yaw_offsets), repeat=base.n - 1))
    c0 = _c0(base.c0)
    ref_screen = score(base, ref, dt, horizon)
    patterns = [(sg, yw, link_gap(sg, yw)) for sg in sign_set for yw in yaw_set]
    kept = [p for p in patterns if not (prune and gap_bound(p[2], base.n) > ref_screen["d"])]
    stage1 = []
    for sg, yw, _ in kept:
        cands = [Candidate(q1, sg, c0, yw if any(yw) else ()) for q1 in q1s]
        if qi1_keep is not None and qi1_keep < len(cands):
            # heuristic screen (reported as such): Qi1 that put phi2 nearest the line, ahead
            mism = [(static_mismatch(base, c), c) for c in cands]
            cands = [c for (e, s), c in sorted(mism, key=lambda r: r[0][0]) if s > 0][:qi1_keep]
        stage1 += [(base, c, dt, horizon) for c in cands]
    if progress:
        progress(f"stage 0: {len(patterns)} Qi2..7 patterns; {len(patterns) - len(kept)} pruned (attitude-gap "
                 f"lower bound > {ref_screen['d']:.4f} rad, the base model's distance)")
        progress(f"stage 1: {len(stage1)} candidates (Qi1 {len(q1s) if qi1_keep is None else qi1_keep} x patterns "
                 f"{len(kept)}), "
                 f"run 3 to t = {horizon:g} s, dt = {dt:g} s, {jobs} processes")
    r1 = sorted(_pool_map(stage1, jobs, progress, "stage 1 "), key=lambda r: r["d"])
    finalists = r1[:top]
    stage2 = [(base, replace(r["cand"], c0=c), dt, horizon) for r in finalists for c in c0_grid(c0_lengths)]
    if progress:
        progress(f"stage 2: c0 over {len(c0_grid(c0_lengths))} mounts for the {len(finalists)} best: "
                 f"{len(stage2)} runs")
    r2 = sorted(_pool_map(stage2, jobs, progress, "stage 2 "), key=lambda r: r["d"])
    best = r2[0]["cand"]
    refined = None
    if refine_c0:
        # reported as sensitivity only: an off-grid mount fitted to one number is not evidence
        refined = pattern_search_c0(base, r2[0], dt, horizon, jobs, progress)
    final = score(base, best, final_dt, horizon)
    reference = score(base, ref, final_dt, horizon)
    # sensitivity: single sign flips, Qi1 neighbours are the other stage-1 rows, c0 length
    sens = []
    for k in range(len(best.signs)):
        flipped = list(best.signs)
        flipped[k] = -flipped[k]
        sens.append((f"flip Qi{k + 2}", (base, replace(best, signs=tuple(flipped)), final_dt, horizon)))
    norm_c0 = np.linalg.norm(best.c0)
    dir_c0 = np.array(best.c0) / norm_c0 if norm_c0 > 0 else np.array([1.0, 0, 0])
    for L in (0.0, 0.5 * norm_c0, 1.5 * norm_c0 if norm_c0 > 0 else 1.0):
        sens.append((f"|c0| = {L:g} m", (base, replace(best, c0=_c0(L * dir_c0)), final_dt, horizon)))
    sens.append((f"dt = {final_dt / 2:g} s", (base, best, final_dt / 2, horizon)))
    sres = _pool_map([a for _, a in sens], jobs)
    return {"stage1": r1, "stage2": r2, "best": final, "reference": reference,
            "sensitivity": [(lab, r) for (lab, _), r in zip(sens, sres, strict=True)],
            "elapsed": time.perf_counter() - t0, "dt": dt, "final_dt": final_dt, "horizon": horizon,
            "n_stage1": len(stage1), "n_stage2": len(stage2), "n_patterns": len(patterns),
            "n_pruned": len(patterns) - len(kept), "min_gap": min(p[2] for p in patterns),
            "best_gap": link_gap(best.signs, best.yaw()), "ref_screen": ref_screen,
            "base_max": max(r["base_max"] for r in r1 + r2), "refined": refined, "n": base.n}


def report(res: dict[str, Any], base_name: str) -> str:
    b, ref = res["best"], res["reference"]
    lines = [
        f"identify: {res['n_stage1']} + {res['n_stage2']} run-3 paths in {res['elapsed']:.1f} s "
        f"(screen dt = {res['dt']:g} s, horizon {res['horizon']:g} s)",
        f"Qi2..7 patterns: {res['n_patterns']}, pruned by the attitude-gap bound: {res['n_pruned']} "
        f"(bound (gap - {math.degrees(THETA_BASE_MAX):g} deg)/sqrt({res['n']}) > {res['ref_screen']['d']:.4f} rad); "
        f"smallest gap over all patterns {math.degrees(res['min_gap']):.2f} deg",
        f"largest base rotation on any simulated path: {math.degrees(res['base_max']):.2f} deg "
        f"(pruning assumes <= {math.degrees(THETA_BASE_MAX):g} deg)",
        "",
        f"{'rank':>4} {'d_min [rad]':>11} {'max-norm':>9} {'t [s]':>6} {'early peak':>10}  candidate (stage 2, c0 scanned)",
    ]
    for k, r in enumerate(res["stage2"][:10], start=1):
        lines.append(f"{k:>4} {r['d']:>11.4f} {r['maxnorm']:>9.4f} {r['t']:>6.2f} {r['early_peak']:>10.3f}  {r['cand'].text()}")
    lines += ["", f"stage 1 best 5 (c0 of {base_name}):"]
    for r in res["stage1"][:5]:
        lines.append(f"     {r['d']:>11.4f} {r['maxnorm']:>9.4f} {r['t']:>6.2f} {r['early_peak']:>10.3f}  {r['cand'].text()}")
    lines += [
        "",
        f"best at dt = {res['final_dt']:g} s: d_min = {b['d']:.4f} rad (max-norm {b['maxnorm']:.4f}) at t = {b['t']:.3f} s; "
        f"{b['cand'].text()}",
        f"   its link-7 attitude gap {math.degrees(res['best_gap']):.2f} deg, lower bound "
        f"{max(0.0, res['best_gap'] - b['base_max']) / math.sqrt(res['n']):.4f} rad with its base rotation "
        f"{math.degrees(b['base_max']):.2f} deg",
        f"{base_name} at dt = {res['final_dt']:g} s: d_min = {ref['d']:.4f} rad (max-norm {ref['maxnorm']:.4f}) at t = {ref['t']:.3f} s",
        "sensitivity of the best (d_min [rad]):",
    ]
    for lab, r in res["sensitivity"]:
        lines.append(f"   {lab:<16} {r['d']:.4f}")
    if res.get("refined") is not None:
        rf = res["refined"]
        lines.append(f"c0 compass search (stage 3, {rf['evals']} runs, screen dt): d = {rf['d']:.4f} rad at "
                     f"c0 = {[round(v, 3) for v in rf['cand'].c0]} m")
    verdict = ("fits within 0.05 rad" if b["d"] <= 0.05 else
               f"nothing fits within 0.05 rad: best {b['d']:.4f} rad")
    lines.append(f"verdict: {verdict}; improvement over {base_name}: {ref['d'] - b['d']:+.4f} rad")
    return "\n".join(lines)


def cmd_identify(args: argparse.Namespace) -> int:
    base = load_model(args.model)
    signs = None
    if args.signs:
        patterns = args.signs.split(",")
        if any(len(p) != base.n - 1 or not set(p) <= {"+", "-"} for p in patterns):
            raise UsageError(f"--signs: expected patterns of {base.n - 1} '+'/'-', comma-separated")
        signs = [tuple(1 if ch == "+" else -1 for ch in pat) for pat in patterns]
    if not (args.dt > 0 and args.horizon > 0 and args.top >= 1):
        raise UsageError("--dt, --horizon must be positive and --top >= 1")
    out = None if args.out is None else check_file(args.out)     # before the search
    prog = reporter(args.quiet)
    res = identify(base, qi1=args.qi1, dt=args.dt, horizon=args.horizon, top=args.top,
                   c0_lengths=tuple(args.c0_lengths), jobs=args.jobs, signs=signs,
                   yaw_offsets=tuple(args.yaw_offsets), prune=not args.no_prune, qi1_keep=args.qi1_keep,
                   refine_c0=not args.no_refine_c0, progress=prog)
    text = report(res, Path(base.path).name)
    print(text)
    if out is not None:
        write_atomic(out, "```\n$ sc-teleop identify " + " ".join(sys.argv[2:]) + "\n" + text + "\n```\n")
    return 0


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=None, help="base model (masses, cc; default models/rrc7.toml)")
    p.add_argument("--qi1", choices=["all", "model"], default="all",
                   help="Qi(:,1): all 24 axis-aligned rotations, or only the base model's")
    p.add_argument("--signs", default=None, help="restrict Qi2..7 to these sign patterns, e.g. '+----+,+-+--+' "
                   "(6 characters each, comma-separated)")
    p.add_argument("--dt", type=float, default=0.02, help="RK4 step of the screening runs [s] (default 0.02)")
    p.add_argument("--horizon", type=float, default=5.0, help="run-3 time searched for phi2 [s] (default 5)")
    p.add_argument("--top", type=int, default=8, help="finalists whose c0 is rescanned (default 8)")
    p.add_argument("--c0-lengths", type=float, nargs="+", default=[0.5, 1.0, 2.0], help="c0 lengths [m]")
    p.add_argument("--yaw-offsets", type=int, nargs="+", default=[0, 2], choices=[0, 1, 2, -1],
                   help="joint-zero offsets Qi(3,2..7) tried, in units of pi/2 (default: 0 2, i.e. 0 and pi)")
    p.add_argument("--qi1-keep", type=int, default=2,
                   help="per pattern, simulate only the K Qi1 (of 24) that place phi2 nearest the commanded "
                        "line, ahead (heuristic static screen, default 2; 24 = exhaustive)")
    p.add_argument("--no-refine-c0", action="store_true", help="skip the continuous c0 search (stage 3)")
    p.add_argument("--no-prune", action="store_true", help="simulate every pattern (no attitude-gap bound)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: all CPUs)")
    p.add_argument("--out", default=None, help="also write the report to this file")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_identify)
