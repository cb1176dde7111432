"""symbolic/trig.py: sin and cos of the joint angles by arithmetic, CasADi == C bit for bit.

The double C evaluates the steps in sct_d_trig (codegen/api.py renders it into
sct_d_api.c); this file compiles that function alone and compares it with CasADi's
evaluation of sincos_sx, with numpy's sin/cos, and checks the claims the fast loop rests on.
"""

from __future__ import annotations

import ctypes
import math
import subprocess

import casadi as ca
import numpy as np
import pytest

from sc_teleop.codegen.api import TRIG_BLOCK, _trig_c, trig_blocks
from sc_teleop.harness.paths import SHIPPED_GENERATED as GENERATED
from sc_teleop.symbolic import load_model, trig

MODEL = load_model()
N = MODEL.n


@pytest.fixture(scope="module")
def c_trig(tmp_path_factory):
    """sct_d_trig exactly as generated/sct_d_api.c has it, built alone with the flags of a
    user's -march=native build and of a generic one."""
    d = tmp_path_factory.mktemp("trig")
    src = d / "trig.c"
    src.write_text(f"#include <math.h>\n#define SCT_N {N}\ntypedef double sct_d_real;\n" + "\n".join(_trig_c(MODEL, "sct_d_real")))
    libs = {}
    for tag, flags in (("native", ["-march=native"]), ("generic", [])):
        so = d / f"trig_{tag}.so"
        subprocess.run(["gcc", "-std=c99", "-O2", *flags, "-fPIC", "-shared", str(src), "-o", str(so), "-lm"],
                       check=True, capture_output=True)
        libs[tag] = ctypes.CDLL(str(so))
    return libs


