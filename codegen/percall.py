"""The per-call file sct_<p>_<fn>.c: CasADi's scheduled statements as a MISRA C:2012 function.

CasADi's own file around the statements (its prefix macros with token pasting, exported
bookkeeping functions that nothing here calls, a null check at every element read and
write, declarations in comma lists, helpers with external linkage) is replaced by one
written for a flight build; the statements themselves, their operands, operations and
order (codegen.schedule) are kept, so the values are bit for bit those of CasADi's code:

* ``sct_<p>_<fn>_f0``: the statements, each a value defined once (the scheduler's single
  assignment; declared in the innermost block that holds its reads: codegen.blocks),
  reading ``arg[k][i]`` and writing ``res[k][i]`` directly: the caller
  (``sct_<p>_<fn>_raw``, from the checked wrapper of sct_<p>_api.c) passes every array;
* CasADi's helpers written in place, and its comparisons as selects (codegen.cexpr);
* ``sct_<p>_<fn>_raw(arg, res)``: cos and sin of the joint angles by ``sct_<p>_trig``
  (sct_<p>_api.c), then ``_f0``; declared in sc_teleop.h's internal section.
"""

from __future__ import annotations

import re

from sc_teleop.symbolic.model import Model

from .batch import Statement, parse_core
from .blocks import scoped
from .cexpr import expression
from .spec import FunctionSpec


def raw_signature(spec: FunctionSpec, p: str) -> str:
    """The internal entry of the per-call file (declared in sc_teleop.h)."""
    return f"void sct_{p}_{spec.name}_raw(const sct_{p}_real *const arg[], sct_{p}_real *const res[])"


def _statement(s: Statement, real: str, precision: str) -> str:
    if s.store is not None:
        return f"    res[{s.store[0]}][{s.store[1]}] = {s.uses[0]};"
    if s.load is not None:
        return f"    const {real} {s.lhs} = arg[{s.load[0]}][{s.load[1]}];"
    return f"    const {real} {s.lhs} = {expression(s.rhs, precision)};"


def render_percall_c(model: Model, spec: FunctionSpec, p: str, precision: str, scheduled: str) -> str:
    """The per-call file's text (without its banner) from ``scheduled``, CasADi's C of the
    "core" graph (cos phi, sin phi as inputs) after codegen.emit's post-processing and
    codegen.schedule."""
    real = f"sct_{p}_real"
    stmts, _ = parse_core(scheduled)
    body = scoped([_statement(s, real, precision) for s in stmts], "    ")
    code = "\n".join(body)
    n, k = model.n, len(spec.inputs)
    core_in = ", ".join(["quat", "cphi", "sphi"] + [name for name, _ in spec.inputs[2:]])
    outs = ", ".join(name for name, *_ in spec.outputs)
    includes = ["#include <math.h>", ""] if re.search(r"\b(sqrt|fabs)f?\(", code) else []
    args = ["arg[0]", "cs", f"&cs[{n}]"] + [f"arg[{i}]" for i in range(2, k)]
    lines = [
        *includes,
        '#include "sc_teleop.h"',
        "",
        f"/* {spec.name}({core_in}) -> ({outs}): CasADi's SX statements with cos and sin of the",
        "   joint angles as inputs, in codegen/schedule.py's order, each value defined once, in the innermost",
        "   block that holds its reads (codegen/blocks.py) */",
        f"static void sct_{p}_{spec.name}_f0(const {real} *const arg[], {real} *const res[])",
        "{",
        *body,
        "}",
        "",
        f"/* cos and sin of the joint angles (arg[1]) by sct_{p}_trig (sct_{p}_api.c: the arithmetic",
        "   of symbolic/trig.py), then the statements above; every array is the caller's */",
        f"{raw_signature(spec, p)}",
        "{",
        f"    {real} cs[{2 * n}];",
        f"    const {real} *a[{k + 1}];",
        f"    sct_{p}_trig(arg[1], cs, &cs[{n}]);",
        *(f"    a[{i}] = {a};" for i, a in enumerate(args)),
        f"    sct_{p}_{spec.name}_f0(a, res);",
        "}",
        "",
    ]
    return "\n".join(lines)
