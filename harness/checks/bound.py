"""The bound of the SC laws for a unit command, searched adversarially (``sc-teleop
robustness``, check 1; harness/checks/robustness.py describes the method).

phidot is linear in ``ell S``, so for ell = 1, |S|_2 = 1 the supremum of |phidot|_2 over S is
the largest singular value of the n x 6 map M(phi) = [phidot(e_1) .. phidot(e_6)] and that of
|phidot|_inf its largest row 2-norm (``gains``), neither depending on the base attitude
(symbolic/MATH.md section 3). The search: CasADi screening of random phi, the generated C
on a subset, IPOPT ascent (``IpoptAscent``) from the worst samples and from root-found
singular points; pinv and nullspace at those points and on rays approaching them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from sc_teleop.codegen.spec import Status
from sc_teleop.harness.checks.pair import LibraryPair
from sc_teleop.harness.configs import AlgorithmicSearch, Measures, SingularSearch, library_measures, random_phi
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.laws import LAW_NAMES, LAW_PARAM, SC_LAWS
from sc_teleop.symbolic.model import Model

IDENT = (1.0, 0.0, 0.0, 0.0)
#: the laws compared at singular points: pinv, nullspace, sc_pinv, sc_nullspace
BLOWUP_LAWS = LAW_NAMES[:4]

Progress = Callable[[str], None]
#: a candidate maximum: (sup |phidot|_2, sup |phidot|_inf, phi, how it was found)
Candidate = tuple[float, float, np.ndarray, str]


# ============================================================================ gains through the C

def gain_matrices(libs: LibraryPair, prec: str, law: str, phis: np.ndarray, param: float | None = None,
                  q: Any = IDENT) -> tuple[np.ndarray, np.ndarray]:
    """(M (N, n, 6) with columns phidot(e_k), ell = 1; worst status (N,) of the six calls
    of each), all 6 N calls as one batch of the C (``prec`` "d" or "f")."""
    phis = np.asarray(phis, float)
    param = LAW_PARAM[law] if param is None else param
    r = libs[prec].call(law, q, np.repeat(phis, 6, axis=0), np.tile(np.eye(6), (len(phis), 1)), 1.0, param)
    M = np.asarray(r["phidot"]).astype(float).reshape(len(phis), 6, libs.n).transpose(0, 2, 1)
    return M, np.asarray(r["status"]).reshape(len(phis), 6).max(axis=1)


def gain_matrix(libs: LibraryPair, prec: str, law: str, phi: Any, param: float | None = None,
                q: Any = IDENT) -> tuple[np.ndarray, int]:
    """(M n x 6 with columns phidot(e_k), ell = 1; worst status of the six calls)."""
    M, worst = gain_matrices(libs, prec, law, np.asarray(phi, float)[None], param, q)
    return M[0], int(worst[0])


def closed_forms(libs: LibraryPair, prec: str, phi: Any, q: Any = IDENT) -> tuple[int, float, float]:
    """(status, det(A), c^T c) of the C at phi."""
    r = libs[prec].call("closed_forms", q, phi)
    return int(r["status"]), float(r["det_A"]), float(r["cTc"])


def gains(M: np.ndarray) -> tuple[Any, Any]:
    """(sup over |S|_2 = 1 of |M S|_2, of |M S|_inf) = (sigma_max, max row 2-norm); floats
    for one M, arrays for a stack of them."""
    M = np.asarray(M)
    if M.ndim == 2:
        return float(np.linalg.norm(M, 2)), float(np.linalg.norm(M, axis=1).max())
    return np.linalg.norm(M, ord=2, axis=(-2, -1)), np.linalg.norm(M, axis=-1).max(axis=-1)


# ============================================================================ screening

def casadi_gain_function(builder: Builder, law: str) -> ca.Function:
    """phi -> M (n x 6) of ``law`` at q = identity, ell = 1 (CasADi, double)."""

    f = builder.law(law)
    phi = ca.SX.sym("phi", builder.model.n)
    cols = [f(ca.DM(IDENT), phi, ca.DM(np.eye(6)[k]), 1.0, LAW_PARAM[law])[0] for k in range(6)]
    return ca.Function(f"M_{law}", [phi], [ca.horzcat(*cols)])


def screen_casadi(builder: Builder, phis: np.ndarray, chunk: int = 50000,
                  progress: Progress | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{law: (g2[N], ginf[N])} for the SC laws in double through CasADi's map."""
    out = {}
    for law in SC_LAWS:
        F = casadi_gain_function(builder, law)
        g2, gi = [], []
        for a in range(0, len(phis), chunk):
            blk = phis[a:a + chunk]
            Fm = F.map(len(blk), "thread", 2)
            M = np.array(Fm(blk.T))                       # n x (6 N), column blocks
            M = M.reshape(builder.model.n, len(blk), 6).transpose(1, 0, 2)
            a2, ai = gains(M)
            g2.append(a2)
            gi.append(ai)
            if progress and (a // chunk) % 5 == 0:
                progress(f"  casadi {law}: {a + len(blk)} / {len(phis)}")
        out[law] = (np.concatenate(g2), np.concatenate(gi))
    return out


def screen_c(libs: LibraryPair, phis: np.ndarray, precs: tuple[str, ...] = ("d", "f"),
             laws: tuple[str, ...] = SC_LAWS) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """{(prec, law): (g2[N], ginf[N], worst status[N])} through the generated C."""
    out = {}
    for prec in precs:
        for law in laws:
            M, st = gain_matrices(libs, prec, law, phis)
            g2, gi = gains(M)
            out[prec, law] = (g2, gi, st.astype(int))
    return out


# ============================================================================ ascent

class IpoptAscent:
    """Local maximization of the gain of an SC law by IPOPT (CasADi ``nlpsol``).

    Why IPOPT through CasADi rather than scipy.optimize: the laws are CasADi functions, so
    the ascent gets exact first derivatives of the very expression graph the C is emitted
    from, IPOPT ships in the casadi wheel (no new dependency), and it takes the clamp
    surface as a constraint, which a derivative-free simplex cannot.

    Formulation. For a selector w in {0, 1}^n (w = 1: the 2-norm; w = e_i: row i, whose
    largest value over the rows is the inf-norm gain) and u in R^6,

        maximize  g(phi, u) = sum_k w_k phidot_k(phi, u)^2 / (u^T u)   over (phi, u),

    phidot(phi, u) = law(q = identity, phi, S = u, ell = 1, eps). phidot is linear in S, so
    max over u of g is the squared largest singular value of the n x 6 map M(phi) (w = 1),
    resp. the squared 2-norm of row i of M (w = e_i): exactly the gains of ``gains``, and
    g is smooth in (phi, u), where sigma_max(M(phi)) is not (singular values cross).

    sc_nullspace's sbar = 1/max(c^T c, eps) has a kink on the surface c^T c = eps, and its
    maximum lies on it (the gain grows with c^T c below eps and falls above). Each start
    is therefore solved twice, once in each smooth piece: c^T c >= eps and c^T c <= eps
    as a constraint (c^T c as the law computes it, ``Builder.cTc_law``). On its own piece
    the law is smooth, and a maximum on the surface is a KKT point of both problems with
    the constraint active. The objective is taken as log(u^T u) - log(sum_k w_k phidot_k^2)
    + (u^T u - 1)^2 (minimized): the logarithm makes it scale-free (gains span 1e-18 to
    1e2), the last term fixes the scale of u without moving the maximum. IPOPT uses the
    exact Hessian (CasADi's AD), with which the ascent on the clamp surface converges where
    L-BFGS stalls. Several local maxima exist, hence the many starts. The phi found is
    evaluated in the generated C by the caller: what is reported is the C at the optimum,
    whatever IPOPT's exit status."""

    def __init__(self, builder: Builder, law: str, max_iter: int = 300):
        self.law = law
        n = builder.model.n
        f = builder.law(law)
        s = builder.sym
        cTc = ca.Function("cTc", [s.quat, s.phi], [builder.cTc_law]) if law == "sc_nullspace" else None
        phi, u, w = ca.SX.sym("phi", n), ca.SX.sym("u", 6), ca.SX.sym("w", n)
        pd = f(ca.DM(IDENT), phi, u, 1.0, LAW_PARAM[law])[0]
        uu = ca.dot(u, u)
        obj = ca.log(uu) - ca.log(ca.dot(w, pd * pd)) + (uu - 1.0) ** 2
        nlp = {"x": ca.vertcat(phi, u), "p": w, "f": obj}
        if cTc is not None:
            nlp["g"] = cTc(ca.DM(IDENT), phi)
        opts: dict[str, Any] = {"ipopt.max_iter": max_iter, "ipopt.tol": 1e-8, "ipopt.print_level": 0,
                "ipopt.sb": "yes", "print_time": False,
                "ipopt.hessian_approximation": "exact"}
        self.solver = ca.nlpsol(f"ascent_{law}", "ipopt", nlp, opts)
        self.n = n
        self.pieces = ([(LAW_PARAM[law], np.inf), (-np.inf, LAW_PARAM[law])] if cTc is not None
                       else [(-np.inf, np.inf)])
        self.M = casadi_gain_function(builder, law)

    def maximize(self, phi0: np.ndarray, which: int) -> list[np.ndarray]:
        """The phi of the local maxima found from phi0, one per smooth piece
        (which = 0: 2-norm objective; 1: inf-norm, the row largest at phi0)."""
        M0 = np.array(self.M(phi0))
        if which == 0:
            w = np.ones(self.n)
            u0 = np.linalg.svd(M0)[2][0]
        else:
            i = int(np.argmax(np.linalg.norm(M0, axis=1)))
            w = np.eye(self.n)[i]
            u0 = M0[i] / max(np.linalg.norm(M0[i]), 1e-300)
        out = []
        for lbg, ubg in self.pieces:
            kw: dict[str, Any] = {"x0": np.concatenate([phi0, u0]), "p": w}
            if len(self.pieces) > 1:
                kw.update(lbg=lbg, ubg=ubg)
            sol = self.solver(**kw)
            x = np.array(sol["x"]).ravel()[: self.n]
            if np.all(np.isfinite(x)):
                out.append(x)
        return out


# ============================================================================ the search

@dataclass
class BoundResult:
    samples: int
    c_samples: int
    seed: int
    starts: int = 0
    max_iter: int = 0
    #: the model's name
    model: str = ""
    #: (prec, law) -> dict(g2, ginf, phi2, phiinf, source) of the worst point found
    best: dict[tuple[str, str], dict[str, Any]] = field(default_factory=dict)
    #: law -> (max g2, max ginf) of the CasADi screening
    screen: dict[str, tuple[float, float]] = field(default_factory=dict)
    #: (kind, phi, det/typical, cTc)
    singular_points: list[tuple[str, np.ndarray, float, float]] = field(default_factory=list)
    #: rows (kind, point, prec, law, status, g2) for pinv / nullspace / SC at singular points
    blowup: list[tuple[str, int, str, str, int, float]] = field(default_factory=list)
    #: rows (t, {law: g2}) along a ray towards a kinematic singular point (double C)
    ray: list[tuple[float, dict[str, float]]] = field(default_factory=list)
    ray_alg: list[tuple[float, dict[str, float]]] = field(default_factory=list)
    seconds: float = 0.0


def singular_points(builder: Builder, rng: np.random.Generator, k_kin: int = 6,
                    k_alg: int = 4, measures: Measures | None = None) -> tuple[list[tuple[str, np.ndarray, float]], float, SingularSearch]:
    """Root-found points of det(A) = 0 and of c = 0 (J regular there): ([(kind, phi,
    det(A)/typical)], typical det(A), the search; ``measures``: configs.library_measures)."""

    ss = SingularSearch(builder, measures)
    typical = ss.typical_det(rng, 200)
    pts: list[tuple[str, np.ndarray, float]] = []
    while sum(1 for p in pts if p[0] == "det(A) = 0") < k_kin:
        p = ss.to_singular(random_phi(rng, 1, builder.model.n)[0])
        if p is not None:
            pts.append(("det(A) = 0", p, ss.det(p) / typical))
    alg = AlgorithmicSearch(builder)
    n_alg = 0
    while n_alg < k_alg:
        p = alg.solve(random_phi(rng, 1, builder.model.n)[0])
        if p is not None and ss.det(p) >= 1e-3 * typical:
            pts.append(("c = 0", p, ss.det(p) / typical))
            n_alg += 1
    return pts, typical, ss


def _c_candidates(libs: LibraryPair, prec: str, law: str, phis: Any, source: str) -> list[Candidate]:
    out = []
    for phi in phis:
        M, _ = gain_matrix(libs, prec, law, phi)
        a2, ai = gains(M)
        out.append((a2, ai, phi, source))
    return out


def _screen(libs: LibraryPair, builder: Builder, phis: np.ndarray, res: BoundResult,
            progress: Progress | None) -> dict[tuple[str, str], list[Candidate]]:
    """The worst samples of the CasADi screening (evaluated in C) and of the C screening."""
    cand: dict[tuple[str, str], list[Candidate]] = {}
    if progress:
        progress(f"screening {len(phis)} configurations (CasADi, double)")
    scr = screen_casadi(builder, phis, progress=progress)
    for law in SC_LAWS:
        g2, gi = scr[law]
        res.screen[law] = (float(g2.max()), float(gi.max()))
        top = np.argsort(g2)[-res.starts:][::-1]
        topi = np.argsort(gi)[-2:][::-1]
        for prec in ("d", "f"):
            cand.setdefault((prec, law), [])
        for k in list(top) + list(topi):
            for prec in ("d", "f"):
                cand[prec, law] += _c_candidates(libs, prec, law, [phis[k]], "CasADi screening, worst sample")
    sub = phis[:res.c_samples]
    if progress:
        progress(f"screening {len(sub)} configurations through the C (double and float)")
    for (prec, law), (g2, gi, st) in screen_c(libs, sub).items():
        if np.any(st != Status.SCT_OK):
            raise AssertionError(f"{law} ({prec}) status {st.max()} on a random configuration")
        for k in {int(np.argmax(g2)), int(np.argmax(gi))}:
            cand[prec, law].append((g2[k], gi[k], sub[k], "C screening, worst sample"))
    return cand


def _ascend(libs: LibraryPair, builder: Builder, res: BoundResult,
            cand: dict[tuple[str, str], list[Candidate]]) -> None:
    """IPOPT ascent from the worst candidates and the singular points; each optimum
    evaluated in the C in both precisions, added to ``cand``."""
    starts = res.starts
    for law in SC_LAWS:
        ascent = IpoptAscent(builder, law, max_iter=res.max_iter)
        starts_phi = [c[2] for c in sorted(cand["d", law], key=lambda c: -c[0])[:starts]]
        starts_phi += [p for _, p, _, _ in res.singular_points]
        for which in (0, 1):   # 2-norm, inf-norm objective
            for x0 in starts_phi[: (starts if which == 0 else 2)] + (starts_phi[starts:] if which == 0 else []):
                for x in ascent.maximize(np.asarray(x0, float), which):
                    for prec in ("d", "f"):
                        M, st = gain_matrix(libs, prec, law, x)
                        if st != Status.SCT_OK:
                            raise AssertionError(f"{law} ({prec}) status {st} at a refined point")
                        a2, ai = gains(M)
                        cand[prec, law].append((a2, ai, x, "IPOPT ascent"))


def _record_best(libs: LibraryPair, res: BoundResult, cand: dict[tuple[str, str], list[Candidate]],
                 typical: float) -> None:
    for key, lst in cand.items():
        b2 = max(lst, key=lambda c: c[0])
        bi = max(lst, key=lambda c: c[1])
        _, det2, ctc2 = closed_forms(libs, "d", b2[2])
        res.best[key] = dict(g2=float(b2[0]), phi2=_wrap(b2[2]), src2=b2[3], det2=det2 / typical, cTc2=ctc2,
                             ginf=float(bi[1]), phiinf=_wrap(bi[2]), srcinf=bi[3])


def _wrap(p: Any) -> np.ndarray:
    return (np.asarray(p, float) + np.pi) % (2 * np.pi) - np.pi


def _blowup(libs: LibraryPair, res: BoundResult, rng: np.random.Generator) -> None:
    """pinv / nullspace and the SC laws at the singular points, and on a ray towards the
    first kinematic and the first algorithmic one."""
    for j, (kind, p, _ratio, _ctc) in enumerate(res.singular_points):
        for prec in ("d", "f"):
            for law in BLOWUP_LAWS:
                M, st = gain_matrix(libs, prec, law, p)
                res.blowup.append((kind, j, prec, law, int(st), gains(M)[0] if st == Status.SCT_OK else math.inf))
    for target, rows in (("det(A) = 0", res.ray), ("c = 0", res.ray_alg)):
        p = next(pt for k, pt, _, _ in res.singular_points if k == target)
        u = rng.standard_normal(libs.n)
        u /= np.linalg.norm(u)
        for e in range(1, 9):
            t = 10.0 ** -e
            row = {}
            for law in BLOWUP_LAWS:
                M, st = gain_matrix(libs, "d", law, p + t * u)
                row[law] = gains(M)[0] if st == Status.SCT_OK else math.inf
            rows.append((t, row))


def search_bound(samples: int = 1_000_000, c_samples: int = 100_000, seed: int = 0, starts: int = 6,
                 max_iter: int = 300, lib: LibraryPair | None = None, progress: Progress | None = None,
                 model: Model | None = None) -> BoundResult:
    """The adversarial search of the module docstring: screening, root-found singular
    points, IPOPT ascent, the worst point of each (precision, law), pinv and nullspace
    at the singular points."""
    t0 = time.perf_counter()
    libs = lib if lib is not None else LibraryPair.load(model)
    builder = Builder(libs.model)
    rng = np.random.default_rng(seed)
    res = BoundResult(samples, min(c_samples, samples), seed, starts, max_iter, model=libs.model.name)
    phis = random_phi(rng, samples, libs.n)
    cand = _screen(libs, builder, phis, res, progress)
    if progress:
        progress("root-finding singular points (det(A) = 0, c = 0)")
    pts, typical, _ = singular_points(builder, rng, measures=library_measures(libs["d"]))
    for kind, p, ratio in pts:
        res.singular_points.append((kind, p, ratio, closed_forms(libs, "d", p)[2]))
    if progress:
        progress("IPOPT ascent (CasADi law, exact gradients; the C evaluated at each optimum)")
    _ascend(libs, builder, res, cand)
    _record_best(libs, res, cand, typical)
    _blowup(libs, res, rng)
    res.seconds = time.perf_counter() - t0
    return res


# ============================================================================ tables

def _fmt_phi(p: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:+.4f}" for x in p) + "]"


