"""Embedded targets: the float library on Cortex-M4F (no double math, no malloc,
sc_nullspace's budget), the harness on 32-bit ARM Linux under qemu-arm against x86-64,
and the fixed-rate teleoperation loop."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sc_teleop.harness.build import build
from sc_teleop.harness.cli import main as cli_main
from sc_teleop.harness.paths import SHIPPED_GENERATED as GENERATED
from sc_teleop.harness.targets import cross, embedded

ROOT = Path(__file__).resolve().parents[1]

needs_m4 = pytest.mark.requires("arm-none-eabi")
needs_qemu = pytest.mark.requires("qemu-arm")


# --- Cortex-M4F ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def m4():
    return cross.build_m4()


@needs_m4
def test_m4_float_library_has_no_double_math_and_no_malloc(m4):
    assert m4.ok, "\n".join(m4.problems)
    assert {f.opt for f in m4.functions} == set(cross.OPT_LEVELS)
    assert {f.name for f in m4.functions} == set(cross.function_names(GENERATED))
    for f in m4.functions:
        assert set(f.math_calls) <= cross.SINGLE_MATH, (f.opt, f.name, f.math_calls)
        assert not (f.double_helpers or f.double_math or f.linked_double or f.f64), (f.opt, f.name)
        assert not f.forbidden and not f.other_calls, (f.opt, f.name, f.forbidden, f.other_calls)
        assert f.fused == 0, "-std=c99 must keep GCC from contracting to vfma"
        assert f.stack_qualifiers == {"static"}
    assert not m4.api_isfinite_calls and not m4.api_double, "isfinite() must stay an inline compare"


@needs_m4
def test_m4_sc_nullspace_meets_the_budget(m4):
    f = m4.by(embedded.TARGET_FUNCTION, embedded.TARGET_OPT)
    text, ok = embedded.m4_targets(m4)
    print(text)
    assert f.body_insns <= embedded.TARGET_INSNS
    assert f.stack_call <= embedded.TARGET_STACK
    assert ok


@needs_m4
def test_m4_measurements_are_consistent(m4):
    for f in m4.functions:
        assert f.body_insns > 100 and f.wrapper_insns > 10
        assert f.worst_chain[0] == f"sct_f_{f.name}"
        assert f.stack_call >= f.stack_body + f.stack_wrapper > 0
        assert f.stack_worst >= f.stack_call
        assert 0 < f.obj_flash and 0 < f.linked_flash
        assert f.obj_data == f.obj_bss == 0, "no static state in the generated code"


@needs_m4
@pytest.mark.parametrize("opt", cross.OPT_LEVELS)
def test_m4_float_objects_call_only_sqrtf_and_fabsf(tmp_path, opt):
    """`arm-none-eabi-nm -u` of every float object (compiled here, as a firmware would):
    besides the library's own sct_f_* symbols only sqrtf and fabsf; no sinf or cosf (sin and
    cos are arithmetic, symbolic/trig.py), no double helper or double math."""
    gcc, nm = cross.tool(cross.M4_TRIPLE, "gcc"), cross.tool(cross.M4_TRIPLE, "nm")
    srcs = [s for s in cross.sources(GENERATED) if s.startswith("sct_f_")]
    assert "sct_f_api.c" in srcs and len(srcs) == len(cross.function_names(GENERATED)) + 1
    external = set()
    for src in srcs:
        obj = tmp_path / (src[:-2] + ".o")
        subprocess.run([gcc, *cross.M4_CPU, opt, *cross.M4_COMMON, "-I", str(GENERATED), "-c", str(GENERATED / src),
                        "-o", str(obj)], check=True, capture_output=True, cwd=tmp_path)
        undef = cross.undefined_symbols(nm, obj)
        assert not {"sinf", "cosf", "sin", "cos"} & undef, (src, undef)
        assert not any(cross.is_double_helper(s) or cross.is_double_math(s) for s in undef), (src, undef)
        external |= {s for s in undef if not s.startswith("sct_f_")}
    assert external <= {"sqrtf", "fabsf"} and "sqrtf" in external, external


@needs_m4
def test_m4_build_fails_on_a_double_call(tmp_path, capsys):
    """A double call smuggled into the float code (explicit casts, so -Wdouble-promotion is
    silent) is found and fails the command."""
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    src = gen / "sct_f_kinematics.c"
    text, n = re.subn(r"=arg\[1\]\? arg\[1\]\[(\d+)\] : 0;", r"=arg[1]? (float)cos((double)arg[1][\1]) : 0;",
                      src.read_text(), count=1)
    assert n == 1
    src.write_text(text)
    rc = cli_main(["embedded", "--generated", str(gen), "--opt", "O2", "--no-qemu", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "kinematics: double-precision helpers" in err and "__aeabi_f2d" in err
    assert "double math calls cos" in err


@needs_m4
def test_embedded_command_prints_and_writes_the_table(tmp_path, capsys):
    report = tmp_path / "embedded.md"
    rc = cli_main(["embedded", "--no-qemu", "--report", str(report), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "| sc_nullspace |" in out and "Targets (sc_nullspace, -O2)" in out
    assert out.strip() in report.read_text()


@needs_m4
def test_committed_report_is_current(m4):
    """harness/reports/embedded.md is what `sc-teleop embedded --report` prints for generated/
    (rerun it after `sc-teleop generate`)."""
    committed = (ROOT / "harness" / "reports" / "embedded.md").read_text()
    assert embedded.m4_tables(m4) in committed, "stale: rerun `sc-teleop embedded --report`"
    assert embedded.m4_targets(m4)[0] in committed


# --- 32-bit ARM Linux under qemu-arm ------------------------------------------------------------

@pytest.fixture(scope="module")
def cross_isa():
    return embedded.cross_isa(None, n_random=500, n_near=50, seed=0)


@needs_qemu
def test_qemu_arm_equals_x86_64(cross_isa):
    rows, meta = cross_isa
    print(embedded.cross_table(rows, meta))
    assert meta["n_random"] == 500 and meta["n_near"] == 50
    assert meta["fused"] == 0, "armhf build contracted to fused multiply-add"
    bad = [f"{r.function} {r.output} {r.precision} {r.check}: {r.max_err:.3e} (tol {r.tol})" for r in rows if not r.ok]
    assert not bad, "\n".join(bad)
    checks = {(r.precision, r.check) for r in rows}
    assert ("double", "arm vs x86-64, all") in checks
    assert ("float", "arm vs x86-64, all") in checks
    # no libm in the float results either: every output bit-identical to x86-64 in both precisions
    assert all(r.identical == meta["n_random"] + meta["n_near"] for r in rows if r.check == "arm vs x86-64, all")
    assert ("float", "arm float vs x86-64 double, away") in checks


def test_armhf_build_is_keyed_by_every_harness_source():
    """The armhf sct_harness is rebuilt when any C file it is made of changes: every local
    #include of sct_harness.c (and theirs) is in the cache key, and each header's .c is compiled."""
    c = cross.C_SOURCES
    todo, seen = ["sct_harness.c"], set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        for inc in re.findall(r'^#include "([^"]+)"', (c / f).read_text(), re.M):
            todo += [g for g in (inc, inc.replace(".h", ".c")) if (c / g).exists()]
    assert seen <= set(cross.HARNESS_C), f"not in cross.HARNESS_C: {sorted(seen - set(cross.HARNESS_C))}"


