"""``sc-teleop mujoco-report`` (harness/dynamics/report.py): the command writes the report
and its figure with a row for every run and every set-up it measures, and the committed
report (harness/reports/mujoco.md) has the same rows; a run that ends before its first
period reads as having no drift, never a perfect one."""

from __future__ import annotations

import re

from conftest import REPORTS, require

from sc_teleop.harness import cli
from sc_teleop.harness.dynamics import report

#: the runs' and sweeps' length here [s] (the committed report: full runs, report.SWEEP_T)
SHORT = 1.0


def _rows(text: str, heading: str) -> list[str]:
    """The first cells of the table under ``heading``."""
    section = text.split(f"## {heading}", 1)[1].split("\n## ", 1)[0]
    return [ln.split(" | ")[0].lstrip("| ") for ln in section.splitlines()
            if ln.startswith("| ") and not ln.startswith("| set-up |") and not ln.startswith("| run |")]


def test_the_command_writes_every_row_and_the_figure(tmp_path, monkeypatch, capsys):
    require("mujoco")
    runs = report.cl.paper_runs
    monkeypatch.setattr(report.cl, "paper_runs", lambda t_max=None: runs(SHORT if t_max is None else min(t_max, SHORT)))
    monkeypatch.setattr(report, "REALTIME_T", SHORT)
    out = tmp_path / "reports" / report.REPORT_NAME
    assert cli.main(["mujoco-report", "--out", str(out)]) == 0
    text = out.read_text()
    assert capsys.readouterr().out.startswith(text)
    assert (out.parent / "figures" / report.FIGURE_NAME).stat().st_size > 0
    committed = (REPORTS / report.REPORT_NAME).read_text()
    heads = {"runs": "The paper's runs", "integration": "Momentum drift by servo",
             "sensitivity": "Sensitivity"}
    assert _rows(text, heads["runs"]) == list(runs()) == _rows(committed, heads["runs"])
    assert _rows(text, heads["integration"]) == [w for w, _ in report.INTEGRATION] == \
        _rows(committed, heads["integration"])
    assert _rows(text, heads["sensitivity"]) == [w for w, _ in report.SENSITIVITY] == \
        _rows(committed, heads["sensitivity"])
    assert "## Real-time factor" in text and "## Why the first set-up" in text
    assert not re.search(r"\bnan\b", text), "every number measured"
    # MuJoCo's velocity actuators diverge under RK4 within the first period: no drift to show
    [row] = [ln for ln in text.splitlines() if ln.startswith("| velocity actuators kv 2000, RK4 1 ms |")]
    assert "unstable at 0 s" in row and row.count(report.NO_PERIOD) == 4, row
