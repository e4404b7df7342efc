"""Writing results to disk: the files of run and steady-state folders.

The folders themselves (markers, atomic replacement, refusal rules) belong to
:mod:`stz_core.results`; a result folder appears whole or not at all.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import platform
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from . import __version__, results
from .registry import REGISTRY
from .run import SERIES, RunResult

#: Units of the time-series columns (SI).
SERIES_UNITS = {
    "time": "s", "strain": "1", "shear_stress": "Pa", "mu": "1", "slip": "m",
    "localization_fraction": "1", "band_width": "m", "chi_max": "1", "chi_mean": "1",
    "mean_plastic_strain_rate": "1/s", "strain_rate": "1/s", "rho": "1",
}


def write_json(path: Path, data: object) -> None:
    """Write JSON through a uniquely named temporary file and rename (atomic on
    POSIX, safe for concurrent writers of the same path)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(data, indent=2, sort_keys=False, allow_nan=True) + "\n")
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    """Write a CSV file with a header row."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(float(v)) if isinstance(v, float | np.floating) else v for v in r])


def parameter_record(params: Mapping[str, object]) -> dict[str, dict[str, object]]:
    """Every parameter value with its unit, for summaries."""
    return {k: {"value": params[k], "unit": REGISTRY[k].unit} for k in REGISTRY}


def summary(result: RunResult, *, scenario: str | None, preset: str | None) -> dict[str, object]:
    """The run's summary record: parameters, versions, timings, diagnostics."""
    return {
        "scenario": scenario,
        "preset": preset,
        "code_version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "run_time_s": result.wall_time,
        "parameters": parameter_record(result.params),
        "diagnostics": result.diagnostics.as_dict(),
        "loading": None if result.loading is None else {
            "strain_rate": {"times_s": list(result.loading.strain_rate.times),
                            "values_per_s": list(result.loading.strain_rate.values)},
            "rho": {"times_s": list(result.loading.rho.times), "values": list(result.loading.rho.values)},
        },
        "solver": {
            "method": "BDF",
            "nfev": result.counters.nfev,
            "njev": result.counters.njev,
            "nlu": result.counters.nlu,
            "nsteps": result.counters.nsteps,
        },
        "series_units": SERIES_UNITS,
    }


def write_run(
    result: RunResult,
    out_dir: Path,
    *,
    scenario: str | None = None,
    preset: str | None = None,
    figures: bool = True,
    figure_formats: Sequence[str] = ("png",),
) -> Path:
    """Write the run folder ``out_dir``: timeseries.csv, fields.npz, fields.nc,
    summary.json and figures (see :mod:`stz_core.results` for the names and
    for what it may replace)."""
    from .netcdf import write_netcdf
    from .plotting import run_figures

    with results.result_folder(Path(out_dir), results.RUN) as tmp:
        cols = list(SERIES)
        rows = np.column_stack([result.series[c] for c in cols])
        write_csv(tmp / results.RUN_TIMESERIES, cols, rows.tolist())
        np.savez_compressed(
            tmp / results.RUN_FIELDS,
            y=result.y,
            time=result.series["time"],
            strain=result.series["strain"],
            chi=result.chi,
            plastic_strain_rate=result.plastic_strain_rate,
        )
        write_netcdf(result, tmp / results.RUN_NETCDF, scenario=scenario, preset=preset)
        write_json(tmp / results.RUN_SUMMARY, summary(result, scenario=scenario, preset=preset))
        if figures:
            run_figures(tmp, result, scenario=scenario, preset=preset, formats=figure_formats)
    return Path(out_dir)


#: Columns of steady.csv.
STEADY_COLUMNS = ("case", "strain_rate", "chi", "mu")


def write_steady(
    rows: Sequence[Mapping[str, object]],
    out_dir: Path,
    title: str,
    *,
    figure_formats: Sequence[str] = ("png",),
    keep_existing: bool = False,
) -> Path:
    """Write the steady-state folder ``out_dir``: steady.csv and its figure.
    With ``keep_existing`` a finished steady folder already there is kept (an
    identical request wrote it)."""
    from .plotting import steady_figure

    with results.result_folder(Path(out_dir), results.STEADY, keep_existing=keep_existing) as tmp:
        write_csv(tmp / results.STEADY_TABLE, STEADY_COLUMNS, [[r[c] for c in STEADY_COLUMNS] for r in rows])
        for fmt in figure_formats:
            steady_figure(tmp / f"{results.STEADY_FIGURE}.{fmt}", rows, title)
    return Path(out_dir)


def read_steady(out_dir: Path) -> list[dict[str, object]]:
    """The rows of a steady folder's steady.csv (floats exactly as written)."""
    with open(Path(out_dir) / results.STEADY_TABLE, newline="") as f:
        return [
            {"case": r["case"], **{c: float(r[c]) for c in STEADY_COLUMNS[1:]}}
            for r in csv.DictReader(f)
        ]
