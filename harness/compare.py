"""C == CasADi == numpy reference: run the generated C through ``sct_harness`` on random
and near-singular configurations and tabulate the errors.

Error of an output on one sample: max|a - b| / max(max|b|, typical), ``typical`` the
median of max|b| over the random samples: relative where the output has its normal
size, absolute in units of its typical size where it is near zero (det(A), n, c and
the SC joint rates vanish at singularities).

Tolerances (the manual, docs/generated-c.md, "Accuracy"):
* double C vs CasADi: 1e-12 on every sample (the same expression graph);
* double C vs reference: 1e-10 on every sample, except for pinv and nullspace, which
  divide by det(A) (and c^T c): near a singularity two correct double computations differ
  by up to eps cond^2, so each of their samples is held to max(1e-10, 1e-15 cond^2),
  cond = cond(J) for pinv and max(cond(J), |n| |Ht_wphi| / |c|) for nullspace (the
  amplification of its projector near an algorithmic singularity);
* float C vs CasADi (double): FLOAT_TOL (FLOAT_TOL_W0 for the base reaction w0 of every
  law) on random samples away from singularities: det(A) >= 1e-2 typical and
  kappa_c = |n| |Ht_wphi| / |c| <= 20 (the amplification of the null-space projector, which
  grows towards an algorithmic singularity c = 0); near-singular samples must be finite,
  and all but pinv and nullspace within FLOAT_NEAR_TOL in units of the output's typical size.
"""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from sc_teleop.codegen.emit import FunctionSpec, flat_functions
from sc_teleop.harness import reference as ref
from sc_teleop.harness.configs import SingularSearch, random_phi, random_quat
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import LAW_PARAM, has_nullspace
from sc_teleop.symbolic.model import Model

TOL_C_CASADI = 1e-12
#: anything (the C, CasADi) vs the numpy reference
TOL_REF = 1e-10
#: two correct double computations of a law that divides by det(A) (and c^T c) differ by
#: up to this times cond^2 (ILL_CONDITIONED)
TOL_COND2 = 1e-15
FLOAT_TOL = 1e-4
#: w0 = G phidot (G = -Ht_w^-1 Ht_wphi, eq. 2) carries phidot's rounding times |G|, which
#: exceeds |w0| / |phidot| where the motion happens to cause little reaction
FLOAT_TOL_W0 = 5e-4
FLOAT_NEAR_TOL = 1e-3
#: "away from singularities": det(A) >= AWAY_DET * typical (kinematic) and
#: kappa_c = |n| |Ht_wphi| / |c| <= AWAY_KAPPA_C (algorithmic: the null-space projector
#: E - n c^T Ht_wphi / (c^T c) amplifies rounding by up to kappa_c; median about 24 for rrc7)
AWAY_DET = 1e-2
AWAY_KAPPA_C = 20.0
ILL_CONDITIONED = ("pinv", "nullspace")


@dataclass
class Samples:
    quat: np.ndarray
    phi: np.ndarray
    S: np.ndarray
    ell: np.ndarray
    near: np.ndarray          # bool: from the near-singular set
    det_ratio: np.ndarray     # det(A) / typical
    kappa: np.ndarray         # cond(J)
    cTc: np.ndarray           # c^T c (zeros without the null-space vector)
    kappa_c: np.ndarray       # |n| |Ht_wphi|_2 / |c|: conditioning of the nullspace projector

    def cond(self, law: str) -> np.ndarray:
        """Condition estimate of a non-SC law (see the module docstring)."""
        return self.kappa if law == "pinv" else np.maximum(self.kappa, self.kappa_c)

    def __len__(self) -> int:
        return len(self.phi)

    def rows(self, spec: FunctionSpec) -> np.ndarray:
        cols = [self.quat, self.phi]
        if spec.is_law:
            cols += [self.S, self.ell[:, None], np.full((len(self), 1), LAW_PARAM[spec.name])]
        return np.hstack(cols)


