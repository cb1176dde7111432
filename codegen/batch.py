"""Lane-parallel batch entries: ``sct_<p>_<fn>_batch`` evaluates n configurations with the
configurations in the lanes of a loop that compilers vectorize, each lane computing exactly
what the checked per-call function ``sct_<p>_<fn>`` computes (bit for bit).

Emitted per function and precision as ``sct_<p>_<fn>_batch.c`` (portable C99; no malloc, no
static state, no intrinsics). Design:

* **Blocks of lanes, structure of arrays.** The entry takes the caller's inputs row-major
  (``quat`` n x 4, ``phi`` n x SCT_N, ..., a scalar input n values: the numpy layout) and
  evaluates them in blocks of ``SCT_<P>_BATCH_LANES`` = B configurations (default
  ``BATCH_LANES``). For each block it copies the inputs into the caller's work buffer as a
  structure of arrays (value j of lane l at ``w[j*B + l]``), runs the block's lane loops
  and copies the outputs and statuses back to the caller's rows. The work buffer holds one
  block: ``SCT_<P>_<FN>_BATCH_WORK`` elements of the precision's type (``work_blocks``
  blocks of B), checked against the caller's ``work_size``; a last partial block is padded
  with zero inputs whose results are not copied.
* **Lane loops.** Every step is a loop ``for (l = 0; l < B; ++l)`` over the lanes whose body
  is straight-line scalar C: the compiler vectorizes it (GCC and clang at -O2 do, with B a
  constant), ``SCT_SIMD`` (``_Pragma("omp simd")`` when ``SCT_OPENMP_SIMD`` or ``_OPENMP``
  is defined, else nothing) asks for it, and a target without vector unit runs it as a
  scalar loop, with the same results. The steps are those of the checked wrapper
  (codegen.api) in its order: (1) input finiteness, the quaternion's norm check and
  normalization, the law's parameter check; (2) cos and sin of every joint angle by
  symbolic/trig.py's steps (``trig.c_loop``, the loop body of ``sct_<p>_trig``, over the
  SCT_N x B angles); (3) CasADi's scheduled statements of ``sct_<p>_<fn>_core``
  (codegen.schedule), reading the block's arrays where the per-call code reads ``arg[k][j]``
  and writing the block's outputs where it writes ``res[k][j]``; (4) the outputs'
  finiteness and the selection of zero outputs for a status other than SCT_OK.
* **Branchless selects.** Each branch of the wrapper is a select: the status of a lane is
  a value of the precision's type (0 .. 4, exact; vectorizers take a select on a real
  but not an int chosen by a real comparison), chosen in the wrapper's order of precedence
  (a non-finite input, then the quaternion, then the parameter, then a non-finite result);
  every lane computes every step and a lane whose status is not SCT_OK gets zero outputs,
  as the per-call function writes them. The trig steps always run with their clamps, which
  are exact no-ops where ``sct_<p>_trig`` leaves them out (|phi| <= trig's fast limit:
  symbolic/trig.py), so a lane's sin and cos are the per-call values for every angle.
  The finiteness tests are exact for every value (the sum of x - x is 0 if every x is
  finite, NaN otherwise; the wrapper's faster test decides the same).
* **Phases.** CasADi's body of a law is a few thousand statements; one loop body of that
  size is larger than a core's decoded-instruction cache, and the vectorized loop then runs
  at the legacy decoders' speed. The statements are cut into phases of about
  ``PHASE_STATEMENTS``, each its own lane loop, at the points of the schedule where fewest
  values are alive; a value computed in one phase and read in a later one passes through
  a slot of the work buffer (slots are reused once their value is dead). Each phase's
  loop then runs B / (vector width) times from the decoded-instruction cache.
  Measured: ``sc-teleop bench`` (harness/reports/bench.md, the batch table).

The same statements in the same order on the same operands: with IEEE arithmetic and no
contraction (``-std=c99``, as for the per-call code) every output and status is the
per-call function's, bit for bit (tests/test_batch.py on the host, ``sc-teleop targets``
on every target). Vectorizing compilers need ``-fno-math-errno`` (sqrt may then be a vector
instruction: errno is never set, the values are the same) and ``-fno-trapping-math``
(selects of values that may raise a floating-point exception: the flags raised are not
part of the API); the generated Makefile and CMakeLists.txt pass both, and
``-fopenmp-simd -DSCT_OPENMP_SIMD`` where the compiler takes it, for these files only.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from sc_teleop.symbolic import trig
from sc_teleop.symbolic.model import Model

from .blocks import fewest_live_cuts, live_counts, scoped
from .cexpr import expression
from .schedule import CASADI_BODY
from .spec import PARAM_REJECT, FunctionSpec

#: configurations per block (SCT_D_BATCH_LANES, SCT_F_BATCH_LANES): a multiple of every
#: vector width (8 doubles, 16 floats), small enough that a block's arrays stay in L1
BATCH_LANES = {"double": 32, "float": 32}
#: statements per phase of the core (about; module docstring): of 400, 700, 1000 and one phase
#: (2069 statements), 1000 was the fastest sc_nullspace on an AMD EPYC (Zen 3, AVX2)
PHASE_STATEMENTS = 1000

#: the batch files' own compiler flags (values unchanged: module docstring), and those of their
#: SCT_SIMD loops where the compiler takes them: the generated Makefile and CMakeLists.txt,
#: and the harness's cross builds
BATCH_CFLAGS = ("-fno-math-errno", "-fno-trapping-math")
SIMD_CFLAGS = ("-fopenmp-simd", "-DSCT_OPENMP_SIMD")

_VAR = re.compile(r"\bt\d+\b")
_ASSIGN = re.compile(r"^(t\d+)=(.*);$")
_LOAD = re.compile(r"^arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0$")
_STORE = re.compile(r"^if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=(t\d+);$")
_HELPER = re.compile(r"^casadi_real (casadi_\w+)\(")
_DECL = re.compile(r"^casadi_real t\d+(, t\d+)*;$")


def lanes_macro(p: str) -> str:
    return f"SCT_{p.upper()}_BATCH_LANES"


def work_macro(spec: FunctionSpec, p: str) -> str:
    return f"SCT_{p.upper()}_{spec.name.upper()}_BATCH_WORK"


@dataclass(frozen=True)
class Statement:
    """One statement of CasADi's scheduled body: ``lhs = rhs`` (rhs with the operands'
    names), an input read (``load``: core argument, element) or an output write
    (``store``: result, element, value)."""

    lhs: str | None
    rhs: str
    uses: tuple[str, ...]
    load: tuple[int, int] | None = None
    store: tuple[int, int] | None = None


def parse_core(text: str) -> tuple[list[Statement], list[str]]:
    """The statements of the one ``casadi_f<k>`` body of a scheduled, post-processed CasADi
    file (codegen.schedule's output) and the definitions of CasADi's helpers it calls
    (casadi_sq, casadi_fmax, ...), as the file defines them."""
    lines = text.split("\n")
    starts = [i for i, line in enumerate(lines) if CASADI_BODY.match(line)]
    if len(starts) != 1:
        raise ValueError(f"expected one CasADi function body, found {len(starts)}")
    stmts: list[Statement] = []
    i = starts[0] + 1
    while lines[i] != "}":
        s = lines[i].strip()
        i += 1
        if not s or _DECL.match(s) or s in ("(void)iw; (void)w; (void)mem;", "return 0;"):
            continue
        m = _STORE.match(s)
        if m:
            stmts.append(Statement(None, s, (m[3],), store=(int(m[1]), int(m[2]))))
            continue
        m = _ASSIGN.match(s)
        if not m:
            raise ValueError(f"unexpected statement in the scheduled body: {s!r}")
        ld = _LOAD.match(m[2])
        if ld:
            stmts.append(Statement(m[1], m[2], (), load=(int(ld[1]), int(ld[2]))))
        else:
            stmts.append(Statement(m[1], m[2], tuple(_VAR.findall(m[2]))))
    helpers = []
    k = 0
    while k < len(lines):
        j = k
        if _HELPER.match(lines[k]):
            while not (lines[j].rstrip().endswith("}") and (j == k or lines[j] == "}")):
                j += 1
            helpers.append("static " + "\n".join(lines[k:j + 1]))
        k = j + 1
    return stmts, helpers


def phase_cuts(stmts: list[Statement], per_phase: int | None = None) -> list[int]:
    """The first statement of each phase (0 first): ``len / per_phase`` phases (rounded),
    each cut at the position of fewest live values within a quarter phase of an even cut
    (codegen.blocks' rule)."""
    phases = max(1, round(len(stmts) / (per_phase or PHASE_STATEMENTS)))
    return fewest_live_cuts(live_counts([s.lhs for s in stmts], [s.uses for s in stmts]), phases)


def cross_slots(stmts: list[Statement], cuts: list[int]) -> tuple[dict[str, int], int]:
    """(slot of every value read in a later phase than its own, number of slots): a slot is
    free again after the last phase that reads its value. Reads of inputs have none: a later
    phase reads the input again."""
    phase_of = []
    for p in range(len(cuts)):
        end = cuts[p + 1] if p + 1 < len(cuts) else len(stmts)
        phase_of += [p] * (end - cuts[p])
    defined: dict[str, int] = {}
    last_phase: dict[str, int] = {}
    for k, s in enumerate(stmts):
        if s.lhs is not None and s.load is None:        # a read of an input is read again where used
            defined[s.lhs] = phase_of[k]
        for v in s.uses:
            if v in defined and phase_of[k] != defined[v]:
                last_phase[v] = max(last_phase.get(v, 0), phase_of[k])
    slots: dict[str, int] = {}
    free_at: list[int] = []          # per slot: the first phase it is free in
    for k, s in enumerate(stmts):
        if s.lhs is None or s.lhs not in last_phase:
            continue
        p = phase_of[k]
        slot = next((i for i, f in enumerate(free_at) if f <= p), None)
        if slot is None:
            slot = len(free_at)
            free_at.append(0)
        free_at[slot] = last_phase[s.lhs] + 1
        slots[s.lhs] = slot
    return slots, len(free_at)


@dataclass(frozen=True)
class Layout:
    """The blocks (of B elements) of the work buffer: the inputs (declared order), the
    normalized quaternion, cos and sin of phi, the outputs, the status, the phases' slots."""

    inputs: dict[str, int]
    q: int
    cos: int
    sin: int
    outputs: dict[str, int]
    status: int
    slots: int
    n_slots: int

    @property
    def blocks(self) -> int:
        return self.slots + self.n_slots


def layout(spec: FunctionSpec, n: int, n_slots: int) -> Layout:
    off, inputs = 0, {}
    for name, size in spec.inputs:
        inputs[name] = off
        off += size
    q, cos, sin = off, off + 4, off + 4 + n
    off = sin + n
    outputs = {}
    for name, r, c in spec.outputs:
        outputs[name] = off
        off += r * c
    return Layout(inputs, q, cos, sin, outputs, off, off + 1, n_slots)


def core_args(spec: FunctionSpec, lay: Layout) -> list[int]:
    """The block of each argument of the core entry: its arguments are the normalized quat,
    cos phi and sin phi, then the public inputs after phi (codegen.percall: the order of sct_<p>_<fn>_raw)."""
    names = [name for name, _ in spec.inputs]
    if names[:2] != ["quat", "phi"]:
        raise ValueError(f"{spec.name}: the batch entries need inputs quat, phi first, got {names}")
    return [lay.q, lay.cos, lay.sin] + [lay.inputs[name] for name in names[2:]]


def _at(e: int) -> str:
    """Element ``e`` of the lane in the work buffer: ``w[(e*B)+l]`` (``w[l]`` for 0, ``w[B+l]`` for 1), the
    precedence written out (MISRA C:2012 rules 12.1, 2.2)."""
    return "w[l]" if e == 0 else ("w[B+l]" if e == 1 else f"w[({e}*B)+l]")


def _tree(ts: list[str]) -> str:
    while len(ts) > 1:
        ts = [f"({ts[i]} + {ts[i + 1]})" if i + 1 < len(ts) else ts[i] for i in range(0, len(ts), 2)]
    return ts[0]


def _finite_sum(elements: list[int]) -> str:
    """C expression: 0 if every element of the lane is finite, NaN otherwise (exact)."""
    return _tree([f"({_at(e)} - {_at(e)})" for e in elements])


@dataclass(frozen=True)
class Precision:
    """What the emitted text needs of one precision."""

    p: str
    precision: str
    lit: str          # literal suffix
    fs: str           # math suffix

    @property
    def real(self) -> str:
        return f"sct_{self.p}_real"


def _check_phase(spec: FunctionSpec, lay: Layout, pr: Precision) -> list[str]:
    """Lane loop (1): the wrapper's input checks and unit_quat's normalization (codegen.api)."""
    R, lit, fs = pr.real, pr.lit, pr.fs
    elems = list(range(lay.q))
    qv = [f"{_at(lay.inputs['quat'] + k)}" for k in range(4)]
    out = [
        "    /* (1) the checks of the per-call wrapper, its precedence as selects; unit_quat */",
        "    SCT_SIMD",
        "    for (l = 0; l < B; ++l) {",
        f"        const {R} fin = {_finite_sum(elems)};",
        f"        const {R} qs = " + " + ".join(f"({x} * {x})" for x in qv) + ";",
        f"        const {R} inv = 1.0{lit} / sqrt{fs}(qs);",
        f"        {R} st = ({R})SCT_OK;",
    ]
    if spec.name in PARAM_REJECT:
        cond = PARAM_REJECT[spec.name][0].format(param=f"{_at(lay.inputs['param'])}", lit=lit)
        out.append(f"        st = ({cond}) ? ({R})SCT_E_PARAM : st;")
    out += [
        f"        st = (fabs{fs}(qs - 1.0{lit}) <= ({R})SCT_QUAT_TOL) ? st : ({R})SCT_E_QUAT;",
        f"        st = (fin == 0.0{lit}) ? st : ({R})SCT_E_NONFINITE;",
    ]
    out += [f"        {_at(lay.q + k)} = {qv[k]} * inv;" for k in range(4)]
    out += [f"        {_at(lay.status)} = st;", "    }"]
    return out


def _trig_phase(lay: Layout, pr: Precision) -> list[str]:
    """Lane loop (2): sct_<p>_trig's loop body, all steps, over the SCT_N x B angles."""
    table = trig.TABLES[pr.precision]
    return [
        "    /* (2) cos and sin of the SCT_N x B angles: the body of sct_" + pr.p + "_trig's loop, every step */",
        "    {",
        f"        const {pr.real} *restrict phi = &w[{lay.inputs['phi']}*B];",
        f"        {pr.real} *restrict c = &w[{lay.cos}*B];",
        f"        {pr.real} *restrict s = &w[{lay.sin}*B];",
        "        SCT_SIMD",
        "        for (i = 0; i < (SCT_N * B); ++i) {",
        *trig.c_loop(pr.real, "            ", table=table),
        "        }",
        "    }",
    ]


def _core_phases(spec: FunctionSpec, stmts: list[Statement], lay: Layout, cuts: list[int],
                 slots: dict[str, int], pr: Precision) -> list[list[str]]:
    """Lane loops (3): CasADi's statements, one loop per phase."""
    args = core_args(spec, lay)
    outs = [lay.outputs[name] for name, _, _ in spec.outputs]
    loops: list[list[str]] = []
    bounds = [*cuts, len(stmts)]
    owner: dict[str, int] = {}
    home: dict[str, str] = {}         # where a later phase reads a value
    for p in range(len(cuts)):
        out = [f"    /* (3) CasADi's statements {bounds[p]}..{bounds[p + 1] - 1} (phase {p + 1} of {len(cuts)}) */",
               "    SCT_SIMD", "    for (l = 0; l < B; ++l) {"]
        loops.append(out)

        local: set[str] = set()
        body: list[str] = []

        def operand(m: re.Match[str], p: int = p, local: set[str] = local, body: list[str] = body) -> str:
            v = m[0]
            if owner[v] != p and v not in local:      # an input or a value of an earlier phase: read once
                body.append(f"        const {pr.real} {v} = {home[v]};")
                local.add(v)
            return v

        for s in stmts[bounds[p]:bounds[p + 1]]:
            if s.store is not None:
                value = _VAR.sub(operand, s.uses[0])
                body.append(f"        {_at(outs[s.store[0]] + s.store[1])} = {value};")
                continue
            assert s.lhs is not None
            if s.load is not None:          # read where it is used (the block's inputs never change)
                owner[s.lhs] = -1
                home[s.lhs] = f"{_at(args[s.load[0]] + s.load[1])}"
                continue
            owner[s.lhs] = p
            body.append(f"        const {pr.real} {s.lhs} = {_VAR.sub(operand, expression(s.rhs, pr.precision))};")
            if s.lhs in slots:
                home[s.lhs] = f"{_at(lay.slots + slots[s.lhs])}"
                body.append(f"        {home[s.lhs]} = {s.lhs};")
        out.extend(scoped(body, "        "))
        out.append("    }")
    return loops


def _output_phase(spec: FunctionSpec, lay: Layout, pr: Precision) -> list[str]:
    """Lane loop (4): SCT_E_SINGULAR for a non-finite output, zero outputs unless SCT_OK."""
    R, lit = pr.real, pr.lit
    elems = [lay.outputs[name] + k for name, r, c in spec.outputs for k in range(r * c)]
    out = [
        "    /* (4) the outputs' finiteness, zero outputs unless SCT_OK */",
        "    SCT_SIMD",
        "    for (l = 0; l < B; ++l) {",
        f"        const {R} fin = {_finite_sum(elems)};",
        f"        const {R} st0 = {_at(lay.status)};",
        f"        const {R} st1 = (st0 == ({R})SCT_OK) ? ({R})SCT_E_SINGULAR : st0;",
        f"        const {R} st = (fin == 0.0{lit}) ? st0 : st1;",
    ]
    out += [f"        {_at(e)} = (st == ({R})SCT_OK) ? {_at(e)} : 0.0{lit};" for e in elems]
    out += [f"        {_at(lay.status)} = st;", "    }"]
    return out


def _steps(pr: Precision, loops: list[list[str]]) -> list[str]:
    """Each lane loop a function of its own, and ``lanes`` calling them in order. Apart, not
    inlined (SCT_NOINLINE), so that the compiler's loop passes see one loop at a time: their
    cost grows faster than the length of a function."""
    out = ["#if defined(__GNUC__)", "#define SCT_NOINLINE __attribute__((noinline))", "#else",
           "#define SCT_NOINLINE", "#endif", ""]
    for k, loop in enumerate(loops):
        index = "i" if any(line.lstrip().startswith("for (i = ") for line in loop) else "l"
        out += [f"static SCT_NOINLINE void step_{k}({pr.real} *restrict w)", "{", f"    int {index};", *loop, "}", ""]
    out += [f"static void lanes({pr.real} *restrict w)", "{"]
    out += [f"    step_{k}(w);" for k in range(len(loops))]
    return out + ["}", ""]


def batch_args(spec: FunctionSpec, R: str) -> str:
    """The batch entry's parameters: n, the inputs' and outputs' row-major arrays, the
    statuses, the work buffer and its size."""
    parts = ["long n"]
    parts += [f"const {R} *{name}" for name, _ in spec.inputs]
    parts += [f"{R} *{name}" for name, _, _ in spec.outputs]
    parts += ["int *status", f"{R} *work", "long work_size"]
    return ", ".join(parts)


def _block(name: str, e: int) -> str:
    """Block ``e`` of the work buffer (``name``) as an address."""
    return name if e == 0 else (f"&{name}[B]" if e == 1 else f"&{name}[{e}*B]")


def _times(expr: str, k: int) -> str:
    """``expr`` times ``k``, without a multiplication by 1 (rule 2.2)."""
    return expr if k == 1 else f"({expr})*{k}"


def _entry(spec: FunctionSpec, lay: Layout, pr: Precision) -> list[str]:
    """sct_<p>_<fn>_batch: the argument checks, then per block: rows in, lanes, rows out;
    one exit."""
    R = pr.real
    arrays = [name for name, _ in spec.inputs] + [name for name, _, _ in spec.outputs] + ["status", "work"]
    null = " || ".join(f"({a} == NULL)" for a in arrays)
    out = [
        f"int sct_{pr.p}_{spec.name}_batch({batch_args(spec, R)})",
        "{",
        "    long i0;",
        "    int l;",
        "    int st = SCT_OK;",
        f"    if ((n < 0) || {null} || (work_size < {work_macro(spec, pr.p)})) {{",
        "        if (n != 0) {",
        "            st = SCT_E_BATCH;",
        "        }",
        "    } else {",
        "        for (i0 = 0; i0 < n; i0 += B) {",
        "            const int m = ((n - i0) < B) ? (int)(n - i0) : B;",
    ]
    for name, size in spec.inputs:
        out.append(f"            rows_in({_block('work', lay.inputs[name])}, &{name}[{_times('i0', size)}], {size}, m);")
    out.append("            if ((i0 + B) < n) {      /* the next block's rows, while this one computes */")
    ahead = "(((n - i0) - B) < B) ? ((n - i0) - B) : B"
    for name, size in spec.inputs:
        out.append(f"                prefetch(&{name}[{_times('i0 + B', size)}], {_times(ahead, size)}, 0);")
    for name, rows, cols in spec.outputs:
        out.append(f"                prefetch(&{name}[{_times('i0 + B', rows * cols)}], {_times(ahead, rows * cols)}, 1);")
    out.append("            }")
    out.append("            lanes(work);")
    for name, rows, cols in spec.outputs:
        out.append(f"            rows_out(&{name}[{_times('i0', rows * cols)}], {_block('work', lay.outputs[name])}, {rows * cols}, m);")
    out += ["            for (l = 0; l < m; ++l) {",
            f"                status[i0 + l] = (int){_at(lay.status).replace('w[', 'work[', 1)};",
            "            }", "        }", "    }", "    return st;", "}", ""]
    return out


def _transposes(pr: Precision) -> list[str]:
    """rows_in, rows_out: a block's rows of one input (output) to (from) its blocks of the
    work buffer; the padding of a last partial block is zero. prefetch: a block's rows asked
    for ahead of their use (a hint, GCC and clang; nothing elsewhere), so that a batch larger
    than the caches does not wait for memory at each block."""
    R, lit = pr.real, pr.lit
    return [
        "#if defined(__GNUC__)",
        "#define SCT_PREFETCH(p, write) __builtin_prefetch((p), (write))",
        "#else",
        "#define SCT_PREFETCH(p, write) ((void)(p), (void)(write))",
        "#endif",
        "",
        "/* a hint: the k values at p (their cache lines) will be read (write 0) or written (1) */",
        f"static void prefetch(const {R} *p, long k, int write)",
        "{",
        "    long i;",
        f"    for (i = 0; i < k; i += 64 / (long)sizeof({R})) {{",
        "        if (write != 0) {",
        "            SCT_PREFETCH(&p[i], 1);",
        "        } else {",
        "            SCT_PREFETCH(&p[i], 0);",
        "        }",
        "    }",
        "}",
        "",
        "/* rows 0..m-1 of a (k values each) into the k blocks of d: value j of row l at d[j*B + l];",
        " * lanes m..B-1 zero */",
        f"static void rows_in({R} *restrict d, const {R} *restrict a, int k, int m)",
        "{",
        "    int j;",
        "    int l;",
        "    for (j = 0; j < k; ++j) {",
        "        if (m == B) {",
        "            for (l = 0; l < B; ++l) {",
        "                d[(j*B) + l] = a[(l*k) + j];",
        "            }",
        "        } else {",
        "            for (l = 0; l < m; ++l) {",
        "                d[(j*B) + l] = a[(l*k) + j];",
        "            }",
        "            for (l = m; l < B; ++l) {",
        f"                d[(j*B) + l] = 0.0{lit};",
        "            }",
        "        }",
        "    }",
        "}",
        "",
        "/* the inverse for an output: lanes 0..m-1 of the k blocks of s to rows 0..m-1 of a */",
        f"static void rows_out({R} *restrict a, const {R} *restrict s, int k, int m)",
        "{",
        "    int j;",
        "    int l;",
        "    for (j = 0; j < k; ++j) {",
        "        if (m == B) {",
        "            for (l = 0; l < B; ++l) {",
        "                a[(l*k) + j] = s[(j*B) + l];",
        "            }",
        "        } else {",
        "            for (l = 0; l < m; ++l) {",
        "                a[(l*k) + j] = s[(j*B) + l];",
        "            }",
        "        }",
        "    }",
        "}",
        "",
    ]


def render_batch_c(model: Model, spec: FunctionSpec, p: str, precision: str, core_text: str) -> tuple[str, int]:
    """(sct_<p>_<fn>_batch.c, its work blocks) from the scheduled CasADi file of the
    function's core (``core_text``)."""
    pr = Precision(p, precision, "f" if precision == "float" else "", "f" if precision == "float" else "")
    stmts, _ = parse_core(core_text)
    cuts = phase_cuts(stmts)
    slots, n_slots = cross_slots(stmts, cuts)
    lay = layout(spec, model.n, n_slots)
    out = [
        "#include <math.h>",
        "#include <stddef.h>",
        "",
        '#include "sc_teleop.h"',
        "",
        f"#define B {lanes_macro(p)}",
        "#if defined(SCT_OPENMP_SIMD) || defined(_OPENMP)",
        '#define SCT_SIMD _Pragma("omp simd")',
        "#else",
        "#define SCT_SIMD",
        "#endif",
        "",
        f"/* One block of B configurations in w ({work_macro(spec, p)} elements, structure of",
        f" * arrays: element k of lane l at w[k*B + l]): inputs at 0, normalized quat at {lay.q}, cos phi",
        f" * at {lay.cos}, sin phi at {lay.sin}, outputs at {lay.outputs[spec.outputs[0][0]]}, status at "
        f"{lay.status}, {n_slots} slots of the phases at {lay.slots}. */",
        *_steps(pr, [_check_phase(spec, lay, pr), _trig_phase(lay, pr), *_core_phases(spec, stmts, lay, cuts, slots, pr),
                     _output_phase(spec, lay, pr)]),
        *_transposes(pr),
        *_entry(spec, lay, pr),
    ]
    return "\n".join(out), lay.blocks
