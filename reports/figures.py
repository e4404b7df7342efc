"""The report's figures, each written as PNG and SVG with the plotted data as CSV.

Every figure function takes one preset's :class:`stz_reports.runs.Evidence` and a
folder, draws with :mod:`stz_core.plotting` (one style, deterministic
metadata), writes ``NAME.png``, ``NAME.svg`` and ``NAME.csv`` (exactly the
numbers drawn) and returns a :class:`FigureInfo` with the caption.

The files are a function of the code and its inputs only: every drawn number
is first rounded to :data:`DIGITS` significant digits (:data:`MAP_DIGITS` for
the compactivity maps), so that the CSV holds exactly what is drawn and a
difference in the last bits of a result (another processor's rounding) changes
neither; series windows and the band's cell are chosen from the parameters or
from rounded values, never from a computed quantity compared with a threshold.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from stz_core import plotting
from stz_core.scenarios import IV_DURATIONS, IV_INTENSITIES, IV_START_STRAIN, STEADY_PRESSURE
from stz_core.steady import CASES, as_rows

from .runs import CONVERGENCE, IV, RATES, Evidence

FORMATS = ("png", "svg")
#: Compactivity maps are drawn (and stored) on at most this many strain rows
#: and y columns, to keep the report a few MB.
MAP_ROWS = 101
MAP_COLUMNS = 80
#: Significant digits of the drawn and tabulated numbers: stresses to 1 kPa at
#: tens of MPa, strains and fractions to 1e-4 or finer (the solver's relative
#: tolerance is 1e-8, so more digits would print rounding, not physics).
DIGITS = 5
#: Significant digits of the compactivity maps (chi is O(0.1-1): 1e-4).
MAP_DIGITS = 4


@dataclass(frozen=True)
class FigureInfo:
    """A written figure: its base name (files NAME.png/.svg/.csv) and caption."""

    name: str
    title: str
    caption: str


def rounded(values: object, digits: int = DIGITS) -> np.ndarray:
    """``values`` rounded to ``digits`` significant digits, as the CSV prints them
    (the figures draw these, so the CSV is exactly what is drawn)."""
    a = np.asarray(values, dtype=float)
    spec = f".{digits}g"
    return np.array([float(format(v, spec)) for v in a.ravel()]).reshape(a.shape)


def write_table(path: Path, header: Sequence[str], rows: Sequence[Sequence[object]],
                digits: int = DIGITS) -> None:
    """CSV with floats to ``digits`` significant digits (compact and reproducible)."""
    spec = f".{digits}g"
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            w.writerow([format(float(v), spec) if isinstance(v, float | np.floating) else v for v in r])


def _save(fig, folder: Path, name: str) -> None:
    for fmt in FORMATS:
        plotting.save(fig, folder / f"{name}.{fmt}")


def _grid_text(ev: Evidence) -> str:
    r = next(iter(ev.runs.values()))
    return (f"preset `{ev.preset}`, {int(r.params['n_cells'])} cells across L = "
            f"{float(r.params['thickness']) * 100:g} cm")


def _preset_title(ev: Evidence) -> str:
    r = next(iter(ev.runs.values()))
    return f"preset {ev.preset}, {int(r.params['n_cells'])} cells"


def _interval(ev: Evidence) -> float:
    return float(next(iter(ev.runs.values())).params["output_interval"])


def _label(case: str) -> str:
    return case.replace("-", ", ")


def steady(ev: Evidence, folder: Path) -> FigureInfo:
    """Fig. 2: homogeneous steady chi and mu against strain rate, four cases."""
    rows = [{**r, "chi": float(rounded(r["chi"])), "mu": float(rounded(r["mu"]))}
            for r in as_rows(ev.steady)]
    plotting.steady_figure([folder / f"fig2-steady.{fmt}" for fmt in FORMATS], rows,
                           f"steady states, preset {ev.preset}")
    write_table(folder / "fig2-steady.csv", ["case", "strain_rate", "chi", "mu"],
                [[r["case"], r["strain_rate"], r["chi"], r["mu"]] for r in rows])
    g = [float(r["strain_rate"]) for r in rows]
    return FigureInfo("fig2-steady", "Fig. 2: steady states",
                      f"Homogeneous steady compactivity chi_ss and stress ratio mu_ss against imposed "
                      f"strain rate ({min(g):g} to {max(g):g}/s), p = {STEADY_PRESSURE / 1e6:g} MPa, "
                      f"preset `{ev.preset}`, four cases (friction xi0 = 0 or the preset's value, "
                      f"vibration rho = 0 or the preset's value), each its own marker (open markers "
                      f"where cases coincide); every root is shown.")


def _fig3_grid(ev: Evidence, series: str,
               scale: float = 1.0) -> tuple[np.ndarray, list[str], list[np.ndarray]]:
    names = [f"r{rate}-{case}" for rate in RATES for case in CASES]
    strain = rounded(ev.runs[names[0]].series["strain"])
    return strain, names, [rounded(ev.runs[n].series[series] / scale) for n in names]


def _rate_panels(strain, names, cols, ylabel: str, ylim: tuple[float, float] | None = None,
                 reference: float | None = None, title: str = ""):
    """One panel per rate (10, 100, 1000/s), the four cases in each; ``reference``:
    the uniform-flow value of the localization fraction, drawn in every panel;
    ``title``: the figure's (it names the preset)."""
    fig = plotting.new_figure(10.0, 3.6)
    if title:
        fig.suptitle(title, fontsize=9)
    axes = fig.subplots(1, 3, sharey=True)
    for ax, rate in zip(axes, RATES, strict=True):
        for n, c in zip(names, cols, strict=True):
            if n.startswith(f"r{rate}-"):
                case = n.split("-", 1)[1]
                ax.plot(strain, c, label=_label(case), **plotting.case_line(case))
        if reference is not None:
            plotting.localization_reference(ax, reference)
        ax.set_title(f"{rate}/s")
        ax.set_xlabel("imposed shear strain")
        if ylim is not None:
            ax.set_ylim(*ylim)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=7)
    return fig