def make_samples(model: Model, n_random: int, n_near: int, seed: int = 0) -> Samples:
    rng = np.random.default_rng(seed)
    builder = Builder(model)
    search = SingularSearch(builder)
    typical = search.typical_det(rng)
    near_phi, _ = search.near_singular(rng, n_near, lo=1e-10, hi=1e-8, typical=typical) if n_near else (np.zeros((0, model.n)), None)
    k = n_random + n_near
    phi = np.vstack([random_phi(rng, n_random, model.n), near_phi])
    S = rng.standard_normal((k, 6))
    S /= np.linalg.norm(S, axis=1, keepdims=True)
    gj = builder.gjacobian()
    cf = builder.closed_forms()
    mom = builder.momentum()
    dets, kappas, ctcs, kcs = [], [], [], []
    for p in phi:
        sig = np.linalg.svd(np.array(gj([1, 0, 0, 0], p)), compute_uv=False)
        dets.append(np.prod(sig**2))
        kappas.append(sig[0] / sig[-1])
        if has_nullspace(model.n):
            out = cf([1, 0, 0, 0], p)
            Ht = np.array(mom([1, 0, 0, 0], p)[3])
            ctc = float(out[4])
            ctcs.append(ctc)
            kcs.append(np.sqrt(float(out[0])) * np.linalg.norm(Ht, 2) / max(np.sqrt(ctc), 1e-300))
        else:
            ctcs.append(0.0)
            kcs.append(0.0)
    return Samples(
        quat=random_quat(rng, k), phi=phi, S=S, ell=rng.uniform(0.5, 3.0, k),
        near=np.r_[np.zeros(n_random, bool), np.ones(n_near, bool)],
        det_ratio=np.array(dets) / typical, kappa=np.array(kappas), cTc=np.array(ctcs),
        kappa_c=np.array(kcs),
    )


def api_normalized(q: np.ndarray) -> np.ndarray:
    """The quaternion the C API evaluates: q * (1/sqrt(|q|^2)), the same IEEE operations in
    the same order as sct_<p>_api.c (Python floats are scalar IEEE doubles).

    CasADi and the reference are fed this, the C the raw input: a 1-ulp difference in q
    would otherwise enter the comparison (near singularities the non-SC laws amplify it
    by cond(J)^2). Normalization has no fixed point in general (it can cycle between
    neighbours of 1), so it is applied exactly once, as in the C."""
    out = np.array(q, dtype=float)
    for k, row in enumerate(out.tolist()):
        s = row[0] * row[0] + row[1] * row[1] + row[2] * row[2] + row[3] * row[3]
        inv = 1.0 / math.sqrt(s)
        out[k] = [x * inv for x in row]
    return out


def away_mask(smp: Samples, n_joints: int) -> np.ndarray:
    """Random samples away from kinematic and algorithmic singularities (module docstring)."""
    return (~smp.near) & (smp.det_ratio >= AWAY_DET) & ((smp.kappa_c <= AWAY_KAPPA_C) | (not has_nullspace(n_joints)))


def float_tol(output: str) -> float:
    """Float-vs-double tolerance of an output on the away samples."""
    return FLOAT_TOL_W0 if output == "w0" else FLOAT_TOL


