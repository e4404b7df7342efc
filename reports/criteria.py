"""Measurable criteria: pure functions over run series and steady-state curves.

Every verdict of the claims table is computed by these functions, so that
anyone can recompute it from the CSV files the report writes.  They know
nothing about the model: they take arrays and return numbers or booleans, and
are unit-tested on synthetic series.

Thresholds are module constants, stated once and quoted by the claims table.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np

from stz_core.diagnostics import DROP_THRESHOLD, StressDrop, stress_drops
from stz_core.registry import REGISTRY

#: Final values are averaged over this last fraction of the imposed strain.
TAIL_FRACTION = 0.2
#: A run "localizes" when its localization fraction (share of plastic flow in a
#: window of width w = 0.1 L around the peak) is at least this, i.e. three
#: times the uniform-flow value w/L.
LOCALIZED = 0.3
#: A run is "delocalized" (no band) when the fraction is below this: twice the
#: uniform value, well under :data:`LOCALIZED`.
DELOCALIZED = 0.2
#: A run "localizes to some degree" (B6: "all cases exhibit strain localization to
#: different degrees", IV.C) when the fraction is at least this: 1.5 times the
#: uniform value.  Below it a run carries no band (the resolution rule, B5, B8).
SOME_BAND = 0.15
#: Stick-slip means at least this many stress drops after the first
#: (post-yield) drop, each larger than DROP_THRESHOLD of the peak stress.
MIN_EVENTS = 3
#: "The stick-slip pattern observed in Fig. 3a is periodic" (IV.B): the
#: intervals between successive events have a coefficient of variation below
#: this (0 for a strict period; a random, Poisson-like sequence gives about 1).
PERIODIC_CV = 0.5
#: "The stick-slip pattern observed in Fig. 3a is periodic" (IV.B), the band
#: "persists" and "its width remains approximately constant throughout the
#: simulation time" (IV.C): stick-slip is persistent when at least
#: :data:`MIN_EVENTS` events lie in the last :data:`PERSISTENT_FRACTION` of the
#: imposed strain, the yardstick of D8 ("the sliding becomes stable after a few
#: short-lived stick-slip cycles", IV.B: no drop in the second half = stable).
PERSISTENT_FRACTION = 0.5
#: A stick-slip result is about dynamics, so it counts only when converged: on
#: every grid of the report's convergence series from the report's own grid on,
#: and at a tighter solver tolerance, the event count differs from the main
#: run's by strictly less than this relative difference (a count exactly at the
#: limit is not converged) ...
EVENT_COUNT_TOL = 0.2
#: ... and the mean stress drop by strictly less than this one.
MEAN_DROP_TOL = 0.1
#: "Applying low intensity vibrations after the onset of stick-slip cycles has
#: very little effect on shear response ... the stick-slip pattern does not
#: change during or after the vibration episode" (IV.D).  Phase-insensitive:
#: in each window (during, after the episode) the event count within
#: max(1, this share) of the unvibrated run's in the same window ...
LITTLE_EFFECT_COUNT = 0.1
#: ... the mean stress drop within this relative difference ...
LITTLE_EFFECT_DROP = 0.05
#: ... and the window-mean stress within this one.
LITTLE_EFFECT_STRESS = 0.01
#: The event counts of :func:`little_effect` may always differ by this many
#: events: a window of about one cycle is not judged by its phase.
LITTLE_EFFECT_MIN_COUNT = 1
#: A band narrower than this many cells is not resolved by the grid (its
#: width and share of flow are set by the grid, not the model): a band claim
#: that passes on such a run is *under-resolved* there and counts as not
#: reproduced; one that fails where every band it reads is resolved is FAIL.
MIN_BAND_CELLS = 10
#: Band widths in cells are compared with :data:`MIN_BAND_CELLS` after rounding
#: to this many decimals, so that a band of exactly ten cells (whose FWHM the
#: linear interpolation at the crossings and the tail mean put at 9.9996) is ten
#: cells: resolution is a count of cells, not a last-digit comparison.
BAND_CELLS_DECIMALS = 1
#: "Modified – in terms of its amplitude and frequency" (IV.D): the mean drop
#: or the mean recurrence in the episode's window differs from the
#: unvibrated run's by more than the "very little effect" margin.
MODIFIED = LITTLE_EFFECT_DROP
#: A PASS that flips (to anything else) under a perturbation of this size of
#: the input is *indeterminate* (set by rounding, not by the model): each factor
#: is applied to one parameter at a time, the other inputs as in the main run.
#: A FAIL or N/A that flips stays what it is (it is not a pass either way).
PERTURBATIONS: tuple[tuple[str, float], ...] = (
    ("init_amplitude", 1.0 + 1e-9), ("init_amplitude", 1.0 - 1e-9),
    ("machine_stiffness", 1.0 + 1e-3), ("machine_stiffness", 1.0 - 1e-3),
)
#: The tighter relative tolerance at which every dynamic verdict is checked: a
#: tenth of the registry's default ``rtol``, which the runs themselves use.  (It
#: was 1e-8 while the default was 1e-6; with the default at 1e-8 the check must go
#: below it to check anything.)
TIGHT_RTOL = float(REGISTRY["rtol"].default) / 10.0
#: Every dynamic verdict (sections IV.B-IV.D, V) is also computed on this many
#: times the report's grid and at :data:`TIGHT_RTOL`; a verdict that differs
#: there is *unconverged* (never a pass): "a result about dynamics counts only
#: once it is converged in grid and in solver tolerance".
GRID_CHECK_FACTOR = 2
#: "At 1000/s ... the different cases yield very similar stress-slip response"
#: (IV.B): the curves, not their ends.  At every output strain the four stresses
#: lie within this share of their mean peak stress of one another.
SIMILAR_CURVES = 0.1


#: Drop lists already found, by the content of the series and the threshold: the claims
#: read the same runs' drops many times over, and finding them walks every step.
_DROPS: OrderedDict[bytes, list[StressDrop]] = OrderedDict()
#: How many drop lists are kept (each a few kB; a report reads a few hundred runs).
DROPS_KEPT = 1024


def drops(strain: np.ndarray, stress: np.ndarray, min_drop: float) -> list[StressDrop]:
    """:func:`stz_core.diagnostics.stress_drops`, remembered by the series' content (not by
    the arrays' identity, so a changed or another array never gets a stale answer)."""
    e = np.ascontiguousarray(strain, dtype=float)
    s = np.ascontiguousarray(stress, dtype=float)
    h = hashlib.blake2b(digest_size=16)
    for part in (np.array([e.size, s.size], dtype=np.int64), e, s, np.array([min_drop], dtype=float)):
        h.update(part.data)
    key = h.digest()
    if key in _DROPS:
        _DROPS.move_to_end(key)
    else:
        _DROPS[key] = stress_drops(e, s, min_drop)
        if len(_DROPS) > DROPS_KEPT:
            _DROPS.popitem(last=False)
    return list(_DROPS[key])


