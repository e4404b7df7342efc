"""The committed report matches the code that generates it (claims, criteria, presets, files).

Regenerate with `stz report` (and `python -m stz_reports.calibration`) when one of these fails.
"""

from __future__ import annotations

import re
from pathlib import Path

from stz_reports import claims
from stz_reports.build import REPORT_PRESETS

from stz_core.registry import PRESET_REASONS

ROOT = Path(__file__).resolve().parents[2] / "reports"


def test_committed_claims_table_has_the_current_claims_and_criteria() -> None:
    text = (ROOT / "claims.md").read_text()
    assert re.findall(r"^## (\w+) \(section ", text, flags=re.M) == [c.key for c in claims.CLAIMS]
    for c in claims.CLAIMS:
        assert f"**Criterion:** {c.criterion}" in text, f"claims.md is stale for {c.key}"
    assert "--quick" not in text.splitlines()[2], "the committed report must be the full one"


def test_committed_readme_has_the_current_preset_reasons_and_every_figure() -> None:
    text = (ROOT / "README.md").read_text()
    for reason in PRESET_REASONS["calibrated"].values():
        assert reason in text, "README.md is stale: the calibrated preset's reasons changed"
    for link in re.findall(r"\]\((figures/[^)]+)\)", text):
        assert (ROOT / link).is_file(), link
    for preset in REPORT_PRESETS:
        assert f"](figures/{preset}/fig4-compactivity.png)" in text


def test_committed_calibration_study_covers_every_claim() -> None:
    text = (ROOT / "calibration.md").read_text()
    rows = re.findall(r"^\| (\w+) \| (?: ?\**(?:PASS|FAIL|N/A|INDETERMINATE|UNDER-RESOLVED)\** \|)+$", text,
                      flags=re.M)
    assert rows == [c.key for c in claims.CLAIMS], "calibration.md is stale: rerun the study"