def run_harness(exe: Path, name: str, precision: str, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    text = "\n".join(" ".join(repr(float(x)) for x in r) for r in rows) + "\n"
    r = subprocess.run([str(exe), "--precision", precision, name], input=text, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"sct_harness {name} failed (exit {r.returncode}): {r.stderr[-2000:]}")
    out = np.array([[float(t) for t in line.split()] for line in r.stdout.splitlines()])
    if out.shape[0] != len(rows):
        raise RuntimeError(f"sct_harness {name}: {out.shape[0]} output lines for {len(rows)} inputs")
    return out[:, :-1], out[:, -1].astype(int)


def eval_casadi(f: ca.Function, rows: np.ndarray) -> np.ndarray:
    fm = f.map(len(rows))
    sizes = [f.size1_in(i) for i in range(f.n_in())]
    args = [rows[:, start:start + s].T for start, s in zip(np.cumsum([0, *sizes[:-1]]), sizes, strict=True)]
    outs = fm(*args)
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    return np.vstack([np.array(o) for o in outs]).T


def eval_reference(spacedyn: dict[str, Any], spec: FunctionSpec, rows: np.ndarray) -> np.ndarray:
    fn = getattr(ref, spec.name)
    res = []
    for r in rows:
        args = [part for _, part in spec.split_inputs(r)]
        out = fn(spacedyn, *args)
        res.append(np.concatenate([np.asarray(out[o], float).reshape(-1) for o, _, _ in spec.outputs]))
    return np.array(res)


def per_output_errors(a: np.ndarray, b: np.ndarray, spec: FunctionSpec,
                      typical: dict[str, float] | None) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """{output: (abs_err[N], rel_err[N], scale[N])} for row blocks a, b (N x out_total)."""
    res, off = {}, 0
    for name, r, c in spec.outputs:
        k = r * c
        da = np.abs(a[:, off:off + k] - b[:, off:off + k]).max(axis=1)
        scale = np.abs(b[:, off:off + k]).max(axis=1)
        floor = typical[name] if typical is not None else 0.0
        res[name] = (da, da / np.maximum(np.maximum(scale, floor), 1e-300), scale)
        off += k
    return res


@dataclass
class Row:
    function: str
    output: str
    check: str
    abs_err: float
    rel_err: float
    tol: str
    ok: bool


@dataclass
class Report:
    precision: str
    n_random: int
    n_near: int
    rows: list[Row] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.rows)

    def table(self) -> str:
        head = f"{'function':<13} {'output':<8} {'check':<30} {'max abs err':>12} {'max rel err':>12} {'tolerance':>16}  result"
        lines = [f"compare: precision {self.precision}, {self.n_random} random + {self.n_near} near-singular configurations", head, "-" * len(head)]
        for r in self.rows:
            lines.append(f"{r.function:<13} {r.output:<8} {r.check:<30} {r.abs_err:>12.3e} {r.rel_err:>12.3e} {r.tol:>16}  "
                         f"{'pass' if r.ok else 'FAIL'}")
        bad = sum(not r.ok for r in self.rows)
        lines.append(f"{len(self.rows) - bad} passed, {bad} failed")
        return "\n".join(lines)


@dataclass
class Evaluations:
    """One function evaluated on the samples by the three sources: the C (``c``, its
    ``status``), CasADi (``casadi``, on the quaternion the C API evaluates, api_normalized)
    and, in double, the numpy reference (``reference``); rows (N, out_total), outputs
    concatenated row-major."""

    spec: FunctionSpec
    precision: str
    c: np.ndarray
    status: np.ndarray
    casadi: np.ndarray
    reference: np.ndarray | None


def evaluate(model: Model, exe: Path, spec: FunctionSpec, f: ca.Function, precision: str,
             smp: Samples) -> Evaluations:
    """Run ``spec`` on every sample through sct_harness, CasADi ``f`` and the reference."""
    rows = smp.rows(spec)
    c_out, status = run_harness(exe, spec.name, precision, rows)
    rows = rows.copy()
    rows[:, :4] = api_normalized(rows[:, :4])
    cas = eval_casadi(f, rows)
    refv = eval_reference(model.to_spacedyn(), spec, rows) if precision == "double" else None
    return Evaluations(spec, precision, c_out, status, cas, refv)


def typical_sizes(ev: Evaluations, smp: Samples) -> dict[str, float]:
    """{output: median over the random samples of max|CasADi output|}: the floor of the
    relative errors (module docstring)."""
    return {name: float(np.median(v[2][~smp.near])) for name, v in per_output_errors(ev.casadi, ev.casadi, ev.spec, None).items()}


def check(ev: Evaluations, smp: Samples, n_joints: int) -> list[Row]:
    """The rows of the verdict on one function's evaluations: its status, then each output
    held to the tolerances of its precision (module docstring)."""
    name = ev.spec.name
    n_bad = float((ev.status != 0).sum())
    rows = [Row(name, "-", "status == SCT_OK on all samples", n_bad, 0.0, "0 nonzero", bool(np.all(ev.status == 0)))]
    typical = typical_sizes(ev, smp)
    if ev.precision == "double":
        return rows + _check_double(ev, smp, typical)
    return rows + _check_float(ev, smp, typical, away_mask(smp, n_joints))