def stress_strain(ev: Evidence, folder: Path) -> FigureInfo:
    """Fig. 3: stress against strain at 10, 100, 1000/s, four cases each."""
    strain, names, cols = _fig3_grid(ev, "shear_stress", 1e6)
    fig = _rate_panels(strain, names, cols, "shear stress (MPa)",
                       title=f"stress-strain, {_preset_title(ev)} (output samples every "
                             f"{_interval(ev):g} of strain)")
    _save(fig, folder, "fig3-stress-strain")
    write_table(folder / "fig3-stress-strain.csv", ["strain", *[f"{n}_MPa" for n in names]],
                np.column_stack([strain, *cols]).tolist())
    return FigureInfo("fig3-stress-strain", "Fig. 3: stress-strain",
                      f"Shear stress against imposed strain at 10, 100 and 1000/s, p = 40 MPa "
                      f"(Table I), four cases each; {_grid_text(ev)}, to strain {strain[-1]:g}; drawn "
                      f"at the output samples (every {_interval(ev):g} of strain), which may cut a "
                      f"stick-slip drop's peak or trough: the drops of the claims and of the "
                      f"stick-slip figure are measured on the integrator's steps.")


def localization(ev: Evidence, folder: Path) -> FigureInfo:
    """Localization fraction against strain for the twelve runs, with its
    uniform-flow value (the window ``band_window``) as a reference line."""
    strain, names, cols = _fig3_grid(ev, "localization_fraction")
    w = float(next(iter(ev.runs.values())).params["band_window"])
    fig = _rate_panels(strain, names, cols, "localization fraction", (0.0, 1.05), reference=w,
                       title=f"localization fraction, {_preset_title(ev)}: "
                             f"{plotting.localization_definition(w)}")
    _save(fig, folder, "localization")
    write_table(folder / "localization.csv", ["strain", *names], np.column_stack([strain, *cols]).tolist())
    return FigureInfo("localization", "Localization fraction",
                      f"Share of the plastic flow carried by a window of width {w:g} L centred on the "
                      f"peak of the plastic strain rate (dashed: uniform flow, {w:g}), for the twelve "
                      f"runs of Fig. 3; {_grid_text(ev)}. Sampled at the outputs, every "
                      f"{_interval(ev):g} of strain: in a stick-slip run (frictional, unvibrated, 10 "
                      f"and 100/s) the fraction rises in each slip and falls in each stick phase, so "
                      f"the samples catch the cycles at scattered phases and the trace's scatter is "
                      f"the cycle sampled, not noise; the claims read tail means over many cycles.")


