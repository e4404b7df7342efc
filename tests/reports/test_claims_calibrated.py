"""The calibrated preset's headline verdicts, at the grid it is meant for (the
registry's default n_cells, the scenarios' own strains), as claimed in
docs/calibration.md.

Only what the calibration achieves is asserted.  Stick-slip at 10/s and 100/s
(claims D2, D3) and the frictional band at 10/s (part of B1) are not
reproduced by any defensible setting; docs/calibration.md gives the evidence.
"""

from __future__ import annotations

import pytest

from reports import claims, criteria
from reports.runs import Evidence, full_resolution, run_jobs
from stz_core.registry import PRESETS

pytestmark = pytest.mark.slow

NEEDED = (
    "r10-frictionless-unvibrated", "r10-frictionless-vibrated", "r10-frictional-vibrated",
    "r100-frictionless-unvibrated", "r100-frictionless-vibrated",
    "r1000-frictionless-unvibrated", "r1000-frictionless-vibrated",
    "r1000-frictional-unvibrated", "r1000-frictional-vibrated",
)


@pytest.fixture(scope="module")
def evidence() -> Evidence:
    res = full_resolution()
    results = run_jobs([(n, "calibrated", {}) for n in NEEDED], workers=2)
    return Evidence("calibrated", res, dict(zip(NEEDED, results, strict=True)), {}, [])


def verdict(ev: Evidence, key: str) -> bool:
    c = next(c for c in claims.CLAIMS if c.key == key)
    return c.evaluate(ev)[1]


def test_the_calibrated_preset_changes_table_one_values_only_with_reasons() -> None:
    values = PRESETS["calibrated"]
    assert values, "the calibrated preset must differ from Table I"
    from stz_core.registry import PRESET_REASONS

    assert set(PRESET_REASONS["calibrated"]) == set(values)


def test_band_without_vibration_at_low_rate_for_frictionless_grains(evidence: Evidence) -> None:
    e = evidence.runs["r10-frictionless-unvibrated"].series
    assert criteria.tail_mean(e["strain"], e["localization_fraction"]) >= criteria.LOCALIZED


def test_no_band_with_vibration_at_low_rate(evidence: Evidence) -> None:
    assert verdict(evidence, "B2")


def test_no_stick_slip_without_friction(evidence: Evidence) -> None:
    assert verdict(evidence, "D4")


def test_no_stick_slip_at_1000_per_second(evidence: Evidence) -> None:
    assert verdict(evidence, "D5")
