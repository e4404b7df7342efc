"""The calibrated preset's headline verdicts at the grid it is meant for (the
registry's default n_cells, the scenarios' own strains), as claimed in
docs/calibration.md: periodic stick-slip with friction at 10/s and 100/s,
none at 1000/s, none without friction, none left under vibration from the
start at 100/s (claim D8), and post-peak softening without friction at 10/s.

The grid- and tolerance-convergence of the stick-slip counts is checked by the
report (claims D2, D3 with their 400-cell and tight-tolerance runs) and by
reports/confirm.py (every claim at 400 cells and at a tenth of the tolerance), not here.
"""

from __future__ import annotations

import pytest

from reports import claims
from reports import criteria as cr
from reports.runs import Evidence, full_resolution, run_jobs
from stz_core.registry import PRESET_REASONS, PRESETS

pytestmark = pytest.mark.slow

NEEDED = (
    "r10-frictional-unvibrated", "r100-frictional-unvibrated", "r1000-frictional-unvibrated",
    "r10-frictionless-unvibrated", "r100-frictionless-unvibrated", "r100-frictional-vibrated",
)


@pytest.fixture(scope="module")
def evidence() -> Evidence:
    res = full_resolution()
    results = run_jobs([(n, "calibrated", {}) for n in NEEDED], workers=2)
    return Evidence("calibrated", res, dict(zip(NEEDED, results, strict=True)), {}, [])


def verdict(ev: Evidence, key: str) -> bool | None:
    c = next(c for c in claims.CLAIMS if c.key == key)
    try:
        return c.evaluate(ev)[1]
    except claims.PremiseAbsentError:
        return None


def series(ev: Evidence, name: str):
    r = ev.runs[name]
    return r.series["strain"], r.series["shear_stress"]


def test_the_calibrated_preset_changes_table_one_values_only_with_reasons() -> None:
    values = PRESETS["calibrated"]
    assert values, "the calibrated preset must differ from Table I"
    assert set(PRESET_REASONS["calibrated"]) == set(values)


@pytest.mark.parametrize("key", ["D2", "D3"])
def test_periodic_stick_slip_with_friction_at_10_and_100_per_second(evidence: Evidence, key: str) -> None:
    assert verdict(evidence, key) is True


def test_no_stick_slip_at_1000_per_second_nor_without_friction(evidence: Evidence) -> None:
    for name in ("r1000-frictional-unvibrated", "r10-frictionless-unvibrated",
                 "r100-frictionless-unvibrated"):
        assert len(cr.stick_slip_events(*series(evidence, name))) < cr.MIN_EVENTS, name


def test_vibration_from_the_start_leaves_no_stick_slip_at_100_per_second(evidence: Evidence) -> None:
    # claim D8: none in the second half of the vibrated run, against many without vibration
    e, s = series(evidence, "r100-frictional-vibrated")
    eu, su = series(evidence, "r100-frictional-unvibrated")
    late_unvibrated = len(cr.stick_slip_events(eu, su, start=0.5 * float(eu[-1])))
    assert late_unvibrated >= 20
    assert verdict(evidence, "D8") is True
    assert cr.stick_slip_events(e, s, start=0.5 * float(e[-1])) == []


def test_post_peak_softening_of_the_frictionless_layer_at_10_per_second(evidence: Evidence) -> None:
    assert cr.softening(*series(evidence, "r10-frictionless-unvibrated")) >= 0.05
