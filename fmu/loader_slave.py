"""``SpringBlockLoader``: a spring-block loading machine as an FMI 2.0 co-simulation slave.

Input: the gouge's ``shear_stress`` (and ``load_velocity``).  Outputs: the
gouge's ``strain_rate`` = block velocity / thickness, the block position and
velocity, the spring stress.  The block's inertia means the outputs do not
depend on the current input, so coupling it with the gouge has no algebraic
loop.

``strain_rate`` is the block's *mean* velocity over the last communication
step divided by the thickness (before the first step: its initial velocity
over the thickness).  A gouge that holds this input over the same step then
shears by exactly the block's displacement / thickness.  The block starts at
``initial_velocity_fraction`` x the load point's velocity (default: moving
with it) with the spring unstretched.

Failure statuses are as for ``StzGouge`` (see :mod:`fmu.gouge_slave`).
"""

from __future__ import annotations

import math
from typing import Any

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from .clock import default_experiment, time_matches
from .fmi_variables import input_variable, output_variable, parameter_variable
from .loader_params import LOADER_DEFAULTS, LOADER_REGISTRY, ParameterError, resolve_loader
from .spring_block import BlockState, step

#: Loader parameters that are FMU inputs (their defaults are the start values).
INPUTS: tuple[str, ...] = ("load_velocity",)

#: Outputs: name, unit, description.
OUTPUTS: tuple[tuple[str, str, str], ...] = (
    ("strain_rate", "1/s",
     "shear strain rate imposed on the gouge: the block's mean velocity over the last step / thickness"),
    ("position", "m", "block position (slip of the block)"),
    ("velocity", "m/s", "block velocity at the end of the last step"),
    ("spring_stress", "Pa", "spring stress stiffness x (load point position - block position)"),
    ("load_position", "m", "position of the load point"),
)

STATE_FORMAT = "stz-spring-block-state/1"

class SpringBlockLoader(Fmi2Slave):
    """Spring-block loader for the gouge layer, co-simulation slave."""

    author = "stz-gouge developers"
    description = (
        "Load point at velocity load_velocity pulling a block of mass block_mass through a spring of "
        "stiffness stiffness; the block slides on a gouge layer of the given thickness"
    )
    license = "MIT"
    version = "1"
    default_experiment = default_experiment()

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._values: dict[str, float] = {
            k: float(v) for k, v in LOADER_DEFAULTS.items() if k not in INPUTS
        }
        self._inputs: dict[str, float] = {
            "load_velocity": float(LOADER_DEFAULTS["load_velocity"]),
            "shear_stress": 0.0,
        }
        self._params = resolve_loader()
        self._time = 0.0
        self._initialized = False
        self._refused: str | None = None
        self._block = self._initial_block()
        for name, p in LOADER_REGISTRY.items():
            if name in INPUTS:
                continue
            self.register_variable(parameter_variable(
                p, (lambda n=name: self._values[n]), (lambda v, n=name: self._set_parameter(n, v)),
            ))
        p = LOADER_REGISTRY["load_velocity"]
        self.register_variable(input_variable(
            "load_velocity", f"{p.description}; held over each step; allowed {p.range_text()}",
            lambda: self._inputs["load_velocity"], lambda v: self._set_input("load_velocity", v),
        ))
        self.register_variable(input_variable(
            "shear_stress", "shear stress of the gouge resisting the block, held over each step",
            lambda: self._inputs["shear_stress"], lambda v: self._set_input("shear_stress", v),
        ))
        for name, _unit, text in OUTPUTS:
            self.register_variable(output_variable(name, text, (lambda n=name: self._output(n))))

    def _initial_block(self) -> BlockState:
        v0 = self._inputs["load_velocity"] * self._params["initial_velocity_fraction"]
        return BlockState(0.0, 0.0, v0, v0)

    def _output(self, name: str) -> float:
        b = self._block
        if name == "strain_rate":
            return b.mean_velocity / self._params["thickness"]
        if name == "spring_stress":
            return self._params["stiffness"] * (b.load_position - b.position)
        return float(getattr(b, name))

    def _set_parameter(self, name: str, value: Any) -> None:
        if self._initialized:
            self.log(f"parameter '{name}' is fixed after initialization; the value {value!r} is ignored",
                     Fmi2Status.error)
            return
        self._values[name] = float(value)

    def _set_input(self, name: str, value: float) -> None:
        self._inputs[name] = float(value)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Start the FMU's clock at the master's start time."""
        self._time = float(start_time)

    def exit_initialization_mode(self) -> None:
        """Validate the parameters and set the block at the load point's velocity."""
        try:
            self._params = resolve_loader({**self._values, "load_velocity": self._inputs["load_velocity"]})
        except ParameterError as exc:
            self._refused = f"initialization refused: {exc}"  # see fmu.gouge_slave: never raise
            self.log(self._refused, Fmi2Status.error)
            return
        self._block = self._initial_block()
        self._initialized = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance the block exactly over the step; False (discard) with a
        logged message and the state unchanged on bad input or a time jump."""
        if not self._initialized:
            self.log(self._refused or "do_step called before initialization", Fmi2Status.error)
            return False
        if not time_matches(current_time, self._time):
            self.log(f"do_step refused: current_time = {current_time!r} s is not the FMU's time "
                     f"{self._time!r} s", Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"do_step refused: step size {step_size!r} s must be positive and finite",
                     Fmi2Status.error)
            return False
        stress = self._inputs["shear_stress"]
        if not math.isfinite(stress):
            self.log(f"do_step refused: input 'shear_stress' = {stress!r} is not finite", Fmi2Status.error)
            return False
        try:
            velocity = float(LOADER_REGISTRY["load_velocity"].validate(self._inputs["load_velocity"]))
        except ParameterError as exc:
            self.log(f"do_step refused: input {exc}", Fmi2Status.error)
            return False
        p = self._params
        self._block = step(self._block, step_size, velocity, stress, p["block_mass"], p["stiffness"])
        self._time = current_time + step_size
        return True

    def _get_fmu_state(self) -> dict[str, Any]:
        """The full state: parameters, inputs, clock and the block's motion."""
        b = self._block
        return {
            "format": STATE_FORMAT,
            "initialized": self._initialized,
            "time": self._time,
            "values": dict(self._values),
            "params": dict(self._params),
            "inputs": dict(self._inputs),
            "block": [b.load_position, b.position, b.velocity, b.mean_velocity],
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`_get_fmu_state` (or its JSON round trip)."""
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            self.log("setFMUstate ignored: not a SpringBlockLoader state", Fmi2Status.error)
            return
        self._initialized = bool(state["initialized"])
        self._time = float(state["time"])
        self._values = {k: float(v) for k, v in state["values"].items()}
        self._params = {k: float(v) for k, v in state["params"].items()}
        self._inputs = {k: float(v) for k, v in state["inputs"].items()}
        self._block = BlockState(*(float(x) for x in state["block"]))