def _blocks(n: int, limit: int) -> list[np.ndarray]:
    """At most ``limit`` consecutive blocks of indices covering ``range(n)`` (the
    first and last index each in a block): the rows and columns a map draws, each
    the mean of its block, so that a cycle faster than a block is averaged rather
    than aliased into stripes by picking every k-th sample."""
    size = max(1, int(np.ceil(n / limit)))
    return [np.arange(i, min(i + size, n)) for i in range(0, n, size)]


def _block_means(a: np.ndarray, rows: list[np.ndarray], cols: list[np.ndarray]) -> np.ndarray:
    """``a`` averaged over each (row block, column block)."""
    by_row = np.vstack([a[r].mean(axis=0) for r in rows])
    return np.column_stack([by_row[:, c].mean(axis=1) for c in cols])


#: The compactivity maps' colour scale runs between multiples of this step (so
#: that its ends do not follow the last bits of the extreme values).
MAP_SCALE_STEP = 0.01


def _maps(ev: Evidence, folder: Path, name: str, layout: list[list[str]], titles: list[list[str]],
          title: str) -> None:
    runs = [[ev.runs[n] for n in row] for row in layout]
    flat = [r for row in runs for r in row]
    lo = np.floor(min(float(r.chi.min()) for r in flat) / MAP_SCALE_STEP) * MAP_SCALE_STEP
    hi = np.ceil(max(float(r.chi.max()) for r in flat) / MAP_SCALE_STEP) * MAP_SCALE_STEP
    lo, hi = round(lo, 6), round(hi, 6)
    nrow, ncol = len(layout), len(layout[0])
    fig = plotting.new_figure(3.0 * ncol + 0.8, 2.3 * nrow)
    axes = np.atleast_2d(fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False))
    table: list[list[object]] = []
    mesh = None
    for i in range(nrow):
        for j in range(ncol):
            r = runs[i][j]
            L = float(r.params["thickness"])
            rows = _blocks(r.chi.shape[0], MAP_ROWS)
            cols = _blocks(r.chi.shape[1], MAP_COLUMNS)
            strain = rounded([float(np.mean(r.series["strain"][b])) for b in rows])
            yl = rounded([float(np.mean(r.y[b])) / L for b in cols])
            chi = rounded(_block_means(r.chi, rows, cols), MAP_DIGITS)  # drawn as stored
            ax = axes[i, j]
            mesh = ax.pcolormesh(yl, strain, chi, shading="nearest", cmap="viridis",
                                 vmin=lo, vmax=hi, rasterized=True)
            ax.grid(False)
            ax.set_title(titles[i][j], fontsize=8)
            if i == nrow - 1:
                ax.set_xlabel("y / L")
            if j == 0:
                ax.set_ylabel("imposed strain")
            for k, e in enumerate(strain):
                table.append([layout[i][j], e, *chi[k]])
            header_y = yl
    fig.colorbar(mesh, ax=axes, label="compactivity chi", shrink=0.8)
    fig.suptitle(title, fontsize=9)
    _save(fig, folder, name)
    write_table(folder / f"{name}.csv", ["scenario", "strain", *[f"y/L={v:.4f}" for v in header_y]], table,
                digits=MAP_DIGITS)


