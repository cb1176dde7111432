"""Statement order of CasADi's generated SX code (a post-processing pass of codegen.emit).

CasADi writes an SX function as straight-line C in the order of its algorithm, reusing a
few hundred work variables. The operations are right; the order is not chosen for a CPU:
GCC does not schedule before register allocation on x86-64 at -O2, so the order decides
how many values are alive at once (spills) and how soon long dependency chains start.

``schedule_body`` renames every assignment to a fresh variable, assigned once (SSA), and re-emits
the same statements in a list-scheduling order: among the statements whose operands are
ready it takes the one that ends the life of most operands (fewest live values), then the
one on the longest remaining dependency path (latency weights: 20 for sqrt, 14 for a
division, 4 otherwise), then the earliest in CasADi's order. Reads of the inputs and
writes of the outputs keep their order relative to each other (a write stays after the reads
before it and before the reads after it, so the code means the same even if an output array
overlaps an input array; the output arrays themselves must not overlap, as for CasADi's code).

Nothing else changes: every statement keeps its text, operands and operation, so the
function computes bit for bit what CasADi computes. Measured: harness/reports/bench.md.
"""

from __future__ import annotations

import heapq
import re

_VAR = re.compile(r"\ba\d+\b")
_ASSIGN = re.compile(r"^(a\d+)=(.*);$")
_STORE = re.compile(r"^if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=(a\d+);$")
_SKIP = re.compile(r"^(casadi_real a\d+(, a\d+)*;|\(void\)iw; \(void\)w; \(void\)mem;|return 0;)$")


class ScheduleError(ValueError):
    """A statement of CasADi's output that this pass does not know."""


def _latency(rhs: str) -> int:
    if "sqrt" in rhs:
        return 20
    if "/" in rhs:
        return 14
    return 4


def schedule_body(lines: list[str], real: str = "casadi_real") -> list[str]:
    """The statements of one ``casadi_f<k>`` body (without its braces), re-ordered: parsed
    into a DAG (SSA), list-scheduled, emitted with one variable per statement."""
    text, ops, is_mem = _parse(lines)
    return _emit(text, ops, _order(text, ops, is_mem), real)


def _parse(lines: list[str]) -> tuple[list[str], list[list[int]], list[bool]]:
    """(statement text with %s for its operands, operand statements, reads or writes
    memory) of each statement, in CasADi's order."""
    text: list[str] = []
    ops: list[list[int]] = []
    is_mem: list[bool] = []
    current: dict[str, int] = {}
    for line in lines:
        s = line.strip()
        if not s or _SKIP.match(s):
            continue
        m = _STORE.match(s)
        if m:
            if m[3] not in current:
                raise ScheduleError(f"{s!r} writes {m[3]} before any assignment")
            text.append(f"if (res[{m[1]}]!=0) res[{m[1]}][{m[2]}]=%s;")
            ops.append([current[m[3]]])
            is_mem.append(True)
            continue
        m = _ASSIGN.match(s)
        if not m:
            raise ScheduleError(f"unexpected statement in CasADi's code: {s!r}")
        lhs, rhs = m[1], m[2]
        names = _VAR.findall(rhs)
        try:
            ops.append([current[v] for v in names])
        except KeyError as e:
            raise ScheduleError(f"{s!r} reads {e.args[0]} before any assignment") from None
        text.append(_VAR.sub("%s", rhs.replace("%", "%%")))
        is_mem.append("arg[" in rhs)
        current[lhs] = len(text) - 1
    return text, ops, is_mem


def _dependencies(text: list[str], ops: list[list[int]], is_mem: list[bool]) -> list[set[int]]:
    """The statements each must follow: its operands; a write after every read before it,
    a read after every write before it (writes of distinct output elements need no order
    among themselves)."""
    deps = [set(o) for o in ops]
    loads: list[int] = []
    stores: list[int] = []
    for i in range(len(text)):
        if text[i].startswith("if (res["):
            deps[i].update(loads)
            stores.append(i)
        elif is_mem[i]:
            deps[i].update(stores)
            loads.append(i)
    return deps


