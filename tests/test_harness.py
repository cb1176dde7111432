"""The C harness: C == CasADi == reference (compare, >= 2000 samples, both precisions; double
C == CasADi bit for bit on x86-64),
its input contract, the C API's status codes, and the same under ASan + UBSan."""

from __future__ import annotations

import platform
import subprocess

import numpy as np
import pytest

from sc_teleop.codegen.emit import flat_functions
from sc_teleop.harness.build import build
from sc_teleop.harness.compare import Report, check, compare, evaluate, make_samples
from sc_teleop.symbolic import load_model
from sc_teleop.symbolic.functions import Builder

PHI1 = [0.0, -1.5707963267948966, 0.0, 1.5707963267948966, 0.0, 1.5707963267948966, 0.0]
S1 = [-0.7071067811865476, 0.0, -0.7071067811865476, 0.0, 0.0, 0.0]


def _line(quat, phi, S=None, ell=None, param=None) -> str:
    vals = list(quat) + list(phi)
    if S is not None:
        vals += list(S) + [ell, param]
    return " ".join(repr(float(v)) if isinstance(v, (int, float)) else str(v) for v in vals)


@pytest.fixture(scope="session")
def exe():
    return build()


@pytest.fixture(scope="session")
def asan_exe():
    return build(sanitize=True)


@pytest.fixture(scope="session")
def samples_2000():
    return make_samples(load_model(), 2000, 200, seed=0)


def run(exe, args, text):
    return subprocess.run([str(exe), *args], input=text, capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="session")
def evaluations_2000(exe, samples_2000):
    """{precision: [each function's C, CasADi and reference outputs on the 2000 + 200 samples]}."""
    model = load_model()
    specs, flat = flat_functions(model)
    return {p: [evaluate(model, exe, s, flat[s.name], p, samples_2000) for s in specs] for p in ("double", "float")}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_compare_2000_samples(exe, samples_2000, evaluations_2000, precision):
    rep = Report(precision, int((~samples_2000.near).sum()), int(samples_2000.near.sum()))
    for ev in evaluations_2000[precision]:
        rep.rows += check(ev, samples_2000, load_model().n)
    print(rep.table())
    assert rep.n_random >= 2000 and rep.n_near >= 100
    assert rep.ok, "\n".join(r.function + " " + r.output + " " + r.check for r in rep.rows if not r.ok)


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="README: bit for bit in double on x86-64")
def test_double_c_equals_casadi_bit_for_bit_on_2000_samples(evaluations_2000):
    """README, Accuracy: double C vs CasADi measured 0, bit-identical, on x86-64 (compare's
    tolerance TOL_C_CASADI is the bound elsewhere); every output value of every function on
    the random and the near-singular samples."""
    for ev in evaluations_2000["double"]:
        assert ev.c.dtype == ev.casadi.dtype == np.float64 and ev.c.shape == ev.casadi.shape
        differ = ev.c.view(np.uint64) != ev.casadi.view(np.uint64)
        assert not differ.any(), (ev.spec.name, int(differ.sum()), np.abs(ev.c - ev.casadi).max())


def test_list_names_every_function_with_sizes(exe):
    r = run(exe, ["--list"], "")
    assert r.returncode == 0
    lines = r.stdout.splitlines()
    assert len(lines) == len(Builder(load_model()).functions())
    assert lines[1].startswith("joint_positions  in: quat[4] phi[7]  out: p_j[3x7]")
    assert lines[-2].startswith("sc_nullspace  in: quat[4] phi[7] S[6] ell[1] param[1]  out: phidot[7x1] w0[3x1]")


def _statuses(stdout):
    return [int(line.split()[-1]) for line in stdout.splitlines()]