# --- the teleoperation loop ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def loop():
    exe = build().parent / "teleop_loop"
    assert exe.exists(), "harness/CMakeLists.txt builds teleop_loop when harness/teleop_loop.c exists"
    return exe


def run_loop(exe, args, text, timeout=120):
    return subprocess.run([str(exe), *args], input=text, capture_output=True, text=True, timeout=timeout)


def states(stdout: str) -> list[list[str]]:
    return [l.split() for l in stdout.splitlines() if l and not l.startswith("#")]


def test_loop_times_1e5_steps(loop):
    r = run_loop(loop, ["--repeat-last", "100000", "--no-state", "--integrator", "euler"],
                 "0 0 1 0 0 0 0.5 10\n")
    assert r.returncode == 0, r.stderr
    print(r.stderr)
    m = re.search(r"over (\d+) steps", r.stderr)
    assert m and int(m.group(1)) >= 100000
    row = re.search(r"^\| ([\d.]+) us \| ([\d.]+) us \| ([\d.]+) us \| ([\d.]+) us \| ([\d.]+) us", r.stderr, re.M)
    mn, med, p99, mx, _ = (float(v) for v in row.groups())
    assert 0 < mn <= med <= p99 <= mx


@pytest.mark.parametrize("bad, why", [
    ("1 0 0 nan 0 0 0.5", "non-finite"),
    ("1 0 0 0 0 0 inf", "non-finite"),
    ("1 0 0 0 0 0 abc", "not a number: 'abc'"),
    ("1 0 0", "expected 7 or 8 numbers"),
    ("1 0 0 0 0 0 0.5 0", "steps must be a positive integer"),
    ("1 0 0 0 0 0 0.5 2.5", "steps must be a positive integer"),
    ("1 0 0 0 0 0 0.5\x00 9", "contains a NUL byte"),
    ("1 " * 3000, "longer than 4096 characters"),
])
def test_loop_safe_stop_on_a_bad_command(loop, bad, why):
    r = run_loop(loop, [], f"# header\n1 0 0 0 0 0 0.5 3\n{bad}\n1 0 0 0 0 0 0.5 5\n")
    assert r.returncode == 3
    assert "line 3:" in r.stderr and why in r.stderr and "safe stop" in r.stderr
    rows = states(r.stdout)
    assert rows[-1][-1] == "SAFE_STOP" and len(rows) == 1 + 3 + 1     # start, 3 steps, stop
    n = (len(rows[-1]) - 1 - 4 - 1) // 2
    assert all(float(v) == 0.0 for v in rows[-1][1 + n + 4:1 + 2 * n + 4]), "joint rates must be zero"
    assert rows[-1][:1 + n + 4] == rows[-2][:1 + n + 4], "the state holds"


