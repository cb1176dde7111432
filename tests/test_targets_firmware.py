"""Bare-metal firmware on qemu-system-arm (harness/targets/firmware.py): the generated library
on the mps2-an386 (Cortex-M4F, float) and mps2-an500 (Cortex-M7, double and float) boards,
bit for bit against the x86-64 build on the compare's input sets, with executed
instructions per call, stack and flash."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sc_teleop.harness.clib import load_library
from sc_teleop.harness.paths import SHIPPED_GENERATED as GENERATED
from sc_teleop.harness.targets import binutils, firmware, tools

needs_board = pytest.mark.requires("qemu-system-arm", "arm-none-eabi")

#: fewer rows than the default (200 + 20) to keep the test short
RANDOM, NEAR = 24, 6
#: the executed-instruction goal of sc_nullspace on the Cortex-M4F
M4F_SC_NULLSPACE_GOAL = 4000


@pytest.fixture(scope="module")
def rows():
    return {(r.target.split()[0], r.precision): r for r in firmware.run_boards(samples=RANDOM, near=NEAR, seed=3)}


def _float_calls_libm_trig() -> list[str]:
    return sorted(p.name for p in GENERATED.glob("sct_f_*.c") if re.search(r"\b(sinf|cosf)\s*\(", p.read_text()))


def _summary(r) -> str:
    bad = {n: f"{v['total'] - v['identical']}/{v['total']} differ, max rel {v['max_rel_err']:.2e}"
           for n, v in r.extra["functions"].items() if v["identical"] != v["total"]}
    trig = _float_calls_libm_trig()
    why = (f"the float C still calls the libm's sinf/cosf ({', '.join(trig)}): newlib's differ from glibc's"
           if trig else "the float C computes sin/cos by arithmetic")
    return f"{r.target} {r.precision}: {r.identical}/{r.total} identical; {bad}; {why}"


@needs_board
def test_rows_are_the_board_precisions_on_every_value(rows, model):
    assert set(rows) == {("mps2-an386", "float"), ("mps2-an500", "double"), ("mps2-an500", "float")}
    lib = load_library()
    names = tools.function_names(GENERATED)
    per_row = sum(f.out_total for f in lib.functions)
    for r in rows.values():
        assert r.ran and r.endianness == "little"
        assert list(r.functions) == names
        assert r.total == (RANDOM + NEAR) * per_row
        assert r.extra["rows"] == RANDOM + NEAR and r.extra["near_rows"] == NEAR
        assert 0 <= r.identical <= r.total
        assert all(v["status_differs"] == 0 for v in r.extra["functions"].values()), r.extra["functions"]


@needs_board
def test_m7_double_is_bit_identical_to_x86_64(rows):
    r = rows[("mps2-an500", "double")]
    assert r.bit_identical, _summary(r)
    assert r.batch_bit_identical, f"{r.target} {r.precision}: batch entries vs per-call {r.batch_identical} / {r.total}"
    assert r.max_rel_err == 0.0


@needs_board
@pytest.mark.float_trig
@pytest.mark.parametrize("board", ["mps2-an386", "mps2-an500"])
def test_float_firmware_is_bit_identical_to_x86_64(rows, board):
    """Depends on the float trig: with the platform's sinf/cosf the M4F's newlib (fdlibm)
    rounds differently from glibc; with sin/cos by arithmetic every target gives the same bits."""
    r = rows[(board, "float")]
    assert r.bit_identical, _summary(r)
    assert r.batch_bit_identical, f"{r.target} {r.precision}: batch entries vs per-call {r.batch_identical} / {r.total}"


@needs_board
@pytest.mark.float_trig
def test_m4f_sc_nullspace_meets_the_instruction_goal(rows):
    """Depends on the float trig: newlib's sinf/cosf (range reduction included) cost a few hundred
    instructions per call."""
    r = rows[("mps2-an386", "float")]
    each = r.extra["insns_each"]["sc_nullspace"]
    assert max(each) <= M4F_SC_NULLSPACE_GOAL, (each, _float_calls_libm_trig())


@needs_board
def test_instruction_counts_bracket_the_call_alone(rows):
    for r in rows.values():
        k = r.extra["count_rows"]
        assert k == firmware.COUNT_ROWS
        # the dispatch alone (out-of-range index): sct_<p>_call's compare, branch and return
        assert 2 <= r.extra["dispatch_insns"] <= 16, r.extra["dispatch_insns"]
        for name in r.functions:
            each = r.extra["insns_each"][name]
            assert len(each) == k and min(each) > 10 * r.extra["dispatch_insns"], (r.target, name, each)
            assert r.insns_per_call[name] == pytest.approx(np.mean(each))
    # the same double code on the same rows executes the same path: a law's count varies only
    # through its data-dependent branches (the SC laws' clamp), the state functions' not at all
    m7 = rows[("mps2-an500", "double")]
    for name in ("kinematics", "momentum", "gjacobian", "closed_forms"):
        assert len(set(m7.extra["insns_each"][name])) == 1, (name, m7.extra["insns_each"][name])


@needs_board
def test_static_stack_covers_the_measured_stack(rows):
    for r in rows.values():
        for name in r.functions:
            measured, static = r.extra["stack_measured"][name], r.extra["stack_static"][name]
            assert 0 < measured <= static, (r.target, r.precision, name, measured, static)
        assert r.stack == max(r.extra["stack_static"].values())


@needs_board
def test_flash_is_the_image_without_the_input_rows(rows):
    lib = load_library()
    in_per_row = sum(f.in_total for f in lib.functions)
    for r in rows.values():
        elf = Path(r.extra["elf"])
        out = subprocess.run([tools.tool(tools.M4_TRIPLE, "size"), str(elf)], capture_output=True, text=True, check=True).stdout
        text, data, _ = binutils.parse_size(out)
        itemsize = 8 if r.precision == "double" else 4
        assert text + data - r.flash == (RANDOM + NEAR) * in_per_row * itemsize
        assert 0 < r.extra["flash_library"] < r.flash + r.extra["flash_library"]


# --- without the boards -------------------------------------------------------------------------

def test_missing_tools_give_rows_with_the_install_command(monkeypatch):
    monkeypatch.setattr(firmware, "have_tools", lambda: False)
    rows = firmware.run_boards()
    assert [(r.target.split()[0], r.precision) for r in rows] == [
        ("mps2-an386", "float"), ("mps2-an500", "double"), ("mps2-an500", "float")]
    for r in rows:
        assert not r.ran and not r.bit_identical and "apt-get install qemu-system-arm" in r.note


def test_trace_count_excludes_the_loop_and_the_marks(tmp_path):
    ranges = {"main": (0x100, 0x200), "fw_mark": (0x300, 0x304), "lib": (0x400, 0x800)}
    pcs = [0x110, 0x300, 0x120, 0x400, 0x404, 0x408, 0x130, 0x300, 0x140,   # 3 library instructions
           0x300, 0x410, 0x150, 0x300]                                     # 1
    trace = tmp_path / "trace"
    trace.write_text("".join(f"Trace 0: 0x7f0000 [00000000/{pc:08x}/112000c0/01000000] x\n" for pc in pcs))
    assert firmware.count_calls(trace, ranges) == [3, 1]
    trace.write_text("".join(f"Trace 0: 0x7f0000 [00000000/{pc:08x}/112000c0/01000000] x\n" for pc in pcs[:-1]))
    with pytest.raises(firmware.FirmwareError, match="unmatched fw_mark"):
        firmware.count_calls(trace, ranges)


def test_truncated_output_is_an_error():
    with pytest.raises(firmware.FirmwareError, match="before its end marker"):
        firmware.parse_output("F 00\n00 3f800000\n", "float", {0: 1}, 1)
    with pytest.raises(firmware.FirmwareError, match="FAULT CFSR 00080000"):
        firmware.parse_output("FAULT CFSR 00080000 HFSR 40000000\nE\n", "float", {0: 1}, 1)
    with pytest.raises(firmware.FirmwareError, match=r"function 0: .*\(2, 2\)"):
        firmware.parse_output("F 00\n00 3f800000\nE\n", "float", {0: 1}, 2)
    with pytest.raises(firmware.FirmwareError, match="no batch line"):
        firmware.parse_output("F 00\n00 3f800000\n04 00000000\nS 00 00000120\nE\n", "float", {0: 1}, 2)
    out = firmware.parse_output("F 00\n00 3f800000\n04 00000000\nS 00 00000120\nB 00 00000001\nE\n", "float",
                                {0: 1}, 2)
    assert out.rows[0].tolist() == [[0x3f800000], [0]] and out.status[0].tolist() == [0, 4] and out.stack == {0: 0x120}
    assert out.batch_differ == {0: 1}
