"""Bisection of an interval: the one search the harness uses to step out of a singular
point to a target det(A) or c^T c (harness.configs, harness.checks.float_accuracy) and to
place a stop rule inside an integration step (harness.paper.simulate); ``bisect_many`` runs
many such searches together, one batch evaluation per halving (the generated C's batch
entries through harness.clib)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def bisect(below: Callable[[float], bool], lo: float, hi: float, iters: int) -> tuple[float, float]:
    """The bracket [lo, hi] after ``iters`` halvings: the midpoint replaces ``lo`` where
    ``below(mid)`` holds, else ``hi``. For ``below`` true up to a point and false after it
    (a measure below its target, a stop rule not yet met) the bracket holds that point."""
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if below(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


def bisect_many(below: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray,
                iters: int) -> tuple[np.ndarray, np.ndarray]:
    """``bisect`` of k brackets at once: ``below`` maps the k midpoints to k booleans, and
    bracket i ends exactly where ``bisect(below_i, lo[i], hi[i], iters)`` ends (the same
    midpoints, in IEEE double)."""
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        b = np.asarray(below(mid), dtype=bool)
        lo = np.where(b, mid, lo)
        hi = np.where(b, hi, mid)
    return lo, hi
