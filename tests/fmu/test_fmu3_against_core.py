"""StzGouge3.fmu under fmpy's FMI 3.0 simulation and stepped directly: the
scalar outputs and the profiles equal the core stepped with the same steps."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
from fmpy import simulate_fmu
from fmu3_fixtures import PROFILES, fmu3_fixture, step_core_profiles  # noqa: F401
from fmu_fixtures import OUTPUT_NAMES, start_values
from stz_fmu.hosts.host3 import load3

from stz_core.registry import DEFAULTS, resolve

DT = 1e-4
N_CELLS = 8


def test_simulate_fmu_runs_fmi3_and_equals_the_core(fmu3):
    p = resolve(overrides={"n_cells": N_CELLS, "xi0": 0.004, "strain_rate": 150.0})
    res = simulate_fmu(str(fmu3), start_values=start_values(p), stop_time=12 * DT, output_interval=DT,
                       output=list(OUTPUT_NAMES))
    steps = np.diff(res["time"])
    assert len(res) == 13 and np.allclose(steps, DT, rtol=1e-9, atol=0)
    ref = step_core_profiles(p, list(steps))
    for name in OUTPUT_NAMES:
        np.testing.assert_allclose(res[name], ref[name], rtol=1e-10, atol=1e-10 * np.abs(ref[name]).max(),
                                   err_msg=name)
    # the stress is loading: the run is not trivially constant
    assert res["shear_stress"][-1] > res["shear_stress"][1] > 0.0


def test_simulate_fmu_records_the_arrays_at_the_default_grid(fmu3):
    """fmpy sizes the arrays by n_cells' start value, so at the default grid it
    records whole profiles; they equal the core's, and y is the cell centres."""
    p = resolve()
    res = simulate_fmu(str(fmu3), stop_time=3 * DT, output_interval=DT,
                       output=["shear_stress", *PROFILES, "y"])
    n = int(DEFAULTS["n_cells"])
    assert res["chi"].shape == (4, n)
    ref = step_core_profiles(p, list(np.diff(res["time"])))
    for name in PROFILES:
        np.testing.assert_allclose(res[name], ref[name], rtol=1e-10, atol=1e-10 * np.abs(ref[name]).max(),
                                   err_msg=name)
    thickness = float(p["thickness"])
    centres = (np.arange(n) + 0.5) * thickness / n - thickness / 2  # by hand
    np.testing.assert_allclose(res["y"][-1], centres, rtol=0, atol=1e-15 * thickness)


def test_stepped_directly_the_profiles_equal_the_core_and_agree_with_the_scalars(fmu3):
    p = resolve(overrides={"n_cells": N_CELLS, "strain_rate": 200.0, "rho": 1e-3})
    s = load3(fmu3, "profiles", start_values(p))
    rows = {name: [] for name in (*OUTPUT_NAMES, *PROFILES)}
    try:
        assert s.size("chi") == N_CELLS
        y = np.array(s.get_array("y"))
        for k in range(10):
            if k:
                s.fmu.doStep((k - 1) * DT, DT)
            for name, value in zip(OUTPUT_NAMES, s.get_floats(OUTPUT_NAMES), strict=True):
                rows[name].append(value)
            for name in PROFILES:
                rows[name].append(s.get_array(name))
        assert s.messages("error") == [] and s.messages("discard") == []
    finally:
        s.close()
    ref = step_core_profiles(p, [DT] * 9)
    for name, values in rows.items():
        np.testing.assert_allclose(np.array(values), ref[name], rtol=1e-10,
                                   atol=1e-10 * np.abs(ref[name]).max(), err_msg=name)
    chi, gpl = np.array(rows["chi"]), np.array(rows["plastic_strain_rate"])
    # the scalars are reductions of the profiles (independently of the core)
    np.testing.assert_allclose(rows["chi_max"], chi.max(axis=1), rtol=0, atol=0)
    np.testing.assert_allclose(rows["chi_mean"], chi.mean(axis=1), rtol=1e-14)
    np.testing.assert_allclose(rows["mean_plastic_strain_rate"], gpl.mean(axis=1), rtol=1e-12)
    thickness = float(p["thickness"])
    np.testing.assert_allclose(y, (np.arange(N_CELLS) + 0.5) * thickness / N_CELLS - thickness / 2,
                               rtol=0, atol=1e-15 * thickness)
    np.testing.assert_allclose(y, -y[::-1], rtol=0, atol=1e-15 * thickness)  # symmetric grid


def test_profiles_before_initialization_follow_n_cells_and_read_nan(fmu3):
    s = load3(fmu3, "before", {"n_cells": 5}, initialize=False)
    try:
        assert s.size("chi") == 5
        assert np.isnan(s.get_array("chi")).all()
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        chi = np.array(s.get_array("chi"))
        assert chi.shape == (5,) and np.isfinite(chi).all()
    finally:
        s.close()


def test_a_master_that_sizes_an_array_by_the_start_value_does_not_crash(fmu3):
    """fmpy 0.3 sizes arrays by n_cells' start value (200) although n_cells is
    8: the FMU pads its answer, so the host reads the 8 values and NaN after
    them instead of memory past the list (run in a fresh process)."""
    script = textwrap.dedent(f"""
        import numpy as np
        from fmpy import simulate_fmu
        res = simulate_fmu({str(fmu3)!r}, start_values={{"n_cells": {N_CELLS}}}, stop_time={2 * DT!r},
                           output_interval={DT!r}, output=["chi"])
        chi = res["chi"]
        print(chi.shape, bool(np.isfinite(chi[:, :{N_CELLS}]).all()),
              bool(np.isnan(chi[:, {N_CELLS}:]).all()))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split("\n")[-2] == f"(3, {int(DEFAULTS['n_cells'])}) True True"