def tail_mean(strain: np.ndarray, values: np.ndarray, fraction: float = TAIL_FRACTION) -> float:
    """Mean of ``values`` over the last ``fraction`` of the strain range."""
    e = np.asarray(strain, dtype=float)
    v = np.asarray(values, dtype=float)
    if e.size == 0 or e.size != v.size:
        raise ValueError("tail_mean: strain and values must be equally long and not empty")
    start = e[-1] - fraction * (e[-1] - e[0])
    return float(np.mean(v[e >= start]))


def window_mean(strain: np.ndarray, values: np.ndarray, lo: float, hi: float) -> float:
    """Mean of ``values`` for ``lo <= strain <= hi`` (NaN if no sample lies there)."""
    e = np.asarray(strain, dtype=float)
    v = np.asarray(values, dtype=float)
    sel = (e >= lo) & (e <= hi)
    return float(np.mean(v[sel])) if sel.any() else float("nan")


def window_min(strain: np.ndarray, values: np.ndarray, lo: float, hi: float) -> float:
    """Smallest of ``values`` for ``lo <= strain <= hi`` (NaN if none)."""
    e = np.asarray(strain, dtype=float)
    v = np.asarray(values, dtype=float)
    sel = (e >= lo) & (e <= hi)
    return float(np.min(v[sel])) if sel.any() else float("nan")


