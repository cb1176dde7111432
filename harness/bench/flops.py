"""Floating-point operations per evaluation, counted in the emitted lane loops of a batch
entry (generated/sct_d_<fn>_batch.c, codegen/batch.py), and the machine's peak they are set
against (``sc-teleop bench``'s batch table).

Counted in the statements of the lane loops (the per-call function performs the same ones:
codegen/batch.py): ``+ - * /`` (binary; a unary minus is a sign flip, counted with them),
``sqrt``, ``casadi_sq`` (a multiplication), and selects: ``?:``, ``casadi_fmax``,
``casadi_fabs`` / ``fabs`` (a comparison or a sign mask). Array indices (``w[k*B+l]``) and
literals are not operations. The trig loop runs once per angle: its count is multiplied by
the joints."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

_INDEX = re.compile(r"\b[a-z_]+\[[^\]]*\]")
_LITERAL = re.compile(r"(?<![\w.])\d+\.?\d*(?:[eE][+-]?\d+)?f?")
_LOOP = re.compile(r"^\s+for \((l|i) = 0; (l < B|i < SCT_N \* B); \+\+\1\) \{$")


@dataclass(frozen=True)
class OpCount:
    add_sub: int
    mul: int
    div: int
    sqrt: int
    select: int

    @property
    def total(self) -> int:
        return self.add_sub + self.mul + self.div + self.sqrt + self.select


def _count(code: str) -> list[int]:
    code = _LITERAL.sub("x", _INDEX.sub("x", code))
    sq = code.count("casadi_sq(")
    sel = code.count("?") + code.count("casadi_fmax(") + code.count("fabs(")
    sqrt = len(re.findall(r"\bsqrtf?\(", code))
    body = re.sub(r"\b(casadi_\w+|sqrtf?|fabsf?)\(", "(", code)
    add = len(re.findall(r"[+-]", body))
    mul = body.count("*") + sq
    div = body.count("/")
    return [add, mul, div, sqrt, sel]


def lane_ops(batch_c: Path, joints: int) -> OpCount:
    """The operations of one evaluation in the lane loops of ``batch_c``."""
    lines = batch_c.read_text().splitlines()
    totals = [0] * 5
    i = 0
    while i < len(lines):
        m = _LOOP.match(lines[i])
        if not m:
            i += 1
            continue
        indent = len(lines[i]) - len(lines[i].lstrip())
        j = i + 1
        while not (lines[j].strip() == "}" and len(lines[j]) - len(lines[j].lstrip()) == indent):
            j += 1
        body = [ln for ln in lines[i + 1:j] if "=" in ln and not ln.lstrip().startswith(("/*", "*"))]
        # the right-hand sides only (a store's target is an index)
        counts = _count("\n".join(ln.split("=", 1)[1] for ln in body))
        scale = joints if m[1] == "i" else 1
        totals = [t + scale * c for t, c in zip(totals, counts, strict=True)]
        i = j
    return OpCount(*totals)


def peak(cpuinfo: str | None = None) -> tuple[float, str]:
    """(FP operations per ns, how it is reckoned): double lanes of the widest vector unit
    (/proc/cpuinfo flags: avx512f 8, avx 4, else 2) x the vector FP pipes (AMD family >= 0x17,
    Zen: 2 FMA/multiply + 2 add pipes, 4; otherwise 2, Intel's two FMA ports) x the nominal
    clock (cpu MHz; a turbo clock is higher). Without contraction a pipe does one add or
    multiply per lane and cycle: this is the peak of separate adds and multiplies, not the
    FMA peak (twice as high)."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            cpuinfo = ""
    field: dict[str, str] = {}
    for ln in cpuinfo.splitlines():
        if ":" in ln:
            k, v = ln.split(":", 1)
            field.setdefault(k.strip(), v.strip())
    flags = field.get("flags", "").split()
    mhz = float(field.get("cpu MHz", "0") or 0)
    lanes, unit = (8, "AVX-512") if "avx512f" in flags else (4, "AVX") if "avx" in flags else (2, "SSE2")
    zen = field.get("vendor_id") == "AuthenticAMD" and int(field.get("cpu family", "0") or 0) >= 0x17
    pipes, which = (4, "2 FMA/multiply + 2 add pipes (AMD Zen)") if zen else (2, "2 FP pipes")
    ops = lanes * pipes * mhz / 1e3
    return ops, (f"{lanes} double lanes ({unit}) x {which} x {mhz:.0f} MHz (nominal, /proc/cpuinfo) = {ops:.1f} "
                 "operations/ns; adds and multiplies, no FMA (the generated C is not contracted)")
