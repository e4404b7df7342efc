"""The spring-block co-simulation figure, through the fmu package's co-simulation.

The FMUs are built into a temporary folder with :func:`fmu.build.build` and run
with :func:`fmu.cosim.cosimulate` (the ``stz cosim`` machinery); this module
only draws the result in the report's style and writes its CSV.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from stz_core import plotting

from .figures import FigureInfo, _save, write_table


class CosimUnavailableError(RuntimeError):
    """The co-simulation could not be run; the message says why."""


def cosim_figure(preset: str, folder: Path, stop_time: float | None = None) -> FigureInfo:
    """Run the gouge FMU on the spring-block loader FMU with ``preset`` and
    write ``cosim.png/.svg/.csv`` into ``folder``."""
    try:
        from fmu.build import build
        from fmu.cosim import CosimError, cosimulate
    except ImportError as exc:  # the fmu package or its dependencies are missing
        raise CosimUnavailableError(f"the fmu package cannot be imported: {exc}") from None
    with tempfile.TemporaryDirectory(prefix="stz_report_fmu_") as tmp:
        try:
            built = build(Path(tmp))
            result = cosimulate(built.gouge, built.loader, {"preset": preset}, {}, stop_time, None)
        except CosimError as exc:
            raise CosimUnavailableError(f"the co-simulation failed: {exc}") from None
    s = result.series
    fig = plotting.new_figure(9.0, 3.4)
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(s["load_position"] * 1e3, s["shear_stress"] / 1e6, color="k", label="gouge shear stress")
    ax1.plot(s["load_position"] * 1e3, s["spring_stress"] / 1e6, "--", color="#d62728", label="spring stress")
    ax1.set_xlabel("load-point displacement (mm)")
    ax1.set_ylabel("stress (MPa)")
    ax1.legend(fontsize=7)
    ax2.plot(s["time"] * 1e3, s["velocity"], color="k", label="block")
    ax2.axhline(float(result.loader_values["load_velocity"]), color="0.6", lw=0.8, label="load point")
    ax2.set_xlabel("time (ms)")
    ax2.set_ylabel("block velocity (m/s)")
    ax2.legend(fontsize=7)
    _save(fig, folder, "cosim")
    names = ["time", "load_position", "position", "velocity", "spring_stress", "shear_stress",
             "strain", "localization_fraction"]
    write_table(folder / "cosim.csv", names, list(zip(*(s[n] for n in names), strict=True)))
    lv = result.loader_values
    return FigureInfo(
        "cosim", "Spring-block co-simulation",
        f"The gouge FMU (preset `{preset}`) driven by the spring-block loader FMU (stiffness "
        f"{lv['stiffness']:g} Pa/m, block mass {lv['block_mass']:g} kg/m^2, load velocity "
        f"{lv['load_velocity']:g} m/s), co-simulated to t = {float(s['time'][-1]):g} s with the "
        f"fmu package's defaults; left: stresses against load-point displacement, right: block "
        f"velocity.",
    )
