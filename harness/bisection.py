"""Bisection of an interval: the one search the harness uses to step out of a singular
point to a target det(A) or c^T c (harness.configs, harness.checks.float_accuracy) and to
place a stop rule inside an integration step (harness.paper.simulate)."""

from __future__ import annotations

from collections.abc import Callable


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