def run_c(lib, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sct_d_trig over x in groups of N angles."""
    P = ctypes.POINTER(ctypes.c_double)
    x = np.asarray(x, float)
    pad = (-len(x)) % N
    xs = np.concatenate([x, np.zeros(pad)])
    s, c = np.zeros(len(xs)), np.zeros(len(xs))
    for k in range(0, len(xs), N):
        phi = np.ascontiguousarray(xs[k:k + N])
        co, so = np.zeros(N), np.zeros(N)
        lib.sct_d_trig(phi.ctypes.data_as(P), co.ctypes.data_as(P), so.ctypes.data_as(P))
        s[k:k + N], c[k:k + N] = so, co
    return s[:len(x)], c[:len(x)]


@pytest.fixture(scope="module")
def sx_trig():
    x = ca.SX.sym("x")
    s, c = trig.sincos_sx(x)
    return ca.Function("sincos", [x], [s, c])


def run_sx(f, x):
    x = np.asarray(x, float)
    out = f.map(len(x))(x.reshape(1, -1))
    return np.array(out[0]).ravel(), np.array(out[1]).ravel()


def samples() -> np.ndarray:
    rng = np.random.default_rng(7)
    k = rng.integers(-600000, 600000, 4000)
    return np.concatenate([
        rng.uniform(-4.0, 4.0, 20000),
        rng.uniform(-1e5, 1e5, 20000),
        (k + 0.5) * (np.pi / 2) + rng.uniform(-1e-9, 1e-9, 4000),   # where the rounding of k flips
        k * (np.pi / 2),                                          # r close to 0
        [0.0, -0.0, np.pi, -np.pi, np.pi / 2, np.pi / 4, 5e-324, -1e-300, 1e-8],
    ])


def huge() -> np.ndarray:
    return np.array([1e6 + 0.5, -2e6, 1.6e6, 1e7, -3.3e9, 1e15, -1e15, 4e15, 1e16, -1e100, 1e300, -1.7e308])


@pytest.mark.parametrize("tag", ["native", "generic"])
def test_c_loop_equals_casadi_bit_for_bit(c_trig, sx_trig, tag):
    """Fast blocks (|x| <= 1e6) and the full loop (any finite x): the same doubles as CasADi."""
    for x in (samples(), huge(), np.concatenate([samples()[:5], huge()[:2]])):
        s_c, c_c = run_c(c_trig[tag], x)
        s_x, c_x = run_sx(sx_trig, x)
        assert np.array_equal(s_c, s_x) and np.array_equal(c_c, c_x), (
            x[(s_c != s_x) | (c_c != c_x)][:5])


def test_accuracy_against_libm(sx_trig):
    x = samples()
    s, c = run_sx(sx_trig, x)
    err = max(np.abs(s - np.sin(x)).max(), np.abs(c - np.cos(x)).max())
    print(f"max |sincos_sx - numpy| over {len(x)} angles in [-1e6, 1e6]: {err:.3g}")
    assert err <= 1.2e-16


def test_finite_and_bounded_for_every_finite_angle(sx_trig):
    s, c = run_sx(sx_trig, huge())
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(c))
    assert np.abs(s).max() <= 1.0001 and np.abs(c).max() <= 1.0001


@pytest.mark.parametrize("tag", ["native", "generic"])
def test_nan_and_infinity_give_nan_in_casadi_and_c(c_trig, sx_trig, tag):
    """A non-finite angle is not turned into a finite sine (the clamps would: the guard
    step keeps it NaN)."""
    x = np.array([np.nan, np.inf, -np.inf, 0.5, 1.0, 2.0, 3.0])
    for s, c in (run_sx(sx_trig, x), run_c(c_trig[tag], x)):
        assert np.all(np.isnan(s[:3])) and np.all(np.isnan(c[:3]))
        assert np.all(np.isfinite(s[3:])) and np.all(np.isfinite(c[3:]))


def _steps_in_python(x: float) -> dict:
    """STEPS evaluated with Python floats (IEEE double, the same roundings)."""
    env = {"x": x}
    for name, op, a, b in trig.STEPS:
        u = env[a] if isinstance(a, str) else a
        v = None if b is None else (env[b] if isinstance(b, str) else b)
        env[name] = {"add": lambda: u + v, "sub": lambda: u - v, "mul": lambda: u * v,
                     "min": lambda: min(u, v), "max": lambda: max(u, v),
                     "round": lambda: float(math.floor((u + trig.MAGIC) + (-trig.MAGIC))),
                     "guard": lambda: 0.0 if abs(u) <= trig.DBL_MAX else math.nan}[op]()
    return env


def test_fast_steps_are_the_steps_without_the_clamps():
    fast = trig.fast_steps()
    assert {n for n, *_ in trig.STEPS} - {n for n, *_ in fast} == set(trig.CLAMP_STEPS)
    assert all(op not in ("min", "max") for _, op, _, _ in fast)
    used = {a for _, _, a, b in fast for a in (a, b) if isinstance(a, str)}
    assert not used & set(trig.CLAMP_STEPS) and "x" in used


def test_clamps_are_no_ops_up_to_the_fast_limit():
    """The fast C loop leaves the clamps out for |x| <= FAST_LIMIT: there the reduction is
    exact enough that |r| stays below R_CLAMP, and x below X_CLAMP. Checked where |r| is
    largest, at the rounding boundaries x = (k + 1/2) pi/2, up to the limit."""
    worst = 0.0
    ks = np.unique(np.concatenate([np.arange(-50, 50), np.linspace(-6.4e5, 6.4e5, 20001).astype(int)]))
    for k in ks:
        x0 = (k + 0.5) * (math.pi / 2)
        for x in (math.nextafter(x0, -math.inf), x0, math.nextafter(x0, math.inf)):
            if abs(x) > trig.FAST_LIMIT:
                continue
            env = _steps_in_python(x)
            assert env["xc"] == x
            worst = max(worst, abs(env["r1"]))
    print(f"max |r| at the boundaries below {trig.FAST_LIMIT:g}: {worst!r} (clamp {trig.R_CLAMP})")
    assert math.pi / 4 < worst < trig.R_CLAMP


def test_python_model_of_the_steps_equals_casadi(sx_trig):
    """The table means what it says (guards against CasADi simplifying an expression:
    it would, for example, turn (t + M) - M into t)."""
    x = samples()[::97]
    s, c = run_sx(sx_trig, x)
    for xi, si, ci in zip(x, s, c, strict=True):
        env = _steps_in_python(float(xi))
        assert (env["s"], env["c"]) == (si, ci)


def test_derivatives_are_those_of_sin_and_cos():
    """floor has derivative 0: the jacobian of the arithmetic is cos and -sin (the
    configuration searches of harness/configs.py differentiate through it)."""
    x = ca.SX.sym("x")
    s, c = trig.sincos_sx(x)
    d = ca.Function("d", [x], [ca.jacobian(s, x), ca.jacobian(c, x)])
    xs = np.random.default_rng(3).uniform(-20, 20, 500)
    ds, dc = (np.array(v).ravel() for v in d.map(len(xs))(xs.reshape(1, -1)))
    assert np.abs(ds - np.cos(xs)).max() <= 1e-14
    assert np.abs(dc + np.sin(xs)).max() <= 1e-14


@pytest.mark.parametrize("n", [6, 7, 8, 9, 12, 13])
def test_blocks_cover_every_joint(n):
    b = trig_blocks(n)
    covered = {i for s in b for i in range(s, s + TRIG_BLOCK)}
    assert covered == set(range(n)) and b[0] == 0 and b[-1] + TRIG_BLOCK == n


def test_generated_library_has_this_trig_loop():
    """generated/sct_d_api.c contains exactly the function this file tests."""

    assert "\n".join(_trig_c(MODEL, "sct_d_real")) in (GENERATED / "sct_d_api.c").read_text()
