"""One row of the target matrix (``sc-teleop targets``): the generated C built for one
target and precision, run on the compare's input sets, and compared with the x86-64 build."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sc_teleop.codegen.emit import FunctionSpec
from sc_teleop.harness import compare as hc


@dataclass
class TargetResult:
    """What one target measured.

    ``identical`` of ``total`` output values (samples x outputs, every function) equal the
    x86-64 build's bit for bit; ``max_rel_err`` is the worst difference of the others in
    units of the output's typical size (harness.compare's measure), 0 when all are equal.
    ``insns_per_call`` (function -> executed instructions per call, where the target can
    count them), ``stack`` (worst stack of a call, bytes) and ``flash`` (code + data of the
    library as linked, bytes) are None where they do not apply. ``batch_identical`` of
    ``total`` output values of the batch entries (``sct_<p>_call_batch`` on all the rows of a
    function at once) equal the same target's per-call values bit for bit, with the rows'
    statuses (None: not run). ``note`` says why a target was not run (a missing toolchain:
    the install command) or what it ran on."""

    target: str                 # e.g. "mps2-an386 (Cortex-M4F)", "powerpc (qemu-ppc)"
    isa: str                    # e.g. "ARMv7E-M Thumb-2, FPv4-SP", "PowerPC 32"
    endianness: str             # "little" or "big"
    precision: str              # "double" or "float"
    functions: tuple[str, ...]
    identical: int
    total: int
    max_rel_err: float
    insns_per_call: dict[str, float] | None = None
    stack: int | None = None
    flash: int | None = None
    note: str = ""
    ran: bool = True
    batch_identical: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def bit_identical(self) -> bool:
        return self.ran and self.total > 0 and self.identical == self.total

    @property
    def batch_bit_identical(self) -> bool:
        return self.ran and self.batch_identical == self.total


def max_rel_err(got: np.ndarray, ref: np.ndarray, spec: FunctionSpec, random: np.ndarray) -> float:
    """harness.compare's error measure of a target's outputs ``got`` against the x86-64
    ones ``ref`` (rows x out_total): the largest max|a - b| / max(max|b|, typical) over the
    outputs, typical = the median of max|b| over the ``random`` rows (0 without any); a NaN
    where the x86-64 value is finite counts as infinitely wrong."""
    typical = {nm: float(np.median(v[2][random])) if random.any() else 0.0
               for nm, v in hc.per_output_errors(ref, ref, spec, None).items()}
    with np.errstate(invalid="ignore"):
        rel = np.concatenate([e[1] for e in hc.per_output_errors(got, ref, spec, typical).values()])
    return float(np.max(np.where(np.isnan(rel), np.inf, rel))) if rel.size else 0.0
