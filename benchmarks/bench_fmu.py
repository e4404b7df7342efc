"""Benchmark: StzGouge.fmu stepped by fmpy against the core stepped directly.

One paper scenario is run to a given strain with a fixed communication step,
(a) through the FMU with fmpy's FMU2Slave (doStep, then getReal of every
output, as a master does) and (b) with ``GougeLayer.advance`` at the same
steps.  The stepping loops are timed in process CPU time (the FMU runs inside this
process; CPU time is far less disturbed than wall time by other jobs on a
shared machine), after one untimed warm-up of each; the FMU is instantiated
and initialized before the clock starts.  Each configuration is repeated,
interleaved, and the median is reported, with the ratio FMU / direct and the
per-step overhead in microseconds.  The overhead is measured within each FMU
run as its loop time minus the time spent inside the layer's ``advance``
(the FMU's vendored ``GougeLayer.advance`` is wrapped with a clock), which is
far less noisy than the difference of two runs; "overhead / direct" is that
overhead relative to the direct run, i.e. the ratio the FMU costs beyond
direct stepping.  The two runs are also checked to give the same answer.

    python benchmarks/bench_fmu.py [--repeats 5] [--markdown]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from fmu import host
from fmu.build import build
from fmu.gouge_slave import OUTPUTS, fmu_parameters
from stz_core.layer import GougeLayer
from stz_core.registry import DEFAULTS
from stz_core.scenarios import get

OUTPUT_NAMES = [name for name, _, _ in OUTPUTS]


def scenario_params(name: str, n_cells: int, strain: float) -> dict:
    """The scenario's parameters on the given grid, run to ``strain``."""
    return get(name).params(overrides={"n_cells": n_cells, "strain_end": strain})


def time_direct(params: dict, dt: float, n_steps: int) -> tuple[float, float]:
    """Seconds for n steps of GougeLayer.advance; final shear stress."""
    layer = GougeLayer(params)
    g, r = float(params["strain_rate"]), float(params["rho"])
    t0 = time.process_time()
    for _ in range(n_steps):
        out = layer.advance(dt, g, r)
    return time.process_time() - t0, out.shear_stress


class AdvanceClock:
    """Wraps ``GougeLayer.advance`` of the FMU's own (vendored) core to add up the
    CPU time spent inside it, so that the FMU's overhead per step is measured
    within one run rather than as a difference of two noisy runs."""

    def __init__(self, layer_module: object) -> None:
        self.cls = layer_module.GougeLayer  # type: ignore[attr-defined]
        self.original = self.cls.advance
        self.inside = 0.0
        clock = self

        def advance(layer: object, *args: object) -> object:
            t0 = time.process_time()
            try:
                return clock.original(layer, *args)
            finally:
                clock.inside += time.process_time() - t0

        self.cls.advance = advance

    def restore(self) -> None:
        self.cls.advance = self.original


def time_fmu(fmu_file: Path, source_hash: str, params: dict, dt: float,
             n_steps: int) -> tuple[float, float, float]:
    """CPU seconds for n fmpy doStep calls with all outputs read after each,
    the part of it spent inside the layer's advance, and the final shear stress."""
    names = {p.name for p in fmu_parameters()}
    start = {k: v for k, v in params.items() if k in names and v != DEFAULTS[k]}
    start.update(strain_rate=float(params["strain_rate"]), rho=float(params["rho"]))
    s = host.load(fmu_file, "bench", start)
    clock = AdvanceClock(sys.modules[f"stzgouge_{source_hash}_code.stz_core.layer"])
    vrs = [s.vr(n) for n in OUTPUT_NAMES]
    i_stress = OUTPUT_NAMES.index("shear_stress")
    try:
        t = 0.0
        t0 = time.process_time()
        for k in range(n_steps):
            s.fmu.doStep(t, dt)
            t = (k + 1) * dt
            values = s.fmu.getReal(vrs)
        elapsed = time.process_time() - t0
    finally:
        clock.restore()
        s.close()
    return elapsed, clock.inside, values[i_stress]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="r100-frictional-unvibrated")
    ap.add_argument("--strain", type=float, default=1.0, help="imposed strain of each run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table row per case")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        built = build(Path(tmp))
        rows = []
        #: (cells, strain per communication step, strain of the run): the
        #: paper's grid at the output interval; a small grid; and tiny steps
        #: whose physics is cheap, so that the fixed cost per step shows
        cases = ((200, 0.01, args.strain), (40, 0.01, args.strain), (40, 1e-5, 0.01))
        for n_cells, strain_step, strain in cases:
            p = scenario_params(args.scenario, n_cells, strain)
            rate = float(p["strain_rate"])
            dt = strain_step / rate
            n_steps = round(strain / strain_step)
            time_direct(p, dt, n_steps)  # warm-up
            time_fmu(built.gouge, built.source_hash, p, dt, n_steps)
            direct, fmu, overhead = [], [], []
            for i in range(args.repeats):  # interleaved, alternating which goes first
                if i % 2:
                    tf, inside, sf = time_fmu(built.gouge, built.source_hash, p, dt, n_steps)
                    td, sd = time_direct(p, dt, n_steps)
                else:
                    td, sd = time_direct(p, dt, n_steps)
                    tf, inside, sf = time_fmu(built.gouge, built.source_hash, p, dt, n_steps)
                direct.append(td)
                fmu.append(tf)
                overhead.append((tf - inside) / n_steps)
                if abs(sf - sd) > 1e-10 * abs(sd):
                    raise SystemExit(f"FMU and core disagree: {sf!r} vs {sd!r}")
            md, mf = statistics.median(direct), statistics.median(fmu)
            over = statistics.median(overhead)
            rows.append((n_cells, dt, n_steps, md, mf, mf / md, over * 1e6, over * n_steps / md))
    header = ("| n_cells | step (s) | steps | direct CPU (s) | FMU CPU (s) | FMU / direct "
              "| overhead per step (µs) | overhead / direct |")
    if args.markdown:
        print(header)
        print("|---|---|---|---|---|---|---|---|")
    for n_cells, dt, n, md, mf, ratio, over, share in rows:
        if args.markdown:
            print(f"| {n_cells} | {dt:g} | {n} | {md:.3f} | {mf:.3f} | {ratio:.3f} | {over:.0f} "
                  f"| {share:.3f} |")
        else:
            print(f"n_cells={n_cells} step={dt:g} s steps={n}: direct {md:.3f} s, FMU {mf:.3f} s, "
                  f"ratio {ratio:.3f}, overhead {over:.0f} us/step ({share:.1%} of direct)")


if __name__ == "__main__":
    main()
