"""Float accuracy of the SC laws: `sc-teleop float-accuracy`.

For sc_pinv and sc_nullspace, the float C (sct_f_*) against the double C (sct_d_*) on
identical inputs, binned

* by det(A)/typical in decades [1, 1e-1), [1e-1, 1e-2), ..., [1e-11, 1e-12]
  (configurations stepped out of a kinematic singularity along a random direction by
  bisection to a target ratio drawn log-uniformly in the decade, as
  ``SingularSearch.near_singular`` does), and
* by c^T c in decades (>= 1 from random configurations; below 1 stepped out of an
  algorithmic singularity c = 0 found by ``AlgorithmicSearch``; only points with
  det(A) >= 1e-2 typical are kept, so the bin isolates the algorithmic singularity).

Inputs: random unit S, ell = 1, eps = 0.01. Every input is rounded to float32 first (the
quaternion normalized in double as ``api_normalized`` does, then rounded), and the same
numbers are fed to both precisions, so the measured error is the float arithmetic only.

Measures per sample: direction error = angle between float and double phidot [deg]
(2 atan2(|u_f - u_d|, |u_f + u_d|) with unit vectors u: accurate at small angles);
magnitude error = | |f| - |d| | / |d|. The SC rates shrink like det(A) near a kinematic
singularity, so an error relative to phidot's own size is the meaningful measure there
(compare.py's errors are in units of the typical size, which hides it).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from sc_teleop.codegen.emit import generate_raw, postprocess
from sc_teleop.codegen.spec import Status
from sc_teleop.harness import process
from sc_teleop.harness.bisection import bisect_many
from sc_teleop.harness.checks.pair import LibraryPair
from sc_teleop.harness.clib import RawFunction
from sc_teleop.harness.compare import api_normalized
from sc_teleop.harness.configs import (
    AlgorithmicSearch,
    Measures,
    SingularSearch,
    casadi_measures,
    library_measures,
    random_phi,
    random_quat,
)
from sc_teleop.harness.paths import output_file, write_atomic
from sc_teleop.harness.progress import reporter
from sc_teleop.symbolic import closed_forms as cf
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import LAW_REFLECTIONS, SX_OPS, Builder
from sc_teleop.symbolic.kinematics import point_jacobians, skew
from sc_teleop.symbolic.laws import LAW_PARAM, SC_LAWS, has_nullspace
from sc_teleop.symbolic.momentum import inv3_spd

#: a bin (upper edge, lower edge); a progress callback
Bin = tuple[float, float]
Progress = Callable[[str], None]
EPS = LAW_PARAM["sc_nullspace"]
ELL = 1.0
#: det(A)/typical decade bins: (hi, lo), the first is [1, 1e-1)
DET_BINS = [(10.0 ** -k, 10.0 ** -(k + 1)) for k in range(12)]
#: c^T c bins [kg^2 m^4]: (hi, lo); hi = inf for ">= 1"; the last spans two decades
CTC_BINS = [(np.inf, 1.0)] + [(10.0 ** -k, 10.0 ** -(k + 1)) for k in range(6)] + [(1e-6, 1e-8)]
DIAG_PER_BIN = 50
REPORT_NAME = "float_accuracy.md"

#: The precision a user can count on (README_float.md), checked by the command on every
#: run and asserted by tests/test_float_accuracy.py: (group, lowest bin edge, laws,
#: max direction error [deg], max magnitude error) over every sample of every bin of
#: that group whose lower edge is >= the given one. Measured maxima (200 per bin, seeds
#: 0, 1, 2) are 2-3x below the direction bounds and 2.5-7x below the magnitude bounds.
GUARANTEES = (
    ("det", 1e-6, SC_LAWS, 0.1, 3e-3),
    ("det", 1e-8, SC_LAWS, 1.0, 2e-2),
    ("cTc", 1e-2, ("sc_pinv",), 0.01, 1e-4),
    ("cTc", 1e-8, ("sc_pinv",), 0.01, 1e-4),
    ("cTc", 1e-2, ("sc_nullspace",), 0.3, 3e-3),
    ("cTc", 1e-8, ("sc_nullspace",), 3.0, 5e-2),
)
#: the deepest det(A) bins carry no bound but this: the median direction error [deg]
DEEP_MEDIAN_DEG = 5.0


def _bin_label(hi: float, lo: float, what: str) -> str:
    if np.isinf(hi):
        return f">= {lo:g}"
    return f"[{hi:.0e}, {lo:.0e})".replace("e+00", "").replace("1e-0", "1e-").replace("1e-01", "1e-1")


@dataclass
class Sample:
    group: str          # "det" or "cTc"
    bin: int
    quat: np.ndarray
    phi: np.ndarray
    S: np.ndarray
    det_ratio: float
    ctc: float


def _f32(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def _bisect_out(measure: Callable[[np.ndarray], np.ndarray], PS: np.ndarray, U: np.ndarray, target: np.ndarray,
                iters: int = 80) -> np.ndarray:
    """Rows ps + t u with measure(.) = target, t by bisection in log t (the measure grows
    ~t^2), all rows in one halving loop (``measure``: one batch evaluation of many rows)."""
    hi = np.log(0.5)
    far = PS + np.exp(hi) * U
    lo_s, hi_s = bisect_many(lambda s: measure(PS + np.exp(s)[:, None] * U) < target,
                             np.full(len(PS), -20.0), np.full(len(PS), hi), iters)
    out = PS + np.exp(0.5 * (lo_s + hi_s))[:, None] * U
    return np.where((measure(far) < target)[:, None], far, out)


def make_samples(per_bin: int, seed: int, det_bins: list[Bin] = DET_BINS, ctc_bins: list[Bin] = CTC_BINS,
                 progress: Progress | None = None, measures: Measures | None = None) -> tuple[list[Sample], float]:
    """(samples, typical det(A)): per_bin samples in every det(A) and c^T c bin.

    ``measures``: det(A) and c^T c of many rows (configs.library_measures: the double C's
    batch entry; CasADi's Function if not given, the same numbers). Each bin draws its
    candidates in rounds of as many as are missing (a one-at-a-time search would draw them
    all too) and bisects them together."""

    rng = np.random.default_rng(seed)
    model = load_model()
    builder = Builder(model)
    measures = casadi_measures(builder) if measures is None else measures
    ss, alg = SingularSearch(builder, measures), AlgorithmicSearch(builder)
    typical = ss.typical_det(rng, 400)
    det_of = lambda P: measures(P)[0]   # noqa: E731
    ctc_of = lambda P: measures(P)[1]   # noqa: E731
    raw: list[tuple[str, int, np.ndarray]] = []   # (group, bin, phi)
    for b, (hi, lo) in enumerate(det_bins):
        got = 0
        while got < per_bin:
            ps_l: list[np.ndarray] = []
            u_l: list[np.ndarray] = []
            t_l: list[float] = []
            while len(ps_l) < per_bin - got:
                ps = ss.to_singular(random_phi(rng, 1, model.n)[0])
                if ps is None:
                    continue
                u = rng.standard_normal(model.n)
                u_l.append(u / np.linalg.norm(u))
                t_l.append(typical * 10 ** rng.uniform(np.log10(lo), np.log10(hi)))
                ps_l.append(ps)
            P = _f32(_bisect_out(det_of, np.array(ps_l), np.array(u_l), np.array(t_l)))
            r = det_of(P) / typical
            for i in range(len(P)):
                if lo <= r[i] <= hi:
                    raw.append(("det", b, P[i]))
                    got += 1
        if progress:
            progress(f"det(A) bin {b + 1}/{len(det_bins)}: {per_bin} configurations")
    for b, (hi, lo) in enumerate(ctc_bins):
        got = 0
        while got < per_bin:
            if np.isinf(hi):
                P = _f32(random_phi(rng, per_bin - got, model.n))
            else:
                pa_l: list[np.ndarray] = []
                u_l = []
                t_l = []
                while len(pa_l) < per_bin - got:
                    pa = alg.solve(random_phi(rng, 1, model.n)[0])
                    if pa is None or det_of(pa[None, :])[0] < 1e-2 * typical:
                        continue
                    u = rng.standard_normal(model.n)
                    u_l.append(u / np.linalg.norm(u))
                    t_l.append(10 ** rng.uniform(np.log10(lo), np.log10(hi)))
                    pa_l.append(pa)
                P = _f32(_bisect_out(ctc_of, np.array(pa_l), np.array(u_l), np.array(t_l)))
            d, c = measures(P)
            for i in range(len(P)):
                if lo <= c[i] < hi and d[i] >= 1e-2 * typical:
                    raw.append(("cTc", b, P[i]))
                    got += 1
        if progress:
            progress(f"c^T c bin {b + 1}/{len(ctc_bins)}: {per_bin} configurations")
    k = len(raw)
    quat = _f32(api_normalized(random_quat(rng, k)))
    S = rng.standard_normal((k, 6))
    S = _f32(S / np.linalg.norm(S, axis=1, keepdims=True))
    phis = np.array([p for _, _, p in raw]).reshape(k, model.n)
    d, c = measures(phis)
    out = [Sample(g, bb, quat[i], p, S[i], d[i] / typical, c[i]) for i, (g, bb, p) in enumerate(raw)]
    return out, typical


def phidot(libs: LibraryPair, prec: str, law: str, quat: np.ndarray, phi: np.ndarray, S: np.ndarray,
           ell: float = ELL, eps: float = EPS) -> np.ndarray:
    """The law's phidot of the C in ``prec`` ("d" or "f"), one sample or a batch (leading
    N); any nonzero status is an error (the samples are regular)."""
    r = libs[prec].call(law, quat, phi, S, ell, eps)
    if np.any(np.asarray(r["status"]) != Status.SCT_OK):
        raise RuntimeError(f"sct_{prec}_{law}: status {np.max(r['status'])}")
    return np.asarray(r["phidot"]).astype(np.float64)


def direction_deg(f: np.ndarray, d: np.ndarray) -> float:
    uf, ud = f / np.linalg.norm(f), d / np.linalg.norm(d)
    return float(np.degrees(2.0 * np.arctan2(np.linalg.norm(uf - ud), np.linalg.norm(uf + ud))))


def magnitude_rel(f: np.ndarray, d: np.ndarray) -> float:
    return float(abs(np.linalg.norm(f) - np.linalg.norm(d)) / np.linalg.norm(d))


@dataclass
class Result:
    per_bin: int
    seed: int
    typical: float
    samples: list[Sample]
    det_bins: list[Bin] = field(default_factory=lambda: list(DET_BINS))
    ctc_bins: list[Bin] = field(default_factory=lambda: list(CTC_BINS))
    errors: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)   # law -> (dir[N], mag[N])

    def select(self, group: str, b: int) -> np.ndarray:
        return np.array([s.group == group and s.bin == b for s in self.samples])

    def stats(self, law: str, group: str, b: int) -> tuple[int, tuple[float, float, float], tuple[float, float, float]]:
        sel = self.select(group, b)
        d, m = self.errors[law][0][sel], self.errors[law][1][sel]
        q = lambda v: (float(np.median(v)), float(np.percentile(v, 99)), float(v.max()))  # noqa: E731
        return int(sel.sum()), q(d), q(m)

    def table(self, group: str) -> str:
        bins = self.det_bins if group == "det" else self.ctc_bins
        what = "det(A)/typical" if group == "det" else "c^T c [kg^2 m^4]"
        head = (f"| {what} | N | " + " | ".join(f"{law} dir med / p99 / max [deg] | {law} mag med / p99 / max"
                                                for law in SC_LAWS) + " |")
        lines = [head, "|---|---:|" + "---:|" * (2 * len(SC_LAWS))]
        for b, (hi, lo) in enumerate(bins):
            cells = []
            n = 0
            for law in SC_LAWS:
                n, dd, mm = self.stats(law, group, b)
                cells.append(" / ".join(f"{v:.2g}" for v in dd))
                cells.append(" / ".join(f"{v:.1e}" for v in mm))
            lines.append(f"| {_bin_label(hi, lo, group)} | {n} | " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def worst(self, group: str, floor: float, law: str) -> tuple[float, float, int]:
        """Max direction [deg] and magnitude error, and the sample count, over the bins of
        ``group`` whose lower edge is >= floor."""
        bins = self.det_bins if group == "det" else self.ctc_bins
        sel = np.array([s.group == group and bins[s.bin][1] >= floor * (1 - 1e-9) for s in self.samples])
        if not sel.any():
            return float("nan"), float("nan"), 0
        return float(self.errors[law][0][sel].max()), float(self.errors[law][1][sel].max()), int(sel.sum())

    def check(self) -> list[tuple[str, float, float, int, bool]]:
        """[(statement, measured dir, measured mag, N, ok)] for GUARANTEES (bins present only)."""
        rows = []
        for group, floor, laws, bd, bm in GUARANTEES:
            for law in laws:
                d, m, n = self.worst(group, floor, law)
                if n == 0:
                    continue
                what = "det(A)/typical" if group == "det" else "c^T c"
                extra = "" if group == "det" else " (det(A) >= 1e-2 typical)"
                rows.append((f"{law}, {what} >= {floor:g}{extra}: dir <= {bd:g} deg, mag <= {bm:g}", d, m, n,
                             bool(d <= bd and m <= bm)))
        return rows

    def check_table(self) -> str:
        lines = ["| statement | N | measured max dir [deg] | measured max mag | result |", "|---|---:|---:|---:|---|"]
        for st, d, m, n, ok in self.check():
            lines.append(f"| {st} | {n} | {d:.2g} | {m:.2g} | {'holds' if ok else 'FAILS'} |")
        return "\n".join(lines)


def run(per_bin: int = 200, seed: int = 0, progress: Progress | None = None, det_bins: list[Bin] = DET_BINS,
        ctc_bins: list[Bin] = CTC_BINS) -> Result:
    """Both SC laws' float errors on ``per_bin`` samples of every bin (module docstring)."""
    c = LibraryPair.load()
    samples, typical = make_samples(per_bin, seed, det_bins, ctc_bins, progress, library_measures(c["d"]))
    res = Result(per_bin, seed, typical, samples, list(det_bins), list(ctc_bins))
    quat, phi, S = (np.array([getattr(s, k) for s in samples]) for k in ("quat", "phi", "S"))
    for law in SC_LAWS:
        d, f = phidot(c, "d", law, quat, phi, S), phidot(c, "f", law, quat, phi, S)
        res.errors[law] = (np.array([direction_deg(a, b) for a, b in zip(f, d, strict=True)]),
                           np.array([magnitude_rel(a, b) for a, b in zip(f, d, strict=True)]))
    return res