def test_status_codes_and_zero_outputs(exe):
    rows = [
        _line([1, 0, 0, 0], PHI1, S1, 3.0, 0.01),                 # ok
        _line([1, 0, 0, 0], ["nan"] + PHI1[1:], S1, 3.0, 0.01),   # non-finite input
        _line([1, 0, 0, 0], PHI1, S1, "inf", 0.01),
        _line([2, 0, 0, 0], PHI1, S1, 3.0, 0.01),                 # not a unit quaternion
        _line([0, 0, 0, 0], PHI1, S1, 3.0, 0.01),
        _line([1, 0, 0, 0], PHI1, S1, 3.0, 0.0),                  # eps <= 0
        _line([1, 0, 0, 0], PHI1, S1, 3.0, -1.0),
    ]
    r = run(exe, ["sc_nullspace"], "\n".join(rows) + "\n")
    assert r.returncode == 0, r.stderr
    assert _statuses(r.stdout) == [0, 1, 1, 2, 2, 3, 3]
    for line in r.stdout.splitlines()[1:]:
        assert all(float(t) == 0.0 for t in line.split()[:-1])
    r = run(exe, ["dls"], _line([1, 0, 0, 0], PHI1, S1, 3.0, 0.0) + "\n")      # lambda == 0
    assert _statuses(r.stdout) == [3]
    r = run(exe, ["pinv"], _line([1, 0, 0, 0], PHI1, S1, 1e308, 0.0) + "\n")   # result overflows
    assert _statuses(r.stdout) == [4]
    assert all(float(t) == 0.0 for t in r.stdout.split()[:-1])


def test_nearly_unit_quaternion_is_normalized(exe):
    a = run(exe, ["kinematics"], _line([1, 0, 0, 0], PHI1) + "\n").stdout.split()
    b = run(exe, ["kinematics"], _line([1 + 4e-6, 0, 0, 0], PHI1) + "\n").stdout.split()
    assert a[-1] == b[-1] == "0"
    assert np.allclose(np.array(a[:-1], float), np.array(b[:-1], float), rtol=0, atol=1e-15)


MALFORMED = {
    "too-few": ("1 0 0 0 0 0 0", "expected 11 numbers"),
    "too-many": (" ".join(["0"] * 12), "expected 11 numbers"),
    "non-numeric": ("1 0 0 0 0 0 x 0 0 0 0", "not a number: 'x'"),
    "trailing-garbage": ("1 0 0 0 0 0 0 0 0 0 0abc", "not a number"),
    "comma-separated": ("1,0,0,0,0,0,0,0,0,0,0", "not a number"),
    "empty": ("", "got 0"),
    "overlong": ("1 " * 40000, "longer than"),
    "nul-byte": ("1 0 0 0 0 0 0 0 0 0 0\x00 5", "contains a NUL byte"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
@pytest.mark.parametrize("which", ["release", "asan"])
def test_malformed_line_is_reported_with_its_number(case, which, exe, asan_exe):
    binary = exe if which == "release" else asan_exe
    good = _line([1, 0, 0, 0], PHI1)
    bad, message = MALFORMED[case]
    r = run(binary, ["kinematics"], f"{good}\n{bad}\n{good}\n")
    assert r.returncode == 2
    assert "line 2: " in r.stderr and message in r.stderr, r.stderr
    assert len(r.stdout.splitlines()) == 2                 # both good lines evaluated
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr


@pytest.mark.parametrize("args", [["nosuch"], ["--precision", "half", "kinematics"], [], ["--bogus"]])
def test_bad_command_line_exits_2(exe, args):
    r = run(exe, args, "")
    assert r.returncode == 2 and r.stderr


def test_nan_and_inf_tokens_are_numbers(exe):
    r = run(exe, ["kinematics"], _line([1, 0, 0, 0], ["NaN", "inf", "-Infinity"] + PHI1[3:]) + "\n")
    assert r.returncode == 0
    assert _statuses(r.stdout) == [1]


@pytest.mark.parametrize("precision", ["double", "float"])
def test_asan_ubsan_build_passes_compare(asan_exe, precision):
    smp = make_samples(load_model(), 300, 30, seed=5)
    rep = compare(load_model(), asan_exe, 300, precision, samples=smp)
    assert rep.ok, rep.table()
