"""Embedded targets: the float library on Cortex-M4F (no double math, no malloc,
sc_nullspace's budget) and the harness on 32-bit ARM Linux under qemu-arm against x86-64
(the teleoperation loop: tests/test_teleop_loop.py)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from sc_teleop.harness.cli import main as cli_main
from sc_teleop.harness.paths import C_SOURCES
from sc_teleop.harness.paths import SHIPPED_GENERATED as GENERATED
from sc_teleop.harness.targets import binutils, embedded, linux, m4f, tools

ROOT = Path(__file__).resolve().parents[1]

needs_m4 = pytest.mark.requires("arm-none-eabi")
needs_qemu = pytest.mark.requires("qemu-arm")


# --- Cortex-M4F ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def m4():
    return m4f.build_m4()


@needs_m4
def test_m4_float_library_has_no_double_math_and_no_malloc(m4):
    assert m4.ok, "\n".join(m4.problems)
    assert {f.opt for f in m4.functions} == set(m4f.OPT_LEVELS)
    assert {f.name for f in m4.functions} == set(tools.function_names(GENERATED))
    for f in m4.functions:
        assert set(f.math_calls) <= m4f.SINGLE_MATH, (f.opt, f.name, f.math_calls)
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
@pytest.mark.parametrize("opt", m4f.OPT_LEVELS)
def test_m4_float_objects_call_only_sqrtf_and_fabsf(opt):
    """`arm-none-eabi-nm -u` of every float object (each source compiled alone with the flight
    flags, as a firmware would): besides the library's own sct_f_* symbols only sqrtf and
    fabsf; no sinf or cosf (sin and cos are arithmetic, symbolic/trig.py), no double helper or
    double math."""
    nm = tools.tool(tools.M4_TRIPLE, "nm")
    objs = m4f.float_objects(GENERATED, opt)
    srcs = [s for s in tools.sources(GENERATED) if s.startswith("sct_f_")]
    assert "sct_f_api.c" in srcs and len(srcs) == 2 * len(tools.function_names(GENERATED)) + 1   # per call, batch
    external = set()
    for src in srcs:
        obj = objs[src]
        undef = binutils.undefined_symbols(nm, obj)
        assert not {"sinf", "cosf", "sin", "cos"} & undef, (src, undef)
        assert not any(m4f.is_double_helper(s) or m4f.is_double_math(s) for s in undef), (src, undef)
        external |= {s for s in undef if not s.startswith("sct_f_")}
    assert external <= {"sqrtf", "fabsf"} and "sqrtf" in external, external


@needs_m4
def test_m4_build_fails_on_a_double_call(tmp_path, capsys):
    """A double call smuggled into the float code (explicit casts, so -Wdouble-promotion is
    silent) is found and fails the command."""
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    src = gen / "sct_f_kinematics.c"
    text, n = re.subn(r"= arg\[1\]\[(\d+)\];", r"= (float)cos((double)arg[1][\1]);", src.read_text(), count=1)
    assert n == 1
    src.write_text("#include <math.h>\n" + text)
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
    c = C_SOURCES
    todo, seen = ["sct_harness.c"], set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        for inc in re.findall(r'^#include "([^"]+)"', (c / f).read_text(), re.M):
            todo += [g for g in (inc, inc.replace(".h", ".c")) if (c / g).exists()]
    assert seen <= set(linux.HARNESS_C), f"not in linux.HARNESS_C: {sorted(seen - set(linux.HARNESS_C))}"