#: the float-formulation experiments of ``diagnose`` (column key, description)
DIAG_COLUMNS = (
    ("C", "float C (sct_f_sc_pinv) as shipped"),
    ("Jc_exact", "float C's J (sct_f_gjacobian), the laws' closed form in double: the loss from J alone"),
    ("Jc_lin", "linear rows (v_e) of float C's J, angular rows rounded once, closed form in double"),
    ("Jc_ang", "angular rows (w_e) of float C's J, linear rows rounded once, closed form in double"),
    ("Jr_float", "J rounded once to float32 (exact J), the laws' closed form in float32"),
    ("Jr_exact", "J rounded once to float32, the closed form in double"),
    ("Jr_float_rev", "as Jr_float, rows of [S | J] in reverse order (angular rows first)"),
    ("Jr_float_norm", "as Jr_float, rows ordered by decreasing norm"),
    ("proto_C", "the prototype emission of the shipped formulation (CasADi float C of x from J^B, S^B given): check that it is C"),
    ("proto_altJ", "the same with J's linear rows in the base-centroid form (alt_jacobian), the alternative to the shipped tip-relative form"),
    ("phi_ulp", "double C at phi moved by 1 float32 ulp per joint (random sign) vs double C: the problem's own sensitivity"),
)


def alt_jacobian(builder: Builder) -> ca.SX:
    """J^B with the linear rows in the base-centroid form: J_v = J_Te - H_vphi / M - S(p_e - r_0g) G, J_Te[:, j] = z_j x (p_e - p_j),
    positions measured from the base centroid (|c0| = 2 m for rrc7), which cancel in float.

    symbolic/jacobian.py computes the linear rows relative to the end effector (this module
    measures the float direction error of both); the diagnostic compares the shipped J
    against this form. Identical in exact arithmetic."""

    ch, mom, n = builder.ch, builder.mom, builder.model.n
    J_Te, _ = point_jacobians(ch, n, ch.p_e)
    G = -ca.mtimes(inv3_spd(mom.Ht_w), mom.Ht_wphi)
    top = J_Te - mom.H_vphi * (1.0 / mom.M) - ca.mtimes(skew(ch.p_e - mom.r_0g), G)
    return ca.vertcat(top, builder.J_b[3:, :])


