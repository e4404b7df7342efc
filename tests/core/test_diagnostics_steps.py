"""Stress drops measured on a run's step record, not on its output samples."""

from __future__ import annotations

import numpy as np
import pytest

from stz_core.diagnostics import run_diagnostics


def sawtooth(e: np.ndarray, period: float = 0.1, onset: float = 0.3) -> np.ndarray:
    """Rise to 12 at ``onset``, then teeth between 9 and 10 that drop at once."""
    u = np.mod(e - onset, period) / period
    return np.where(e < onset, 12.0 * e / onset, 9.0 + u)


def test_run_diagnostics_measures_drops_on_the_steps_when_given() -> None:
    steps = np.round(np.arange(0.0, 3.0 + 5e-4, 1e-3), 9)  # the integrator's dense record
    outputs = steps[::37]  # an output grid that lands anywhere in a cycle
    s_out = sawtooth(outputs)
    flat = np.zeros_like(outputs)
    sampled = run_diagnostics(outputs, s_out, flat, flat)
    stepped = run_diagnostics(outputs, s_out, flat, flat,
                              steps={"strain": steps, "shear_stress": sawtooth(steps)})
    # every tooth drops by 1 (to rounding of the step grid): the steps see it, the samples do not
    assert stepped.stick_slip_events == 27  # teeth end at 0.4, 0.5, ..., 3.0
    assert stepped.mean_event_size == pytest.approx(1.0, abs=0.011)
    assert sampled.mean_event_size < 0.8
    assert stepped.peak_stress == sampled.peak_stress  # whole-run measures on the output samples
    # the steady stress stays the mean over the evenly spaced output samples
    assert stepped.steady_stress == sampled.steady_stress


def test_a_reversed_run_with_steps_is_the_mirror_image() -> None:
    steps = np.round(np.arange(0.0, 2.0 + 5e-4, 1e-3), 9)
    outputs = steps[::20]
    flat = np.zeros_like(outputs)
    fwd = run_diagnostics(outputs, sawtooth(outputs), flat, flat,
                          steps={"strain": steps, "shear_stress": sawtooth(steps)})
    rev = run_diagnostics(-outputs, -sawtooth(outputs), flat, flat,
                          steps={"strain": -steps, "shear_stress": -sawtooth(steps)})
    assert rev.event_sizes == pytest.approx(fwd.event_sizes)
    assert rev.peak_stress == pytest.approx(-fwd.peak_stress)
