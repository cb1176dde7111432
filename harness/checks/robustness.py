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
   IPOPT ascent (``bound.IpoptAscent``: CasADi nlpsol, exact derivatives of the law) from the
   worst samples and from root-found points of det(A) = 0 and c = 0, each optimum
   evaluated in the C. sc_nullspace uses the paper's eps = 0.01.
   pinv and nullspace are evaluated at root-found singular points and on a ray approaching
   one: their gain grows without bound (like 1/distance, resp. 1/|c|) or the C returns
   SCT_E_SINGULAR.
2. **No NaN or Inf.** Every law in both precisions at exactly/root-found singular
   configurations (arm straight, det(A) = 0, c = 0, wrist axes aligned) and extreme but
   finite inputs: the status is one the API documents, the outputs are finite, and zero on
   a nonzero status. Quaternion rule (the C API's): | |q|^2 - 1 | <= SCT_QUAT_TOL (codegen/spec.py) is
   normalized, beyond it (and q = 0) SCT_E_QUAT with zero outputs; both sides of the
   threshold are checked in both precisions. Non-finite inputs: SCT_E_NONFINITE, zeros.
3. **Parser fuzz.** ``fuzz.fuzz_corpus`` generates malformed and valid lines with a fixed seed
   (random tokens, non-ASCII bytes, huge numbers, hex floats, nan/inf spellings, wrong
   counts, overlong lines, empty lines, CRLF), each labelled with the expected verdict;
   ``fuzz.run_fuzz`` feeds them to the ASan + UBSan harness in a few processes and checks that
   every rejected line is reported with its own line number, every accepted line gives
   exactly one output line, no sanitizer report, exit status 0 or 2. NUL bytes are fuzzed
   separately (``fuzz.nul_byte_check``): a line with a NUL byte must be rejected alone.

Each check is a module of harness/checks/ (bound.py, nonfinite.py, fuzz.py); this one holds
the command and the report. ``--report`` writes ./out/reports/robustness.md (or the file named).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from sc_teleop.codegen.spec import QUAT_TOL_C
from sc_teleop.harness.build import ensure_built
from sc_teleop.harness.checks.bound import BoundResult, blowup_table, bound_table, ray_table, search_bound
from sc_teleop.harness.checks.fuzz import FuzzResult, nul_byte_check, run_fuzz, run_libfuzzer
from sc_teleop.harness.checks.nonfinite import (
    QUAT_SIDES,
    Check,
    checks_table,
    exact_singular_checks,
    quat_normalization_check,
    scaled_tol,
)
from sc_teleop.harness.checks.pair import LibraryPair
from sc_teleop.harness.paths import build_lock, cache_root, output_file, write_atomic
from sc_teleop.harness.progress import reporter
from sc_teleop.symbolic.errors import UsageError

REPORT_NAME = "robustness.md"


# ============================================================================ the command

def write_report(path: Path, res: BoundResult, checks: list[Check], quat_probs: list[str], fz: FuzzResult,
                 nul: dict[str, Any], seconds: float, libfuzzer: str = "not run") -> None:
    """The report of the three checks (harness/reports/robustness.md)."""
    n_fail = sum(not c.ok for c in checks)
    lines = [
        "# Robustness (written by `sc-teleop robustness --report`)", "",
        f"Model `{res.model}`; {res.samples} random configurations screened in CasADi (double), "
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
        f"Quaternion rule (C API): normalized if abs(abs(q)^2 - 1) <= {QUAT_TOL_C}, else SCT_E_QUAT with zero outputs "
        f"(also q = 0); checked at {' / '.join(map(scaled_tol, QUAT_SIDES['d']))} (double) and "
        f"{' / '.join(map(scaled_tol, QUAT_SIDES['f']))} (float) on both sides of 1, and "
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
    write_atomic(path, "\n".join(lines) + "\n")


def cmd_robustness(args: argparse.Namespace) -> int:
    if args.samples < 1000 or args.c_samples < 1:
        raise UsageError("--samples must be at least 1000 and --c-samples at least 1")
    path = None if args.report is None else output_file(REPORT_NAME, args.report or None)   # before the search
    progress = reporter(args.quiet)
    t0 = time.perf_counter()
    ensure_built()
    asan = ensure_built(sanitize=True)
    lib = LibraryPair.load()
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
