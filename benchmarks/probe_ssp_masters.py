"""Probe: the SSP's stick-slip parameter set under two co-simulation masters.

Runs StzGouge.fmu on SpringBlockLoader.fmu with the set ``resources/StickSlip.ssv``
of the shipped SSP to a load-point strain of 0.9 (18000 steps of 5e-7 s) through

* ``stz cosim``'s master (``stz_fmu.hosts.cosim.cosimulate``: Gauss-Seidel, loader first, no lag), and
* fmpy's SSP master (``fmpy.ssp.simulation.simulate_ssp``: Jacobi, the gouge one step behind),

and the core with the calibrated preset's own machine spring, and prints the peak stress,
the stick-slip drops and the largest block velocity of each (docs/fmu.md).

    python benchmarks/probe_ssp_masters.py [--fmu-dir DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def _line(name: str, strain: np.ndarray, stress: np.ndarray, velocity: np.ndarray | None) -> str:
    from stz_core.diagnostics import run_diagnostics

    d = run_diagnostics(strain, stress, stress, stress)
    sizes = ", ".join(f"{x / 1e6:.2f}" for x in d.event_sizes)
    v = "" if velocity is None else f", block velocity up to {np.max(velocity):.1f} m/s"
    return f"{name}: peak {d.peak_stress / 1e6:.2f} MPa, {d.stick_slip_events} drops ({sizes} MPa){v}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu-dir", type=Path, default=None, help="prebuilt FMUs (default: build them afresh)")
    args = ap.parse_args()
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv
    from stz_fmu.build import build
    from stz_fmu.hosts.cosim import cosimulate
    from stz_fmu.shared.ssp import (
        SSP_NAME,
        STICK_SLIP_GOUGE,
        STICK_SLIP_RATE,
        STICK_SLIP_SSV,
        STICK_SLIP_STEP,
        stick_slip_choices,
        stick_slip_parameters,
    )

    from stz_core.registry import resolve
    from stz_core.run import run

    stop = 0.009
    with tempfile.TemporaryDirectory() as tmp:
        d = args.fmu_dir or build(Path(tmp)).gouge.parent
        ps = stick_slip_parameters()
        gouge = {k.split(".", 1)[1]: v for k, v in ps.items() if k.startswith("gouge.")}
        loader = {k.split(".", 1)[1]: v for k, v in ps.items() if k.startswith("loader.")}
        t0 = time.perf_counter()
        r = cosimulate(d / "StzGouge.fmu", d / "SpringBlockLoader.fmu", gouge, loader, stop, STICK_SLIP_STEP)
        print(_line("stz cosim", r["time"] * STICK_SLIP_RATE, r["shear_stress"], r["velocity"]),
              f"({time.perf_counter() - t0:.1f} s)")
        t0 = time.perf_counter()
        ssp = str(d / SSP_NAME)
        res = simulate_ssp(ssp, stop_time=stop, step_size=STICK_SLIP_STEP,
                           parameter_set=read_ssv(ssp, resource=STICK_SLIP_SSV))
        print(_line("fmpy simulate_ssp", res["time"] * STICK_SLIP_RATE, res["gouge.shear_stress"],
                    res["loader.velocity"]), f"({time.perf_counter() - t0:.1f} s)")
    core = run(resolve(preset="calibrated", overrides={
        **STICK_SLIP_GOUGE, **stick_slip_choices(), "strain_rate": STICK_SLIP_RATE,
        "strain_end": STICK_SLIP_RATE * stop, "output_interval": 1e-3}))
    print(_line("core, calibrated machine spring", core["strain"], core["shear_stress"], None))


if __name__ == "__main__":
    main()