def value_at(strain: np.ndarray, values: np.ndarray, at: float) -> float:
    """``values`` linearly interpolated at imposed strain ``at``."""
    return float(np.interp(at, np.asarray(strain, dtype=float), np.asarray(values, dtype=float)))


def softening(strain: np.ndarray, stress: np.ndarray) -> float:
    """Relative post-peak softening (peak - final) / peak, with the final stress
    the tail mean: 0 for a monotonic curve, near 1 for a complete drop."""
    s = np.asarray(stress, dtype=float)
    peak = float(np.max(s))
    if peak <= 0.0:
        return 0.0
    return (peak - tail_mean(strain, s)) / peak


def stick_slip_events(
    strain: np.ndarray,
    stress: np.ndarray,
    start: float | None = None,
    end: float | None = None,
    rel_threshold: float = DROP_THRESHOLD,
) -> list[float]:
    """Sizes of the stick-slip stress drops (same unit as ``stress``).

    Drops are those of :func:`stz_core.diagnostics.stress_drops` with the
    threshold ``rel_threshold`` times the peak stress (the core's hysteresis),
    excluding the first drop of the run (the post-yield softening, not a
    slip event).  With ``start``/``end`` only drops whose peak lies in that
    strain window are kept.
    """
    e = np.asarray(strain, dtype=float)
    s = np.asarray(stress, dtype=float)
    peak = float(np.max(np.abs(s))) if s.size else 0.0
    found = drops(e, s, rel_threshold * max(peak, 1e-300))[1:]
    lo = -np.inf if start is None else start
    hi = np.inf if end is None else end
    return [d.size for d in found if lo <= d.strain_peak <= hi]


def has_stick_slip(strain: np.ndarray, stress: np.ndarray, start: float | None = None,
                   end: float | None = None) -> bool:
    """At least :data:`MIN_EVENTS` stick-slip drops in the window."""
    return len(stick_slip_events(strain, stress, start, end)) >= MIN_EVENTS


def recurrence_cv(strain: np.ndarray, stress: np.ndarray) -> float:
    """Coefficient of variation (std / mean) of the strain intervals between
    successive stick-slip events (NaN with fewer than three events)."""
    e = np.asarray(strain, dtype=float)
    s = np.asarray(stress, dtype=float)
    peak = float(np.max(np.abs(s))) if s.size else 0.0
    found = drops(e, s, DROP_THRESHOLD * max(peak, 1e-300))[1:]
    if len(found) < 3:
        return float("nan")
    gaps = np.diff([d.strain_peak for d in found])
    return float(np.std(gaps) / np.mean(gaps))


def events_agree(reference: Sequence[float], other: Sequence[float]) -> tuple[bool, float, float]:
    """Whether two stick-slip event lists agree to :data:`EVENT_COUNT_TOL` in
    count and :data:`MEAN_DROP_TOL` in mean size, relative to ``reference``;
    returns (agree, count difference, mean-size difference), both relative."""
    n_ref, n = len(reference), len(other)
    if n_ref == 0:
        return n == 0, (0.0 if n == 0 else float("inf")), 0.0
    dn = abs(n - n_ref) / n_ref
    if n == 0:
        return False, dn, float("inf")
    m_ref = float(np.mean(reference))
    dm = abs(float(np.mean(other)) - m_ref) / m_ref
    return dn < EVENT_COUNT_TOL and dm < MEAN_DROP_TOL, dn, dm


def late_events(strain: np.ndarray, stress: np.ndarray,
                fraction: float = PERSISTENT_FRACTION) -> list[float]:
    """Stick-slip drops whose peak lies in the last ``fraction`` of the imposed
    strain (D8's "second half of the run" for the default)."""
    e = np.asarray(strain, dtype=float)
    return stick_slip_events(e, stress, start=float(e[-1]) - fraction * float(e[-1] - e[0]))


