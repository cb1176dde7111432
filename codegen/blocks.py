"""The scope of each value of a long straight-line body: blocks at the points of fewest live values.

A per-call body (codegen.percall) and a batch phase's lane loop (codegen.batch) are
hundreds to thousands of statements, each a ``const`` value defined once. A static
analyser follows every value from its definition to the end of its scope; cppcheck's
value flow (the MISRA check, harness/misra/) takes a time that grows faster than the
square of a scope's length, and with the number of values a scope holds. ``scoped`` cuts
such a body in two at the point of fewest live values near its middle, each half into a
compound statement ``{ ... }`` cut the same way, down to blocks of about
``BLOCK_STATEMENTS`` lines; each value lives in the innermost block that holds its
definition and all its reads: a ``const`` of its own block where its reads are there,
else declared (without ``const`` and without a value) at the top of the enclosing block and
assigned once, where it was defined. Compilers see the same program (a scope changes no
value, no operation and no order: the object code is the same, tests/test_blocks.py); the
analyser follows most values over one small block.

``live_counts`` and ``fewest_live_cuts`` are the cut rule, shared with the batch phases
(codegen.batch.phase_cuts).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

#: lines per block of a scoped body (about: the cuts move to fewer live values)
BLOCK_STATEMENTS = 200

_DEF = re.compile(r"^(\s*)const (\w+) (t\d+) = (.*;)$")
_NAME = re.compile(r"\bt\d+\b")


def live_counts(lhs: Sequence[str | None], uses: Sequence[Sequence[str]]) -> list[int]:
    """live[k]: values defined before statement k (``lhs[j]``, j < k) and read at k or
    after (``uses[i]``, i >= k)."""
    last: dict[str, int] = {}
    for k, u in enumerate(uses):
        for v in u:
            last[v] = k
    delta = [0] * (len(lhs) + 1)
    for k, name in enumerate(lhs):
        if name is not None and name in last:
            delta[k + 1] += 1
            delta[last[name] + 1] -= 1
    live, cur = [], 0
    for k in range(len(lhs)):
        cur += delta[k]
        live.append(cur)
    return live


def fewest_live_cuts(live: Sequence[int], parts: int) -> list[int]:
    """The first statement of each of ``parts`` parts (0 first), each cut at the position of
    fewest live values within a quarter part of an even cut (the nearer on a tie)."""
    n = len(live)
    cuts = [0]
    for c in range(1, parts):
        mid, half = c * n // parts, n // (4 * parts)
        cuts.append(min(range(mid - half, mid + half + 1), key=lambda k: (live[k], abs(k - mid))))
    return cuts


def scoped(lines: list[str], indent: str, per_block: int | None = None) -> list[str]:
    """``lines`` (one statement each, at ``indent``: ``const <real> t<k> = ...;`` or a
    statement that reads values, e.g. an output's store) as nested blocks: a body of more
    than about 1.5 ``per_block`` lines (default ``BLOCK_STATEMENTS``) is cut in two at the
    point of fewest live values near its middle, each half a block cut the same way (a
    shorter body is returned as it is); a value is declared in the innermost
    block that holds its definition and every read (a ``const`` where that is the block of
    its definition, else before that block's first inner block, assigned where defined)."""
    per_block = per_block or BLOCK_STATEMENTS
    defs = [_DEF.match(s) for s in lines]
    if any(not s.startswith(indent) for s in lines):
        raise ValueError(f"a statement not at the body's indent {indent!r}")
    lhs = [m[3] if m else None for m in defs]
    uses = [tuple(_NAME.findall(m[4] if m else s)) for m, s in zip(defs, lines, strict=True)]
    live = live_counts(lhs, uses)
    last = {v: k for k, u in enumerate(uses) for v in u}
    declared: set[str] = set()
    out: list[str] = []

    def emit(a: int, b: int, ind: str) -> None:
        if round((b - a) / per_block) <= 1:
            for m, s in zip(defs[a:b], lines[a:b], strict=True):
                out.append(f"{ind}{m[3]} = {m[4]}" if m and m[3] in declared else f"{ind}{s[len(indent):]}")
            return
        mid = a + fewest_live_cuts(live[a:b], 2)[1]
        for m in defs[a:mid]:
            if m and last.get(m[3], -1) >= mid and m[3] not in declared:
                out.append(f"{ind}{m[2]} {m[3]};")
                declared.add(m[3])
        for lo, hi in ((a, mid), (mid, b)):
            out.append(f"{ind}{{")
            emit(lo, hi, ind + "    ")
            out.append(f"{ind}}}")

    emit(0, len(lines), indent)
    return out