class _ProtoX:
    """x = J^T adj(A) S^B (the SC core of sc_pinv) from a J^B expression, emitted by
    codegen.emit exactly as generated/ is (float-clean), compiled with gcc -std=c99 and
    called through harness.clib.RawFunction."""

    def __init__(self, builder: Builder, J: ca.SX, name: str, tmp: Path, output: str = "x"):
        Sb = ca.SX.sym("Sb", 6)
        rows = [[J[i, k] for k in range(J.shape[1])] for i in range(6)]
        if output == "x":

            x = ca.vertcat(*cf.householder_sc(SX_OPS, rows, [Sb[i] for i in range(6)], False,
                                              LAW_REFLECTIONS if has_nullspace(len(rows[0])) else None)[0])
        else:                                   # J itself, row-major
            x = ca.vertcat(*[r for row in rows for r in row])
        f = ca.Function(name, [builder.sym.phi, Sb], ca.cse([x]), ["phi", "Sb"], ["x"])
        cname = f"fa_{name}_f"
        (tmp / f"{cname}.c").write_text(postprocess(generate_raw(f, cname, "float"), "float"))
        process.run(["gcc", "-std=c99", "-O2", "-fPIC", "-shared", str(tmp / f"{cname}.c"), "-o", str(tmp / f"{cname}.so"), "-lm"],
            RuntimeError, what=f"compiling {cname}.c")
        self.fn = RawFunction(tmp / f"{cname}.so", cname + "_raw", "float", x.shape[0], f.sz_w())

    def __call__(self, phi: np.ndarray, Sb: np.ndarray) -> np.ndarray:
        return self.fn(phi, Sb)


