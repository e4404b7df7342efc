"""``StzGouge``: the gouge layer as an FMI 2.0 co-simulation slave (pythonfmu).

A thin layer over :class:`stz_core.layer.GougeLayer`: parameters are the
registry's, each ``do_step`` is one ``advance(step_size, strain_rate, rho)``
with the inputs held over the step, and the outputs are the layer's.

Failure statuses.  pythonfmu 0.7's C wrapper turns a Python exception into
``fmi2Fatal`` and frees the Python object, and maps ``do_step`` returning
False to ``fmi2Discard``.  So ``do_step`` never raises: a bad input, a time
jump or a solver failure returns ``fmi2Discard`` with the state unchanged, and
logs a message naming the problem (status ``fmi2Error`` in the log for bad
input and jumps, ``fmi2Discard`` for a solver failure).  Parameters outside
the registry's ranges are refused at ``exitInitializationMode`` by a logged
message (status ``fmi2Error``) naming the parameter, and every later step
returns ``fmi2Discard`` with that message: raising there would become
``fmi2Fatal``, after which pythonfmu 0.7 cannot free the instance safely
(it releases the Python objects twice).
"""

from __future__ import annotations

from typing import Any

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from . import _core
from .clock import default_experiment, time_matches
from .fmi_variables import input_variable, output_variable, parameter_variable, string_parameter

registry = _core.registry
layer_module = _core.layer

#: Registry entries that are FMU inputs rather than parameters.
INPUTS: tuple[str, ...] = ("strain_rate", "rho")

#: Registry entries that are not FMU variables, and why.
NOT_VARIABLES: dict[str, str] = {
    "strain_end": "the master chooses the stop time",
    "output_interval": "the master chooses the communication points",
}

#: Outputs: name, unit, description (the names are fields of LayerOutputs).
OUTPUTS: tuple[tuple[str, str, str], ...] = (
    ("shear_stress", "Pa", "shear stress s on the layer"),
    ("slip", "m", "slip across the layer: thickness x layer-mean plastic strain"),
    ("localization_fraction", "1",
     "share of the plastic flow inside a window of width band_window x thickness around its peak "
     "(uniform flow gives band_window, a narrow band about 1)"),
    ("mu", "1", "stress ratio s / p"),
    ("band_width", "m", "full width at half maximum of the plastic strain rate across the layer"),
    ("chi_max", "1", "largest compactivity in the layer"),
    ("chi_mean", "1", "layer-mean compactivity"),
    ("mean_plastic_strain_rate", "1/s", "layer-mean plastic strain rate"),
    ("strain", "1", "imposed shear strain: the integral of strain_rate"),
)

#: Version tag of the serialized state.
STATE_FORMAT = "stz-gouge-fmu-state/1"


def fmu_parameters() -> list[Any]:
    """The registry parameters that are FMU parameters, in registry order."""
    return [p for name, p in registry.REGISTRY.items() if name not in INPUTS and name not in NOT_VARIABLES]


