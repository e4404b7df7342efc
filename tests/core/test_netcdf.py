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