def diagnose(per_bin: int, seed: int, progress: Progress | None = None) -> tuple[list[str], dict[str, dict[Any, tuple[float, float]]]]:
    """Where sc_pinv's float direction error comes from, and what reordering the expansion
    gains: numpy float32 evaluation of the laws' closed form
    (``closed_forms.householder_sc`` with the laws' reflections on np.float32 scalars, the
    operations in the order the generated code does them; CasADi's CSE changes no value)
    on J from several sources, against the double C. Returns (table lines, {column: {bin: (median, max)}}).

    One loop over the samples evaluates every experiment (DIAG_COLUMNS) on the same
    sample side by side, which is why it is longer than one screen."""

    c = LibraryPair.load()
    samples, _ = make_samples(per_bin, seed, DET_BINS, [], progress, library_measures(c["d"]))
    # CasADi's cos and sin (cosf, sinf in the float prototypes below; the float library's
    # trig steps, symbolic/trig.py, agree with them to about 1 ulp)
    b = Builder(load_model(), trig="libm")
    gj = b.gjacobian()
    R0f = ca.Function("R0", [b.sym.quat], [b.R0])
    rng = np.random.default_rng(seed + 1)
    tmpdir = tempfile.TemporaryDirectory()
    Jalt = alt_jacobian(b)
    proto_C = _ProtoX(b, b.J_b, "shipped", Path(tmpdir.name))
    proto_alt = _ProtoX(b, Jalt, "altJ", Path(tmpdir.name))
    fJalt = ca.Function("Jalt", [b.sym.phi], [Jalt])
    proto_Jalt = _ProtoX(b, Jalt, "altJ_J", Path(tmpdir.name), output="J")
    ulps_alt: tuple[list[float], list[float]] = ([], [])

    def _ops(dt: Any) -> cf.Ops:
        return (lambda v: dt(np.sqrt(v)), lambda a, b_: dt(max(a, b_)), lambda v: dt(abs(v)),
                lambda a, b_: dt(1) if a >= b_ else dt(0))

    def x_of(J: np.ndarray, S: np.ndarray, dt: Any, rows: np.ndarray | None = None) -> np.ndarray:
        if rows is not None:
            J, S = J[rows], S[rows]
        x, _, _ = cf.householder_sc(_ops(dt), [[dt(v) for v in r] for r in J], [dt(v) for v in S], False,
                                    LAW_REFLECTIONS)
        return np.array(x, np.float64)

    cols: dict[str, list[float]] = {k: [] for k, _ in DIAG_COLUMNS}
    ulps: tuple[list[float], list[float]] = ([], [])   # max error of J's linear / angular rows in units of 2^-24 of the row's max
    for s in samples:
        R0 = np.array(R0f(s.quat))
        Sb = np.r_[R0.T @ s.S[:3], R0.T @ s.S[3:]]
        Jd = np.array(gj([1, 0, 0, 0], s.phi))
        xd = phidot(c, "d", "sc_pinv", s.quat, s.phi, s.S)
        Jc = np.asarray(c["f"].call("gjacobian", [1, 0, 0, 0], s.phi)["J"]).astype(np.float64)
        Jr = Jd.astype(np.float32).astype(np.float64)
        cols["C"].append(direction_deg(phidot(c, "f", "sc_pinv", s.quat, s.phi, s.S), xd))
        cols["Jc_exact"].append(direction_deg(x_of(Jc, Sb, float), xd))
        Jl, Ja = Jr.copy(), Jr.copy()
        Jl[:3], Ja[3:] = Jc[:3], Jc[3:]
        cols["Jc_lin"].append(direction_deg(x_of(Jl, Sb, float), xd))
        cols["Jc_ang"].append(direction_deg(x_of(Ja, Sb, float), xd))
        ulp = np.abs(Jc - Jd) / np.abs(Jd).max(axis=1, keepdims=True) / 2.0 ** -24
        ulps[0].append(ulp[:3].max())
        ulps[1].append(ulp[3:].max())
        cols["Jr_float"].append(direction_deg(x_of(Jr, Sb, np.float32), xd))
        cols["Jr_exact"].append(direction_deg(x_of(Jr, Sb, float), xd))
        cols["Jr_float_rev"].append(direction_deg(x_of(Jr, Sb, np.float32, rows=np.arange(6)[::-1]), xd))
        cols["Jr_float_norm"].append(direction_deg(x_of(Jr, Sb, np.float32, rows=np.argsort(-np.linalg.norm(Jd, axis=1))), xd))
        pp = s.phi + np.spacing(np.abs(s.phi).astype(np.float32)).astype(np.float64) * rng.choice([-1.0, 1.0], len(s.phi))
        Sb32 = Sb.astype(np.float32).astype(np.float64)
        xd32 = x_of(Jd, Sb32, float)
        cols["proto_C"].append(direction_deg(proto_C(s.phi, Sb32), xd32))
        cols["proto_altJ"].append(direction_deg(proto_alt(s.phi, Sb32), xd32))
        Ja_d = np.array(fJalt(s.phi))
        assert np.abs(Ja_d - Jd).max() <= 1e-12 * np.abs(Jd).max(), "alt_jacobian is not J"
        ua_ = np.abs(proto_Jalt(s.phi, Sb32).reshape(6, -1) - Jd) / np.abs(Jd).max(axis=1, keepdims=True) / 2.0 ** -24
        ulps_alt[0].append(ua_[:3].max())
        ulps_alt[1].append(ua_[3:].max())
        cols["phi_ulp"].append(direction_deg(phidot(c, "d", "sc_pinv", s.quat, pp, s.S), xd))
    bins = np.array([s.bin for s in samples])
    stats: dict[str, dict[Any, tuple[float, float]]] = {k: {bb: (float(np.median(np.array(v)[bins == bb])), float(np.max(np.array(v)[bins == bb])))
                 for bb in range(len(DET_BINS))} for k, v in cols.items()}
    lines = ["| det(A)/typical | N | " + " | ".join(k for k, _ in DIAG_COLUMNS) + " |",
             "|---|---:|" + "---:|" * len(DIAG_COLUMNS)]
    for bb, (hi, lo) in enumerate(DET_BINS):
        lines.append(f"| {_bin_label(hi, lo, 'det')} | {int((bins == bb).sum())} | "
                     + " | ".join(f"{stats[k][bb][0]:.2g} / {stats[k][bb][1]:.2g}" for k, _ in DIAG_COLUMNS) + " |")
    tmpdir.cleanup()
    ul, ua = np.array(ulps[0]), np.array(ulps[1])
    stats["J_ulps"] = {"lin": (float(np.median(ul)), float(ul.max())), "ang": (float(np.median(ua)), float(ua.max()))}
    lines += ["", f"Error of float C's J (sct_f_gjacobian, base frame) per row, in units of 2^-24 of the row's largest "
              f"entry, over these {len(ul)} configurations: linear rows median {np.median(ul):.3g}, max {ul.max():.3g}; "
              f"angular rows median {np.median(ua):.3g}, max {ua.max():.3g} (one rounding: <= 0.5). With the "
              f"base-centroid form (float, same emission): linear rows median {np.median(ulps_alt[0]):.3g}, max {np.max(ulps_alt[0]):.3g}; "
              f"angular rows median {np.median(ulps_alt[1]):.3g}, max {np.max(ulps_alt[1]):.3g}."]
    stats["J_ulps_alt"] = {"lin": (float(np.median(ulps_alt[0])), float(np.max(ulps_alt[0]))),
                           "ang": (float(np.median(ulps_alt[1])), float(np.max(ulps_alt[1])))}
    return lines, stats


