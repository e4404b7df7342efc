"""Writing results to disk, atomically: a result folder appears whole or not at all."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import platform
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from . import __version__
from .registry import REGISTRY
from .run import SERIES, RunResult

#: Units of the time-series columns (SI).
SERIES_UNITS = {
    "time": "s", "strain": "1", "shear_stress": "Pa", "mu": "1", "slip": "m",
    "localization_fraction": "1", "band_width": "m", "chi_max": "1", "chi_mean": "1",
    "mean_plastic_strain_rate": "1/s", "strain_rate": "1/s", "rho": "1",
}


def replace_path(src: Path, dst: Path) -> None:
    """Move ``src`` to ``dst``, replacing it: a file by ``os.replace``, a folder
    by renaming the old one aside, renaming the new one in and removing the old."""
    src, dst = Path(src), Path(dst)
    if not src.is_dir():
        os.replace(src, dst)
        return
    old = None
    if dst.exists():
        old = dst.with_name(f".{dst.name}.old-{os.getpid()}")
        dst.rename(old)
    src.rename(dst)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_directory(target: Path) -> Iterator[Path]:
    """Yield a fresh temporary folder beside ``target``; on success it replaces
    ``target`` by rename, on any error it is removed and ``target`` is untouched."""
    target = Path(target).resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)
    try:
        yield tmp
        replace_path(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_json(path: Path, data: object) -> None:
    """Write JSON through a temporary file and rename (atomic on POSIX)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False, allow_nan=True) + "\n")
    os.replace(tmp, path)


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
    """Write timeseries.csv, fields.npz, fields.nc, summary.json and figures
    into ``out_dir`` (replaced whole, atomically)."""
    from .netcdf import FILE_NAME as NETCDF_FILE
    from .netcdf import write_netcdf
    from .plotting import run_figures

    with atomic_directory(Path(out_dir)) as tmp:
        cols = list(SERIES)
        rows = np.column_stack([result.series[c] for c in cols])
        write_csv(tmp / "timeseries.csv", cols, rows.tolist())
        np.savez_compressed(
            tmp / "fields.npz",
            y=result.y,
            time=result.series["time"],
            strain=result.series["strain"],
            chi=result.chi,
            plastic_strain_rate=result.plastic_strain_rate,
        )
        # NetCDF hook: fields.nc (series, fields, units, parameters) beside fields.npz.
        write_netcdf(result, tmp / NETCDF_FILE, scenario=scenario, preset=preset)
        write_json(tmp / "summary.json", summary(result, scenario=scenario, preset=preset))
        if figures:
            title = scenario or "custom run"
            run_figures(
                tmp, result.series, result.y, result.chi, float(result.params["thickness"]),
                title, figure_formats,
            )
    return Path(out_dir)
