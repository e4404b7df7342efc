"""The report's figures say what they show: read back from the drawn artists of
figures made from synthetic evidence whose answers are known by construction
(a sawtooth stress with drops of exactly 2 MPa every 0.1 of strain, a symmetric
band), not from pixels."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from stz_reports import figures
from stz_reports.runs import CONVERGENCE, FIG3, IV, Evidence, Resolution

from stz_core import plotting
from stz_core.registry import resolve
from stz_core.scenarios import IV_DURATIONS, IV_INTENSITIES
from stz_core.steady import CASES, SteadyState

N_CELLS = 20
INTERVAL = 0.01
STRAIN_END = 4.0
DROP_MPA = 2.0
PERIOD = 0.1  # strain between two drops


@dataclass
class FakeRun:
    """What the figures read of a RunResult."""

    params: dict
    y: np.ndarray
    series: dict
    chi: np.ndarray


def _run(seed: int, window: float = 0.1) -> FakeRun:
    params = {**resolve("table1"), "n_cells": N_CELLS, "output_interval": INTERVAL,
              "strain_end": STRAIN_END, "band_window": window}
    n = round(STRAIN_END / INTERVAL) + 1
    k = np.arange(n)
    e = k * INTERVAL
    L = float(params["thickness"])
    y = (np.arange(N_CELLS) + 0.5) / N_CELLS * L - L / 2
    # elastic ramp to 22 MPa at strain 0.5, then a sawtooth: 20 -> 22 MPa over 9 samples, back to 20
    steps = round(PERIOD / INTERVAL)
    saw = 20.0 + DROP_MPA * ((k % steps) / (steps - 1))
    stress = np.where(e < 0.5, 44.0 * e, saw) * 1e6
    chi = 0.2 + 0.05 * np.exp(-(y / (0.05 * L)) ** 2)[None, :] * (1 + 0.01 * seed + 0 * e[:, None])
    series = {"strain": e, "shear_stress": stress, "localization_fraction": np.full(n, 0.5)}
    return FakeRun(params, y, series, chi)


@pytest.fixture(scope="module")
def evidence() -> Evidence:
    runs = {name: _run(i) for i, name in enumerate((*FIG3, *IV))}
    res = Resolution("synthetic", N_CELLS, STRAIN_END, (N_CELLS // 2, N_CELLS, 2 * N_CELLS))
    conv = {(name, n): runs[name] for name in CONVERGENCE for n in res.convergence_cells}
    rates = np.geomspace(1e-2, 1e4, 7)
    steady = [SteadyState(c, float(g), 0.25, 0.3) for c in CASES for g in rates]  # all four coincide
    return Evidence("table1", res, runs, conv, steady)  # type: ignore[arg-type]


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    """Run one figure function; return the figures it saved (by file stem)."""
    saved: dict[str, object] = {}
    real = plotting.save

    def capture(fig, path):
        saved[Path(path).stem] = fig
        real(fig, path)

    monkeypatch.setattr(plotting, "save", capture)

    def draw(function, ev):
        function(ev, tmp_path)
        return saved

    return draw


def _texts(fig) -> str:
    return " | ".join(t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text")))


def test_stick_slip_gives_drop_size_and_recurrence_their_own_axes(evidence, drawn) -> None:
    fig = drawn(figures.stick_slip, evidence)["stick-slip"]
    labels = {ax.get_ylabel(): ax for ax in fig.axes}
    drop_ax = labels["stress drop (MPa)"]
    gap_ax = labels["recurrence (strain)"]
    assert drop_ax is not gap_ax
    (drops,) = drop_ax.get_lines()
    (gaps,) = gap_ax.get_lines()
    # the sawtooth's drops are 2 MPa, every 0.1 of strain (the first, post-peak drop is left out)
    assert np.allclose(drops.get_ydata(), DROP_MPA) and len(drops.get_ydata()) > 20
    assert np.allclose(gaps.get_ydata(), PERIOD)
    assert not [v for v in drops.get_ydata() if v > 5]  # no 10 x interval on the drop axis


def test_stick_slip_window_is_the_last_strains_counted_from_the_parameters(evidence, drawn, tmp_path) -> None:
    drawn(figures.stick_slip, evidence)
    rows = (tmp_path / "stick-slip.csv").read_text().splitlines()
    series = [r.split(",") for r in rows[1:] if r.split(",")[1] == "output"]
    first = {r[0]: float(r[2]) for r in reversed(series)}
    want = STRAIN_END - figures.STICK_SLIP_WINDOW
    assert all(v == pytest.approx(want, abs=1e-9) for v in first.values()), first
    per_run = len(series) // len(figures.STICK_SLIP_RUNS)
    assert per_run == round(figures.STICK_SLIP_WINDOW / INTERVAL) + 1


def test_window_does_not_follow_the_last_bits_of_the_computed_strains() -> None:
    e = np.arange(401) * INTERVAL
    params = {"output_interval": INTERVAL}
    base = figures.window_start(params, e.size, 1.5)
    for nudge in (-1e-12, 1e-12):  # strains off by rounding, either way
        assert figures.window_start(params, (e + nudge).size, 1.5) == base
    assert e[base] == pytest.approx(2.5)


def test_band_cell_is_the_same_for_either_mirror_cell_being_larger() -> None:
    chi = np.array([0.2, 0.25, 0.3, 0.3, 0.25, 0.2])
    a, b = chi.copy(), chi.copy()
    a[2] += 1e-16
    b[3] += 1e-16
    assert figures.band_cell(a) == figures.band_cell(b) == 2


def test_fig5_has_one_panel_per_episode(evidence, drawn) -> None:
    fig = drawn(figures.iv_stress_strain, evidence)["fig5-iv-stress-strain"]
    axes = [ax for ax in fig.axes if ax.get_lines()]
    assert len(axes) == len(IV_INTENSITIES) * len(IV_DURATIONS)
    titles = {ax.get_title() for ax in axes}
    for level in IV_INTENSITIES.values():
        for d in IV_DURATIONS:
            assert f"rho* = {level:g}, {d} episode" in titles
    for ax in axes:  # the reference and this episode's run, and the episode shaded
        assert len(ax.get_lines()) == 2 and ax.patches


def test_localization_figure_defines_the_fraction_and_marks_uniform_flow(evidence, drawn) -> None:
    fig = drawn(figures.localization, evidence)["localization"]
    w = float(evidence.runs[FIG3[0]].params["band_window"])
    assert "window of width 0.1 L" in _texts(fig)
    for ax in fig.axes:
        flat = [ln for ln in ax.get_lines() if np.allclose(ln.get_ydata(), w) and ln.get_linestyle() == "--"]
        assert len(flat) == 1, ax.get_title()


@pytest.mark.parametrize("function", [figures.stress_strain, figures.compactivity, figures.iv_stress_strain,
                                      figures.iv_compactivity, figures.localization, figures.stick_slip])
def test_figures_three_to_six_name_their_preset_and_grid_on_the_image(evidence, drawn, function) -> None:
    fig = next(iter(drawn(function, evidence).values()))
    assert f"preset {evidence.preset}, {N_CELLS} cells" in fig._suptitle.get_text()


def test_a_map_averages_a_cycle_faster_than_its_rows_instead_of_aliasing_it(evidence, tmp_path) -> None:
    """chi alternating between two values at every output sample (a cycle of two
    samples): picking every k-th row would draw one of the two values (stripes or a
    false constant); each drawn row is the mean of its block (of an even number of
    samples here, but the last, which holds the final sample alone)."""
    ev = Evidence(evidence.preset, evidence.resolution, dict(evidence.runs), evidence.convergence,
                  evidence.steady)
    name = "r10-frictional-unvibrated"
    r = ev.runs[name]
    flicker = 0.2 + 0.1 * (np.arange(r.chi.shape[0]) % 2)[:, None] + 0.0 * r.chi
    ev.runs[name] = FakeRun(r.params, r.y, r.series, flicker)
    figures.compactivity(ev, tmp_path)
    rows = [line.split(",") for line in (tmp_path / "fig4-compactivity.csv").read_text().splitlines()[1:]]
    drawn = np.array([[float(v) for v in row[2:]] for row in rows if row[0] == name])
    size = -(-r.chi.shape[0] // figures.MAP_ROWS)
    assert size > 1  # the map has fewer rows than outputs
    assert size % 2 == 0 and np.allclose(drawn[:-1], 0.25)


def test_a_map_caption_names_the_runs_whose_cycle_is_longer_than_a_row(evidence, tmp_path) -> None:
    """A drawn row of 4 samples spans 0.04 of strain: the sawtooth of period 0.1 is longer
    and is named with its recurrence; one of period 0.03 is averaged (not named), and a
    run without drops is not named either."""
    ev = Evidence(evidence.preset, evidence.resolution, dict(evidence.runs), evidence.convergence,
                  evidence.steady)
    base = ev.runs["r10-frictional-unvibrated"]
    e = base.series["strain"]
    smooth = {**base.series, "shear_stress": np.minimum(44.0 * e, 22.0) * 1e6}
    k = np.arange(e.size)
    fast = {**base.series, "shear_stress": np.where(e < 0.5, 44.0 * e, 20.0 + (k % 3)) * 1e6}
    for name in FIG3:
        series = base.series if name == "r10-frictional-unvibrated" else (
            fast if name == "r100-frictional-unvibrated" else smooth)
        ev.runs[name] = FakeRun(base.params, base.y, series, base.chi)
    caption = figures.compactivity(ev, tmp_path).caption
    span = -(-e.size // figures.MAP_ROWS) * INTERVAL
    assert 0.03 < span < PERIOD
    assert f"drawn row ({span:g} of strain)" in caption
    assert f"The cycles of r10-frictional-unvibrated ({PERIOD:g}) " in caption
    assert "r100-frictional-unvibrated (" not in caption and "that panel" in caption


def test_compactivity_maps_have_no_grid_lines(evidence, drawn) -> None:
    fig = drawn(figures.compactivity, evidence)["fig4-compactivity"]
    maps = [ax for ax in fig.axes if ax.get_title()]  # not the colour bar
    assert len(maps) == 12
    for ax in maps:
        assert not any(g.get_visible() for g in (*ax.get_xgridlines(), *ax.get_ygridlines()))


def test_steady_cases_that_coincide_all_stay_visible(evidence, drawn) -> None:
    fig = drawn(figures.steady, evidence)["fig2-steady"]
    for ax in fig.axes:
        lines = ax.get_lines()
        assert len(lines) == 4
        looks = {(ln.get_marker(), ln.get_markersize()) for ln in lines}
        assert len(looks) == 4  # each case its own marker shape and size
        # drawn in order of decreasing size; every marker with a smaller one on top is open
        sizes = [ln.get_markersize() for ln in lines]
        assert sizes == sorted(sizes, reverse=True)
        for ln in lines[:-1]:
            assert ln.get_markerfacecolor() == "none", ln.get_label()


def test_csv_values_are_rounded_to_the_stated_digits(evidence, drawn, tmp_path) -> None:
    drawn(figures.stress_strain, evidence)
    rows = (tmp_path / "fig3-stress-strain.csv").read_text().splitlines()[1:]
    for row in rows:
        for v in row.split(","):
            digits = v.lstrip("-").replace(".", "").split("e")[0].lstrip("0")
            assert len(digits) <= figures.DIGITS, v


def test_the_cost_order_holds_every_figure_once() -> None:
    assert sorted(f.__name__ for f in figures.BY_COST) == sorted(f.__name__ for f in figures.ALL)
    assert len(figures.BY_COST) == len(figures.ALL)


def test_figures_drawn_on_two_workers_are_the_files_drawn_in_one_process(evidence, tmp_path) -> None:
    """The report's figures are drawn on a pool, longest first; the files, their
    captions and their order are those of one process drawing them one by one."""
    two_presets = {"table1": evidence, "calibrated": evidence}
    one = figures.write_presets(two_presets, tmp_path / "one", workers=1)
    two = figures.write_presets(two_presets, tmp_path / "two", workers=2)
    assert one == two
    assert [f.name for f in one["table1"]] == [
        "fig2-steady", "fig3-stress-strain", "fig4-compactivity", "fig5-iv-stress-strain",
        "fig6-iv-compactivity", "localization", "stick-slip", "convergence"]  # the order of figures.ALL
    files = sorted(p.relative_to(tmp_path / "one") for p in (tmp_path / "one").rglob("*") if p.is_file())
    assert len(files) == 2 * 3 * len(figures.ALL)  # PNG, SVG and CSV of each figure of each preset
    for f in files:
        assert (tmp_path / "one" / f).read_bytes() == (tmp_path / "two" / f).read_bytes(), f


def _square(x: int) -> int:
    return x * x


def test_parallel_map_keeps_the_order_and_runs_the_meanwhile_work_once() -> None:
    from stz_reports.runs import parallel_map

    done: list[tuple[int, int]] = []
    here: list[str] = []
    items = list(range(7))
    for workers in (1, 2):
        done.clear()
        here.clear()
        out = parallel_map(_square, items, workers, on_done=lambda k, n: done.append((k, n)),
                           meanwhile=lambda: here.append("ran"))
        assert out == [x * x for x in items]
        assert done == [(k, 7) for k in range(1, 8)] and here == ["ran"]