def render(res: Result, argv: list[str], elapsed: float, diag: tuple[list[str], int] | None = None) -> str:
    """The report (tables by det(A) and c^T c, the precision statement, the diagnosis)."""
    n_det = sum(s.group == "det" for s in res.samples)
    n_ctc = len(res.samples) - n_det
    out = [
        "# Float accuracy of the SC laws (float C vs double C)",
        "",
        f"Command: `{' '.join(argv)}`; seed {res.seed}; {res.per_bin} configurations per bin "
        f"({n_det} in the det(A) bins, {n_ctc} in the c^T c bins); typical det(A) = {res.typical:.4g} "
        f"(median over 400 random configurations); ell = {ELL:g}, eps = {EPS:g}, random unit S; {elapsed:.0f} s.",
        "",
        "Direction error: angle between the float and the double phidot [deg]. Magnitude error: "
        "| |f| - |d| | / |d|. Both relative to phidot's own size (the SC rates shrink like det(A) "
        "towards a kinematic singularity). Inputs rounded to float32 and fed identically to both.",
        "",
        "## By det(A) / typical (stepped out of a kinematic singularity)",
        "",
        res.table("det"),
        "",
        "## By c^T c (det(A) >= 1e-2 typical; >= 1: random configurations, below: stepped out of c = 0)",
        "",
        res.table("cTc"),
        "",
        "## The precision statement (README), checked on these samples",
        "",
        res.check_table(),
        "",
    ]
    if diag is not None:
        lines, per = diag
        out += [
            f"## Where the direction is lost, and alternatives (sc_pinv, {per} per bin, seed {res.seed})",
            "",
            "Direction error [deg] against the double C, median / max per bin. Columns:",
            "",
            *[f"* `{k}`: {d}" for k, d in DIAG_COLUMNS],
            "",
            *lines,
            "",
        ]
    return "\n".join(out)


