"""sin and cos of the joint angles by arithmetic, one definition for CasADi and C.

symbolic/MATH.md section 1 needs cos(phi_i) and sin(phi_i) for the rotations Rz(phi_i). The
double-precision functions evaluate them with the steps in ``STEPS`` instead of libm:

* x is clamped to +-1e15 (a no-op for any angle a robot has; beyond, no reduction of this
  kind means anything, and the clamp keeps k below 2^51, where the quadrant arithmetic below
  is exact);
* k = round(x 2/pi) (to nearest, by adding and subtracting 1.5 * 2^52, exact for
  |x 2/pi| < 2^51); r = (x - k P1) - k P2, the two-part Cody-Waite reduction of fdlibm
  (P1 = pio2_1 has 33 significant bits, so k P1 and x - k P1 are exact for |k| < 2^20,
  |x| < 1.6e6; P2 = pio2_1t = pi/2 - P1 to 53 bits);
* r is clamped to +-0.7854 (both clamps are no-ops for |x| <= FAST_LIMIT = 1e6, where
  |r| <= pi/4 + 1.6e-10, measured at the rounding boundaries by tests/test_trig.py; for
  larger |x| it keeps sin and cos finite and within [-1.0001, 1.0001] instead of letting the
  polynomials grow);
* sin r and cos r by fdlibm's minimax kernels (__kernel_sin, __kernel_cos, |r| <= pi/4,
  below 1 ulp), evaluated by Estrin's scheme (shorter dependency chains than Horner);
* the quadrant q = k mod 4 from two more roundings (floor(k/2) = round(k/2 - 1/4),
  floor(k/4) = round(k/4 - 3/8); p = k - 2 floor(k/2), p2 = floor(k/2) - 2 floor(k/4), each
  in {0, 1}) and the exact selection
  sin x = (p sa) cos r + ((1 - p) sa) sin r, cos x = (p sb) sin r + ((1 - p) sb) cos r,
  sa = 1 - 2 p2, sb = sa (1 - 2 p) (the products are by 0 and +-1, so nothing rounds);
* a guard g = 0 for a finite x, NaN otherwise (|x| <= DBL_MAX), is added to both: the
  clamps would turn a NaN or an infinity into a number, the guard keeps it NaN.

Measured against numpy's sin and cos on 48,009 angles in [-1e6, 1e6] (random, and where
the rounding of k flips): at most 1.11e-16 absolute (`pytest -s tests/test_trig.py`).

Why: libm's sin and cos are calls that a C compiler cannot vectorize, and in
sc_nullspace they are over a sixth of the time (harness/bench/benchmark.py). These steps use only
+, -, * and comparisons, so the generated C evaluates them for all joints in one loop that
compilers vectorize (``c_loop``), with the same operations in the same order as CasADi's
evaluation of ``sincos_sx``: C and CasADi agree bit for bit for every finite angle, and
both give NaN for a NaN or infinite one. In the CasADi graph each
rounding (u + M) + (-M) is wrapped in floor() (floor of an integer is that integer, and its
derivative is 0, so derivatives with respect to x are those of sin and cos); the C loop
omits the floor, and needs no comparison or select outside the clamps and the guard.

Single precision is not built from these steps (the constants are for double): the float C
keeps sinf and cosf (codegen.emit).
"""

from __future__ import annotations

import casadi as ca

#: 1.5 * 2^52: y + MAGIC - MAGIC rounds y to an integer (round to nearest even, |y| < 2^51)
MAGIC = 6755399441055744.0
X_CLAMP = 1e15
DBL_MAX = 1.7976931348623157e308
#: |x| up to which the clamps are exact no-ops (codegen's trig loop leaves them out there)
FAST_LIMIT = 1e6
TWO_OVER_PI = 6.36619772367581382433e-01
PIO2_1 = 1.57079632673412561417e+00       # fdlibm pio2_1 (33 bits)
PIO2_1T = 6.07710050650619224932e-11      # fdlibm pio2_1t = pi/2 - pio2_1
R_CLAMP = 0.7854
S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
     2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
     -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)

