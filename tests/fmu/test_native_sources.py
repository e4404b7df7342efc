"""The C sources the native FMUs carry: fmpy's source-FMU build (CMake and the
system C compiler, from the FMU's own source list: FMI 2.0 SourceFiles, FMI 3.0
sources/buildDescription.xml) compiles them, and the binary it builds gives the
prebuilt binary's answers to the last bit.  And the native FMUs under
valgrind in plain C masters (FMI 2.0 and 3.0): no invalid access, no leak, over 100
instantiate/free cycles and a co-simulation."""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.build import build_platform_binary
from native_fixtures import native_fmus
from test_native_c_master import compile_master, master_command


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    return native_fmus(tmp_path_factory)


@pytest.mark.parametrize("which", ["gouge", "gouge3", "loader", "loader3"])
def test_fmpys_source_build_compiles_the_shipped_sources_to_the_same_answers(native, tmp_path, which):
    fmu = getattr(native, which)
    prebuilt, rebuilt = tmp_path / "prebuilt", tmp_path / "rebuilt"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(prebuilt)
        z.extractall(rebuilt)
    shutil.rmtree(rebuilt / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(rebuilt, build_dir=tmp_path / "cmake")
    assert list((rebuilt / "binaries").rglob("*.so"))
    if which.startswith("loader"):
        start, out = {"stiffness": 1e9, "block_mass": 1e3}, ["position", "velocity", "strain_rate"]
    else:
        start, out = {"n_cells": 10, "rho": 5e-4}, ["shear_stress", "slip", "localization_fraction"]
    runs = [simulate_fmu(str(d), start_values=start, stop_time=3e-3, output_interval=1e-4, output=out)
            for d in (prebuilt, rebuilt)]
    for name in out:
        assert np.array_equal(runs[0][name], runs[1][name]), name
    assert np.ptp(runs[0][out[0]]) > 0.0


@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
def test_the_native_fmus_under_valgrind_have_no_invalid_access_and_no_leak(native, tmp_path, fmi):
    valgrind = shutil.which("valgrind")
    assert valgrind, "valgrind is needed for this test"
    exe = compile_master(tmp_path, fmi)
    cmd, _ = master_command(exe, native, tmp_path, n_steps=20, fmi=fmi)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_PRELOAD"))}
    env["CYCLES"] = "100"
    proc = subprocess.run([valgrind, "--error-exitcode=9", "--leak-check=full", "--show-leak-kinds=all",
                           "--errors-for-leak-kinds=all", *cmd], env=env, capture_output=True, text=True,
                          timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in proc.stderr
    assert "All heap blocks were freed -- no leaks are possible" in proc.stderr, proc.stderr[-2000:]
    assert len(proc.stdout.split()) == 21  # the co-simulation ran to its end
