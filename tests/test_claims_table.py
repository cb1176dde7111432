"""``sc-teleop reproduce``'s terminal table: a failing claim's line names the sub-check that
fails with its value and bound (not its first sub-check, which may hold), and a closing
line per failing claim lists every failing sub-check."""

from __future__ import annotations

from sc_teleop.harness.paper.claims import Claim, Quantity, failing, table


def _claims() -> list[Claim]:
    c3 = Claim("C3", "Figure 3", "sc_nullspace speeds up late", quantities=[
        Quantity("early peak joint speed", 9.3547, ">= 5", True, "rad/s", 5.0),
        Quantity("late joint-speed rebound", 0.1321, ">= 2", False, "", 2.0),
        Quantity("late min of the clamp measure", 0.068532, "< 0.01", False, "", 0.01),
    ])
    c1 = Claim("C1", "Figure 1", "pinv diverges", quantities=[
        Quantity("peak joint speed", 120.0, ">= 100", True, "rad/s", 100.0)])
    return [c1, c3]


def test_failing_claim_line_names_its_failing_sub_check_and_value():
    lines = table(_claims()).splitlines()
    (c3,) = [line for line in lines if line.startswith("C3 ")]
    assert "FAILS" in c3 and "late joint-speed rebound = 0.1321 (>= 2)" in c3 and "<- fails" in c3
    assert "early peak" not in c3


def test_summary_lists_every_failing_sub_check_of_each_failing_claim():
    lines = table(_claims()).splitlines()
    assert "1 of 2 claims fail:" in lines
    (summary,) = [line for line in lines if line.strip().startswith("C3 cofactor FAILS:")]
    assert "late joint-speed rebound = 0.1321 (>= 2)" in summary
    assert "late min of the clamp measure = 0.068532 (< 0.01)" in summary
    assert "early peak" not in summary


def test_holding_claims_print_no_summary():
    c1 = _claims()[0]
    assert failing(c1) == []
    assert "claims fail" not in table([c1])
