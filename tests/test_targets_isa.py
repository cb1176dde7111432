"""The Linux targets under qemu-user (armhf, aarch64, riscv64, big-endian powerpc and sparc):
both precisions bit for bit equal to x86-64 on the compare's input sets, no fused
multiply-add in the generated code; the target matrix and `sc-teleop targets`."""

from __future__ import annotations

import re
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import REPORTS, require

from sc_teleop.codegen.emit import FunctionSpec
from sc_teleop.harness.build import ensure_built
from sc_teleop.harness.cli import main as cli_main
from sc_teleop.harness.targets import binutils, isa, linux, matrix
from sc_teleop.harness.targets.embedded import specs_from_harness

ROOT = Path(__file__).resolve().parents[1]
TARGETS = [t.name for t in linux.LINUX_TARGETS]
#: small input sets: the command's default (200 + 20) runs in the committed report
SAMPLES, NEAR = 24, 4


@pytest.fixture(scope="module")
def rows():
    """The rows of the installed targets (each test requires its own)."""
    have = [t.name for t in linux.LINUX_TARGETS if t.available()]
    if not have:
        require(*(t.qemu for t in linux.LINUX_TARGETS))
    return isa.run_isas(samples=SAMPLES, near=NEAR, seed=1, targets=have)


def require_all():
    require(*(t.qemu for t in linux.LINUX_TARGETS))


def row(rows, name, precision):
    [r] = [r for r in rows if r.target == linux.LINUX[name].label and r.precision == precision]
    return r


# --- the table -------------------------------------------------------------------------------

def test_table_names_every_target_once():
    assert TARGETS == ["armhf", "aarch64", "riscv64", "powerpc", "sparc"]
    assert {t.endianness for t in linux.LINUX_TARGETS} == {"big", "little"}
    assert [t.name for t in linux.LINUX_TARGETS if t.endianness == "big"] == ["powerpc", "sparc"]
    for t in linux.LINUX_TARGETS:
        assert t.qemu in t.apt or "qemu-user" in t.apt.split()
        assert f"gcc-{t.triple}" in t.apt.split()


def test_ci_installs_every_target():
    """.ci/run installs the packages of every Linux target (it cannot import linux.py)."""
    ci = (ROOT / ".ci" / "run").read_text()
    listed = set(re.findall(r"[\w.+-]+", ci))
    for t in linux.LINUX_TARGETS:
        assert set(t.apt.split()) <= listed, f".ci/run lacks {sorted(set(t.apt.split()) - listed)}"


# --- the comparison ----------------------------------------------------------------------------

SPEC = FunctionSpec("f", (("x", 1),), (("a", 1, 2), ("b", 1, 1)))


def test_compare_outputs_counts_one_digit_and_a_status():
    ref = isa.Output(np.array([["1", "0.5", "2"], ["3", "4", "-0"]], dtype="U32"), np.array(["0", "0"]))
    same = isa.Output(ref.text.copy(), ref.status.copy())
    assert isa.compare_outputs(same, ref, SPEC, np.array([True, True])) == (6, 6, 0.0)
    one = isa.Output(ref.text.copy(), ref.status.copy())
    one.text[0, 1] = "0.50000000000000011"                 # one ulp above 0.5
    i, t, e = isa.compare_outputs(one, ref, SPEC, np.array([True, True]))
    assert (i, t) == (5, 6) and 0 < e < 1e-15
    zero = isa.Output(ref.text.copy(), ref.status.copy())
    zero.text[1, 2] = "0"                                   # +0 vs -0: other bits
    assert isa.compare_outputs(zero, ref, SPEC, np.array([True, True]))[0] == 5
    status = isa.Output(ref.text.copy(), np.array(["0", "3"]))
    assert isa.compare_outputs(status, ref, SPEC, np.array([True, True]))[:2] == (3, 6)


# --- per target ----------------------------------------------------------------------------------

@pytest.mark.parametrize("name", TARGETS)
def test_fused_count_sees_contraction(name, tmp_path):
    """The fused-instruction pattern of each ISA finds GCC's contraction where the FPU has
    it (-ffp-contract=fast) and none under -std=c99: the zero of the real build means something."""
    t = linux.LINUX[name]
    require(t.qemu)
    src = tmp_path / "probe.c"
    src.write_text("double probe_d(double a, double b, double c) { return a * b + c; }\n"
                   "float probe_f(float a, float b, float c) { return a * b - c; }\n")
    counts = {}
    for label, flags in (("fast", ["-ffp-contract=fast", *t.fma_probe]), ("c99", ["-std=c99", *t.fma_probe])):
        obj = tmp_path / f"{label}.o"
        subprocess.run([t.tool("gcc"), *t.mflags, "-O2", *flags, "-c", str(src), "-o", str(obj)], check=True)
        dis = subprocess.run([t.tool("objdump"), "-d", str(obj)], capture_output=True, text=True, check=True).stdout
        counts[label] = binutils.fused_in_objdump(dis, t.fused, prefixes=("probe_",))
    assert counts["fast"][0] >= 2, counts
    assert counts["c99"][0] == 0 and counts["c99"][1] > 0, counts


