"""Kothari-Elbanna STZ model of a sheared granular gouge layer.

The public names: the parameter registry, the steppable layer, runs,
steady states, scenarios, run specifications and sweeps.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("stz-gouge")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

from .layer import GougeLayer, LayerOutputs, LayerState, SolverError
from .loading import LoadingHistory, Schedule, VibrationEpisode
from .registry import PRESETS, REGISTRY, Parameter, ParameterError, resolve
from .run import RunResult, run
from .scenarios import SCENARIOS, Scenario
from .spec import ResolvedRun, RunSpec

__all__ = [
    "PRESETS",
    "REGISTRY",
    "SCENARIOS",
    "GougeLayer",
    "LayerOutputs",
    "LayerState",
    "LoadingHistory",
    "Parameter",
    "ParameterError",
    "ResolvedRun",
    "RunResult",
    "RunSpec",
    "Scenario",
    "Schedule",
    "SolverError",
    "VibrationEpisode",
    "__version__",
    "resolve",
    "run",
]