#: (name, op, a, b): op in add, sub, mul, round (to an integer), min, max, guard (0 if a
#: is finite, else NaN); operands are earlier names, "x", or float constants. Outputs "s", "c".
STEPS = (
    ("xc0", "min", "x", X_CLAMP),
    ("xc", "max", "xc0", -X_CLAMP),
    ("t", "mul", "xc", TWO_OVER_PI),
    ("k", "round", "t", None),
    ("kp1", "mul", "k", PIO2_1),
    ("kp2", "mul", "k", PIO2_1T),
    ("r0", "sub", "xc", "kp1"),
    ("r1", "sub", "r0", "kp2"),
    ("r2", "min", "r1", R_CLAMP),
    ("r", "max", "r2", -R_CLAMP),
    ("z", "mul", "r", "r"),
    ("z2", "mul", "z", "z"),
    ("z4", "mul", "z2", "z2"),
    ("rz", "mul", "r", "z"),
    # sin r = r + r z ((S1 + z S2) + z^2 (S3 + z S4) + z^4 (S5 + z S6))
    ("sa0", "mul", "z", S[1]), ("sa", "add", "sa0", S[0]),
    ("sb0", "mul", "z", S[3]), ("sb", "add", "sb0", S[2]),
    ("sc0", "mul", "z", S[5]), ("sc", "add", "sc0", S[4]),
    ("sd0", "mul", "z2", "sb"), ("sd", "add", "sa", "sd0"),
    ("se0", "mul", "z4", "sc"), ("se", "add", "sd", "se0"),
    ("sf", "mul", "rz", "se"), ("sr", "add", "r", "sf"),
    # cos r = w + (((1 - w) - z/2) + z^2 ((C1 + z C2) + z^2 (C3 + z C4) + z^4 (C5 + z C6))),
    # w = 1 - z/2 (fdlibm's splitting of 1 - z/2)
    ("ca0", "mul", "z", C[1]), ("ca", "add", "ca0", C[0]),
    ("cb0", "mul", "z", C[3]), ("cb", "add", "cb0", C[2]),
    ("cc0", "mul", "z", C[5]), ("cc", "add", "cc0", C[4]),
    ("cd0", "mul", "z2", "cb"), ("cd", "add", "ca", "cd0"),
    ("ce0", "mul", "z4", "cc"), ("ce", "add", "cd", "ce0"),
    ("cf", "mul", "z2", "ce"),
    ("hz", "mul", "z", 0.5),
    ("w", "sub", 1.0, "hz"),
    ("w1", "sub", 1.0, "w"),
    ("w2", "sub", "w1", "hz"),
    ("w3", "add", "w2", "cf"),
    ("cr", "add", "w", "w3"),
    # quadrant: h = floor(k / 2) = round(k / 2 - 1/4), p = k - 2 h;
    # h2 = floor(k / 4) = round(k / 4 - 3/8) (from k, in parallel), p2 = h - 2 h2
    ("kh", "mul", "k", 0.5), ("kh1", "sub", "kh", 0.25), ("h", "round", "kh1", None),
    ("h_2", "mul", "h", 2.0), ("p", "sub", "k", "h_2"),
    ("kq", "mul", "k", 0.25), ("kq1", "sub", "kq", 0.375), ("h2", "round", "kq1", None),
    ("h2_2", "mul", "h2", 2.0), ("p2", "sub", "h", "h2_2"),
    ("p2_2", "mul", "p2", 2.0), ("sgn_s", "sub", 1.0, "p2_2"),
    ("p_2", "mul", "p", 2.0), ("alt", "sub", 1.0, "p_2"), ("sgn_c", "mul", "sgn_s", "alt"),
    ("q", "sub", 1.0, "p"),
    ("ps", "mul", "p", "sgn_s"), ("qs", "mul", "q", "sgn_s"),
    ("pc", "mul", "p", "sgn_c"), ("qc", "mul", "q", "sgn_c"),
    ("s1", "mul", "ps", "cr"), ("s2", "mul", "qs", "sr"), ("s0", "add", "s1", "s2"),
    ("c1", "mul", "pc", "sr"), ("c2", "mul", "qc", "cr"), ("c0", "add", "c1", "c2"),
    # NaN for a non-finite x (which the clamps would have made a number), +0 otherwise
    ("g", "guard", "x", None),
    ("s", "add", "s0", "g"), ("c", "add", "c0", "g"),
)


