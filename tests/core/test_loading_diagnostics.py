"""Loading schedules and the localization and stick-slip measures."""

from __future__ import annotations

import numpy as np
import pytest

from stz_core import diagnostics as dg
from stz_core.loading import LoadingHistory, Schedule, VibrationEpisode, strain_at_time, time_at_strain
from stz_core.registry import ParameterError, resolve
from stz_core.run import run


def test_strain_is_the_exact_integral_of_a_piecewise_linear_rate():
    rate = Schedule((0.0, 1.0, 3.0), (10.0, 30.0, 30.0))
    # trapezoid 0..1: 20; then 30/s for 2 s: 60; then constant 30/s
    assert strain_at_time(rate, 1.0) == pytest.approx(20.0)
    assert strain_at_time(rate, 3.0) == pytest.approx(80.0)
    assert strain_at_time(rate, 4.0) == pytest.approx(110.0)
    assert time_at_strain(rate, 80.0) == pytest.approx(3.0, rel=1e-12)
    assert time_at_strain(Schedule.constant(100.0), 0.5) == 0.005


def test_a_repeated_knot_is_a_step_in_the_rate():
    rate = Schedule((0.0, 1e-3, 1e-3, 2e-3), (100.0, 100.0, 300.0, 300.0))
    assert strain_at_time(rate, 1e-3) == pytest.approx(0.1, rel=1e-12)
    assert strain_at_time(rate, 2e-3) == pytest.approx(0.4, rel=1e-12)
    assert strain_at_time(rate, 3e-3) == pytest.approx(0.7, rel=1e-12)
    assert time_at_strain(rate, 0.4) == pytest.approx(2e-3, rel=1e-12)


def test_vibration_episode_becomes_a_trapezoid_in_time():
    h = LoadingHistory.with_episodes(
        Schedule.constant(100.0), 0.0, [VibrationEpisode(0.5, 1.5, 5e-4, 0.1)]
    )
    assert h.rho(0.004) == 0.0
    assert h.rho(0.0055) == pytest.approx(2.5e-4)  # halfway up the ramp (strain 0.55)
    assert h.rho(0.01) == pytest.approx(5e-4)
    assert h.rho(0.0145) == pytest.approx(2.5e-4)
    assert h.rho(0.02) == 0.0
    bp = np.array(h.breakpoints())
    for t in (0.005, 0.006, 0.014, 0.015):
        assert np.min(np.abs(bp - t)) < 1e-15


@pytest.mark.parametrize(
    "args",
    [(1.0, 0.5, 1e-4, 0.1), (0.5, 1.0, -1.0, 0.1), (0.5, 0.6, 1e-4, 0.1)],
)
def test_bad_episodes_are_refused(args):
    with pytest.raises(ParameterError):
        VibrationEpisode(*args)


def test_run_follows_a_rate_schedule():
    p = resolve(overrides={"n_cells": 30, "strain_end": 0.3, "output_interval": 0.01, "rho": 0.0})
    rate = Schedule((0.0, 0.002, 0.004), (50.0, 150.0, 150.0))
    r = run(p, LoadingHistory(rate, Schedule.constant(0.0)))
    # the imposed strain is integrated with the rest of the state: solver tolerance
    np.testing.assert_allclose(r["strain"], np.arange(r["strain"].size) * 0.01, rtol=1e-6, atol=1e-9)
    # elastic stage: mu = (G/p) strain whatever the rate history
    early = r["strain"] < 0.08
    np.testing.assert_allclose(r["mu"][early], 109 / 40 * r["strain"][early], rtol=1e-5, atol=1e-12)
    assert r["strain_rate"][0] == 50.0 and r["strain_rate"][-1] == 150.0


def test_localization_fraction_limits():
    L, n = 0.02, 200
    y = (np.arange(n) + 0.5) * L / n - L / 2
    assert dg.localization_fraction(y, np.ones(n), 0.1, L) == pytest.approx(0.1)
    band = np.where(np.abs(y) < 0.2e-3, 1.0, 0.0)
    assert dg.localization_fraction(y, band, 0.1, L) == pytest.approx(1.0)
    edge = np.where(y > L / 2 - 1e-3, 1.0, 0.0)  # a band at the face: window shifted inside
    assert dg.localization_fraction(y, edge, 0.1, L) == pytest.approx(1.0)
    assert dg.localization_fraction(y, np.zeros(n), 0.1, L) == 0.1


def test_band_width_of_a_gaussian_is_its_fwhm():
    L, n = 0.02, 4000
    y = (np.arange(n) + 0.5) * L / n - L / 2
    sigma = 0.5e-3
    g = np.exp(-0.5 * (y / sigma) ** 2)
    assert dg.band_width(y, g) == pytest.approx(2 * np.sqrt(2 * np.log(2)) * sigma, rel=1e-4)
    assert dg.band_width(y, np.ones(n)) == pytest.approx(L)


def test_stress_drops_on_a_sawtooth():
    e = np.linspace(0, 4.999, 5000)
    s = 1.0 + 0.1 * (e % 1.0)  # rises 0.1 per unit strain, drops at each integer
    drops = dg.stress_drops(e, s, 0.01)
    assert len(drops) == 4
    assert all(d.size == pytest.approx(0.1, abs=1e-3) for d in drops)
    d = dg.run_diagnostics(e, s, np.full(e.size, 0.5), np.full(e.size, 1e-3))
    assert d.n_drops == 4 and d.stick_slip_events == 3
    assert d.recurrence_strain == pytest.approx(1.0, abs=1e-3)
    # noise below the threshold is not an event
    g = np.random.default_rng(0)
    assert dg.stress_drops(e, 1.0 + 1e-4 * g.standard_normal(e.size), 1e-2) == []


def test_run_through_a_rate_step_integrates_each_side_with_its_own_rate():
    p = resolve(overrides={"n_cells": 24, "strain_end": 0.06, "output_interval": 0.01, "rho": 0.0})
    rate = Schedule((0.0, 1e-4, 1e-4), (100.0, 100.0, 300.0))
    r = run(p, LoadingHistory(rate, Schedule.constant(0.0)))
    # elastic: mu = (G/p) strain with strain = 0.01 at the step, then 300/s
    np.testing.assert_allclose(r["strain"], np.arange(7) * 0.01, rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(r["mu"], 109 / 40 * r["strain"], rtol=1e-5, atol=1e-12)
    assert r["time"][-1] == pytest.approx(1e-4 + 0.05 / 300.0, rel=1e-12)


def test_steady_stress_does_not_depend_on_the_rounding_of_the_strain_series():
    """The tail starts on an output point: one ulp in the strain series must not move a
    sample in or out of it (a mirrored run carries such rounding differences)."""
    from stz_core.diagnostics import run_diagnostics

    strain = np.arange(76) * 0.02
    stress = 1e6 + 1e5 * np.sin(7.0 * strain)  # distinct values, so a moved sample shows
    width = np.zeros_like(strain)
    exact = run_diagnostics(strain, stress, width, width).steady_stress
    for nudge in (np.nextafter, lambda a, b: np.nextafter(a, -b)):
        shifted = strain.copy()
        shifted[60] = nudge(shifted[60], np.inf)  # 1.2, where the last 20 % begin
        assert run_diagnostics(shifted, stress, width, width).steady_stress == exact