def _order(text: list[str], ops: list[list[int]], is_mem: list[bool]) -> list[int]:
    """The list-scheduling order (module docstring): fewest live values, then the longest
    remaining path, then CasADi's order."""
    n = len(text)
    deps = _dependencies(text, ops, is_mem)
    users: list[list[int]] = [[] for _ in range(n)]
    for i, d in enumerate(deps):
        for o in d:
            users[o].append(i)
    value_users = [0] * n         # unscheduled statements that read the value of i
    for i in range(n):
        for o in set(ops[i]):
            value_users[o] += 1
    height = [0] * n
    for i in reversed(range(n)):
        height[i] = _latency(text[i]) + max((height[u] for u in users[i]), default=0)

    def frees(i: int) -> int:
        return sum(1 for o in set(ops[i]) if value_users[o] == 1)

    waiting = [len(d) for d in deps]
    heap: list[tuple[int, int, int]] = []
    key: list[tuple[int, int, int] | None] = [None] * n

    def push(i: int) -> None:
        k = (-frees(i), -height[i], i)
        key[i] = k
        heapq.heappush(heap, k)

    for i in range(n):
        if waiting[i] == 0:
            push(i)
    done = [False] * n
    order = []
    while heap:
        k = heapq.heappop(heap)
        i = k[2]
        if done[i] or k != key[i]:
            continue
        done[i] = True
        order.append(i)
        for o in set(ops[i]):
            value_users[o] -= 1
            if value_users[o] == 1:           # its last reader now frees it: re-rank that reader
                for u in users[o]:
                    if not done[u] and waiting[u] == 0 and o in ops[u]:
                        push(u)
        for u in users[i]:
            waiting[u] -= 1
            if waiting[u] == 0:
                push(u)
    if len(order) != n:  # pragma: no cover - a DAG always schedules completely
        raise ScheduleError("cyclic statement dependencies")
    return order


def _emit(text: list[str], ops: list[list[int]], order: list[int], real: str) -> list[str]:
    """The statements in ``order``, one variable per statement, numbered in that order and
    each assigned once, declared first."""
    name: list[str] = [""] * len(text)
    body = []
    count = 0
    for i in order:
        args = tuple(name[o] for o in ops[i])
        if text[i].startswith("if (res["):
            body.append("  " + text[i] % args)
        else:
            name[i] = f"t{count}"
            count += 1
            body.append(f"  {name[i]}=" + (text[i] % args) + ";")
    decl = [f"t{k}" for k in range(count)]
    out = [f"  {real} " + ", ".join(decl[k:k + 12]) + ";" for k in range(0, count, 12)]
    return out + body


#: the first line of a ``casadi_f<k>`` body in CasADi's C: the one scanner of its
#: evaluation signature (codegen.emit's postprocess finds the bodies with it too)
CASADI_BODY = re.compile(r"^static int (casadi_f\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, "
                         r"casadi_int\* iw, casadi_real\* w, int mem\) \{$", re.M)


def schedule_file(text: str) -> str:
    """``schedule_body`` applied to every ``casadi_f<k>`` of a generated file."""
    lines = text.split("\n")
    out: list[str] = []
    i, done = 0, 0
    while i < len(lines):
        out.append(lines[i])
        if CASADI_BODY.match(lines[i]):
            j = i + 1
            while lines[j] != "}":
                j += 1
            out.append("  (void)iw; (void)w; (void)mem;")
            out.extend(schedule_body(lines[i + 1:j]))
            out.append("  return 0;")
            done += 1
            i = j
            continue
        i += 1
    if done == 0:
        raise ScheduleError("no CasADi function body found (has CasADi's signature changed?)")
    return "\n".join(out)
