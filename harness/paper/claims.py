"""The paper's claims C1-C8 (harness/paper/CLAIMS.md) measured on simulated runs.

Every quantity is computed from trajectories of ``harness.simulate``; nothing is stored.
Runs are compared at equal end-effector travel along the commanded line, not at equal
time, because the SC laws slow the end effector by det(J J^T) (harness/paper/CLAIMS.md).

Definitions used where the claim's words need a number (harness/paper/CLAIMS.md gives the rest):

* "near the end" of a run: the states whose travel is at least LATE_FRACTION of the run's
  final travel;
* "joint speed rises" there: the late rebound max_t |phidot(t)| / min_{t_pk <= t' <= t}
  |phidot(t')| over the late states (t_pk the run's early peak) is at least LATE_RISE (a
  monotone decay gives 1);
* "c^T c falls below eps": the quantity the law's clamp compares with eps falls below eps
  in the late states: c^T c for the cofactor reading of sc_nullspace, c_u^T c_u =
  c^T c / det(A) for the unit null-vector reading (symbolic/MATH.md section 5);
* C7's bound: the paper gives phi2 to 4 decimals and says it "matches" a configuration
  of run 3; the claim is read as: some reconstruction fits within C7_BOUND = 0.05 rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from sc_teleop.harness.paper.simulate import EPS_PAPER, PHI1, PHI2, UNSTABLE_SPEED, RunSpec, Trajectory, wrap

#: time limit of every run [s]: long enough that every SC run of the default model stalls
T_MAX = 500.0
#: C8's nullspace run uses l = 0.1 (the joint path does not depend on l, symbolic/MATH.md section 6):
#: at l = 3 its initial joint speed (104 rad/s) already exceeds the 100 rad/s stop rule
ELL_C8 = 0.1
#: step of the non-SC runs (1 and 8) relative to the SC runs': their joint rates grow like
#: 1/det(A) (1/c^T c) towards the stop, and they last a few seconds (at dt = 0.01 s run 1's
#: stop moves by 6 % when the step is halved; at dt/10 by 1e-5)
NON_SC_STEP = 0.1
#: step of the unit null-vector runs (3u, 4u) relative to the SC runs': the clamped projection
#: of the unit reading is stiff near its algorithmic singularity (gain up to |Ht_wphi|^2/eps);
#: at dt = 0.01 s RK4 goes unstable there (a spurious 0.87 rad/s spike in run 3u at t = 115 s
#: that is gone, with every reported value converged, at 0.005 s and below)
UNIT_STEP = 0.5
LATE_FRACTION = 0.9
LATE_RISE = 2.0
EARLY_T = 0.5
C7_BOUND = 0.05
#: C8's "grows without bound (>= 10x initial)"
C8_RISE = 10.0


def paper_runs(t_max: float = T_MAX, variant: str = "cofactor") -> dict[str, RunSpec]:
    """The paper's five runs (symbolic/MATH.md section 6) and the nullspace run of C8.

    ``variant`` selects the null-vector reading of sc_nullspace (runs 3 and 4)."""
    eps = EPS_PAPER
    runs = {
        "run1": RunSpec("run1", "pinv", PHI1, t_max, title="Figure 1: conventional pseudoinverse, phi1",
                        step_scale=NON_SC_STEP),
        "run2": RunSpec("run2", "sc_pinv", PHI1, t_max, title="Figure 2: SC pseudoinverse, phi1"),
        "run3": RunSpec("run3", "sc_nullspace", PHI1, t_max, param=eps, variant=variant,
                        title="Figure 3: SC null-space minimum disturbance, phi1 (non-optimal)"),
        "run4": RunSpec("run4", "sc_nullspace", PHI2, t_max, param=eps, variant=variant,
                        title="Figure 4: SC null-space minimum disturbance, phi2 (optimal)"),
        "run5": RunSpec("run5", "sc_pinv", PHI2, t_max, title="Figure 5: SC pseudoinverse, phi2"),
        "run8": RunSpec("run8", "nullspace", PHI1, t_max, ell=ELL_C8, step_scale=NON_SC_STEP,
                        title=f"C8: conventional null-space law (eq. 9), phi1, l = {ELL_C8:g}"),
    }
    if variant != "cofactor":
        runs = {k: replace(v, step_scale=UNIT_STEP) for k, v in runs.items() if k in ("run3", "run4")}
    return runs


@dataclass
class Quantity:
    """One measured number of a claim, with the bound it is held to."""

    name: str
    value: float
    bound: str           # e.g. ">= 10", "<= 0.02", "< run2 (0.2355)"
    ok: bool
    unit: str = ""
    threshold: float | None = None   # the number the bound compares with (for convergence floors)

    def text(self) -> str:
        v = "nan" if not math.isfinite(self.value) else f"{self.value:.5g}"
        return f"{self.name} = {v}{(' ' + self.unit) if self.unit else ''} ({self.bound})"


@dataclass
class Claim:
    id: str
    figure: str
    words: str
    quantities: list[Quantity] = field(default_factory=list)
    info: list[Quantity] = field(default_factory=list)   # reported, not asserted
    variant: str = "cofactor"

    @property
    def holds(self) -> bool:
        return all(q.ok for q in self.quantities)

    @property
    def verdict(self) -> str:
        return "holds" if self.holds else "FAILS"


def _q(name: str, value: float, op: str, threshold: float, unit: str = "", label: str | None = None) -> Quantity:
    value = float(value)
    ok = {">=": value >= threshold, "<=": value <= threshold, "<": value < threshold,
          ">": value > threshold}[op] and math.isfinite(value)
    return Quantity(name, value, f"{op} {label if label is not None else f'{threshold:g}'}", bool(ok), unit,
                    float(threshold))


def _info(name: str, value: float, unit: str = "") -> Quantity:
    return Quantity(name, float(value), "reported", True, unit, None)


# ------------------------------------------------------------------------ measurements

def _monotone(s: np.ndarray) -> np.ndarray:
    return np.maximum.accumulate(s)


def at_travel(tr: Trajectory, s: float, values: np.ndarray) -> float:
    """values interpolated at travel s (travel is non-decreasing for all five laws)."""
    return float(np.interp(s, _monotone(tr.travel), values))


def clamp_measure(tr: Trajectory) -> np.ndarray:
    """What sc_nullspace's clamp compares with eps: c^T c (cofactor), c^T c/det(A) (unit)."""
    if tr.spec.variant == "unit":
        return tr.cTc / np.maximum(tr.det_A, 1e-300)
    return tr.cTc


