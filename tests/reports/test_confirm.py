"""The confirmation table: a verdict holds only when it is the same at every setting."""

from __future__ import annotations

import re
from pathlib import Path

from stz_reports import claims, confirm

ROOT = Path(__file__).resolve().parents[2] / "reports"


def _verdicts(flip: str | None = None, label: str = "") -> list[claims.Verdict]:
    return [claims.Verdict(c.key, f"value of {c.key}", c.key != flip) for c in claims.CLAIMS]


def test_a_verdict_that_changes_with_the_grid_does_not_hold():
    events = {name: 3 for name in confirm.EVENT_RUNS}
    text = confirm.markdown(
        "p", {"200 cells": _verdicts(), "400 cells": _verdicts("D2"), "rtol 1e-09": _verdicts()},
        {"200 cells": events, "400 cells": events, "rtol 1e-09": events}, 1.0)
    assert "| D2 | PASS | FAIL | PASS | **no** |" in text
    assert "| D3 | PASS | PASS | PASS | yes |" in text
    assert f"Verdicts that hold in all three: {len(claims.CLAIMS) - 1} of {len(claims.CLAIMS)}" in text
    assert "- **D2**: 200 cells: value of D2 (PASS); 400 cells: value of D2 (FAIL)" in text
    assert "Nowhere" not in text


def test_every_verdict_holding_is_said_and_na_is_not_a_pass():
    na = [claims.Verdict(c.key, "premise absent", None) for c in claims.CLAIMS]
    events = {name: 0 for name in confirm.EVENT_RUNS}
    text = confirm.markdown("p", {"a": na, "b": na}, {"a": events, "b": events}, 1.0)
    assert "Claims passed: a 0 / " in text and "Nowhere: every verdict" in text
    assert "| D2 | N/A | N/A | yes |" in text


def test_the_committed_confirmation_covers_every_claim_at_three_settings():
    text = (ROOT / "confirmation.md").read_text()
    word = r"(?:PASS|FAIL|N/A|INDETERMINATE|UNDER-RESOLVED)"
    rows = re.findall(rf"^\| (\w+) \| {word} \| {word} \| {word} \| ", text, flags=re.M)
    assert rows == [c.key for c in claims.CLAIMS], \
        "confirmation.md is stale: rerun python -m stz_reports.confirm"