def is_persistent(strain: np.ndarray, stress: np.ndarray) -> bool:
    """At least :data:`MIN_EVENTS` stick-slip drops in the second half of the run."""
    return len(late_events(strain, stress)) >= MIN_EVENTS


def event_peaks(strain: np.ndarray, stress: np.ndarray, start: float | None = None,
                end: float | None = None) -> list[float]:
    """Strains of the peaks of the stick-slip drops (as :func:`stick_slip_events`)."""
    e = np.asarray(strain, dtype=float)
    s = np.asarray(stress, dtype=float)
    peak = float(np.max(np.abs(s))) if s.size else 0.0
    found = drops(e, s, DROP_THRESHOLD * max(peak, 1e-300))[1:]
    lo = -np.inf if start is None else start
    hi = np.inf if end is None else end
    return [float(d.strain_peak) for d in found if lo <= d.strain_peak <= hi]


def mean_recurrence(peaks: Sequence[float]) -> float:
    """Mean strain interval between successive event peaks (NaN with fewer than two)."""
    return float(np.mean(np.diff(peaks))) if len(peaks) >= 2 else float("nan")


def little_effect(reference: Sequence[float], other: Sequence[float], ref_stress: float,
                  stress: float) -> tuple[bool, str]:
    """The "very little effect" of IV.D in one strain window, phase-insensitive:
    event counts within max(:data:`LITTLE_EFFECT_MIN_COUNT`, :data:`LITTLE_EFFECT_COUNT`)
    of the reference's,
    mean drops within :data:`LITTLE_EFFECT_DROP` (compared when both windows
    have events: with one of them empty the count's tolerance of one event
    decides, so that a window of about one cycle is not judged by its phase),
    window-mean stresses within :data:`LITTLE_EFFECT_STRESS`."""
    n_ref, n = len(reference), len(other)
    ok = abs(n - n_ref) <= max(float(LITTLE_EFFECT_MIN_COUNT), LITTLE_EFFECT_COUNT * n_ref)
    parts = [f"{n} vs {n_ref} events"]
    if n_ref and n:
        dm = abs(float(np.mean(other)) / float(np.mean(reference)) - 1.0)
        parts.append(f"mean drop off {dm:.1%}")
        ok = ok and dm <= LITTLE_EFFECT_DROP
    ds = abs(stress / ref_stress - 1.0) if ref_stress else float("inf")
    parts.append(f"mean stress off {ds:.2%}")
    return ok and ds <= LITTLE_EFFECT_STRESS, ", ".join(parts)


def band_cells(band_width: float, thickness: float, n_cells: int) -> float:
    """A band width in cells of the grid."""
    return band_width / (thickness / n_cells)


def margin(value: float, threshold: float, below: bool = True) -> str:
    """``value`` against its limit, in words: "limit < 0.5" (passing means
    ``value < threshold``) or "limit >= 0.05" (``below=False``); a value that is
    not defined (NaN: e.g. a recurrence with fewer than three events) says so."""
    if not np.isfinite(value):
        return f"undefined, limit {'<' if below else '>='} {threshold:g}"
    return f"limit {'<' if below else '>='} {threshold:g}"


def band_resolved(cells: float) -> bool:
    """Whether a band of ``cells`` cells (FWHM) is resolved: at least
    :data:`MIN_BAND_CELLS` after rounding to :data:`BAND_CELLS_DECIMALS`."""
    return round(float(cells), BAND_CELLS_DECIMALS) >= MIN_BAND_CELLS


def curve_spread(stresses: Sequence[np.ndarray]) -> float:
    """Largest difference between curves on one strain grid, at any sample, as a
    share of their mean peak: max_e (max_i s_i(e) - min_i s_i(e)) / mean_i max_e s_i."""
    a = np.vstack([np.asarray(s, dtype=float) for s in stresses])
    scale = float(np.mean(np.max(a, axis=1)))
    if scale <= 0.0:
        raise ValueError("curve_spread: the curves must have positive peaks")
    return float(np.max(np.ptp(a, axis=0)) / scale)


