"""A run's fields and time series as a self-describing NetCDF dataset (``fields.nc``).

:func:`run_dataset` turns a :class:`~stz_core.run.RunResult` into an
``xarray.Dataset`` (pure, no I/O); :func:`write_netcdf` writes it.  Coordinates
are ``time`` (s) and ``y`` (m, across the layer); the imposed ``strain`` is a
second coordinate along ``time``.  Every variable carries ``units`` and
``long_name``; units come from the run's series definitions
(:data:`stz_core.io.SERIES_UNITS`) and the registry, never restated here.  The
run's parameters are global attributes ``param_<name>`` with their units in
``param_<name>_units``, so that ``xarray.open_dataset("fields.nc")`` gives
everything needed to interpret and repeat the run.

The file is NetCDF-4 (HDF5) written through the netCDF4 library, which any
NetCDF-4 reader (xarray, netCDF4, ncdump, MATLAB, ParaView) opens.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__
from .io import SERIES_UNITS, preset_name
from .registry import REGISTRY
from .results import RUN_NETCDF
from .run import SERIES, RunResult

#: File name of the dataset in a run's result folder.
FILE_NAME = RUN_NETCDF
#: The NetCDF engine xarray writes with.
ENGINE = "netcdf4"

#: Long names of the run's series.  The two loading inputs take theirs from
#: the registry.
SERIES_LONG_NAMES: Mapping[str, str] = {
    "time": "time since the start of the run",
    "strain": "imposed shear strain (signed; the integral of the strain rate)",
    "shear_stress": "shear stress s, uniform across the layer",
    "mu": "stress ratio mu = s / p",
    "slip": "slip across the layer, L times the layer-mean plastic strain",
    "localization_fraction": "share of the plastic flow inside the localization window",
    "band_width": "full width at half maximum of |plastic strain rate|",
    "chi_max": "largest compactivity across the layer",
    "chi_mean": "layer-mean compactivity",
    "mean_plastic_strain_rate": "layer-mean plastic strain rate",
    "strain_rate": REGISTRY["strain_rate"].description,
    "rho": REGISTRY["rho"].description,
}

#: The fields across the layer: name -> (the series whose unit it shares, long name).
FIELDS: Mapping[str, tuple[str, str]] = {
    "chi": ("chi_mean", "compactivity chi (effective disorder temperature)"),
    "plastic_strain_rate": ("mean_plastic_strain_rate", "local plastic strain rate gdot_pl"),
}


def _attrs(unit: str, long_name: str) -> dict[str, str]:
    return {"units": unit, "long_name": long_name}


def _attr_value(value: object) -> float | int | str:
    """A parameter value as a NetCDF attribute (numbers stay numbers)."""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, int | float | str):
        return value
    return str(value)


def run_dataset(
    result: RunResult, *, scenario: str | None = None, preset: str | None = None
) -> xr.Dataset:
    """The run as an ``xarray.Dataset``: series on ``time``, fields on
    ``(time, y)``, parameters and provenance as attributes."""
    missing = [n for n in SERIES if n not in SERIES_UNITS or n not in SERIES_LONG_NAMES]
    if missing:
        raise KeyError(f"series without unit or long name: {', '.join(missing)}")
    coords = {
        "time": ("time", np.asarray(result.series["time"], dtype=float),
                 {**_attrs(SERIES_UNITS["time"], SERIES_LONG_NAMES["time"]), "axis": "T"}),
        "y": ("y", np.asarray(result.y, dtype=float),
              {**_attrs(REGISTRY["thickness"].unit, "position across the layer"),
               "axis": "Y"}),
        "strain": ("time", np.asarray(result.series["strain"], dtype=float),
                   _attrs(SERIES_UNITS["strain"], SERIES_LONG_NAMES["strain"])),
    }
    data_vars: dict[str, tuple] = {}
    for name in SERIES:
        if name in coords:
            continue
        data_vars[name] = ("time", np.asarray(result.series[name], dtype=float),
                           _attrs(SERIES_UNITS[name], SERIES_LONG_NAMES[name]))
    for name, (unit_of, long_name) in FIELDS.items():
        data_vars[name] = (("time", "y"), np.asarray(getattr(result, name), dtype=float),
                           _attrs(SERIES_UNITS[unit_of], long_name))
    attrs: dict[str, object] = {
        "title": "stz-gouge run: sheared granular layer, STZ model of Kothari and Elbanna",
        "Conventions": "CF-1.8",
        "source": f"stz-gouge {__version__}",
        "references": "K. R. Kothari and A. E. Elbanna, Phys. Rev. E 95, 022901 (2017)",
        "scenario": scenario or "",
        "preset": preset_name(preset),
    }
    for name, p in REGISTRY.items():
        attrs[f"param_{name}"] = _attr_value(result.params[name])
        attrs[f"param_{name}_units"] = p.unit
    if result.loading is not None:
        attrs["loading_strain_rate_times"] = np.asarray(result.loading.strain_rate.times, dtype=float)
        attrs["loading_strain_rate_values"] = np.asarray(result.loading.strain_rate.values, dtype=float)
        attrs["loading_rho_times"] = np.asarray(result.loading.rho.times, dtype=float)
        attrs["loading_rho_values"] = np.asarray(result.loading.rho.values, dtype=float)
        attrs["loading_note"] = (
            "piecewise-linear schedules: times in s, strain-rate values in "
            f"{REGISTRY['strain_rate'].unit}, rho values in {REGISTRY['rho'].unit}"
        )
    return xr.Dataset(data_vars=data_vars, coords=coords, attrs=attrs)


def write_netcdf(
    result: RunResult, path: Path, *, scenario: str | None = None, preset: str | None = None
) -> Path:
    """Write :func:`run_dataset` to ``path`` (NetCDF-4, compressed fields; a
    run has no missing values, so no variable gets a fill value)."""
    ds = run_dataset(result, scenario=scenario, preset=preset)
    encoding: dict[str, dict[str, object]] = {name: {"_FillValue": None} for name in ds.variables}
    for name in FIELDS:
        encoding[name].update(zlib=True, complevel=4)
    ds.to_netcdf(Path(path), engine=ENGINE, format="NETCDF4", encoding=encoding)
    return Path(path)
