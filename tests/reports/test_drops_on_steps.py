"""Stress drops are measured on the integrator's accepted steps: the event list of a
stick-slip run does not change with the output interval."""

from __future__ import annotations

import numpy as np
import pytest
from stz_reports import claims
from stz_reports import criteria as cr
from stz_reports.runs import Evidence, quick_resolution

from stz_core.run import run
from stz_core.scenarios import SCENARIOS


def _run(interval: float):
    sc = SCENARIOS["r100-frictional-unvibrated"]
    params = sc.params("calibrated", {"n_cells": 40, "strain_end": 2.0, "output_interval": interval})
    return run(params, sc.loading(params))


@pytest.fixture(scope="module")
def runs():
    return {dt: _run(dt) for dt in (0.002, 0.01, 0.05)}


def test_the_event_list_does_not_change_with_the_output_interval(runs) -> None:
    lists = {}
    for dt, r in runs.items():
        ev = Evidence("p", quick_resolution(), {"r100-frictional-unvibrated": r}, {}, [])
        e, s = claims._d(ev, "r100-frictional-unvibrated")
        assert e is r.steps["strain"]  # the step record, not the output samples
        drops = cr.stick_slip_events(e, s)
        lists[dt] = (drops, cr.event_peaks(e, s))
        assert r.diagnostics.event_sizes == drops  # the run's own diagnostics agree
    ref_sizes, ref_peaks = lists[0.002]
    assert len(ref_sizes) >= cr.MIN_EVENTS
    for dt in (0.01, 0.05):
        sizes, peaks = lists[dt]
        assert len(sizes) == len(ref_sizes)
        np.testing.assert_allclose(sizes, ref_sizes, rtol=1e-9)
        np.testing.assert_allclose(peaks, ref_peaks, rtol=1e-9)


def test_the_output_samples_would_shrink_the_drops(runs) -> None:
    """The reason for the step record: on the coarse output grid the same run's
    drops come out smaller (the samples miss the peaks and troughs)."""
    fine = runs[0.002]
    coarse = runs[0.05]
    on_steps = np.mean(cr.stick_slip_events(fine.steps["strain"], fine.steps["shear_stress"]))
    sampled = cr.stick_slip_events(coarse.series["strain"], coarse.series["shear_stress"])
    assert not sampled or np.mean(sampled) < 0.98 * on_steps