def lasts_window(peaks: Sequence[float], lo: float, hi: float) -> bool:
    """Stick-slip lasts the strain window [lo, hi]: at least :data:`MIN_EVENTS`
    event peaks in it and at least one in its last :data:`LASTS_LATE_SHARE` (it has
    not died out by then, as stick-slip under vibration from the start does: "the
    sliding becomes stable after a few short-lived stick-slip cycles", IV.B)."""
    inside = [p for p in peaks if lo <= p <= hi]
    return len(inside) >= MIN_EVENTS and any(p >= hi - LASTS_LATE_SHARE * (hi - lo) for p in inside)


#: The share of a window, at its end, in which :func:`lasts_window` looks for an event.
LASTS_LATE_SHARE = 0.5


def relative_spread(values: Sequence[float]) -> float:
    """(max - min) / mean of positive values: 0 when they coincide."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise ValueError("relative_spread: no values")
    m = float(np.mean(v))
    if m <= 0.0:
        raise ValueError("relative_spread: values must have a positive mean")
    return float((v.max() - v.min()) / m)


def max_relative_deviation(strain: np.ndarray, a: np.ndarray, b: np.ndarray,
                           start: float = -np.inf) -> float:
    """max |a - b| / max |b| over samples with strain >= start (same strain grid)."""
    e = np.asarray(strain, dtype=float)
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if x.shape != y.shape or x.shape != e.shape:
        raise ValueError("max_relative_deviation: the series must share one strain grid")
    sel = e >= start
    scale = float(np.max(np.abs(y[sel])))
    return float(np.max(np.abs(x[sel] - y[sel])) / scale) if scale > 0 else 0.0


def is_increasing(values: Sequence[float]) -> bool:
    """Strictly increasing sequence."""
    v = np.asarray(values, dtype=float)
    return bool(np.all(np.diff(v) > 0.0))


def weakening_intervals(rates: np.ndarray, mu: np.ndarray) -> list[tuple[float, float]]:
    """Rate intervals [g1, g2] over which mu_ss strictly decreases with rate
    (the curve is sorted by rate first; consecutive decreasing steps merge)."""
    g = np.asarray(rates, dtype=float)
    m = np.asarray(mu, dtype=float)
    order = np.argsort(g)
    g, m = g[order], m[order]
    out: list[tuple[float, float]] = []
    start: int | None = None
    for i in range(1, g.size):
        if m[i] < m[i - 1]:
            if start is None:
                start = i - 1
        elif start is not None:
            out.append((float(g[start]), float(g[i - 1])))
            start = None
    if start is not None:
        out.append((float(g[start]), float(g[-1])))
    return out


def main_weakening_interval(rates: np.ndarray, mu: np.ndarray) -> tuple[float, float] | None:
    """The weakening interval with the largest relative drop of mu (or None)."""
    g = np.asarray(rates, dtype=float)
    m = np.asarray(mu, dtype=float)
    best, best_drop = None, 0.0
    for lo, hi in weakening_intervals(g, m):
        drop = float(np.interp(lo, g, m) - np.interp(hi, g, m)) / float(np.interp(lo, g, m))
        if drop > best_drop:
            best, best_drop = (lo, hi), drop
    return best


def decades_overlap(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Overlap of two rate intervals, in decades (0 when disjoint)."""
    lo = max(a[0], b[0])
    hi = min(a[1], b[1])
    return float(np.log10(hi / lo)) if hi > lo else 0.0


def log_slope(rates: np.ndarray, mu: np.ndarray, lo: float, hi: float) -> float:
    """d mu / d log10(rate) between two rates (linear interpolation in log rate)."""
    lg = np.log10(np.asarray(rates, dtype=float))
    m = np.asarray(mu, dtype=float)
    order = np.argsort(lg)
    a = float(np.interp(np.log10(lo), lg[order], m[order]))
    b = float(np.interp(np.log10(hi), lg[order], m[order]))
    return (b - a) / (np.log10(hi) - np.log10(lo))