class StzGouge(Fmi2Slave):
    """Sheared granular gouge layer (Kothari-Elbanna STZ model), co-simulation slave."""

    author = "stz-gouge developers"
    description = (
        "Kothari-Elbanna shear-transformation-zone model of a sheared granular fault gouge layer: "
        "imposed strain rate and vibration intensity in, shear stress, slip and localization out"
    )
    license = "MIT"
    version = "1"
    default_experiment = default_experiment()

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._values: dict[str, Any] = {p.name: p.default for p in fmu_parameters()}
        self._preset: str = registry.DEFAULT_PRESET
        self._inputs: dict[str, float] = {n: float(registry.REGISTRY[n].default) for n in INPUTS}
        self._layer = layer_module.GougeLayer(registry.resolve())
        self._out = self._layer.outputs()
        self._time = 0.0
        self._initialized = False
        self._refused: str | None = None
        self.register_variable(string_parameter(
            "preset",
            "named parameter set applied under the parameters set to non-default values; one of "
            + ", ".join(sorted(registry.PRESETS)),
            lambda: self._preset, self._set_preset,
        ))
        for p in fmu_parameters():
            self.register_variable(parameter_variable(
                p, (lambda n=p.name: self._values[n]), (lambda v, n=p.name: self._set_parameter(n, v)),
            ))
        for name in INPUTS:
            p = registry.REGISTRY[name]
            self.register_variable(input_variable(
                name, f"{p.description}, held over each step; allowed {p.range_text()}",
                (lambda n=name: self._inputs[n]), (lambda v, n=name: self._set_input(n, v)),
            ))
        for name, _unit, text in OUTPUTS:
            self.register_variable(output_variable(name, text, (lambda n=name: getattr(self._out, n))))

    # ----------------------------------------------------------------- setters
    def _set_parameter(self, name: str, value: Any) -> None:
        if self._initialized:
            self.log(f"parameter '{name}' is fixed after initialization; the value {value!r} is ignored",
                     Fmi2Status.error)
            return
        self._values[name] = value

    def _set_preset(self, value: str) -> None:
        if self._initialized:
            self.log(f"parameter 'preset' is fixed after initialization; {value!r} is ignored",
                     Fmi2Status.error)
            return
        self._preset = value

    def _set_input(self, name: str, value: float) -> None:
        self._inputs[name] = float(value)

    # ----------------------------------------------------------------- life cycle
    def resolved_parameters(self) -> dict[str, Any]:
        """The parameter set of the layer: the preset, then every parameter
        whose value differs from its registry default (a master that writes
        all start values therefore does not undo the preset)."""
        overrides = {k: v for k, v in self._values.items() if v != registry.DEFAULTS[k]}
        return registry.resolve(preset=self._preset, overrides=overrides)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Start the FMU's clock at the master's start time."""
        self._time = float(start_time)

    def exit_initialization_mode(self) -> None:
        """Build the layer from the parameters; refuse values the registry refuses."""
        try:
            params = self.resolved_parameters()
        except registry.ParameterError as exc:
            # Raising here would become fmi2Fatal, after which pythonfmu 0.7
            # cannot even free the instance safely; refuse by message instead.
            self._refused = f"initialization refused: {exc}"
            self.log(self._refused, Fmi2Status.error)
            return
        self._layer = layer_module.GougeLayer(params)
        self._values = {k: params[k] for k in self._values}  # report the values in use
        self._out = self._layer.outputs()
        self._initialized = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One ``advance`` over ``step_size`` with the inputs held; False (discard)
        with a logged message and the state unchanged on any problem."""
        if not self._initialized:
            self.log(self._refused or "do_step called before initialization", Fmi2Status.error)
            return False
        if not time_matches(current_time, self._time):
            self.log(
                f"do_step refused: current_time = {current_time!r} s is not the FMU's time "
                f"{self._time!r} s (a jump of {current_time - self._time!r} s); restore a state "
                "with setFMUstate to go back", Fmi2Status.error)
            return False
        try:
            out = self._layer.advance(step_size, self._inputs["strain_rate"], self._inputs["rho"])
        except registry.ParameterError as exc:
            self.log(f"do_step at t = {current_time!r} s refused: {exc}; the state is unchanged",
                     Fmi2Status.error)
            return False
        except layer_module.SolverError as exc:
            self.log(f"do_step at t = {current_time!r} s discarded: {exc}; the state is unchanged",
                     Fmi2Status.discard)
            return False
        self._out = out
        self._time = current_time + step_size
        return True

    # ----------------------------------------------------------------- state
    def _get_fmu_state(self) -> dict[str, Any]:
        """The full state: parameters, inputs, clock and the whole layer state
        (chi field, stress, strains and the integrator's next step size)."""
        return {
            "format": STATE_FORMAT,
            "initialized": self._initialized,
            "time": self._time,
            "preset": self._preset,
            "values": dict(self._values),
            "params": dict(self._layer.params),
            "inputs": dict(self._inputs),
            "layer": self._layer.get_state().to_dict(),
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`_get_fmu_state` (or its JSON round trip)."""
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            self.log("setFMUstate ignored: not a StzGouge state", Fmi2Status.error)
            return
        if dict(state["params"]) != dict(self._layer.params):
            self._layer = layer_module.GougeLayer(state["params"])
        self._layer.set_state(layer_module.LayerState.from_dict(state["layer"]))
        self._initialized = bool(state["initialized"])
        self._time = float(state["time"])
        self._preset = str(state["preset"])
        self._values = dict(state["values"])
        self._inputs = {k: float(v) for k, v in state["inputs"].items()}
        self._out = self._layer.outputs()
