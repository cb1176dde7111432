"""Fuzzing the harness's line parser (``sc-teleop robustness``, check 3).

``fuzz_corpus`` generates malformed and valid lines with a fixed seed (random tokens,
non-ASCII bytes, huge numbers, hex floats, nan/inf spellings, wrong counts, overlong lines,
empty lines, CRLF), each labelled with the expected verdict; ``run_fuzz`` feeds them to the
ASan + UBSan harness in a few processes and checks that every rejected line is reported with
its own line number, every accepted line gives exactly one output line, no sanitizer report,
exit status 0 or 2. NUL bytes are fuzzed separately (``nul_byte_check``): a line with a NUL
byte must be rejected alone. ``run_libfuzzer`` runs the libFuzzer target
(harness/c/fuzz/fuzz_parser.c) where clang is installed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sc_teleop.harness.paths import C_SOURCES, cache_root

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


def _rand_bytes_token(rng: np.random.Generator) -> bytes:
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
    out: list[tuple[bytes, bool]] = []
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
    problems: list[str] = field(default_factory=list)
    exit_codes: list[int] = field(default_factory=list)
    seconds: float = 0.0
    functions: list[str] = field(default_factory=list)


def _fuzz_one(exe: Path, fn: str, n_in: int, prec: str, corpus: list[tuple[bytes, bool]],
              last_newline: bool) -> tuple[int, int, int, int, int, list[str]]:
    """One harness process on one corpus: (lines, accepted, rejected, bytes, exit status, problems)."""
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


def nul_byte_check(exe: Path) -> dict[str, Any]:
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


