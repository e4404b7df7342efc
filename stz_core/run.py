"""One run of the layer through a loading history: the engine, with no I/O.

The run integrates one implicit solve per smooth piece of the loading history
(pieces end at the schedules' knots) and samples the outputs by the solver's
dense output at equal intervals of imposed strain.
"""

from __future__ import annotations

import itertools
import time as _time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from .diagnostics import RunDiagnostics, run_diagnostics
from .layer import GougeLayer, LayerState, WorkCounters
from .loading import LoadingHistory, time_at_strain
from .registry import resolve

Progress = Callable[[float], None]

#: Series every run returns, one value per output step (SI units).
SERIES = (
    "time", "strain", "shear_stress", "mu", "slip", "localization_fraction", "band_width",
    "chi_max", "chi_mean", "mean_plastic_strain_rate", "strain_rate", "rho",
)


@dataclass
class RunResult:
    """Outputs of a run: series, fields and whole-run diagnostics."""

    params: dict[str, float | int | str]
    y: np.ndarray
    series: dict[str, np.ndarray]
    chi: np.ndarray
    plastic_strain_rate: np.ndarray
    diagnostics: RunDiagnostics
    counters: WorkCounters
    wall_time: float
    final_state: LayerState = field(repr=False)
    loading: LoadingHistory | None = field(default=None, repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.series[name]


def output_times(loading: LoadingHistory, strain_end: float, interval: float) -> np.ndarray:
    """Times of the outputs: every ``interval`` of accumulated imposed strain (the integral of
    |strain rate|, docs/model.md "Reversed shear"), from 0 to ``strain_end``."""
    n = int(np.floor(strain_end / interval + 1e-9))
    strains = np.arange(n + 1) * interval
    if strains[-1] < strain_end * (1 - 1e-12):
        strains = np.append(strains, strain_end)
    return np.array([time_at_strain(loading.strain_rate, e) for e in strains])


def run(
    params: Mapping[str, object] | None = None,
    loading: LoadingHistory | None = None,
    progress: Progress | None = None,
) -> RunResult:
    """Run the layer from its initial state to ``strain_end``.

    ``params`` are resolved against the registry; ``loading`` defaults to the
    constant ``strain_rate`` and ``rho`` of the parameters.  ``progress`` is
    called with the completed fraction; an exception it raises stops the run.
    """
    t_start = _time.perf_counter()
    p = resolve(base=params) if params is not None else resolve()
    layer = GougeLayer(p)
    if loading is None:
        loading = LoadingHistory.constant(float(p["strain_rate"]), float(p["rho"]))
    t_out = output_times(loading, float(p["strain_end"]), float(p["output_interval"]))
    t_end = float(t_out[-1])
    cuts = [0.0] + [b for b in loading.breakpoints() if 0.0 < b < t_end] + [t_end]
    state = layer.get_state()
    y = state.y
    hint = state.next_step
    samples = np.empty((t_out.size, y.size))
    samples[0] = y
    on_step = None
    if progress is not None:
        last = [0.0]

        def on_step(t: float) -> None:
            frac = t / t_end
            if frac - last[0] >= 0.005:
                last[0] = frac
                progress(frac)

    for a, b in itertools.pairwise(cuts):
        if b <= a:
            continue
        sel = np.nonzero((t_out > a) & (t_out <= b))[0]
        chunk = t_out[sel]
        y, hint, got = layer.integrate(y, a, b, loading.piece(a, b), hint, chunk, on_step)
        if got is not None and sel.size:
            samples[sel] = got
    if progress is not None:
        progress(1.0)
    g_in = np.array([loading.strain_rate(t) for t in t_out])
    r_in = np.array([loading.rho(t) for t in t_out])
    outs = [layer.outputs_of(t, s, r, g) for t, s, r, g in zip(t_out, samples, r_in, g_in, strict=True)]
    series = {name: np.array([getattr(o, name) for o in outs]) for name in SERIES[:10]}
    series["strain_rate"] = g_in
    series["rho"] = r_in
    chi = np.array([o.chi for o in outs])
    gpl = np.array([o.plastic_strain_rate for o in outs])
    diag = run_diagnostics(
        series["strain"], series["shear_stress"], series["localization_fraction"], series["band_width"]
    )
    final = LayerState(t_end, y, hint, float(g_in[-1]), float(r_in[-1]))
    return RunResult(
        params=p, y=layer.grid.y, series=series, chi=chi, plastic_strain_rate=gpl,
        diagnostics=diag, counters=layer.counters, wall_time=_time.perf_counter() - t_start,
        final_state=final, loading=loading,
    )