#: the clamp steps: exact no-ops for |x| <= FAST_LIMIT (tests/test_trig.py)
CLAMP_STEPS = ("xc0", "xc", "r2", "r")


def fast_steps() -> tuple:
    """STEPS without the clamps, each use of a clamp's result reading its operand instead:
    the same values for |x| <= FAST_LIMIT (codegen's fast trig blocks)."""
    passes = {name: a for name, _, a, _ in STEPS if name in CLAMP_STEPS}

    def resolve(a):
        while isinstance(a, str) and a in passes:
            a = passes[a]
        return a

    return tuple((name, op, resolve(a), resolve(b)) for name, op, a, b in STEPS if name not in CLAMP_STEPS)


def _c_literal(v: float) -> str:
    s = repr(float(v))
    return s if ("e" in s or "." in s) else s + ".0"


#: each op of STEPS: (on CasADi SX, as C text). guard: CasADi's if_else(c, 0, NaN) is
#: if_else_zero(!c, NaN), the C ternary the same value. round: (u + M) + (-M), not (u + M) - M,
#: which CasADi simplifies to u; in the graph floor() of that integer, which is the integer,
#: with derivative 0; the C has no floor. min, max: C comparisons, which a vectorizer turns
#: into vector min/max or masks, the same values as fmin/fmax for every non-NaN argument
#: (the checked API admits finite angles only).
_OPS = {
    "add": (lambda u, v: u + v, "{u} + {v}"),
    "sub": (lambda u, v: u - v, "{u} - {v}"),
    "mul": (lambda u, v: u * v, "{u} * {v}"),
    "min": (ca.fmin, "{u} > {v} ? {v} : {u}"),
    "max": (ca.fmax, "{u} < {v} ? {v} : {u}"),
    "round": (lambda u, _: ca.floor((u + MAGIC) + (-MAGIC)),
              "({u} + " + _c_literal(MAGIC) + ") + " + _c_literal(-MAGIC)),
    "guard": (lambda u, _: ca.if_else(ca.fabs(u) <= DBL_MAX, 0.0, float("nan")),
              "fabs({u}) <= " + _c_literal(DBL_MAX) + " ? 0.0 : NAN"),
}


def sincos_sx(x: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(sin x, cos x) of a scalar SX by ``STEPS``."""
    env = {"x": x}
    for name, op, a, b in STEPS:
        u = env[a] if isinstance(a, str) else a
        v = None if b is None else (env[b] if isinstance(b, str) else b)
        env[name] = _OPS[op][0](u, v)
    return env["s"], env["c"]


def c_loop(real: str, indent: str = "        ", steps=None) -> list[str]:
    """The body of the C loop over joints ``i``: the same operations as ``sincos_sx`` on
    ``phi[i]`` (``steps``, default STEPS), written to ``s[i]`` and ``c[i]``."""
    out = [f"{indent}const {real} x_i = phi[i];"]
    names = {"x": "x_i"}
    for name, op, a, b in (STEPS if steps is None else steps):
        u = names[a] if isinstance(a, str) else _c_literal(a)
        v = None if b is None else (names[b] if isinstance(b, str) else _c_literal(b))
        out.append(f"{indent}const {real} v_{name} = " + _OPS[op][1].format(u=u, v=v) + ";")
        names[name] = f"v_{name}"
    out.append(f"{indent}s[i] = {names['s']};")
    out.append(f"{indent}c[i] = {names['c']};")
    return out
