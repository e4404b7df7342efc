"""StzGouge.fmu in a host that is not Python: a plain C FMI 2.0 master
(tests/c_master/master.c, compiled here with the system C compiler) loads the
FMU's binary with libpython preloaded, as docs/fmu.md tells non-Python masters
to do, and must give the same outputs as the core stepped identically."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmu_fixtures import assert_close, step_core

from stz_core.registry import resolve

MASTER_SOURCE = Path(__file__).with_name("c_master") / "master.c"
OUTPUTS = ("shear_stress", "slip", "mu", "localization_fraction", "chi_max", "strain")


def _compile(tmp_path: Path) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler (Debian's gcc) is needed to build the test master"
    exe = tmp_path / "master"
    subprocess.run([cc, "-O1", "-Wall", "-Werror", "-o", str(exe), str(MASTER_SOURCE), "-ldl"],
                   check=True, capture_output=True, text=True)
    return exe


def _libpython() -> str:
    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    assert lib.exists(), f"this Python has no shared libpython at {lib}"
    return str(lib)


def test_a_plain_c_master_runs_the_fmu_like_the_core(fmus, tmp_path):
    exe = _compile(tmp_path)
    unpacked = tmp_path / "fmu"
    with zipfile.ZipFile(fmus.gouge) as z:
        z.extractall(unpacked)
    md = read_model_description(str(fmus.gouge))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    binary = unpacked / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    dt, n_steps, n_cells, rate = 1e-4, 30, 40, 100.0
    env = dict(
        os.environ,
        LD_PRELOAD=_libpython(),
        PYTHONHOME=sys.base_prefix,
        PYTHONPATH=os.pathsep.join(p for p in sys.path if p),
    )
    cmd = [str(exe), str(binary), (unpacked / "resources").as_uri(), md.guid, repr(dt), str(n_steps),
           str(vr["n_cells"]), str(n_cells), str(vr["strain_rate"]), repr(rate), str(vr["rho"]), "0",
           *[str(vr[name]) for name in OUTPUTS]]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    table = np.array([[float(x) for x in line.split(",")] for line in proc.stdout.strip().splitlines()])
    assert table.shape == (n_steps + 1, 1 + len(OUTPUTS))
    params = resolve(overrides={"n_cells": n_cells, "strain_rate": rate, "rho": 0.0})
    ref = step_core(params, list(table[:, 0]), steps=[dt] * n_steps)
    for k, name in enumerate(OUTPUTS, start=1):
        assert_close(table[:, k], ref[name], 1e-10, name)
    # the run is past yield, so plastic flow (slip) is part of the comparison
    assert table[-1, 1 + OUTPUTS.index("slip")] > 1e-6
