"""Communication-point bookkeeping shared by both slaves: the default
experiment and the check of the master's ``current_time``."""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import _core

#: Relative tolerance of the check of ``current_time`` against the FMU's own time.
TIME_TOLERANCE = 1e-10


@dataclass(frozen=True)
class DefaultExperiment:
    """The attributes pythonfmu and pythonfmu3 read from a slave's default experiment."""

    start_time: float
    stop_time: float
    step_size: float
    tolerance: float


def default_experiment() -> DefaultExperiment:
    """A run to the registry's ``strain_end`` at its ``strain_rate``, with one
    communication step per ``output_interval`` of strain."""
    d = _core.registry.DEFAULTS
    rate = float(d["strain_rate"])
    return DefaultExperiment(
        start_time=0.0,
        stop_time=float(d["strain_end"]) / rate,
        step_size=float(d["output_interval"]) / rate,
        tolerance=float(d["rtol"]),
    )


def time_matches(current_time: float, own_time: float) -> bool:
    """Whether the master's ``current_time`` is the FMU's own time (to rounding)."""
    scale = max(abs(current_time), abs(own_time))
    return math.isfinite(current_time) and abs(current_time - own_time) <= TIME_TOLERANCE * scale