def test_loop_safe_stop_on_a_law_error(loop):
    r = run_loop(loop, ["--law", "dls", "--param", "0"], "1 0 0 0 0 0 0.5 3\n")
    assert r.returncode == 3 and "dls returned status 3" in r.stderr
    assert states(r.stdout)[-1][-1] == "SAFE_STOP"


def test_loop_reads_a_command_file_like_stdin(loop, tmp_path):
    cmds = "# operator\n0 0 1 0 0 0 0.5 4\n\n0 1 0 0 0 0.2 0.5 3\n"
    (tmp_path / "cmds.txt").write_text(cmds)
    a = run_loop(loop, ["--law", "sc_pinv", str(tmp_path / "cmds.txt")], "")
    b = run_loop(loop, ["--law", "sc_pinv", "-"], cmds)
    assert a.returncode == b.returncode == 0
    assert a.stdout == b.stdout and len(states(a.stdout)) == 1 + 7


@pytest.mark.parametrize("args", [["--law", "nope"], ["--dt", "0"], ["--precision", "half"], ["--phi0", "1,2"],
                                  ["--quat0", "2,0,0,0"], ["--bogus"]])
def test_loop_usage_errors_exit_2(loop, args):
    assert run_loop(loop, args, "").returncode == 2


@pytest.mark.parametrize("precision", ["double", "float"])
def test_loop_moves_the_end_effector_along_S(loop, builder, precision):
    """Zero momentum: the system centroid stays put, and the SC law's end-effector velocity is
    l det(A) S, so p_e - r_0g (inertial) moves along S_v and R_e stays."""
    S = np.array([0.6, -0.8, 0.0, 0.0, 0.0, 0.0])
    r = run_loop(loop, ["--precision", precision, "--dt", "0.01"], " ".join(map(str, S)) + " 2.0 200\n")
    assert r.returncode == 0, r.stderr
    rows = states(r.stdout)
    assert len(rows) == 201 and rows[-1][-1] == "OK"
    kin = builder.kinematics()
    n = builder.model.n

    def ee(row):
        phi = np.array(row[1:1 + n], float)
        q = np.array(row[1 + n:1 + n + 4], float)
        p_e, R_e, r_0g = (np.array(v) for v in kin(q, phi))
        return (p_e - r_0g).ravel(), R_e

    x0, R0 = ee(rows[0])
    x1, R1 = ee(rows[-1])
    d = x1 - x0
    tol = 1e-7 if precision == "double" else 1e-3
    assert np.linalg.norm(d) > 1e-4
    assert np.linalg.norm(d / np.linalg.norm(d) - S[:3]) < tol
    assert np.abs(R1 - R0).max() < tol * max(1.0, np.linalg.norm(d))
    # the integrator keeps the quaternion unit
    q1 = np.array(rows[-1][1 + n:1 + n + 4], float)
    assert abs(np.linalg.norm(q1) - 1) < 1e-12
