"""``sc-teleop robustness``: bounded SC output, no NaN/Inf, parser fuzz (the three checks below).

1. **Bounded output, searched adversarially.** phidot is linear in ``ell S``, so for a unit
   command (ell = 1, |S|_2 = 1) the supremum of |phidot|_2 over S is the largest singular
   value of the 7 x 6 map M(phi) = [phidot(e_1) .. phidot(e_6)], and the supremum of
   |phidot|_inf over S is the largest 2-norm of a row of M. Both are computed exactly from
   six law evaluations per configuration. They do not depend on the base attitude
   (phidot = J^B^T adj(A^B) D^T S with D orthogonal, symbolic/MATH.md section 3), so the search is
   over phi only (q = identity). Screening: ``--samples`` (default 1e6) uniform phi in
   [-pi, pi]^7 through CasADi (``Function.map``, double), a ``--c-samples`` subset (default
   1e5) through the generated C (harness.clib, batched) in double and float; then
   IPOPT ascent (``IpoptAscent``: CasADi nlpsol, exact derivatives of the law) from the
   worst samples and from root-found points of det(A) = 0 and c = 0, each optimum
   evaluated in the C. sc_nullspace uses the paper's eps = 0.01.
   pinv and nullspace are evaluated at root-found singular points and on a ray approaching
   one: their gain grows without bound (like 1/distance, resp. 1/|c|) or the C returns
   SCT_E_SINGULAR.
2. **No NaN or Inf.** Every law in both precisions at exactly/root-found singular
   configurations (arm straight, det(A) = 0, c = 0, wrist axes aligned) and extreme but
   finite inputs: the status is one the API documents, the outputs are finite, and zero on
   a nonzero status. Quaternion rule (the C API's): | |q|^2 - 1 | <= SCT_QUAT_TOL = 1e-5 is
   normalized, beyond it (and q = 0) SCT_E_QUAT with zero outputs; both sides of the
   threshold are checked in both precisions. Non-finite inputs: SCT_E_NONFINITE, zeros.
3. **Parser fuzz.** ``fuzz_corpus`` generates malformed and valid lines with a fixed seed
   (random tokens, non-ASCII bytes, huge numbers, hex floats, nan/inf spellings, wrong
   counts, overlong lines, empty lines, CRLF), each labelled with the expected verdict;
   ``run_fuzz`` feeds them to the ASan + UBSan harness in a few processes and checks that
   every rejected line is reported with its own line number, every accepted line gives
   exactly one output line, no sanitizer report, exit status 0 or 2. NUL bytes are fuzzed
   separately (``nul_byte_check``): a line with a NUL byte must be rejected alone.

``--report`` writes ./out/reports/robustness.md (or the file named).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from sc_teleop.codegen.spec import QUAT_TOL, Status
from sc_teleop.harness.build import ensure_built
from sc_teleop.harness.clib import load_library
from sc_teleop.harness.configs import AlgorithmicSearch, SingularSearch, random_phi
from sc_teleop.harness.paths import C_SOURCES, build_lock, cache_root, output_file
from sc_teleop.harness.progress import reporter
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.errors import UsageError
from sc_teleop.symbolic.functions import Builder
from sc_teleop.symbolic.kinematics import rot_x, rot_y
from sc_teleop.symbolic.laws import LAW_NAMES, LAW_PARAM, SC_LAWS

REPORT_NAME = "robustness.md"
IDENT = (1.0, 0.0, 0.0, 0.0)


# ============================================================================ the C through the Python API

class CLib:
    """The five laws and closed_forms of the generated C in double ("d") and float ("f"),
    through the Python API (harness.clib)."""

    def __init__(self, model=None, generated=None):
        self.model = model if model is not None else load_model()
        self.libs = {p: load_library(generated, prec, model=self.model) for p, prec in (("d", "double"), ("f", "float"))}
        self.n = self.model.n

    def law(self, prec: str, law: str, q, phi, S, ell, param):
        """(status, phidot, w0) of one call (prec 'd' or 'f')."""
        r = self.libs[prec].call(law, q, phi, S, ell, param)
        return r["status"], r["phidot"].astype(float), r["w0"].astype(float)

    def gain_matrices(self, prec: str, law: str, phis, param=None, q=IDENT):
        """(M (N, 7, 6) with columns phidot(e_k), ell = 1; worst status (N,) of the six calls
        of each), all 6 N calls as one batch."""
        phis = np.asarray(phis, float)
        param = LAW_PARAM[law] if param is None else param
        r = self.libs[prec].call(law, q, np.repeat(phis, 6, axis=0), np.tile(np.eye(6), (len(phis), 1)), 1.0, param)
        M = r["phidot"].astype(float).reshape(len(phis), 6, self.n).transpose(0, 2, 1)
        return M, r["status"].reshape(len(phis), 6).max(axis=1)

    def gain_matrix(self, prec: str, law: str, phi, param=None, q=IDENT):
        """(M 7x6 with columns phidot(e_k), ell = 1; worst status of the six calls)."""
        M, worst = self.gain_matrices(prec, law, np.asarray(phi, float)[None], param, q)
        return M[0], int(worst[0])

    def closed_forms(self, prec: str, phi, q=IDENT):
        r = self.libs[prec].call("closed_forms", q, phi)
        return r["status"], float(r["det_A"]), float(r["cTc"])


def gains(M: np.ndarray) -> tuple[float, float]:
    """(sup over |S|_2 = 1 of |M S|_2, of |M S|_inf) = (sigma_max, max row 2-norm)."""
    M = np.asarray(M)
    if M.ndim == 2:
        return float(np.linalg.norm(M, 2)), float(np.linalg.norm(M, axis=1).max())
    return np.linalg.norm(M, ord=2, axis=(-2, -1)), np.linalg.norm(M, axis=-1).max(axis=-1)


# ============================================================================ the bound

def casadi_gain_function(builder, law: str):
    """phi -> M (7 x 6) of ``law`` at q = identity, ell = 1 (CasADi, double)."""

    f = builder.law(law)
    phi = ca.SX.sym("phi", builder.model.n)
    cols = [f(ca.DM(IDENT), phi, ca.DM(np.eye(6)[k]), 1.0, LAW_PARAM[law])[0] for k in range(6)]
    return ca.Function(f"M_{law}", [phi], [ca.horzcat(*cols)])


def screen_casadi(builder, phis: np.ndarray, chunk: int = 50000, progress=None) -> dict:
    """{law: (g2[N], ginf[N])} for the SC laws in double through CasADi's map."""
    out = {}
    for law in SC_LAWS:
        F = casadi_gain_function(builder, law)
        g2, gi = [], []
        for a in range(0, len(phis), chunk):
            blk = phis[a:a + chunk]
            Fm = F.map(len(blk), "thread", 2)
            M = np.array(Fm(blk.T))                       # 7 x (6 N), column blocks
            M = M.reshape(builder.model.n, len(blk), 6).transpose(1, 0, 2)
            a2, ai = gains(M)
            g2.append(a2)
            gi.append(ai)
            if progress and (a // chunk) % 5 == 0:
                progress(f"  casadi {law}: {a + len(blk)} / {len(phis)}")
        out[law] = (np.concatenate(g2), np.concatenate(gi))
    return out


def screen_c(lib: CLib, phis: np.ndarray, precs=("d", "f"), laws=SC_LAWS) -> dict:
    """{(prec, law): (g2[N], ginf[N], worst status[N])} through the generated C."""
    out = {}
    for prec in precs:
        for law in laws:
            M, st = lib.gain_matrices(prec, law, phis)
            g2, gi = gains(M)
            out[prec, law] = (g2, gi, st.astype(int))
    return out


class IpoptAscent:
    """Local maximization of the gain of an SC law by IPOPT (CasADi ``nlpsol``).

    Why IPOPT through CasADi rather than scipy.optimize: the laws are CasADi functions, so
    the ascent gets exact first derivatives of the very expression graph the C is emitted
    from, IPOPT ships in the casadi wheel (no new dependency), and it takes the clamp
    surface as a constraint, which a derivative-free simplex cannot.

    Formulation. For a selector w in {0, 1}^7 (w = 1: the 2-norm; w = e_i: row i, whose
    largest value over the rows is the inf-norm gain) and u in R^6,

        maximize  g(phi, u) = sum_k w_k phidot_k(phi, u)^2 / (u^T u)   over (phi, u),

    phidot(phi, u) = law(q = identity, phi, S = u, ell = 1, eps). phidot is linear in S, so
    max over u of g is the squared largest singular value of the 7 x 6 map M(phi) (w = 1),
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
    L-BFGS stalls. Several local maxima exist, hence the many starts. The phi found is evaluated in the generated C by the caller: what
    is reported is the C at the optimum, whatever IPOPT's exit status."""

    def __init__(self, builder, law: str, max_iter: int = 300):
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
        opts = {"ipopt.max_iter": max_iter, "ipopt.tol": 1e-8, "ipopt.print_level": 0,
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
            kw = {"x0": np.concatenate([phi0, u0]), "p": w}
            if len(self.pieces) > 1:
                kw.update(lbg=lbg, ubg=ubg)
            sol = self.solver(**kw)
            x = np.array(sol["x"]).ravel()[: self.n]
            if np.all(np.isfinite(x)):
                out.append(x)
        return out


@dataclass
class BoundResult:
    samples: int
    c_samples: int
    seed: int
    starts: int = 0
    max_iter: int = 0
    #: (prec, law) -> dict(g2, ginf, phi2, phiinf, source) of the worst point found
    best: dict = field(default_factory=dict)
    #: law -> (max g2, max ginf) of the CasADi screening
    screen: dict = field(default_factory=dict)
    singular_points: list = field(default_factory=list)   # (kind, phi, det/typical, cTc)
    #: rows (kind, point, prec, law, status, g2) for pinv / nullspace / SC at singular points
    blowup: list = field(default_factory=list)
    #: rows (t, {law: g2}) along a ray towards a kinematic singular point (double C)
    ray: list = field(default_factory=list)
    ray_alg: list = field(default_factory=list)
    seconds: float = 0.0


def singular_points(builder, rng, k_kin: int = 6, k_alg: int = 4):
    """Root-found points of det(A) = 0 and of c = 0 (J regular there)."""

    ss = SingularSearch(builder)
    typical = ss.typical_det(rng, 200)
    pts = []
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


def search_bound(samples: int = 1_000_000, c_samples: int = 100_000, seed: int = 0, starts: int = 6,
                 max_iter: int = 300, lib: CLib | None = None, progress=None) -> BoundResult:

    t0 = time.perf_counter()
    lib = lib if lib is not None else CLib()
    builder = Builder(lib.model)
    n = lib.n
    rng = np.random.default_rng(seed)
    res = BoundResult(samples, min(c_samples, samples), seed, starts, max_iter)
    phis = random_phi(rng, samples, n)
    cand = {}       # (prec, law) -> list of (g2, ginf, phi, source)

    if progress:
        progress(f"screening {samples} configurations (CasADi, double)")
    scr = screen_casadi(builder, phis, progress=progress)
    for law in SC_LAWS:
        g2, gi = scr[law]
        res.screen[law] = (float(g2.max()), float(gi.max()))
        top = np.argsort(g2)[-starts:][::-1]
        topi = np.argsort(gi)[-2:][::-1]
        for prec in ("d", "f"):
            cand.setdefault((prec, law), [])
        for k in list(top) + list(topi):
            for prec in ("d", "f"):
                M, _ = lib.gain_matrix(prec, law, phis[k])
                a2, ai = gains(M)
                cand[prec, law].append((a2, ai, phis[k], "CasADi screening, worst sample"))

    sub = phis[:res.c_samples]
    if progress:
        progress(f"screening {len(sub)} configurations through the C (double and float)")
    sc = screen_c(lib, sub)
    for (prec, law), (g2, gi, st) in sc.items():
        if np.any(st != Status.SCT_OK):
            raise AssertionError(f"{law} ({prec}) status {st.max()} on a random configuration")
        for k in {int(np.argmax(g2)), int(np.argmax(gi))}:
            cand[prec, law].append((g2[k], gi[k], sub[k], "C screening, worst sample"))

    if progress:
        progress("root-finding singular points (det(A) = 0, c = 0)")
    pts, typical, ss = singular_points(builder, rng)
    for kind, p, ratio in pts:
        _, _, ctc = lib.closed_forms("d", p)
        res.singular_points.append((kind, p, ratio, ctc))

    if progress:
        progress("IPOPT ascent (CasADi law, exact gradients; the C evaluated at each optimum)")
    for law in SC_LAWS:
        ascent = IpoptAscent(builder, law, max_iter=max_iter)
        starts_phi = [c[2] for c in sorted(cand["d", law], key=lambda c: -c[0])[:starts]]
        starts_phi += [p for _, p, _, _ in res.singular_points]
        for which in (0, 1):   # 2-norm, inf-norm objective
            for x0 in starts_phi[: (starts if which == 0 else 2)] + (starts_phi[starts:] if which == 0 else []):
                for x in ascent.maximize(np.asarray(x0, float), which):
                    for prec in ("d", "f"):
                        M, st = lib.gain_matrix(prec, law, x)
                        if st != Status.SCT_OK:
                            raise AssertionError(f"{law} ({prec}) status {st} at a refined point")
                        a2, ai = gains(M)
                        cand[prec, law].append((a2, ai, x, "IPOPT ascent"))
    for key, lst in cand.items():
        b2 = max(lst, key=lambda c: c[0])
        bi = max(lst, key=lambda c: c[1])
        wrap = lambda p: (np.asarray(p, float) + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
        _, det2, ctc2 = lib.closed_forms("d", b2[2])
        res.best[key] = dict(g2=float(b2[0]), phi2=wrap(b2[2]), src2=b2[3], det2=det2 / typical, cTc2=ctc2,
                             ginf=float(bi[1]), phiinf=wrap(bi[2]), srcinf=bi[3])

    # pinv / nullspace at the singular points, and the SC laws there
    for j, (kind, p, _ratio, _ctc) in enumerate(res.singular_points):
        for prec in ("d", "f"):
            for law in LAW_NAMES[:4]:
                M, st = lib.gain_matrix(prec, law, p)
                res.blowup.append((kind, j, prec, law, int(st), gains(M)[0] if st == Status.SCT_OK else math.inf))
    # a ray towards the first kinematic and the first algorithmic singular point
    for target, rows in (("det(A) = 0", res.ray), ("c = 0", res.ray_alg)):
        p = next(pt for k, pt, _, _ in res.singular_points if k == target)
        u = rng.standard_normal(n)
        u /= np.linalg.norm(u)
        for e in range(1, 9):
            t = 10.0 ** -e
            row = {}
            for law in LAW_NAMES[:4]:
                M, st = lib.gain_matrix("d", law, p + t * u)
                row[law] = gains(M)[0] if st == Status.SCT_OK else math.inf
            rows.append((t, row))
    res.seconds = time.perf_counter() - t0
    return res


def bound_table(res: BoundResult) -> str:
    lines = ["| law | precision | sup abs(phidot)_2 | at phi (found by) | det(A)/typical, c^T c there | "
             "sup abs(phidot)_inf | at phi (found by) |",
             "|---|---|---:|---|---|---:|---|"]
    fmt = lambda p: "[" + ", ".join(f"{x:+.4f}" for x in p) + "]"  # noqa: E731
    for law in SC_LAWS:
        for prec in ("d", "f"):
            b = res.best[prec, law]
            lines.append(f"| {law} | {'double' if prec == 'd' else 'float'} | {b['g2']:.6g} | {fmt(b['phi2'])} "
                         f"({b['src2']}) | {b['det2']:.3g}, {b['cTc2']:.3g} | {b['ginf']:.6g} | {fmt(b['phiinf'])} ({b['srcinf']}) |")
    return "\n".join(lines)


def blowup_table(res: BoundResult) -> str:
    sc_bound = {law: res.best["d", law]["g2"] for law in SC_LAWS}
    lines = ["| point | kind | det(A)/typical | c^T c | prec | pinv | nullspace | sc_pinv | sc_nullspace |",
             "|---|---|---:|---:|---|---:|---:|---:|---:|"]
    by = {}
    for _kind, j, prec, law, st, g in res.blowup:
        by.setdefault((j, prec), {})[law] = (st, g)
    for (j, prec), d in by.items():
        kind, _, ratio, ctc = res.singular_points[j]
        cell = lambda st, g: "SCT_E_SINGULAR" if st == Status.SCT_E_SINGULAR else f"{g:.3g}"  # noqa: E731
        lines.append(f"| {j} | {kind} | {ratio:.1e} | {ctc:.1e} | {'double' if prec == 'd' else 'float'} | "
                     + " | ".join(cell(*d[law]) for law in LAW_NAMES[:4]) + " |")
    lines.append("")
    lines.append(f"(SC bounds found, double: sc_pinv {sc_bound['sc_pinv']:.4g}, sc_nullspace "
                 f"{sc_bound['sc_nullspace']:.4g}; gains are sup over unit S of abs(phidot)_2, ell = 1.)")
    return "\n".join(lines)


def ray_table(rows, title) -> str:
    lines = [f"{title}", "", "| distance t | pinv | nullspace | sc_pinv | sc_nullspace |", "|---:|---:|---:|---:|---:|"]
    for t, r in rows:
        lines.append(f"| {t:.0e} | " + " | ".join(f"{r[law]:.4g}" for law in LAW_NAMES[:4]) + " |")
    return "\n".join(lines)


# ============================================================================ no NaN / Inf

def wrist_aligned(model) -> list[tuple[str, np.ndarray, float]]:
    """Configurations where two joint axes i, i+2 are parallel: z_i and z_{i+2} are related by
    frame i+1's rotation only, so scan phi_{i+1}. Returns (name, phi, |z_i x z_{i+2}|)."""

    def rz(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def frame(link, phi):
        Q = link.Qi
        return rot_x(Q[0]) @ rot_y(Q[1]) @ rz(Q[2] + phi)

    out = []
    n = model.n
    for i in range(n - 2):                       # axes i and i+2 (0-based joints)
        A1, A2 = model.links[i + 1], model.links[i + 2]
        e3 = np.array([0.0, 0.0, 1.0])

        def mis(t):
            # z_{i+2} in frame i: R_{i+1} R_{i+2} e3 (phi_{i+2} does not move its own z)
            return float(np.linalg.norm(np.cross(e3, frame(A1, t) @ frame(A2, 0.0) @ e3)))

        ts = np.linspace(-math.pi, math.pi, 3601)
        vals = np.array([mis(t) for t in ts])
        t = ts[int(np.argmin(vals))]
        lo, hi = t - 2e-3, t + 2e-3                # golden-section polish
        for _ in range(80):
            a, b = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
            if mis(a) < mis(b):
                hi = b
            else:
                lo = a
        t = 0.5 * (lo + hi)
        snap = round(t / (math.pi / 2)) * (math.pi / 2)
        t = snap if mis(snap) <= mis(t) + 1e-15 else t
        if mis(t) < 1e-9:
            # the other joints random (fixed seed), so that it is not the straight arm
            phi = np.random.default_rng(100 + i).uniform(-math.pi, math.pi, n)
            phi[i + 1] = t
            out.append((f"axes {i + 1} and {i + 3} aligned (phi_{i + 2} = {t:+.6f})", phi, mis(t)))
    return out


@dataclass
class Check:
    config: str
    law: str
    precision: str
    case: str
    status: int
    finite: bool
    zero_if_error: bool
    ok: bool
    detail: str = ""


def _expect_ok(law, ell_sane=True) -> set:
    return {Status.SCT_OK} if law in SC_LAWS + ("dls",) and ell_sane else {Status.SCT_OK, Status.SCT_E_SINGULAR}


def exact_singular_checks(lib: CLib, seed: int = 1, k_kin: int = 3, k_alg: int = 2) -> list[Check]:
    rng = np.random.default_rng(seed)
    builder = Builder(lib.model)
    pts, _, _ = singular_points(builder, rng, k_kin, k_alg)
    n = lib.n
    configs = [("arm straight (phi = 0)", np.zeros(n))]
    configs += [(f"{k} root #{j}", p) for j, (k, p, _) in enumerate(pts)]
    configs += [(name, p) for name, p, _ in wrist_aligned(lib.model)]
    configs += [("phi = +1e6", np.full(n, 1e6)), ("phi = -1e6", np.full(n, -1e6)),
                ("phi = 1e300", np.full(n, 1e300)), ("phi denormal", np.full(n, 5e-324)),
                ("phi = -0.0", np.full(n, -0.0))]
    S0 = np.array([-1.0, 0.0, -1.0, 0.0, 0.0, 0.0]) / math.sqrt(2.0)
    rows = []

    def add(config, law, prec, case, q, phi, S, ell, param, allowed):
        if prec == "f":     # a finite double beyond float's range is inf once converted
            vals = np.abs(np.r_[np.ravel(q), np.ravel(phi), np.ravel(S), ell, param])
            if np.any(vals[np.isfinite(vals)] > np.finfo(np.float32).max):
                allowed = {Status.SCT_E_NONFINITE}
        with np.errstate(over="ignore"):
            st, pd, w0 = lib.law(prec, law, q, phi, S, ell, param)
        finite = bool(np.all(np.isfinite(pd)) and np.all(np.isfinite(w0)))
        zero = st == Status.SCT_OK or bool(np.all(pd == 0) and np.all(w0 == 0))
        ok = finite and zero and st in allowed
        rows.append(Check(config, law, "double" if prec == "d" else "float", case, st, finite, zero, ok))

    for name, phi in configs:
        huge_phi = np.abs(phi).max() > 1e30 if len(phi) else False
        for prec in ("d", "f"):
            for law in LAW_NAMES:
                P = LAW_PARAM[law]
                sane = not huge_phi or prec == "d"        # 1e300 is inf in float: SCT_E_NONFINITE
                if huge_phi and prec == "f":
                    allowed = {Status.SCT_E_NONFINITE}
                else:
                    allowed = _expect_ok(law)
                add(name, law, prec, "ell = 1", IDENT, phi, S0, 1.0, P, allowed)
                if not sane:
                    continue
                add(name, law, prec, "ell = 0", IDENT, phi, S0, 0.0, P, _expect_ok(law))
                add(name, law, prec, "ell = 1e3, S = e_1..e_6 sum", IDENT, phi, np.ones(6), 1e3, P, _expect_ok(law))
                big = 1e30 if prec == "f" else 1e300
                add(name, law, prec, f"ell = {big:g}", IDENT, phi, S0, big, P, {Status.SCT_OK, Status.SCT_E_SINGULAR})
                add(name, law, prec, "ell = -1e-30", IDENT, phi, S0, -1e-30, P, _expect_ok(law))
        # parameters at their extremes
        for prec in ("d", "f"):
            for eps in (1e-300 if prec == "d" else 1e-38, 1e-45 if prec == "f" else 5e-324, 1e30):
                add(name, "sc_nullspace", prec, f"eps = {eps:g}", IDENT, phi, S0, 1.0, eps, {Status.SCT_OK, Status.SCT_E_SINGULAR})
            for lam in (1e-300 if prec == "d" else 1e-38, -0.05, 1e30):
                add(name, "dls", prec, f"lambda = {lam:g}", IDENT, phi, S0, 1.0, lam, {Status.SCT_OK, Status.SCT_E_SINGULAR})
            add(name, "sc_nullspace", prec, "eps = 0", IDENT, phi, S0, 1.0, 0.0, {Status.SCT_E_PARAM})
            add(name, "sc_nullspace", prec, "eps = -0.0", IDENT, phi, S0, 1.0, -0.0, {Status.SCT_E_PARAM})
            add(name, "dls", prec, "lambda = 0", IDENT, phi, S0, 1.0, 0.0, {Status.SCT_E_PARAM})
    # quaternion rule and non-finite inputs, at phi1 of the paper and a c = 0 root
    phi1 = np.array([0.0, -math.pi / 2, 0.0, math.pi / 2, 0.0, math.pi / 2, 0.0])
    for name, phi in (("phi1", phi1), ("c = 0 root", pts[-1][1])):
        for prec in ("d", "f"):
            for law in LAW_NAMES:
                P = LAW_PARAM[law]
                for case, q, allowed in quat_cases(prec):
                    add(name, law, prec, case, q, phi, S0, 1.0, P,
                        _expect_ok(law) if allowed == Status.SCT_OK else {allowed})
                for k, bad in enumerate((math.nan, math.inf, -math.inf)):
                    tag = ("nan", "inf", "-inf")[k]
                    add(name, law, prec, f"{tag} in q", (1.0, bad, 0.0, 0.0), phi, S0, 1.0, P, {Status.SCT_E_NONFINITE})
                    add(name, law, prec, f"{tag} in phi", IDENT, np.r_[phi[:-1], bad], S0, 1.0, P, {Status.SCT_E_NONFINITE})
                    add(name, law, prec, f"{tag} in S", IDENT, phi, np.r_[bad, S0[1:]], 1.0, P, {Status.SCT_E_NONFINITE})
                    add(name, law, prec, f"{tag} in ell", IDENT, phi, S0, bad, P, {Status.SCT_E_NONFINITE})
                    add(name, law, prec, f"{tag} in param", IDENT, phi, S0, 1.0, bad, {Status.SCT_E_NONFINITE})
    return rows


def quat_cases(prec: str):
    """(case, q, expected status): both sides of | |q|^2 - 1 | = 1e-5, q = 0, and others."""
    # |q|^2 = s^2; s = sqrt(1 +- d)
    inside, outside = 0.9 * QUAT_TOL, 1.1 * QUAT_TOL
    if prec == "f":       # keep clear of float rounding of |q|^2 (ulp(1) = 1.2e-7)
        inside, outside = 0.95 * QUAT_TOL, 1.05 * QUAT_TOL
    cases = []
    for sgn in (+1, -1):
        for d, st in ((inside, Status.SCT_OK), (outside, Status.SCT_E_QUAT)):
            s = math.sqrt(1.0 + sgn * d)
            q = np.array([0.5, -0.5, 0.5, 0.5]) * s
            cases.append((f"|q|^2 - 1 = {sgn * d:+.2e}", q, st))
    cases += [("q = 0", np.zeros(4), Status.SCT_E_QUAT), ("q = 2 (w)", np.array([2.0, 0, 0, 0]), Status.SCT_E_QUAT),
              ("q = 1e-200", np.full(4, 1e-200), Status.SCT_E_QUAT), ("q = 1e200", np.full(4, 1e200), Status.SCT_E_QUAT),
              ("q = -1 (w)", np.array([-1.0, 0, 0, 0]), Status.SCT_OK)]
    return cases


def quat_normalization_check(lib: CLib) -> list[str]:
    """Accepted non-unit quaternions are normalized: same result as the unit one."""
    problems = []
    phi1 = np.array([0.0, -math.pi / 2, 0.0, math.pi / 2, 0.0, math.pi / 2, 0.0])
    S0 = np.array([-1.0, 0.0, -1.0, 0.0, 0.0, 0.0]) / math.sqrt(2.0)
    qu = np.array([0.5, -0.5, 0.5, 0.5])
    for prec in ("d", "f"):
        for law in LAW_NAMES:
            _, a, wa = lib.law(prec, law, qu, phi1, S0, 1.0, LAW_PARAM[law])
            s = math.sqrt(1.0 + 0.9e-5)
            _, b, wb = lib.law(prec, law, qu * s, phi1, S0, 1.0, LAW_PARAM[law])
            tol = 1e-12 if prec == "d" else 1e-5
            scale = max(np.abs(a).max(), np.abs(wa).max(), 1e-30)
            if max(np.abs(a - b).max(), np.abs(wa - wb).max()) > tol * scale:
                problems.append(f"{law} ({prec}): a quaternion with |q|^2 = 1 + 9e-6 is not normalized")
    return problems


def checks_table(rows: list[Check]) -> str:
    """One row per configuration: counts of checks, statuses seen, failures."""
    by = {}
    for r in rows:
        by.setdefault(r.config, []).append(r)
    lines = ["| configuration | checks | statuses seen | non-finite outputs | failures |", "|---|---:|---|---:|---:|"]
    for cfg, rs in by.items():
        sts = sorted({r.status for r in rs})
        lines.append(f"| {cfg} | {len(rs)} | {', '.join(map(str, sts))} | {sum(not r.finite for r in rs)} | "
                     f"{sum(not r.ok for r in rs)} |")
    return "\n".join(lines)


# ============================================================================ parser fuzz

VALID_TOKENS = [
    "0", "1", "-1", "+1", "1.5", "-0.25", ".5", "5.", "-0", "+0.0", "1e3", "1E-3", "1e+3", "00012", "3.14159265358979",
    "1e308", "1e400", "-1e400", "1e-400", "4.9e-324", "2.5e-310", "0x1p3", "0X1P-3", "0x.8", "-0x1.8p1", "0xAbCp0",
    "0x1p99999", "nan", "NaN", "-nan", "NAN", "nan(123)", "nan()", "nan(abc_9)", "inf", "-inf", "+Inf", "infinity",
    "-Infinity", "INFINITY", "1" * 400, "0." + "0" * 300 + "1", "9" * 20 + "e-20",
]
INVALID_TOKENS = [
    "x", "abc", "1e", "1e+", "--1", "+-1", "-", "+", ".", "e5", "0x", "0xg", "1_000", "1,5", "1.2.3", "infinit",
    "nanq", "nan(", "nan(1", "inf1", "1..2", "0x1p", "1e3e3", "++1", "1f", "1d", "0b101", "#1", "'1'", '"1"', "(1)",
    "1/2", "pi", "one", "\u00e9", "\u0661", "1\u00a0", "\u2212" "1", "1e\u00b2", "\u221e", "NULL", "true", "%d", "1%",
    "[1]", "1;", "\x7f", "1\x01",
]


def _rand_bytes_token(rng) -> bytes:
    """A token of random non-whitespace, non-NUL bytes that strtod cannot fully read."""
    k = int(rng.integers(1, 12))
    b = bytes(int(v) for v in rng.integers(0x80, 0x100, k))        # non-ASCII only: never a number
    pre = VALID_TOKENS[int(rng.integers(len(VALID_TOKENS)))].encode() if rng.random() < 0.5 else b""
    return pre + b


WS = [b" ", b"  ", b"\t", b" \t ", b"\v", b"\f", b"\r"]


def fuzz_corpus(n_lines: int, seed: int = 0, n_in: int = 19, overlong: int = 40) -> list[tuple[bytes, bool]]:
    """n_lines lines (bytes, newline excluded) for a function with n_in inputs, each with
    the expected verdict (True: accepted, one output line). No NUL bytes (nul_byte_check)."""
    rng = np.random.default_rng(seed)
    out = []
    enc = lambda s: s.encode("utf-8")  # noqa: E731
    for i in range(n_lines):
        r = rng.random()
        if i < overlong:                              # overlong and boundary lines
            width = SCT_MAX_LINE_CONTENT + int(rng.integers(-2, 3)) if i % 2 else int(rng.integers(65537, 140000))
            toks = [b"0"] * n_in
            body = b" ".join(toks)
            line = body + b" " * max(0, width - len(body))
            if i % 4 == 1:
                line = line[:width]
            ok = len(line) <= SCT_MAX_LINE_CONTENT and len(line.split()) == n_in
            out.append((line, ok))
            continue
        if r < 0.05:
            out.append((b"", False))
            continue
        if r < 0.08:                                   # whitespace only
            out.append((b"".join(WS[int(k)] for k in rng.integers(0, len(WS), int(rng.integers(1, 6)))), False))
            continue
        count = n_in
        if rng.random() < 0.3:
            count = int(rng.integers(0, 2 * n_in + 3))
        toks, ok = [], count == n_in
        clean = rng.random() < 0.4                    # a line of valid numbers only
        for _ in range(count):
            u = 0.0 if clean else rng.random()
            if u < 0.75:
                toks.append(enc(VALID_TOKENS[int(rng.integers(len(VALID_TOKENS)))]) if rng.random() < 0.5
                            else enc(repr(float(rng.standard_normal() * 10.0 ** int(rng.integers(-5, 6))))))
            elif u < 0.9:
                toks.append(enc(INVALID_TOKENS[int(rng.integers(len(INVALID_TOKENS)))]))
                ok = False
            else:
                toks.append(_rand_bytes_token(rng))
                ok = False
        if count == 0:
            ok = False
        sep = [WS[int(k)] if rng.random() < 0.2 else b" " for k in rng.integers(0, len(WS), max(count - 1, 0))]
        line = b""
        for k, t in enumerate(toks):
            line += t + (sep[k] if k < len(sep) else b"")
        if rng.random() < 0.1:
            line = b"  \t" + line
        if rng.random() < 0.1:
            line += b" \t"
        if rng.random() < 0.1:
            line += b"\r"                               # CRLF line ending
        out.append((line, ok))
    return out


SCT_MAX_LINE_CONTENT = 65536    # the harness accepts a line of at most 65536 characters, newline excluded

_LINE_MSG = re.compile(rb"^sct_harness: line (\d+): ")


@dataclass
class FuzzResult:
    lines: int = 0
    accepted: int = 0
    rejected: int = 0
    bytes: int = 0
    processes: int = 0
    problems: list = field(default_factory=list)
    exit_codes: list = field(default_factory=list)
    seconds: float = 0.0
    functions: list = field(default_factory=list)


def _fuzz_one(exe: Path, fn: str, n_in: int, prec: str, corpus: list[tuple[bytes, bool]], last_newline: bool):
    data = b"\n".join(l for l, _ in corpus) + (b"\n" if last_newline else b"")
    r = subprocess.run([str(exe), "--precision", prec, fn], input=data, capture_output=True, timeout=600)
    problems = []
    tag = f"{fn}/{prec}"
    if r.returncode not in (0, 2):
        problems.append(f"{tag}: exit status {r.returncode}")
    if b"AddressSanitizer" in r.stderr or b"runtime error" in r.stderr or b"LeakSanitizer" in r.stderr:
        problems.append(f"{tag}: sanitizer report: {r.stderr[:500]!r}")
    expected_bad = {i + 1 for i, (_, ok) in enumerate(corpus) if not ok}
    reported = []
    for ln in r.stderr.splitlines():
        m = _LINE_MSG.match(ln)
        if m:
            reported.append(int(m.group(1)))
        elif ln.strip():
            problems.append(f"{tag}: unexpected stderr line {ln[:200]!r}")
    if len(reported) != len(set(reported)):
        problems.append(f"{tag}: a line reported twice")
    got = set(reported)
    if got != expected_bad:
        miss = sorted(expected_bad - got)[:5]
        extra = sorted(got - expected_bad)[:5]
        problems.append(f"{tag}: rejected lines differ: not reported {miss} ..., wrongly reported {extra} ...")
        for k in (miss + extra)[:3]:
            problems.append(f"    line {k}: {corpus[k - 1][0][:120]!r}")
    n_ok = len(corpus) - len(expected_bad)
    outl = r.stdout.splitlines()
    if len(outl) != n_ok:
        problems.append(f"{tag}: {len(outl)} output lines for {n_ok} accepted lines")
    exp_rc = 2 if expected_bad else 0
    if r.returncode != exp_rc:
        problems.append(f"{tag}: exit {r.returncode}, expected {exp_rc}")
    return len(corpus), n_ok, len(expected_bad), len(data), r.returncode, problems


def run_fuzz(exe: Path, n_lines: int = 100_000, seed: int = 0, processes: int = 4) -> FuzzResult:
    """Fuzz the harness parser (see the module docstring)."""
    t0 = time.perf_counter()
    jobs = []
    fns = [("kinematics", 11), ("sc_nullspace", 19), ("dls", 19), ("closed_forms", 11),
           ("pinv", 19), ("sc_pinv", 19), ("momentum", 11), ("nullspace", 19)]
    per = -(-n_lines // processes)
    for k in range(processes):
        fn, n_in = fns[k % len(fns)]
        prec = "double" if k % 2 == 0 else "float"
        corpus = fuzz_corpus(per, seed * 1000 + k, n_in, overlong=40 if k < 2 else 4)
        jobs.append((fn, n_in, prec, corpus, k != processes - 1))
    res = FuzzResult(processes=processes)
    with ThreadPoolExecutor(max_workers=processes) as pool:
        futs = [pool.submit(_fuzz_one, exe, *j) for j in jobs]
        for j, f in zip(jobs, futs, strict=True):
            n, a, b, nb, rc, probs = f.result()
            res.lines += n
            res.accepted += a
            res.rejected += b
            res.bytes += nb
            res.exit_codes.append(rc)
            res.problems += probs
            res.functions.append(f"{j[0]} ({j[2]})")
    res.seconds = time.perf_counter() - t0
    return res


def nul_byte_check(exe: Path) -> dict:
    """Lines with a NUL byte: the harness must not crash and must reject that line alone.

    The harness reads each line with getchar(), so a NUL byte is data: a line length taken
    with strlen() after fgets() would stop at the NUL, report the line as overlong and
    swallow the next one."""
    good = b" ".join([b"1"] + [b"0"] * 10)
    data = good + b"\n" + b"1 0 0\x000 0 0 0 0 0 0 0\n" + good + b"\n" + good + b"\n"
    r = subprocess.run([str(exe), "kinematics"], input=data, capture_output=True, timeout=60)
    return dict(returncode=r.returncode, stdout_lines=len(r.stdout.splitlines()), stderr=r.stderr.decode(errors="replace"),
                sanitizer=b"AddressSanitizer" in r.stderr or b"runtime error" in r.stderr,
                correct=(r.stdout.count(b"\n") == 3 and b"line 2: " in r.stderr and b"line 3" not in r.stderr
                         and b"contains a NUL" in r.stderr))


def run_libfuzzer(seconds: float) -> str:
    """Build and run harness/c/fuzz/fuzz_parser.c (libFuzzer + ASan + UBSan) for ``seconds``;
    a one-line summary for the report."""

    if shutil.which("clang") is None:
        return ("not run: clang is not installed (no -fsanitize=fuzzer); the Python-driven corpus under gcc's "
                "ASan + UBSan stands in for it")
    if seconds <= 0:
        return "not run in this report (`sc-teleop robustness --libfuzzer SECONDS` or harness/c/fuzz/run_libfuzzer.sh)"
    r = subprocess.run(["sh", str(C_SOURCES / "fuzz" / "run_libfuzzer.sh"), str(int(seconds))],
                       capture_output=True, text=True, timeout=seconds + 600,
                       env={**os.environ, "OUT": str(cache_root() / "libfuzzer")})
    text = r.stdout + r.stderr
    runs = re.search(r"Done (\d+) runs in (\d+) second", text)
    cov = re.findall(r"cov: (\d+) ft: (\d+)", text)
    crash = "ERROR: AddressSanitizer" in text or "runtime error" in text or "deadly signal" in text
    if r.returncode != 0 or not runs:
        return f"FAILED (exit {r.returncode}{', crash found' if crash else ''}): {text.strip().splitlines()[-1:]}"
    return (f"harness/c/fuzz/fuzz_parser.c (the harness main() fed by fmemopen, clang -fsanitize=fuzzer,address,"
            f"undefined): {runs.group(1)} runs in {runs.group(2)} s, coverage {cov[-1][0] if cov else '?'} edges / "
            f"{cov[-1][1] if cov else '?'} features, no crash and no sanitizer report")


# ============================================================================ the command

def write_report(path: Path, res: BoundResult, checks: list[Check], quat_probs, fz: FuzzResult, nul: dict,
                 seconds: float, libfuzzer: str = "not run") -> None:
    n_fail = sum(not c.ok for c in checks)
    lines = [
        "# Robustness (written by `sc-teleop robustness --report`)", "",
        f"Model `{CLibModelName.name}`; {res.samples} random configurations screened in CasADi (double), "
        f"{res.c_samples} of them through the generated C in double and float, then IPOPT ascent (CasADi nlpsol, "
        f"exact derivatives of the law, the C evaluated at each optimum) from the {res.starts} worst samples and from "
        f"{len(res.singular_points)} root-found singular points, at most {res.max_iter} iterations each; seed "
        f"{res.seed}; {seconds:.0f} s in all.", "",
        "## 1. Bound of the SC laws for a unit command", "",
        "ell = 1, abs(S)_2 = 1, eps = 0.01 (sc_nullspace). sup abs(phidot)_2 over S is the largest singular value "
        "of the 7 x 6 map S -> phidot; sup abs(phidot)_inf is its largest row 2-norm; neither depends on the "
        "base attitude. Each value is the C evaluated at the configuration given (rad).", "",
        bound_table(res), "",
        "These are lower estimates of the suprema (the largest values a search found, each evaluated in C). "
        "sc_pinv's is stable under more search effort. sc_nullspace's maximum lies on the clamp surface "
        "c^T c = eps, where sbar = 1/max(c^T c, eps) is largest while the correction n c^T Ht_wphi x is not yet "
        "small; it is a thin set that random sampling rarely hits (the screening maximum below against the "
        "table), and the ascent treats it as a constraint, solving each start once on each side of it. Several "
        "local maxima exist, so the value depends on the starts. tests/test_robustness.py asserts a CI search "
        "against 1.25 x the table's double 2-norm values.", "",
        f"CasADi screening maxima (double): sc_pinv {res.screen['sc_pinv'][0]:.6g} (2-norm), "
        f"{res.screen['sc_pinv'][1]:.6g} (inf-norm); sc_nullspace {res.screen['sc_nullspace'][0]:.6g}, "
        f"{res.screen['sc_nullspace'][1]:.6g}.", "",
        "### pinv and nullspace at singular points (sup abs(phidot)_2, unit command)", "",
        blowup_table(res), "",
        ray_table(res.ray, "Approaching a det(A) = 0 point along a random direction (double C):"), "",
        ray_table(res.ray_alg, "Approaching a c = 0 point along a random direction (double C):"), "",
        "pinv grows like 1/t towards det(A) = 0 (adj(A) ~ t, det(A) ~ t^2) and nullspace like 1/t "
        "towards c = 0 (abs(c) ~ t, its projector divides by c^T c): they exceed every bound; the SC laws stay below "
        "the bound above.", "",
        "## 2. No NaN or Inf", "",
        "Every law, both precisions, through the C API (ctypes): status, finiteness of every output, outputs zero "
        "on a nonzero status. Accepted statuses: SC laws and dls SCT_OK for a sane command (abs(ell) <= 1e3); "
        "pinv/nullspace SCT_OK or SCT_E_SINGULAR; an overflowing command (ell = 1e30 float, 1e300 double) "
        "SCT_OK or SCT_E_SINGULAR (documented: a non-finite result is SCT_E_SINGULAR with zeros); "
        "eps <= 0 / lambda = 0 SCT_E_PARAM; NaN/Inf anywhere SCT_E_NONFINITE; phi = 1e300 in float is inf "
        "after the conversion, SCT_E_NONFINITE.", "",
        "Quaternion rule (C API): normalized if abs(abs(q)^2 - 1) <= 1e-5, else SCT_E_QUAT with zero outputs "
        "(also q = 0); checked at 0.9e-5 / 1.1e-5 (double) and 0.95e-5 / 1.05e-5 (float) on both sides of 1, and "
        "that an accepted quaternion gives the unit quaternion's result"
        + (" (" + "; ".join(quat_probs) + ")" if quat_probs else " (holds)") + ".", "",
        checks_table(checks), "",
        f"{len(checks)} checks, {n_fail} failures.", "",
        "## 3. Parser fuzz (ASan + UBSan harness)", "",
        f"{fz.lines} generated lines ({fz.bytes / 1e6:.1f} MB; {fz.accepted} valid, {fz.rejected} malformed: random "
        "tokens, non-ASCII bytes, huge numbers, hex floats, nan/inf spellings, wrong counts, overlong lines up to "
        "140000 characters and at the 65536 boundary, empty and blank lines, CRLF, a last line without newline) in "
        f"{fz.processes} processes ({', '.join(fz.functions)}), {fz.seconds:.1f} s; exit statuses {fz.exit_codes}.",
        "", ("Every malformed line was reported with its own line number, every valid line gave exactly one output "
             "line, no sanitizer report." if not fz.problems else "PROBLEMS:\n\n" + "\n".join(f"- {p}" for p in fz.problems)),
        "", "**NUL bytes** (the harness reads lines with getchar, so a NUL is data): a line containing a NUL byte "
        + ("is rejected alone, with its own line number (good, NUL line, good, good -> 3 output lines)."
           if nul["correct"] else
           f"is NOT handled correctly (input: good, NUL line, good, good -> {nul['stdout_lines']} output lines "
           f"instead of 3; exit {nul['returncode']}; stderr `{nul['stderr'].strip()}`; sanitizer report: "
           f"{nul['sanitizer']})."), "",
        f"libFuzzer: {libfuzzer}.", "",
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


class CLibModelName:
    name = "rrc7"


def cmd_robustness(args: argparse.Namespace) -> int:
    if args.samples < 1000 or args.c_samples < 1:
        raise UsageError("--samples must be at least 1000 and --c-samples at least 1")
    path = None if args.report is None else output_file(REPORT_NAME, args.report or None)   # before the search
    progress = reporter(args.quiet)
    t0 = time.perf_counter()
    ensure_built()
    asan = ensure_built(sanitize=True)
    lib = CLib()
    CLibModelName.name = lib.model.name
    res = search_bound(args.samples, args.c_samples, args.seed, starts=args.starts, max_iter=args.max_iter,
                       lib=lib, progress=progress)
    print(bound_table(res))
    print()
    print(blowup_table(res))
    if progress:
        progress("exact-singular and extreme-input checks")
    checks = exact_singular_checks(lib)
    qp = quat_normalization_check(lib)
    print()
    print(checks_table(checks))
    n_fail = sum(not c.ok for c in checks)
    for c in checks:
        if not c.ok:
            print(f"FAIL {c.config} {c.law} {c.precision} {c.case}: status {c.status} finite {c.finite}")
    if progress:
        progress(f"fuzzing the parser ({args.fuzz_lines} lines, ASan + UBSan)")
    fz = run_fuzz(asan, args.fuzz_lines, args.seed)
    nul = nul_byte_check(asan)
    print(f"\nfuzz: {fz.lines} lines ({fz.accepted} valid, {fz.rejected} malformed), {fz.seconds:.1f} s, "
          f"problems: {len(fz.problems)}")
    for p in fz.problems:
        print("  " + p)
    print(f"NUL-byte line handled correctly: {nul['correct']} (sanitizer report: {nul['sanitizer']})")
    with build_lock(cache_root() / "libfuzzer"):         # its build folder, one process at a time
        lf = run_libfuzzer(args.libfuzzer)
    print(f"libFuzzer: {lf}")
    if path is not None:
        write_report(path, res, checks, qp, fz, nul, time.perf_counter() - t0, lf)
        print(f"wrote {path}")
    return 0 if (n_fail == 0 and not qp and not fz.problems) else 1


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--samples", type=int, default=1_000_000, help="random configurations screened (default 1e6)")
    p.add_argument("--c-samples", type=int, default=100_000,
                   help="of those, evaluated through the C in both precisions (default 1e5)")
    p.add_argument("--starts", type=int, default=16,
                   help="IPOPT ascents from the worst samples, besides the singular points (default 16)")
    p.add_argument("--max-iter", type=int, default=300,
                   help="IPOPT iterations per ascent and smooth piece (default 300)")
    p.add_argument("--libfuzzer", type=float, default=0.0, metavar="SECONDS",
                   help="also build and run the libFuzzer target (harness/c/fuzz/, needs clang) for SECONDS")
    p.add_argument("--fuzz-lines", type=int, default=100_000, help="fuzz lines (default 1e5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--report", nargs="?", const="", default=None, metavar="FILE",
                   help=f"write the report (default file: ./out/reports/{REPORT_NAME})")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_robustness)