def _map_note(ev: Evidence, names: Sequence[str]) -> str:
    """How a map's cells are drawn, and which of its runs cycle more slowly than a drawn row."""
    from . import criteria as cr
    from .runs import drop_series

    r = next(iter(ev.runs.values()))
    rows = -(-r.chi.shape[0] // MAP_ROWS)
    cols = -(-r.chi.shape[1] // MAP_COLUMNS)
    span = float(rounded(rows * _interval(ev)))
    slow = []
    for name in names:
        peaks = cr.event_peaks(*drop_series(ev.runs[name]))
        recurrence = float(rounded(cr.mean_recurrence(peaks), 2)) if len(peaks) >= 3 else 0.0
        if recurrence > span:  # compared rounded, as the caption prints it
            slow.append(f"{name} ({recurrence:g})")
    text = (f"Each drawn cell is the mean of {rows} output samples (every {_interval(ev):g} of strain) "
            f"by {cols} grid cells, so that stick-slip cycles shorter than a drawn row ({span:g} of "
            f"strain) are averaged, not aliased into stripes.")
    if slow:
        panels = "that panel" if len(slow) == 1 else "those panels"
        text += (f" The cycles of {', '.join(slow)} (mean recurrence on the integrator's steps, in "
                 f"strain) are longer than a row: the rows catch them at different phases, so the "
                 f"horizontal stripes in {panels} are the stick-slip cycles, not structure of the band.")
    return text


def compactivity(ev: Evidence, folder: Path) -> FigureInfo:
    """Fig. 4: the twelve compactivity maps (rows: cases, columns: rates)."""
    layout = [[f"r{rate}-{case}" for rate in RATES] for case in CASES]
    titles = [[f"{rate}/s, {_label(case)}" for rate in RATES] for case in CASES]
    _maps(ev, folder, "fig4-compactivity", layout, titles, f"compactivity, {_preset_title(ev)}")
    names = [n for row in layout for n in row]
    return FigureInfo("fig4-compactivity", "Fig. 4: compactivity maps",
                      f"Compactivity chi over y / L (horizontal) and imposed strain (vertical); columns "
                      f"10, 100, 1000/s, rows frictionless unvibrated, frictionless vibrated, frictional "
                      f"unvibrated, frictional vibrated; {_grid_text(ev)}; one colour scale for all "
                      f"panels. {_map_note(ev, names)}")


def _iv_layout() -> tuple[list[list[str]], list[list[str]]]:
    levels, durations = list(IV_INTENSITIES), list(IV_DURATIONS)
    layout = [[f"iv-{lv}-{d}" for lv in levels] for d in durations]
    titles = [[f"rho* {IV_INTENSITIES[lv]:g}, {d}" for lv in levels] for d in durations]
    return layout, titles


def iv_stress_strain(ev: Evidence, folder: Path) -> FigureInfo:
    """Fig. 5: intermittent vibration stress-strain, one panel per run (rows:
    episode durations, columns: intensities), each over the unvibrated layer,
    with the episode shaded, so that no curve hides another."""
    ref = ev.runs["r100-frictional-unvibrated"]
    strain = rounded(ev.runs[IV[0]].series["strain"])
    n = strain.size
    ref_stress = rounded(ref.series["shear_stress"][:n] / 1e6)
    levels, durations = list(IV_INTENSITIES), list(IV_DURATIONS)
    fig = plotting.new_figure(10.0, 7.0)
    axes = fig.subplots(len(durations), len(levels), sharex=True, sharey=True, squeeze=False)
    header, cols = ["strain", "reference_MPa"], [strain, ref_stress]
    for i, d in enumerate(durations):
        dur = IV_DURATIONS[d]
        for j, level in enumerate(levels):
            ax = axes[i, j]
            s = rounded(ev.runs[f"iv-{level}-{d}"].series["shear_stress"] / 1e6)
            ax.axvspan(IV_START_STRAIN, IV_START_STRAIN + dur, color="#fdd0a2", alpha=0.6, lw=0,
                       label=f"episode ({IV_START_STRAIN:g}-{IV_START_STRAIN + dur:g})")
            ax.plot(strain, ref_stress, color="0.6", lw=0.8, label="no vibration")
            ax.plot(strain, s, color="#08306b", lw=1.0, label="with the episode")
            ax.set_title(f"rho* = {IV_INTENSITIES[level]:g}, {d} episode", fontsize=8)
            header.append(f"iv-{level}-{d}_MPa")
            cols.append(s)
            if i == len(durations) - 1:
                ax.set_xlabel("imposed shear strain")
            if j == 0:
                ax.set_ylabel("shear stress (MPa)")
        axes[i, 0].legend(fontsize=6.5, loc="lower right")
    fig.suptitle(f"intermittent vibrations at 100/s, {_preset_title(ev)} (output samples every "
                 f"{_interval(ev):g} of strain)", fontsize=9)
    _save(fig, folder, "fig5-iv-stress-strain")
    write_table(folder / "fig5-iv-stress-strain.csv", header, np.column_stack(cols).tolist())
    return FigureInfo("fig5-iv-stress-strain", "Fig. 5: intermittent vibrations, stress-strain",
                      f"Frictional layer at 100/s, unvibrated except for one episode from strain "
                      f"{IV_START_STRAIN:g} (rows: short, medium, long: "
                      f"{', '.join(f'{v:g}' for v in IV_DURATIONS.values())} in strain, linear ramps, "
                      f"shaded) at rho* = {', '.join(f'{v:g}' for v in IV_INTENSITIES.values())} "
                      f"(columns); grey: the same layer without vibration; {_grid_text(ev)}; drawn at "
                      f"the output samples (every {_interval(ev):g} of strain).")


def iv_compactivity(ev: Evidence, folder: Path) -> FigureInfo:
    """Fig. 6: compactivity maps of the nine intermittent-vibration runs."""
    layout, titles = _iv_layout()
    _maps(ev, folder, "fig6-iv-compactivity", layout, titles,
          f"intermittent vibrations at 100/s, compactivity, {_preset_title(ev)}")
    return FigureInfo("fig6-iv-compactivity", "Fig. 6: intermittent vibrations, compactivity",
                      f"Compactivity maps of the nine runs of Fig. 5: columns rho* = "
                      f"{', '.join(f'{v:g}' for v in IV_INTENSITIES.values())}, rows short, medium, long "
                      f"episodes; {_grid_text(ev)}. {_map_note(ev, [n for row in layout for n in row])}")


def convergence(ev: Evidence, folder: Path) -> FigureInfo:
    """Grid convergence: stress and localization at N/2, N and 2N cells."""
    cells = ev.resolution.convergence_cells
    fig = plotting.new_figure(9.0, 6.0)
    axes = fig.subplots(2, len(CONVERGENCE), squeeze=False)
    header, cols = ["strain"], []
    strain = None
    for j, name in enumerate(CONVERGENCE):
        for k, n in enumerate(cells):
            r = ev.convergence[(name, n)]
            strain = rounded(r.series["strain"]) if strain is None else strain
            m = min(strain.size, r.series["strain"].size)
            s = rounded(r.series["shear_stress"][:m] / 1e6)
            lf = rounded(r.series["localization_fraction"][:m])
            tone = ["#9ecae1", "#3182bd", "#08306b"][k]
            axes[0, j].plot(strain[:m], s, color=tone, label=f"{n} cells")
            axes[1, j].plot(strain[:m], lf, color=tone, label=f"{n} cells")
            header += [f"{name}_N{n}_stress_MPa", f"{name}_N{n}_localization"]
            cols += [s, lf]
        axes[0, j].set_title(name)
        axes[0, j].set_ylabel("shear stress (MPa)")
        axes[1, j].set_ylabel("localization fraction")
        axes[1, j].set_xlabel("imposed shear strain")
        axes[1, j].set_ylim(0.0, 1.05)
        axes[0, j].legend(fontsize=7)
    m = min(c.size for c in cols)
    _save(fig, folder, "convergence")
    table = np.column_stack([strain[:m], *[c[:m] for c in cols]]).tolist()
    write_table(folder / "convergence.csv", header, table)
    return FigureInfo("convergence", "Grid convergence",
                      f"Stress and localization fraction of {', '.join(CONVERGENCE)} on {cells[0]}, "
                      f"{cells[1]} and {cells[2]} cells, preset `{ev.preset}`.")


#: The runs of the stick-slip figure: the paper's two (Figs. 3a, 3b, 4c, 4g).
STICK_SLIP_RUNS = ("r10-frictional-unvibrated", "r100-frictional-unvibrated")
#: Strain window of the stick-slip figure's upper panels (the last of the run).
STICK_SLIP_WINDOW = 1.5


def window_start(params: dict, n_samples: int, window: float) -> int:
    """Index of the first output of the last ``window`` of imposed strain.

    Counted in outputs from the end, from the parameters (``output_interval``),
    not by comparing computed strains with a threshold: the outputs are at whole
    multiples of the interval, so the window holds ``round(window / interval)``
    intervals whatever the last bits of the computed strains."""
    steps = round(window / float(params["output_interval"]))
    return max(0, n_samples - 1 - steps)


#: Smallest ranges of the stick-slip figure's stress (MPa) and chi axes, so that a
#: flat series is drawn flat rather than magnified to its last printed digit.
STICK_SLIP_MIN_SPAN = {"stress": 1.0, "chi": 0.01}


def _min_span(ax, values: np.ndarray, span: float) -> None:
    """Limits of ``ax``'s y axis: the data's range, widened about its middle to ``span``."""
    lo, hi = float(np.min(values)), float(np.max(values))
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * span, mid + 0.5 * span
    pad = 0.05 * (hi - lo)
    ax.set_ylim(lo - pad, hi + pad)
    ax.ticklabel_format(axis="y", useOffset=False)


def band_cell(chi: np.ndarray) -> int:
    """The band's cell: the most disordered one at the end of the run.  The
    profile is symmetric about the centre up to rounding, so mirror cells are
    averaged (exactly symmetric) and compared to :data:`DIGITS` digits; a tie
    goes to the first, the lower half of the layer."""
    sym = 0.5 * (chi + chi[::-1])
    return int(np.argmax(rounded(sym)))


def stick_slip(ev: Evidence, folder: Path) -> FigureInfo:
    """Stick-slip in the band: stress with the band-centre compactivity over the
    last strains (the dilation-compaction cycle of Figs. 4c/4g), and the drop
    sizes and recurrence intervals of every event, each on its own axis.  The
    stress and the events are those of the claims (the integrator's accepted
    steps, :func:`stz_reports.runs.drop_series`); chi is at the output samples."""
    from . import criteria as cr
    from .runs import drop_series

    fig = plotting.new_figure(10.0, 7.5)
    fig.suptitle(f"stick-slip in the band, {_preset_title(ev)}", fontsize=9)
    axes = fig.subplots(3, len(STICK_SLIP_RUNS), squeeze=False, height_ratios=(1.4, 1.0, 1.0))
    header = ["run", "kind", "strain", "stress_MPa", "chi_band", "drop_MPa", "interval_strain"]
    rows: list[list[object]] = []
    notes = []
    nan = float("nan")
    for j, name in enumerate(STICK_SLIP_RUNS):
        r = ev.runs[name]
        e = r.series["strain"]
        de, ds = drop_series(r)
        centre = band_cell(r.chi[-1])
        first = window_start(r.params, e.size, STICK_SLIP_WINDOW)
        ew, cw = rounded(e[first:]), rounded(r.chi[first:, centre])
        keep = np.asarray(de) >= float(e[first])  # the steps in the same window
        sew, ssw = rounded(np.asarray(de)[keep]), rounded(np.asarray(ds)[keep] / 1e6)
        ax = axes[0, j]
        ax.plot(sew, ssw, color="#08306b", lw=0.8)
        ax.set_ylabel("shear stress (MPa), every step", color="#08306b")
        ax.set_title(name)
        twin = ax.twinx()
        twin.plot(ew, cw, color="#e6550d", lw=0.8)
        twin.set_ylabel(f"chi at |y| = {abs(r.y[centre]) * 100:.2f} cm (band), outputs", color="#e6550d")
        twin.grid(False)
        _min_span(ax, ssw, STICK_SLIP_MIN_SPAN["stress"])
        _min_span(twin, cw, STICK_SLIP_MIN_SPAN["chi"])
        ax.set_xlabel("imposed shear strain")
        rows += [[name, "step", a, b, nan, nan, nan] for a, b in zip(sew, ssw, strict=True)]
        rows += [[name, "output", a, nan, c, nan, nan] for a, c in zip(ew, cw, strict=True)]
        raw_sizes = cr.stick_slip_events(de, ds)
        raw_peaks = cr.event_peaks(de, ds)
        peaks = rounded(raw_peaks)
        sizes = rounded(np.asarray(raw_sizes) / 1e6)
        gaps = rounded(np.diff(raw_peaks)) if len(raw_peaks) > 1 else np.array([])
        ax_drop, ax_gap = axes[1, j], axes[2, j]
        ax_drop.plot(peaks, sizes, "o", ms=3, color="#08306b")
        ax_drop.set_ylabel("stress drop (MPa)")
        ax_gap.plot(peaks[1:], gaps, "s", ms=3, color="#31a354")
        ax_gap.set_ylabel("recurrence (strain)")
        ax_gap.set_xlabel("imposed strain of the event")
        for ax2, v in ((ax_drop, sizes), (ax_gap, gaps)):
            ax2.set_xlim(float(e[0]), float(rounded(e[-1])))
            ax2.set_ylim(0.0, 1.15 * float(v.max()) if v.size else 1.0)
        if not sizes.size:
            ax_drop.text(0.5, 0.5, "no stick-slip events", ha="center", va="center",
                         transform=ax_drop.transAxes, color="0.4")
        for k in range(sizes.size):
            rows.append([name, "event", peaks[k], nan, nan, sizes[k], gaps[k - 1] if k > 0 else nan])
        notes.append(f"{name}: {len(raw_sizes)} events" + (
            f", mean drop {float(np.mean(raw_sizes)) / 1e6:.3g} MPa, mean recurrence "
            f"{cr.mean_recurrence(raw_peaks):.3g} in strain" if len(raw_sizes) > 1 else ""))
    _save(fig, folder, "stick-slip")
    write_table(folder / "stick-slip.csv", header, rows)
    return FigureInfo("stick-slip", "Stick-slip in the band",
                      "Top: shear stress at every accepted step of the integrator (blue) and the "
                      "compactivity of the band's centre at the output samples (orange) over the last "
                      f"{STICK_SLIP_WINDOW:g} of strain: each slip dilates the band, each stick phase "
                      "compacts it (the paper's Figs. 4c and 4g). Middle: the size of every stick-slip "
                      "event (drops after the first, above 0.5% of the peak, on the steps: the events of "
                      "the claims); bottom: its interval in strain to the previous event (from the "
                      f"steps, not quantized by the output interval). {'; '.join(notes)}; "
                      f"{_grid_text(ev)}. CSV: the drawn stress (kind 'step'), chi (kind 'output') and "
                      "events (kind 'event', strain of the peak).")


ALL = (steady, stress_strain, compactivity, iv_stress_strain, iv_compactivity, localization, stick_slip,
       convergence)


#: The figures by their drawing time, longest first (measured: the maps take
#: about four times the single-panel figures), so that a pool ends evenly.
BY_COST = (compactivity, iv_compactivity, iv_stress_strain, stick_slip, convergence, steady, localization,
           stress_strain)


def write_all(ev: Evidence, folder: Path) -> list[FigureInfo]:
    """Every figure of one preset into ``folder`` (which must exist)."""
    return [f(ev, folder) for f in ALL]


#: The evidence a figure worker draws from, set once per worker process.
_WORKER_EVIDENCE: dict[str, Evidence] = {}


def _set_worker_evidence(evidence: dict[str, Evidence]) -> None:
    _WORKER_EVIDENCE.clear()
    _WORKER_EVIDENCE.update(evidence)


def _draw(job: tuple[str, str, Path]) -> FigureInfo:
    label, name, folder = job
    return {f.__name__: f for f in ALL}[name](_WORKER_EVIDENCE[label], folder)


def write_presets(evidence: dict[str, Evidence], folder: Path, workers: int = 1,
                  meanwhile: Callable[[], object] | None = None) -> dict[str, list[FigureInfo]]:
    """Every figure of every preset into ``folder / preset`` (created here), the
    figures drawn on ``workers`` processes, longest first; ``meanwhile`` is work
    of this process that overlaps the drawing.  The files do not depend on the
    number of workers: each figure is drawn alone from the same evidence."""
    from .runs import parallel_map

    for label in evidence:
        (folder / label).mkdir(parents=True)
    # the workers need the runs only, not the perturbed copies of the claims' checks
    plain = {label: replace(ev, perturbed={}) for label, ev in evidence.items()}
    jobs = [(label, f.__name__, folder / label) for f in BY_COST for label in evidence]
    drawn = dict(zip(((j[0], j[1]) for j in jobs),
                     parallel_map(_draw, jobs, workers, meanwhile=meanwhile,
                                  initializer=_set_worker_evidence, initargs=(plain,)), strict=True))
    return {label: [drawn[(label, f.__name__)] for f in ALL] for label in evidence}
