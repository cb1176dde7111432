"""Smoke test of `sc-teleop bench`: the quick mode runs end to end, so the
benchmark keeps working. It is not a timed test: no timing is asserted, only that every
part ran, the Pinocchio baseline was checked against the generated C, and the report has
the table. Building the Pinocchio + Eigen baseline takes about a minute."""

from __future__ import annotations

import re

import pytest

from sc_teleop.harness.cli import main


@pytest.mark.requires("pinocchio", "eigen", "g++")
def test_bench_quick_runs_and_writes_the_report(tmp_path, capsys):
    out = tmp_path / "bench.md"
    assert main(["bench", "--quick", "--repeats", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    report = out.read_text()
    for text in (printed, report):
        assert "QUICK (smoke) run" in text
        for name in ("kinematics", "gjacobian", "closed_forms", "sc_nullspace", "dls"):
            assert re.search(rf"^\| {name} \| \d+ \| [\d.]+ \[", text, re.M), name
        # ours, Pinocchio + Eigen, the ratios, Pinocchio's rigid-body part
        assert re.search(r"^\| -O2 -march=native \| [\d.]+ \[.*\| [\d.]+ \[.*\| [\d.]+x \| [\d.]+x \| [\d.]+ \[",
                         text, re.M)
        assert re.search(r"regenerate \+ compile: [\d.]+ s", text)
        # the batch target (its pairs' table), and the batch into reused output arrays (out=)
        assert re.search(r"^\| Python API batch of \d+ sc_nullspace \(1 thread\) <= 0.3 x .*timed in pairs.*\| [\d.]+ x \(",
                         text, re.M)
        assert re.search(r"^\| per-call C, `sct_d_sc_nullspace` called directly .*libsct_percall.so.*\| [\d.]+ \[",
                         text, re.M)
        assert re.search(r"^\| batch / per call: .*\| [\d.]+ x; [\d.]+ \[[\d.]+-[\d.]+\] x \|", text, re.M)
        assert re.search(r"^\| Python API batch, 1 thread, into reused output arrays .*\| [\d.]+ \[", text, re.M)
    assert "Pinocchio + Eigen phidot vs generated C sct_d_sc_nullspace" in report
    assert "CPU:" in report


def test_bench_rejects_bad_repeats(capsys):
    assert main(["bench", "--quick", "--repeats", "0"]) == 2
    assert "--repeats" in capsys.readouterr().err