def cmd_float_accuracy(args: argparse.Namespace) -> int:
    if args.per_bin < 1:
        raise UsageError("--per-bin must be at least 1")
    path = None if args.report is None else output_file(REPORT_NAME, args.report or None)   # before the runs
    t0 = time.perf_counter()
    progress = reporter(args.quiet)
    res = run(args.per_bin, args.seed, progress)
    diag = None
    if args.diagnose:
        k = min(args.per_bin, DIAG_PER_BIN)
        diag = (diagnose(k, args.seed, progress)[0], k)
    argv = ["sc-teleop", "float-accuracy", "--per-bin", str(args.per_bin), "--seed", str(args.seed)]
    argv += (["--diagnose"] if args.diagnose else []) + (["--report"] if args.report is not None else [])
    text = render(res, argv, time.perf_counter() - t0, diag)
    print(text)
    if path is not None:
        write_atomic(path, text)
        print(f"wrote {path}", file=sys.stderr)
    return 0 if all(r[-1] for r in res.check()) else 1


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--per-bin", type=int, default=200, help="configurations per bin (default 200)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--report", nargs="?", const="", default=None, metavar="FILE",
                   help=f"also write the report (default file: ./out/reports/{REPORT_NAME})")
    p.add_argument("--diagnose", action="store_true",
                   help=f"also the float-formulation experiments (sc_pinv, min(per-bin, {DIAG_PER_BIN}) per det(A) bin)")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=cmd_float_accuracy)
