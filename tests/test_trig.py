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


# --- single precision (trig.SINGLE: sct_f_trig in generated/sct_f_api.c) -------------------------
# CasADi evaluates in double only: the float interpretation of the table is trig.sincos_np on
# float32 arrays, which the C loop must equal bit for bit.

F32 = np.float32
_C_PRELUDE_F = f"#include <float.h>\n#include <math.h>\n#define SCT_N {N}\ntypedef float sct_f_real;\n"

@pytest.fixture(scope="module")
def c_trig_f(tmp_path_factory):
    """sct_f_trig exactly as generated/sct_f_api.c has it, built alone (native and generic
    flags, as for double)."""
    d = tmp_path_factory.mktemp("trig_f")
    src = d / "trig_f.c"
    src.write_text(_C_PRELUDE_F + "\n".join(_trig_c(MODEL, "sct_f_real", "float")))
    libs = {}
    for tag, flags in (("native", ["-march=native"]), ("generic", [])):
        so = d / f"trig_f_{tag}.so"
        subprocess.run(["gcc", "-std=c99", "-O2", *flags, "-fPIC", "-shared", str(src), "-o", str(so), "-lm"],
                       check=True, capture_output=True)
        libs[tag] = ctypes.CDLL(str(so))
    return libs


def run_c_f(lib, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sct_f_trig over float32 x in groups of N angles."""
    P = ctypes.POINTER(ctypes.c_float)
    x = np.asarray(x, F32)
    xs = np.concatenate([x, np.zeros((-len(x)) % N, F32)])
    s, c = np.zeros(len(xs), F32), np.zeros(len(xs), F32)
    for k in range(0, len(xs), N):
        phi = np.ascontiguousarray(xs[k:k + N])
        co, so = np.zeros(N, F32), np.zeros(N, F32)
        lib.sct_f_trig(phi.ctypes.data_as(P), co.ctypes.data_as(P), so.ctypes.data_as(P))
        s[k:k + N], c[k:k + N] = so, co
    return s[:len(x)], c[:len(x)]


def samples_f() -> np.ndarray:
    """Float angles in [-1e4, 1e4]: random, and next to multiples of pi/4 (where the rounding
    of k flips, for the odd ones) and of pi/2 (r close to 0), as floats and their neighbours."""
    rng = np.random.default_rng(11)
    k = rng.integers(-12733, 12733, 20000)          # |k pi/4| <= 1e4
    near = (k * (np.pi / 4)).astype(F32)
    return np.concatenate([
        rng.uniform(-4.0, 4.0, 50000).astype(F32),
        rng.uniform(-1e4, 1e4, 100000).astype(F32),
        near, np.nextafter(near, F32(np.inf)), np.nextafter(near, F32(-np.inf)),
        np.array([0.0, -0.0, np.pi, -np.pi, np.pi / 2, np.pi / 4, 1e-8, 1e4, -1e4], F32),
        np.array([1e-45, -1e-45, 1.1754942e-38, 1.17549435e-38], F32),   # subnormals, FLT_MIN
    ])


def huge_f() -> np.ndarray:
    """Finite floats beyond the fast limit, up to FLT_MAX."""
    return np.array([1.0001e4, -2e4, 1.28e4, 6.5e4, 1e5, -3.3e5, 1e6, -1e6, 1.0000001e6, 4e6,
                     1.6777216e7, -1e10, 1e20, -3e30, 3.4028235e38, -3.4028235e38], F32)


def test_float_constants_are_floats_with_the_stated_bits():
    """Every constant of STEPS_F is exactly a float; P1, P2 have 8 and 11 significant bits
    (so k P1, k P2 are exact for |k| < 2^13); P1 + P2 + P3 is pi/2 to 1.8e-15."""
    for _, _, a, b in trig.STEPS_F:
        for v in (a, b):
            if isinstance(v, float):
                assert float(F32(v)) == v, v

    def bits(v: float) -> int:
        m, _ = math.frexp(v)
        n = 0
        while m != int(m):
            m *= 2
            n += 1
        return n

    assert bits(trig.PIO2_F1) == 8 and bits(trig.PIO2_F2) == 11
    resid = (math.pi / 2 - (trig.PIO2_F1 + trig.PIO2_F2)) - trig.PIO2_F3   # both differences exact
    assert abs(resid) < 1.8e-15
    assert trig.MAGIC_F == 1.5 * 2 ** 23 and float(F32(trig.FLT_MAX)) == float(np.finfo(F32).max)


@pytest.mark.parametrize("tag", ["native", "generic"])
def test_float_c_loop_equals_the_float_steps_bit_for_bit(c_trig_f, tag):
    """Fast blocks (|x| <= 1e4), the full loop (any float), a mix: the C's floats are
    sincos_np's float32 evaluation of the same steps."""
    for x in (samples_f(), huge_f(), np.concatenate([samples_f()[:5], huge_f()[:2]])):
        s_c, c_c = run_c_f(c_trig_f[tag], x)
        s_n, c_n = trig.sincos_np(x, trig.SINGLE)
        assert s_c.dtype == s_n.dtype == F32
        assert np.array_equal(s_c, s_n) and np.array_equal(c_c, c_n), x[(s_c != s_n) | (c_c != c_n)][:5]


def test_float_accuracy_against_double_sin_cos():
    """Against double sin and cos of the same float angles, over [-1e4, 1e4]."""
    x = samples_f()
    s, c = trig.sincos_np(x, trig.SINGLE)
    xd = x.astype(np.float64)
    es, ec = np.abs(s - np.sin(xd)), np.abs(c - np.cos(xd))
    err = max(es.max(), ec.max())
    print(f"max |sincos_np (float) - double sin, cos| over {len(x)} float angles in [-1e4, 1e4]: "
          f"{err:.3g} ({err / 2.0 ** -24:.2f} x 2^-24); sin {es.max():.3g}, cos {ec.max():.3g}")
    assert err <= 1.1 * 2.0 ** -24


def _steps_between(first: str, last: str) -> tuple:
    names = [n for n, *_ in trig.STEPS_F]
    return trig.STEPS_F[names.index(first):names.index(last) + 1]


def _floats_between(lo: float, hi: float) -> np.ndarray:
    """Every float32 in [lo, hi] (0 <= lo <= hi), in increasing order."""
    a, b = np.array([lo, hi], F32).view(np.uint32)
    return np.arange(a, b + 1, dtype=np.uint32).view(F32)


def test_float_every_finite_float_gives_bounded_sin_cos():
    """Every finite float gives |sin|, |cos| <= 1, by the structure of the steps, each part
    checked for all the floats it can see:
    * the clamps leave |xc| <= 1e6, so k is an integer with |k| <= 636620 (checked on random
      bit patterns of every exponent), and r is within +-R_CLAMP_F (min, max);
    * for every such integer k the quadrant steps give factors o, e in {-1, 0, 1}, exactly one
      of them non-zero, the signs of sin, cos at q = k mod 4: so s0, c0
      are +-sin r, +-cos r of the kernels exactly (a product by 0 or +-1, a sum with +-0);
    * the kernels for every float r in [2^-13, R_CLAMP_F] (exhaustive: 1.1e8 floats) and on
      samples below (subnormals included: there r z is below half an ulp of r); negative r
      by the exact symmetry of the kernels (checked on samples)."""
    # reduction: random bit patterns (every exponent), finite ones
    rng = np.random.default_rng(5)
    x = rng.integers(0, 2 ** 32, 2_000_000, dtype=np.uint64).astype(np.uint32).view(F32)
    x = np.concatenate([x[np.isfinite(x)], huge_f(), samples_f()])
    env = trig.evaluate_np({"x": x}, trig.SINGLE)
    k = env["k"]
    assert np.all(k == np.round(k)) and np.abs(k).max() <= 636620
    assert np.abs(env["r"]).max() <= trig.R_CLAMP_F
    assert np.all(np.isfinite(env["s"])) and np.all(np.isfinite(env["c"]))
    assert max(np.abs(env["s"]).max(), np.abs(env["c"]).max()) <= 1.0
    # quadrant: every integer k
    ks = np.arange(-636620, 636621).astype(F32)
    q = trig.evaluate_np({"k": ks}, trig.SINGLE, _steps_between("k4", "e"))
    m = np.mod(np.arange(-636620, 636621), 4)
    want_s = {0: (0, 1), 1: (1, 0), 2: (0, -1), 3: (-1, 0)}          # (coefficient of cos r, of sin r)
    want_c = {0: (0, 1), 1: (-1, 0), 2: (0, -1), 3: (1, 0)}          # (coefficient of sin r, of cos r)
    for j in range(4):
        sel = m == j
        assert np.all(q["o"][sel] == want_s[j][0]) and np.all(q["e"][sel] == want_s[j][1])
        assert np.all(-q["o"][sel] == want_c[j][0]) and np.all(q["e"][sel] == want_c[j][1])
    # kernels
    kernel = _steps_between("z", "cr")
    worst = 0.0
    r_all = _floats_between(2.0 ** -13, trig.R_CLAMP_F)
    for lo in range(0, len(r_all), 1 << 21):
        r = r_all[lo:lo + (1 << 21)]
        e = trig.evaluate_np({"r": r}, trig.SINGLE, kernel)
        worst = max(worst, float(np.abs(e["sr"]).max()), float(np.abs(e["cr"]).max()))
        assert np.all(np.isfinite(e["sr"])) and np.all(np.isfinite(e["cr"]))
    tiny = np.concatenate([_floats_between(0.0, 1e-42), rng.uniform(0, 2.0 ** -13, 100000).astype(F32)])
    e = trig.evaluate_np({"r": tiny}, trig.SINGLE, kernel)
    assert np.all(np.abs(e["sr"]) <= tiny) and np.all((e["cr"] <= 1.0) & (e["cr"] > 0.99))
    sym = rng.uniform(0, trig.R_CLAMP_F, 100000).astype(F32)
    ep = trig.evaluate_np({"r": sym}, trig.SINGLE, kernel)
    en = trig.evaluate_np({"r": -sym}, trig.SINGLE, kernel)
    assert np.array_equal(en["sr"], -ep["sr"]) and np.array_equal(en["cr"], ep["cr"])
    print(f"float kernels: max |sin r|, |cos r| over the {len(r_all)} floats r in [2^-13, {trig.R_CLAMP_F:.9g}]: {worst!r}")
    assert worst <= 1.0


@pytest.mark.parametrize("tag", ["native", "generic"])
def test_float_c_on_random_bit_patterns_and_nan(c_trig_f, tag):
    """The C on floats of every exponent (NaN and infinity payloads included) equals the float
    steps bit for bit where finite, and is NaN exactly for the NaN and infinite angles."""
    rng = np.random.default_rng(6)
    x = rng.integers(0, 2 ** 32, 300_000, dtype=np.uint64).astype(np.uint32).view(F32)
    x = np.concatenate([x, np.array([np.inf, -np.inf, np.nan], F32), huge_f()])
    s_c, c_c = run_c_f(c_trig_f[tag], x)
    s_n, c_n = trig.sincos_np(x, trig.SINGLE)
    bad = ~np.isfinite(x)
    assert bad.sum() > 3 and np.all(np.isnan(s_c[bad])) and np.all(np.isnan(c_c[bad]))
    assert np.all(np.isfinite(s_c[~bad])) and np.all(np.isfinite(c_c[~bad]))
    assert np.array_equal(s_c, s_n, equal_nan=True) and np.array_equal(c_c, c_n, equal_nan=True)


def test_float_nan_and_infinity_give_nan():
    x = np.array([np.nan, np.inf, -np.inf, 0.5, 1.0, 2.0, 3.0], F32)
    s, c = trig.sincos_np(x, trig.SINGLE)
    assert np.all(np.isnan(s[:3])) and np.all(np.isnan(c[:3]))
    assert np.all(np.isfinite(s[3:])) and np.all(np.isfinite(c[3:]))


def test_float_clamps_are_no_ops_up_to_the_fast_limit():
    """For |x| <= FAST_LIMIT_F the clamps do nothing and the reduction is what the docs say:
    k P1, k P2, x - k P1 and (x - k P1) - k P2 exact (checked in double, where these products
    and differences of floats are exact), |r| < R_CLAMP_F. Checked at the rounding boundaries
    x = (k + 1/2) pi/2 (as floats and their neighbours), where |r| is largest."""
    k = np.arange(-6367, 6367)
    x0 = ((k + 0.5) * (np.pi / 2)).astype(F32)
    x = np.concatenate([x0, np.nextafter(x0, F32(np.inf)), np.nextafter(x0, F32(-np.inf)), samples_f()])
    x = x[np.abs(x) <= trig.FAST_LIMIT_F]
    full = trig.sincos_np(x, trig.SINGLE)
    fast = trig.sincos_np(x, trig.SINGLE, steps=trig.SINGLE.fast_steps())
    assert np.array_equal(full[0], fast[0]) and np.array_equal(full[1], fast[1])
    env = trig.evaluate_np({"x": x}, trig.SINGLE, _steps_between("xc0", "r2"))
    d = {n: env[n].astype(np.float64) for n in env}
    assert np.array_equal(d["xc"], d["x"])
    assert np.array_equal(d["kp1"], d["k"] * trig.PIO2_F1) and np.array_equal(d["kp2"], d["k"] * trig.PIO2_F2)
    assert np.array_equal(d["r0"], d["xc"] - d["kp1"]) and np.array_equal(d["r1"], d["r0"] - d["kp2"])
    worst = float(np.abs(env["r2"]).max())
    print(f"float: max |r| for |x| <= {trig.FAST_LIMIT_F:g}: {worst!r} (clamp {trig.R_CLAMP_F!r})")
    assert math.pi / 4 < worst < trig.R_CLAMP_F


def test_float_table_shares_the_quadrant_and_guard_steps():
    q = trig.STEPS.index(("k4", "mul", "k", 0.25))
    assert trig.STEPS_F[-len(trig.STEPS) + q:] == trig.STEPS[q:]
    fast = trig.SINGLE.fast_steps()
    assert {n for n, *_ in trig.STEPS_F} - {n for n, *_ in fast} == set(trig.SINGLE.clamp_steps)
    assert all(op not in ("min", "max") for _, op, _, _ in fast)


def test_double_table_in_numpy_equals_casadi(sx_trig):
    """sincos_np with the double table is CasADi's evaluation of sincos_sx (the same
    interpreter as for float, checked where CasADi can check it)."""
    x = np.concatenate([samples()[::7], huge()])
    s_n, c_n = trig.sincos_np(x, trig.DOUBLE)
    s_x, c_x = run_sx(sx_trig, x)
    assert np.array_equal(s_n, s_x) and np.array_equal(c_n, c_x)


def test_generated_library_has_the_float_trig_loop():
    assert "\n".join(_trig_c(MODEL, "sct_f_real", "float")) in (GENERATED / "sct_f_api.c").read_text()