@pytest.mark.parametrize("name", TARGETS)
@pytest.mark.parametrize("precision", isa.PRECISIONS)
def test_bit_identical_to_x86_64(rows, name, precision):
    require(linux.LINUX[name].qemu)
    r = row(rows, name, precision)
    assert r.ran, r.note
    assert r.extra["fused"] == 0 and r.extra["insns_checked"] > 1000
    specs = specs_from_harness([str(ensure_built())])
    assert r.functions == tuple(s.name for s in specs)
    assert r.total == (SAMPLES + NEAR) * sum(rr * c for s in specs for _, rr, c in s.outputs)
    assert r.bit_identical, matrix.notes([r])
    assert r.batch_bit_identical, f"{r.target} {r.precision}: batch entries vs per-call {r.batch_identical} / {r.total}"
    assert r.flash and r.flash > 10_000


def test_sparc_and_powerpc_are_32_bit_big_endian(rows):
    require(linux.LINUX["sparc"].qemu, linux.LINUX["powerpc"].qemu)
    exe = Path(row(rows, "sparc", "double").extra["exe"])
    head = exe.read_bytes()[:20]
    assert head[:4] == b"\x7fELF" and head[4] == 1 and head[5] == 2     # ELFCLASS32, big-endian
    assert int.from_bytes(head[18:20], "big") == 18                      # EM_SPARC32PLUS
    exe = Path(row(rows, "powerpc", "double").extra["exe"])
    head = exe.read_bytes()[:20]
    assert head[4] == 1 and head[5] == 2 and int.from_bytes(head[18:20], "big") == 20   # EM_PPC


# --- the matrix and the command -----------------------------------------------------------------

def test_matrix_has_a_line_per_row_and_no_failure(rows):
    require_all()
    text = matrix.matrix(rows)
    for r in rows:
        assert f"| {r.target} | {r.isa} | {r.endianness} | {r.precision} | {len(r.functions)} " \
               f"| {r.identical:,} / {r.total:,} | 0 |" in text
    assert matrix.failures(rows) == []


def test_failures_name_the_install_command_and_the_differences(rows):
    missing = isa.not_run(linux.LINUX["powerpc"], rows[0].functions, "not run: qemu-ppc missing: apt-get install x")
    off = replace(rows[0], identical=rows[0].total - 3, max_rel_err=2e-16)
    bad = matrix.failures([*rows, *missing, off])
    assert len(bad) == 3
    assert "apt-get install x" in bad[0] and bad[1].startswith("powerpc (qemu-ppc) float")
    assert f"3 of {rows[0].total} values differ" in bad[2]
    text = matrix.render([*rows, *missing], "sc-teleop targets --report", SAMPLES, NEAR, 1, 1.0)
    assert "| not run |" in text and "2 failing" in text


def test_command_rejects_bad_samples(capsys):
    assert cli_main(["targets", "--samples", "0"]) == 2
    assert "--samples must be at least 1" in capsys.readouterr().err


def test_committed_report_matches_the_builds(rows):
    """harness/reports/targets.md holds every Linux row bit-identical, with the flash this
    generated/ and these compilers give."""
    require_all()
    text = (REPORTS / matrix.REPORT_NAME).read_text()
    for r in rows:
        line = [l for l in text.splitlines() if l.startswith(f"| {r.target} | ") and f"| {r.precision} |" in l]
        assert len(line) == 1, f"no row {r.target} {r.precision}: rerun `sc-teleop targets --report " \
                               f"harness/reports/targets.md`"
        cells = [c.strip() for c in line[0].strip("|").split("|")]
        ident, total = (int(x.replace(",", "")) for x in cells[5].split(" / "))
        assert ident == total and cells[6] == "0", line[0]
        assert cells[7] == cells[5], f"batch entries differ from per-call: {line[0]}"
        assert cells[10] == f"{r.flash:,}", "stale flash: rerun `sc-teleop targets --report harness/reports/targets.md`"
    assert "all bit-identical to x86-64" in text


def test_the_whole_command_passes_on_every_target(tmp_path, capsys):
    """`sc-teleop targets` over every row source (boards, ISAs, the console's module), as CI runs it:
    the report it prints is the one it writes, with the command and the input sets."""
    require_all()
    require("qemu-system-arm", "arm-none-eabi", "clang-wasm", "node")
    report = tmp_path / "targets.md"
    rc = cli_main(["targets", "--samples", "16", "--seed", "2", "--quiet", "--report", str(report)])
    out = capsys.readouterr().out
    assert rc == 0, out[-3000:]
    assert out == report.read_text() + "\n"
    assert f"--samples 16 --seed 2 --report {report}" in out
    assert f"16 random + {matrix.NEAR_MIN} near-singular" in out
    n_rows = sum(1 for ln in out.splitlines() if ln.startswith("| ") and (" | little | " in ln or " | big | " in ln))
    assert n_rows == 3 + 2 * len(linux.LINUX_TARGETS) + 1, out[-3000:]      # boards, ISAs, wasm32
    assert f"{n_rows} rows: all bit-identical to x86-64" in out