def bound_table(res: BoundResult) -> str:
    lines = ["| law | precision | sup abs(phidot)_2 | at phi (found by) | det(A)/typical, c^T c there | "
             "sup abs(phidot)_inf | at phi (found by) |",
             "|---|---|---:|---|---|---:|---|"]
    for law in SC_LAWS:
        for prec in ("d", "f"):
            b = res.best[prec, law]
            lines.append(f"| {law} | {'double' if prec == 'd' else 'float'} | {b['g2']:.6g} | {_fmt_phi(b['phi2'])} "
                         f"({b['src2']}) | {b['det2']:.3g}, {b['cTc2']:.3g} | {b['ginf']:.6g} | {_fmt_phi(b['phiinf'])} "
                         f"({b['srcinf']}) |")
    return "\n".join(lines)


def _blowup_cell(st: int, g: float) -> str:
    return "SCT_E_SINGULAR" if st == Status.SCT_E_SINGULAR else f"{g:.3g}"


def blowup_table(res: BoundResult) -> str:
    sc_bound = {law: res.best["d", law]["g2"] for law in SC_LAWS}
    lines = ["| point | kind | det(A)/typical | c^T c | prec | pinv | nullspace | sc_pinv | sc_nullspace |",
             "|---|---|---:|---:|---|---:|---:|---:|---:|"]
    by: dict[tuple[int, str], dict[str, tuple[int, float]]] = {}
    for _kind, j, prec, law, st, g in res.blowup:
        by.setdefault((j, prec), {})[law] = (st, g)
    for (j, prec), d in by.items():
        kind, _, ratio, ctc = res.singular_points[j]
        lines.append(f"| {j} | {kind} | {ratio:.1e} | {ctc:.1e} | {'double' if prec == 'd' else 'float'} | "
                     + " | ".join(_blowup_cell(*d[law]) for law in BLOWUP_LAWS) + " |")
    lines.append("")
    lines.append(f"(SC bounds found, double: sc_pinv {sc_bound['sc_pinv']:.4g}, sc_nullspace "
                 f"{sc_bound['sc_nullspace']:.4g}; gains are sup over unit S of abs(phidot)_2, ell = 1.)")
    return "\n".join(lines)


def ray_table(rows: list[tuple[float, dict[str, float]]], title: str) -> str:
    lines = [f"{title}", "", "| distance t | pinv | nullspace | sc_pinv | sc_nullspace |", "|---:|---:|---:|---:|---:|"]
    for t, r in rows:
        lines.append(f"| {t:.0e} | " + " | ".join(f"{r[law]:.4g}" for law in BLOWUP_LAWS) + " |")
    return "\n".join(lines)
