"""codegen/schedule.py: the re-ordered CasADi code computes bit for bit what CasADi's order does.

(The generated functions themselves are held to C == CasADi by harness/compare, 0 error in
double on x86-64; this file checks the pass on its own, on functions with every kind of
statement CasADi writes, and its guarantees: every statement kept, memory order kept.)
"""

from __future__ import annotations

import ctypes
import re
import subprocess

import casadi as ca
import numpy as np
import pytest

from sc_teleop.codegen.emit import generate_raw, postprocess
from sc_teleop.codegen.schedule import ScheduleError, schedule_body, schedule_file


def _function() -> ca.Function:
    """sqrt, division, fmax, fabs, comparisons, if_else, sin, constants, an unused input
    and an output written between reads of inputs."""
    x, y = ca.SX.sym("x", 4), ca.SX.sym("y", 3)
    a = ca.sqrt(ca.fabs(x[0]) + 1.0) / (2.0 + x[1] * x[1])
    b = ca.fmax(x[2], y[0]) * ca.sin(x[3]) - 3.5 * y[1]
    c = ca.if_else(x[0] >= y[2], a * b, a - b)
    d = ca.vertcat(a * a + b, c, ca.cos(c) * y[1], (x[0] - x[1]) * (x[2] - x[3]))
    return ca.Function("f", [x, y], [ca.cse(d), ca.cse(ca.vertcat(a, b * c))], ["x", "y"], ["d", "e"])


def _build(src: str, path, name: str):
    c = path / f"{name}.c"
    c.write_text(src)
    so = path / f"{name}.so"
    subprocess.run(["gcc", "-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror", str(c), "-o",
                    str(so), "-lm"], check=True, capture_output=True)
    return getattr(ctypes.CDLL(str(so)), name + "_raw")


def _call(fn, x, y):
    P = ctypes.POINTER(ctypes.c_double)
    x, y = np.ascontiguousarray(x, float), np.ascontiguousarray(y, float)
    d, e = np.zeros(4), np.zeros(2)
    fn((P * 2)(x.ctypes.data_as(P), y.ctypes.data_as(P)), (P * 2)(d.ctypes.data_as(P), e.ctypes.data_as(P)),
       None, None, 0)
    return np.concatenate([d, e])


def test_scheduled_code_equals_casadi_order_bit_for_bit(tmp_path):
    f = _function()
    plain = postprocess(generate_raw(f, "plain", "double"), "double")
    sched = schedule_file(postprocess(generate_raw(f, "sched", "double"), "double"))
    assert sched != plain.replace("plain", "sched")
    fa, fb = _build(plain, tmp_path, "plain"), _build(sched, tmp_path, "sched")
    rng = np.random.default_rng(0)
    for _ in range(2000):
        x, y = rng.normal(size=4) * 3, rng.normal(size=3) * 3
        ref = np.concatenate([np.array(v).ravel() for v in f(x, y)])
        a, b = _call(fa, x, y), _call(fb, x, y)
        assert np.array_equal(a, b) and np.array_equal(a, ref)


def _body(text: str) -> list[str]:
    lines = text.split("\n")
    i = next(k for k, ln in enumerate(lines) if ln.startswith("static int casadi_f0("))
    j = next(k for k in range(i, len(lines)) if lines[k] == "}")
    return lines[i + 1:j]


def test_every_statement_kept_once_and_assigned_once():
    f = _function()
    body = _body(postprocess(generate_raw(f, "g", "double"), "double"))
    out = schedule_body(body)
    def ops(lines):
        return sorted(re.sub(r"\b[at]\d+\b", "v", ln.strip().split("=", 1)[1])
                                   for ln in lines if "=" in ln and not ln.strip().startswith("casadi_real"))
    assert ops(out) == ops(body)
    assigned = [ln.strip().split("=", 1)[0] for ln in out if re.match(r"\s+t\d+=", ln)]
    assert len(assigned) == len(set(assigned))


def test_output_writes_keep_their_order_against_input_reads():
    """A write of res[] stays after every read of arg[] before it and before every read after it."""
    body = ["  a0=arg[0]? arg[0][0] : 0;", "  a1=(a0*a0);", "  if (res[0]!=0) res[0][0]=a1;",
            "  a2=arg[0]? arg[0][1] : 0;", "  a3=(a2+a1);", "  if (res[0]!=0) res[0][1]=a3;"]
    out = [ln.strip() for ln in schedule_body(body)]
    pos = {k: next(i for i, ln in enumerate(out) if k in ln) for k in ("arg[0][0]", "res[0][0]", "arg[0][1]",
                                                                       "res[0][1]")}
    assert pos["arg[0][0]"] < pos["res[0][0]"] < pos["arg[0][1]"] < pos["res[0][1]"]


LOAD = "  a0=arg[0]? arg[0][0] : 0;"


@pytest.mark.parametrize("body", [
    ["  a1=(a0*a0);"],                          # reads a variable never assigned
    [LOAD, "  if (res[0]!=0) res[0][0]=a7;"],   # writes one
    [LOAD, "  w[3]=a0;"],                       # a statement form CasADi's SX code does not have
    [LOAD, "  goto done;"],
])
def test_unknown_statements_are_an_error(body):
    with pytest.raises(ScheduleError):
        schedule_body(body)


def test_a_file_without_casadi_functions_is_an_error():
    with pytest.raises(ScheduleError):
        schedule_file("int f(void) { return 0; }\n")