def early_peak(tr: Trajectory, t_end: float = EARLY_T) -> tuple[float, float]:
    """(peak joint speed, its time) over t <= t_end, refined by a parabola through the
    three samples around the sampled maximum (peak error O(dt^3) instead of O(dt^2))."""
    k = int(np.searchsorted(tr.t, t_end + 1e-12))
    js = tr.joint_speed[:max(k, 1)]
    i = int(np.argmax(js))
    return _parabolic_extremum(tr.t, js, i)


def _parabolic_extremum(t: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    if 0 < i < len(y) - 1 and abs((t[i + 1] - t[i]) - (t[i] - t[i - 1])) < 1e-12:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            u = 0.5 * (y0 - y2) / den
            if abs(u) <= 1:
                return float(y1 - 0.25 * (y0 - y2) * u), float(t[i] + u * (t[i + 1] - t[i]))
    return float(y[i]), float(t[i])


def late_rise(tr: Trajectory) -> tuple[float, float]:
    """(late rebound of the joint speed, min clamp measure over the late states)."""
    js = tr.joint_speed
    s = tr.travel
    late = s >= LATE_FRACTION * s[-1]
    i_pk = int(np.argmax(js[: max(int(np.searchsorted(tr.t, EARLY_T + 1e-12)), 1)]))
    run_min = np.minimum.accumulate(np.where(np.arange(len(js)) >= i_pk, js, np.inf))
    rebound = np.where(late & (np.arange(len(js)) >= i_pk), js / np.maximum(run_min, 1e-300), 0.0)
    return float(rebound.max()), float(clamp_measure(tr)[late].min())


def distance_to(tr: Trajectory, target: ArrayLike) -> dict[str, float]:
    """min over the run of |wrap(phi(t) - target)| (2-norm, parabola-refined), the max-norm
    and time there."""
    dphi = wrap(tr.phi - np.asarray(target, float))
    d = np.linalg.norm(dphi, axis=1)
    i = int(np.argmin(d))
    dmin, tmin = _parabolic_extremum(tr.t, -d, i)
    return {"min": -dmin, "t": tmin, "maxnorm": float(np.abs(dphi[i]).max()), "index": i}


def orientation_gap(poses: ca.Function, phi_a: ArrayLike, phi_b: ArrayLike) -> float:
    """Angle [rad] between link n's attitude at phi_a and at phi_b, base frame."""
    Ra = np.array(poses([1, 0, 0, 0], np.asarray(phi_a, float))[1])[:, -3:]
    Rb = np.array(poses([1, 0, 0, 0], np.asarray(phi_b, float))[1])[:, -3:]
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(math.acos(max(-1.0, min(1.0, c))))


def c7_lower_bound(gap: float, base_angle_max: float, n: int = 7) -> float:
    """Rigorous lower bound on |phi(t) - phi2| for a path that keeps the end-effector attitude
    (run 3, J n = 0 and S has no angular part): R_n^B(phi(t)) = R_0(t)^T R_n^B(phi1), so
    gap(phi1, phi2) <= |log R_0(t)| + sqrt(n) |phi(t) - phi2| (|sum z_i dphi_i| <= sqrt(n) |dphi|)."""
    return max(0.0, gap - base_angle_max) / math.sqrt(n)


# ------------------------------------------------------------------------ claims

def measure(tr: dict[str, Trajectory], poses: ca.Function | None = None) -> list[Claim]:
    """Claims C1-C8 from the runs of ``paper_runs`` (keys run1..run5, run8)."""
    r1, r2, r3, r4, r5, r8 = (tr[k] for k in ("run1", "run2", "run3", "run4", "run5", "run8"))
    out = []

    c = Claim("C1", "1", "pinv from phi1 tracks the line, then destabilizes because J loses rank")
    c.quantities += [
        _q("peak joint speed / initial", r1.joint_speed.max() / r1.joint_speed[0], ">=", 10),
        _q("det(A) at stop / initial", r1.det_A[-1] / r1.det_A[0], "<=", 0.02),
    ]
    c.info += [_info("travel at stop", r1.travel[-1], "m"), _info("det(A) initial", r1.det_A[0]),
               _info("initial joint speed", r1.joint_speed[0], "rad/s")]
    out.append(c)

    c = Claim("C2", "2", "sc_pinv from phi1: no instability; motion tends to zero at the singularity")
    tenth = r2.t <= r2.t[-1] / 10
    c.quantities += [
        _q("max joint speed / max over first tenth", r2.joint_speed.max() / r2.joint_speed[tenth].max(), "<=", 3),
        _q("end-effector speed at end / initial", r2.ee_speed[-1] / r2.ee_speed[0], "<=", 1e-3),
        _q(r2.OFF_LINE_WHAT, r2.law_off_line.max(), "<=", 1e-6, "m"),
    ]
    if r2.OFF_LINE_WHAT != Trajectory.OFF_LINE_WHAT:          # the closed loop: the hand's whole distance beside it
        c.info.append(_info("max distance from the line", r2.off_line.max(), "m"))
    c.info += [_info("travel", r2.travel[-1], "m"), _info("peak joint speed", r2.joint_speed.max(), "rad/s"),
               _info("run end", r2.t[-1], "s")]
    out.append(c)

    out += measure_nullspace(tr)

    c = Claim("C5", "5", "sc_pinv from phi2: the path length is now larger (than run 4's)")
    c.quantities += [_q("travel run5 / travel run4", r5.travel[-1] / r4.travel[-1], ">", 1)]
    c.info += [_info("travel run5", r5.travel[-1], "m"), _info("travel run4", r4.travel[-1], "m")]
    out.append(c)

    c = Claim("C6", "6", "base attitude reaction: sc_nullspace lower than sc_pinv, but the gain is not big")
    for tag, pin, nul in (("a", r2, r3), ("b", r5, r4)):
        s = min(pin.travel[-1], nul.travel[-1])
        a_p, a_n = at_travel(pin, s, pin.base_angle), at_travel(nul, s, nul.base_angle)
        c.quantities.append(_q(f"({tag}) base angle sc_nullspace / sc_pinv at the largest common travel",
                               a_n / a_p, "<", 1))
        c.info += [_info(f"({tag}) largest common travel", s, "m"),
                   _info(f"({tag}) base angle sc_pinv", math.degrees(a_p), "deg"),
                   _info(f"({tag}) base angle sc_nullspace", math.degrees(a_n), "deg")]
    out.append(c)

    c = Claim("C7", "text", "phi2 matches a configuration attained shortly after the start of run 3")
    dist = distance_to(r3, PHI2)
    c.quantities.append(_q("min |wrap(phi - phi2)| over run 3", dist["min"], "<=", C7_BOUND, "rad"))
    c.info += [_info("max-norm there", dist["maxnorm"], "rad"), _info("at t", dist["t"], "s")]
    if poses is not None:
        gap = orientation_gap(poses, PHI1, PHI2)
        c.info += [_info("link-7 attitude gap phi1 -> phi2", math.degrees(gap), "deg"),
                   _info("lower bound from it", c7_lower_bound(gap, r3.base_angle.max()), "rad")]
    out.append(c)

    c = Claim("C8", "conclusions", "nullspace (eq. 9) destabilizes at algorithmic singularities, sc_nullspace does not")
    c.quantities += c8_quantities(r8, r3)
    x = crossing(r8, C8_RISE * r8.joint_speed[0])
    c.info += [_info(f"det(A) / initial where the joint speed reaches {C8_RISE:g}x initial", x["det_A"] / r8.det_A[0]),
               _info("c^T c / det(A) there (unit-vector measure)", x["cTc"] / x["det_A"]),
               _info("travel there", x["travel"], "m")]
    out.append(c)
    return out


def crossing(tr: Trajectory, speed: float) -> dict:
    """det(A), c^T c and travel where the joint speed first reaches ``speed`` (geometric
    interpolation inside the step; det(A), c^T c > 0). The state at the stop rule itself
    (100 rad/s, a joint motion of 1 rad per 0.01 s step) is not resolved by a fixed step;
    this point is."""
    js = tr.joint_speed
    i = int(np.argmax(js >= speed))
    if js[i] < speed or i == 0:
        return {"det_A": float("nan"), "cTc": float("nan"), "travel": float("nan")}
    u = math.log(speed / js[i - 1]) / math.log(js[i] / js[i - 1])
    geo = lambda v: float(v[i - 1] * (v[i] / v[i - 1]) ** u)  # noqa: E731
    return {"det_A": geo(tr.det_A), "cTc": geo(tr.cTc),
            "travel": float(tr.travel[i - 1] + u * (tr.travel[i] - tr.travel[i - 1]))}


def c8_quantities(r8: Trajectory, r3: Trajectory) -> list[Quantity]:
    x = crossing(r8, C8_RISE * r8.joint_speed[0])
    m8 = x["cTc"] if r3.spec.variant == "cofactor" else x["cTc"] / x["det_A"]
    label = "c^T c" if r3.spec.variant == "cofactor" else "c_u^T c_u = c^T c/det(A)"
    return [
        _q("nullspace: peak joint speed / initial", r8.joint_speed.max() / r8.joint_speed[0], ">=", C8_RISE),
        _q(f"nullspace: {label} where the joint speed reaches {C8_RISE:g}x initial", m8, "<", EPS_PAPER,
           label="eps"),
        _q("sc_nullspace (run 3): max joint speed", r3.joint_speed.max(), "<", UNSTABLE_SPEED, "rad/s"),
    ]


def measure_nullspace(tr: dict[str, Trajectory]) -> list[Claim]:
    """C3 and C4 (and for a non-default variant C8's sc_nullspace part) from runs 2, 3, 4."""
    r2, r3, r4 = tr["run2"], tr["run3"], tr["run4"]
    var = r3.spec.variant
    out = []
    c = Claim("C3", "3", "sc_nullspace from phi1: fast reconfiguration at the start; speed-up at the end "
                         "as c vanishes; travels less than sc_pinv", variant=var)
    pk3, _ = early_peak(r3)
    pk2, _ = early_peak(r2)
    rise, cmin = late_rise(r3)
    c.quantities += [
        _q("early peak joint speed run3 / run2 (t <= 0.5 s)", pk3 / pk2, ">=", 5),
        _q("late joint-speed rebound", rise, ">=", LATE_RISE),
        _q("late min of the clamp measure", cmin, "<", EPS_PAPER, label="eps"),
        _q("travel run3 / run2", r3.travel[-1] / r2.travel[-1], "<", 1),
    ]
    c.info += [_info("early peak run3", pk3, "rad/s"), _info("early peak run2", pk2, "rad/s"),
               _info("travel run3", r3.travel[-1], "m"), _info("travel run2", r2.travel[-1], "m")]
    out.append(c)

    c = Claim("C4", "4", "sc_nullspace from phi2: no fast initial motion; the end-of-motion problem remains",
              variant=var)
    rise4, cmin4 = late_rise(r4)
    c.quantities += [
        _q("initial joint speed run4 / early peak run3", r4.joint_speed[0] / pk3, "<=", 0.2),
        _q("late joint-speed rebound", rise4, ">=", LATE_RISE),
        _q("late min of the clamp measure", cmin4, "<", EPS_PAPER, label="eps"),
    ]
    c.info += [_info("initial joint speed run4", r4.joint_speed[0], "rad/s")]
    out.append(c)
    return out


def all_quantities(claims: list[Claim]) -> dict[str, Quantity]:
    """Every asserted and reported quantity by a unique key (for the step-halving check)."""
    out = {}
    for c in claims:
        for q in c.quantities + c.info:
            out[f"{c.id}/{c.variant}/{q.name}"] = q
    return out


def failing(claim: Claim) -> list[Quantity]:
    """The sub-checks of ``claim`` that fail, in the claim's order."""
    return [q for q in claim.quantities if not q.ok]


def table(claims: list[Claim]) -> str:
    """The claims table as plain text (what `sc-teleop reproduce` prints): a claim's first
    line shows the sub-check that decides its verdict (for a failing claim, its first
    failing one, with its value and bound), then the claim's other sub-checks; after the
    table, one line per failing claim names every sub-check that fails."""
    lines = [f"{'claim':<6} {'reading':<9} {'verdict':<7}  measured (bound)", "-" * 100]
    for c in claims:
        bad = failing(c)
        shown = bad + [q for q in c.quantities if q.ok]
        for k, q in enumerate(shown):
            head = f"{c.id:<6} {c.variant:<9} {c.verdict:<7}" if k == 0 else " " * 24
            lines.append(f"{head}  {q.text()}{'' if q.ok else '   <- fails'}")
        for q in c.info:
            lines.append(f"{'':<24}  {q.name} = {q.value:.4g}{(' ' + q.unit) if q.unit else ''}")
    fails = [c for c in claims if not c.holds]
    if fails:
        lines += ["", f"{len(fails)} of {len(claims)} claims fail:"]
        lines += [f"  {c.id} {c.variant} FAILS: " + "; ".join(q.text() for q in failing(c)) for c in fails]
    return "\n".join(lines)