def _check_double(ev: Evaluations, smp: Samples, typical: dict[str, float]) -> list[Row]:
    """Double C vs CasADi on every sample, and vs the reference on the random and the
    near-singular samples (pinv, nullspace: per sample, max(TOL_REF, TOL_COND2 cond^2))."""
    spec, rows = ev.spec, []
    if ev.reference is None:
        raise ValueError(f"{spec.name}: a double evaluation without the reference")
    rand, near = ~smp.near, smp.near
    e_cas = per_output_errors(ev.c, ev.casadi, spec, typical)
    e_ref = per_output_errors(ev.c, ev.reference, spec, typical)
    for name, _, _ in spec.outputs:
        da, rel, _ = e_cas[name]
        rows.append(Row(spec.name, name, "C vs CasADi, all", da.max(), rel.max(), f"{TOL_C_CASADI:g}", rel.max() <= TOL_C_CASADI))
        da, rel, _ = e_ref[name]
        if spec.name in ILL_CONDITIONED:
            bound = np.maximum(TOL_REF, TOL_COND2 * smp.cond(spec.name) ** 2)
            for label, sel in (("random", rand), ("near-singular", near)):
                if sel.any():
                    rows.append(Row(spec.name, name, f"C vs reference, {label}", da[sel].max(), rel[sel].max(),
                                    f"max({TOL_REF:g},{TOL_COND2:g}c^2)", bool(np.all(rel[sel] <= bound[sel]))))
            continue
        rows.append(Row(spec.name, name, "C vs reference, random", da[rand].max(), rel[rand].max(),
                        f"{TOL_REF:g}", rel[rand].max() <= TOL_REF))
        if near.any():
            rows.append(Row(spec.name, name, "C vs reference, near-singular", da[near].max(), rel[near].max(),
                            f"{TOL_REF:g}", rel[near].max() <= TOL_REF))
    return rows


def _check_float(ev: Evaluations, smp: Samples, typical: dict[str, float], away: np.ndarray) -> list[Row]:
    """Float C vs CasADi (double) on the samples away from singularities; near-singular
    samples finite (and, but for pinv and nullspace, within FLOAT_NEAR_TOL)."""
    spec, rows = ev.spec, []
    near = smp.near
    e = per_output_errors(ev.c, ev.casadi, spec, typical)
    off = 0
    for name, r, c in spec.outputs:
        da, rel, _ = e[name]
        finite = np.all(np.isfinite(ev.c[:, off:off + r * c]), axis=1)      # this output's values
        off += r * c
        tol = float_tol(name)
        rows.append(Row(spec.name, name, "float vs double, away", da[away].max(), rel[away].max(),
                        f"{tol:g}", rel[away].max() <= tol))
        if near.any():
            if spec.name in ILL_CONDITIONED:
                rows.append(Row(spec.name, name, "near-singular: finite", da[near].max(), rel[near].max(),
                                "finite", bool(finite[near].all())))
            else:
                rows.append(Row(spec.name, name, "near-singular: finite, bounded", da[near].max(), rel[near].max(),
                                f"{FLOAT_NEAR_TOL:g}", bool(finite[near].all()) and rel[near].max() <= FLOAT_NEAR_TOL))
    return rows


def compare(model: Model, exe: Path, n_samples: int, precision: str = "double", seed: int = 0,
            progress: Callable[[str], None] | None = None, samples: Samples | None = None) -> Report:
    """The verdict C == CasADi (== reference in double) on ``samples`` (default: n_samples
    random and max(20, n_samples / 10) near-singular configurations from ``seed``): every
    function evaluated (evaluate), then checked (check)."""
    n_near = max(20, n_samples // 10)
    smp = samples if samples is not None else make_samples(model, n_samples, n_near, seed)
    specs, flat = flat_functions(model)
    rep = Report(precision, int((~smp.near).sum()), int(smp.near.sum()))
    for i, spec in enumerate(specs):
        if progress:
            progress(f"[{i + 1}/{len(specs)}] {spec.name}: C ({precision}), CasADi, reference on {len(smp)} samples")
        rep.rows += check(evaluate(model, exe, spec, flat[spec.name], precision, smp), smp, model.n)
    return rep


def main_compare(model: Model, exe: Path, n_samples: int, precisions: list[str], seed: int = 0, quiet: bool = False) -> bool:
    progress = None if quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    if progress:
        progress(f"sampling {n_samples} random + {max(20, n_samples // 10)} near-singular configurations")
    smp = make_samples(model, n_samples, max(20, n_samples // 10), seed)
    ok = True
    for p in precisions:
        rep = compare(model, exe, n_samples, p, seed, progress, samples=smp)
        print(rep.table())
        ok &= rep.ok
    return ok
