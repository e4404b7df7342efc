"""fields.nc: a run's series and fields as NetCDF, read back through xarray."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from stz_core.io import SERIES_UNITS, write_run
from stz_core.netcdf import FIELDS, FILE_NAME, run_dataset, write_netcdf
from stz_core.registry import REGISTRY, resolve
from stz_core.run import SERIES, run
from stz_core.scenarios import get

#: SI units a user expects, written out independently of the code.
EXPECTED_UNITS = {
    "time": "s", "y": "m", "strain": "1", "shear_stress": "Pa", "mu": "1", "slip": "m",
    "band_width": "m", "mean_plastic_strain_rate": "1/s", "strain_rate": "1/s", "rho": "1",
    "chi": "1", "plastic_strain_rate": "1/s",
}


@pytest.fixture(scope="module")
def result():
    # an episode makes the rho schedule non-trivial; B = 0.37 makes the fields vary
    sc = get("iv-medium-short")
    p = sc.params(None, {"n_cells": 16, "strain_end": 0.8, "output_interval": 0.02, "B": 0.37})
    return run(p, sc.loading(p))


def test_round_trip_through_xarray_open_dataset(result, tmp_path):
    path = write_netcdf(result, tmp_path / FILE_NAME, scenario="iv-medium-short", preset="table1")
    with xr.open_dataset(path) as ds:
        assert ds.sizes == {"time": result.series["time"].size, "y": result.y.size}
        np.testing.assert_array_equal(ds["time"].values, result["time"])
        np.testing.assert_array_equal(ds["y"].values, result.y)
        for name in SERIES:
            assert ds[name].dims == ("time",), name
            np.testing.assert_array_equal(ds[name].values, result[name], err_msg=name)
        np.testing.assert_array_equal(ds["chi"].values, result.chi)
        np.testing.assert_array_equal(ds["plastic_strain_rate"].values, result.plastic_strain_rate)
        assert ds["chi"].dims == ("time", "y")
        # the data are not trivial: chi varies across the layer, rho follows the episode
        assert np.ptp(ds["chi"].values[-1]) > 1e-3 and ds["rho"].values.max() == pytest.approx(5e-4)
        # units: SI as expected, and as the run's series definitions say
        for name, unit in EXPECTED_UNITS.items():
            assert ds[name].attrs["units"] == unit, name
        for name in SERIES:
            assert ds[name].attrs["units"] == SERIES_UNITS[name], name
        for name in (*SERIES, "y", *FIELDS):
            assert len(ds[name].attrs["long_name"]) > 3, name
        assert ds["strain_rate"].attrs["long_name"] == REGISTRY["strain_rate"].description
        # every parameter with its registry unit
        for name, p in REGISTRY.items():
            assert ds.attrs[f"param_{name}"] == result.params[name], name
            assert ds.attrs[f"param_{name}_units"] == p.unit, name
        assert ds.attrs["scenario"] == "iv-medium-short" and ds.attrs["preset"] == "table1"
        assert ds.attrs["source"].startswith("stz-gouge ")
        loading = result.loading
        for key, want in (("loading_rho_times", loading.rho.times),
                          ("loading_rho_values", loading.rho.values),
                          ("loading_strain_rate_values", loading.strain_rate.values)):
            np.testing.assert_array_equal(np.atleast_1d(ds.attrs[key]), want, err_msg=key)
        # time is seconds, not decoded into dates
        assert ds["time"].dtype == np.float64


def test_the_dataset_is_built_without_io_and_plots_against_strain(result):
    ds = run_dataset(result)
    assert "strain" in ds.coords and ds["strain"].dims == ("time",)
    by_strain = ds["shear_stress"].swap_dims(time="strain")
    assert by_strain.sel(strain=result["strain"][-1]).item() == result["shear_stress"][-1]
    assert ds.attrs["scenario"] == ""


def test_run_result_folder_has_fields_nc_beside_fields_npz(result, tmp_path):
    out = write_run(result, tmp_path / "run", scenario="iv-medium-short", figures=False)
    npz = np.load(out / "fields.npz")
    with xr.open_dataset(out / FILE_NAME) as ds:
        for name in ("y", "time", "strain", "chi", "plastic_strain_rate"):
            np.testing.assert_array_equal(ds[name].values, npz[name], err_msg=name)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no partial folder left


def test_parameters_of_a_plain_run_are_attributes(tmp_path):
    p = resolve(overrides={"n_cells": 5, "strain_end": 0.02, "output_interval": 0.01,
                           "diffusion_form": "quadratic"})
    r = run(p)
    with xr.open_dataset(write_netcdf(r, tmp_path / FILE_NAME)) as ds:
        assert ds.attrs["param_diffusion_form"] == "quadratic"
        assert ds.attrs["param_n_cells"] == 5
        assert ds.attrs["param_pressure"] == p["pressure"] and ds.attrs["param_pressure_units"] == "Pa"


def _describe(path) -> dict[str, object]:
    """Everything a NetCDF reader sees in ``path``, read with netCDF4: dimensions,
    global attributes (in order, with their types), and per variable its
    dimensions, type, filters, chunking, attributes (in order) and values."""
    import netCDF4

    def attrs(obj) -> list[tuple[str, str, object]]:
        out = []
        for k in obj.ncattrs():
            v = obj.getncattr(k)
            out.append((k, type(v).__name__, np.asarray(v).tolist()))
        return out

    with netCDF4.Dataset(path) as nc:
        return {
            "format": nc.data_model,
            "dims": [(d.name, d.size, d.isunlimited()) for d in nc.dimensions.values()],
            "attrs": attrs(nc),
            "variables": [
                (n, v.dimensions, str(v.dtype), v.filters(), v.chunking(), attrs(v), v[...].data.tobytes())
                for n, v in nc.variables.items()
            ],
        }


def test_the_file_is_the_one_xarray_writes(result, tmp_path):
    """A second writer: xarray's to_netcdf of run_dataset with the encoding the
    file had when it was written through xarray (no fill values, fields zlib 4)."""
    ours = write_netcdf(result, tmp_path / "ours.nc", scenario="iv-medium-short", preset="calibrated")
    ds = run_dataset(result, scenario="iv-medium-short", preset="calibrated")
    encoding = {name: {"_FillValue": None} for name in ds.variables}
    for name in FIELDS:
        encoding[name].update(zlib=True, complevel=4)
    theirs = tmp_path / "xarray.nc"
    ds.to_netcdf(theirs, engine="netcdf4", format="NETCDF4", encoding=encoding)
    assert _describe(ours) == _describe(theirs)
    with xr.open_dataset(ours) as a, xr.open_dataset(theirs) as b:
        xr.testing.assert_identical(a, b)
        xr.testing.assert_equal(a, ds)  # values and coordinates (a 1-element attribute reads back a scalar)


def test_writing_the_file_does_not_import_xarray(tmp_path):
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from stz_core.registry import resolve\n"
        "from stz_core.run import run\n"
        "from stz_core.netcdf import write_netcdf\n"
        "p = resolve(overrides={'n_cells': 5, 'strain_end': 0.02})\n"
        f"write_netcdf(run(p), {str(tmp_path / 'f.nc')!r})\n"
        "print(sorted(m for m in ('xarray', 'dask', 'pandas') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         check=True)
    assert out.stdout.strip() == "[]"
    with xr.open_dataset(tmp_path / "f.nc") as ds:
        assert ds.attrs["preset"] == "table1" and ds.sizes["y"] == 5
