"""The claims' criteria on synthetic series whose answers are known by construction."""

from __future__ import annotations

import numpy as np
import pytest
from stz_reports import criteria as cr


def sawtooth(n_teeth: int, drop: float = 2.0, base: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Elastic rise to a peak, a first drop, then ``n_teeth`` stick-slip cycles."""
    e = np.linspace(0.0, 1.0 + n_teeth, 200 * (n_teeth + 1) + 1)
    s = np.where(e < 1.0, 12.0 * e, base)
    for k in range(n_teeth):
        phase = e - (1.0 + k)
        tooth = (phase >= 0) & (phase < 1.0)
        s = np.where(tooth, base - drop + drop * phase / 0.9, s)
        s = np.where(tooth & (phase >= 0.9), base - drop, s)
    return e, s


def test_tail_mean_of_a_line_is_the_mid_value_of_the_tail() -> None:
    e = np.linspace(0.0, 10.0, 1001)
    assert cr.tail_mean(e, 2.0 * e) == pytest.approx(2.0 * 9.0, rel=1e-12)
    with pytest.raises(ValueError, match="equally long"):
        cr.tail_mean(e, e[:-1])


def test_softening_is_zero_for_a_monotonic_curve_and_half_for_a_drop_to_half() -> None:
    e = np.linspace(0.0, 5.0, 501)
    assert cr.softening(e, np.minimum(e, 1.0)) == pytest.approx(0.0)
    s = np.where(e < 1.0, 10.0 * e, 5.0)
    s[100] = 10.0
    assert cr.softening(e, s) == pytest.approx(0.5)


@pytest.mark.parametrize("teeth", [0, 1, 4, 7])
def test_stick_slip_events_counts_the_cycles_after_the_first_drop(teeth: int) -> None:
    e, s = sawtooth(teeth)
    sizes = cr.stick_slip_events(e, s)
    # The first drop (from the loading peak 12 to 10 or below) is not an event;
    # each tooth ends with one drop of 2.
    assert len(sizes) == teeth
    assert all(x == pytest.approx(2.0, rel=0.02) for x in sizes)
    assert cr.has_stick_slip(e, s) == (teeth >= cr.MIN_EVENTS)


def test_stick_slip_ignores_noise_below_the_threshold_and_respects_windows() -> None:
    e = np.linspace(0.0, 5.0, 2001)
    rng = np.random.default_rng(1)
    s = 10.0 + 0.001 * rng.standard_normal(e.size)  # 0.01% noise, threshold is 0.5%
    assert cr.stick_slip_events(e, s) == []
    e2, s2 = sawtooth(6)
    all_events = cr.stick_slip_events(e2, s2)
    late = cr.stick_slip_events(e2, s2, start=4.0)
    early = cr.stick_slip_events(e2, s2, end=4.0)
    assert len(late) + len(early) == len(all_events)
    assert 0 < len(late) < len(all_events)


def test_relative_spread_and_monotonicity() -> None:
    assert cr.relative_spread([2.0, 2.0, 2.0]) == 0.0
    assert cr.relative_spread([1.0, 3.0]) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        cr.relative_spread([0.0, 0.0])
    assert cr.is_increasing([1, 2, 3])
    assert not cr.is_increasing([1, 2, 2])


def test_max_relative_deviation() -> None:
    e = np.linspace(0, 1, 11)
    a = np.full(11, 10.0)
    b = a.copy()
    b[7] = 11.0
    assert cr.max_relative_deviation(e, b, a) == pytest.approx(0.1)
    assert cr.max_relative_deviation(e, b, a, start=0.75) == 0.0
    with pytest.raises(ValueError, match="one strain grid"):
        cr.max_relative_deviation(e, a[:5], a)


def rate_curve() -> tuple[np.ndarray, np.ndarray]:
    """mu rising, falling between 1e2 and 1e3/s, then rising (a hand-made Fig. 2 curve)."""
    g = np.logspace(-2, 5, 71)
    lg = np.log10(g)
    # slope +0.01 per decade, minus 0.05 per decade between 1e2 and 1e3/s
    mu = 0.3 + 0.01 * lg - 0.05 * np.clip(lg - 2.0, 0.0, 1.0)
    return g, mu


def test_weakening_interval_of_a_hand_made_curve() -> None:
    g, mu = rate_curve()
    iv = cr.main_weakening_interval(g, mu)
    assert iv is not None
    assert iv[0] == pytest.approx(1e2, rel=1e-9)
    assert iv[1] == pytest.approx(1e3, rel=1e-9)
    assert cr.decades_overlap(iv, (1e2, 4e3)) == pytest.approx(1.0)
    assert cr.decades_overlap((1.0, 10.0), (1e2, 4e3)) == 0.0
    assert cr.main_weakening_interval(g, 0.3 + 0.01 * np.log10(g)) is None


def test_log_slope_of_a_log_linear_curve() -> None:
    g = np.logspace(0, 4, 41)
    assert cr.log_slope(g, 0.2 + 0.03 * np.log10(g), 10.0, 1000.0) == pytest.approx(0.03)


def test_window_helpers() -> None:
    e = np.linspace(0, 4, 401)
    v = e**2
    assert cr.window_min(e, v, 1.0, 2.0) == pytest.approx(1.0)
    assert cr.window_mean(e, np.ones_like(e), 1.0, 2.0) == 1.0
    assert np.isnan(cr.window_min(e, v, 5.0, 6.0))
    assert cr.value_at(e, v, 1.5) == pytest.approx(2.25, abs=1e-3)


def test_recurrence_cv_is_zero_for_a_strict_period_and_nan_for_too_few_events() -> None:
    e, s = sawtooth(6)
    assert cr.recurrence_cv(e, s) == pytest.approx(0.0, abs=0.02)
    e2, s2 = sawtooth(2)
    assert np.isnan(cr.recurrence_cv(e2, s2))


def test_events_agree_within_the_count_and_size_tolerances() -> None:
    ref = [1.0] * 25
    assert cr.events_agree(ref, [1.0] * 27)[0]  # 8% more events, same size
    assert not cr.events_agree(ref, [1.0] * 31)[0]  # 24% more
    assert not cr.events_agree(ref, [1.15] * 25)[0]  # mean drop 15% larger
    ok, dn, dm = cr.events_agree(ref, [1.05] * 22)
    assert ok and dn == pytest.approx(0.12) and dm == pytest.approx(0.05)
    assert not cr.events_agree(ref, [])[0]


def test_a_limit_is_stated_in_words_and_an_undefined_value_says_so() -> None:
    assert cr.margin(0.26, 0.3) == "limit < 0.3"
    assert cr.margin(0.2, 0.05, below=False) == "limit >= 0.05"
    assert cr.margin(float("nan"), 0.5) == "undefined, limit < 0.5"


def test_a_top_hat_band_of_exactly_ten_cells_is_resolved() -> None:
    """The FWHM of a top-hat of ten cells, measured as the diagnostics measure it,
    is ten cells (up to the interpolation's last digits), and ten cells resolve."""
    from stz_core.diagnostics import band_width

    n, L = 200, 0.01
    y = (np.arange(n) + 0.5) * L / n - 0.5 * L
    for k in (9, 10, 11):
        g = np.zeros(n)
        g[95:95 + k] = 3.0
        cells = cr.band_cells(band_width(y, g), L, n)
        assert cells == pytest.approx(k, abs=1e-6)
        assert cr.band_resolved(cells) is (k >= cr.MIN_BAND_CELLS)
    assert cr.band_resolved(9.9996) and cr.band_resolved(9.96)
    assert not cr.band_resolved(9.94) and not cr.band_resolved(6.0)


def test_curve_spread_reads_the_whole_curves_not_their_ends() -> None:
    e = np.linspace(0.0, 7.0, 701)
    a = np.minimum(12 * e, 10.0)
    b = np.where((e > 1.0) & (e < 2.0), 12.0, a)  # same end, 2 higher on the way
    assert cr.curve_spread([a, a, a]) == 0.0
    assert cr.curve_spread([a, b]) == pytest.approx(2.0 / 11.0)
    assert cr.tail_mean(e, a) == cr.tail_mean(e, b)  # the ends alone cannot tell them apart
    with pytest.raises(ValueError, match="positive peaks"):
        cr.curve_spread([np.zeros(3), np.zeros(3)])


def test_stick_slip_lasts_a_window_only_with_an_event_in_its_second_half() -> None:
    assert cr.lasts_window([0.6, 0.8, 1.1], 0.5, 1.5)
    assert not cr.lasts_window([0.55, 0.7, 0.95], 0.5, 1.5)  # died out by the middle
    assert not cr.lasts_window([0.6, 1.2], 0.5, 1.5)  # fewer than three events
    assert not cr.lasts_window([0.1, 0.2, 1.6, 1.7], 0.5, 1.5)  # none inside


def test_remembered_drops_are_the_core_s_and_follow_the_content_not_the_array() -> None:
    """The claims' drop lists are remembered; each is what the core finds on the series
    as it is now: the same array changed in place, or another threshold, is found anew."""
    from stz_reports.criteria import drops

    from stz_core.diagnostics import stress_drops

    rng = np.random.default_rng(7)
    e = np.linspace(0.0, 3.0, 3001)
    s = 20.0 + 2.0 * ((e / 0.1) % 1.0) + 0.01 * rng.standard_normal(e.size)
    assert drops(e, s, 0.5) == stress_drops(e, s, 0.5) and len(drops(e, s, 0.5)) >= 25
    assert drops(e, s, 0.5) == stress_drops(e, s, 0.5)  # remembered, the same answer
    s[e > 1.5] = 21.0  # no drops after strain 1.5, same array object
    assert drops(e, s, 0.5) == stress_drops(e, s, 0.5)
    assert max(d.strain_peak for d in drops(e, s, 0.5)) < 1.51
    assert drops(e, s, 5.0) == stress_drops(e, s, 5.0) == []
