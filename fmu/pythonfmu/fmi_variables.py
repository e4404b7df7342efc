"""FMI variables generated from registry parameters, shared by both slaves.

A :class:`stz_core.registry.Parameter` becomes an FMI parameter of the same
name: Real for ``real``, Integer for ``integer`` and String for ``choice``.
pythonfmu writes no units, ranges or descriptions of its own beyond what is
given here; :mod:`stz_fmu.shared.model_description` adds units and ranges to the XML in
the build.  Non-Real variables get an explicit variability (FMI requires it
for validation).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Variability
from pythonfmu.variables import Integer, Real, ScalarVariable, String

from .shell_base import describe

__all__ = ["describe", "input_variable", "output_variable", "parameter_variable", "string_parameter"]

Getter = Callable[[], Any]
Setter = Callable[[Any], None]


def parameter_variable(param: Any, getter: Getter, setter: Setter) -> ScalarVariable:
    """A fixed FMI parameter for a registry :class:`Parameter`."""
    common: dict[str, Any] = {
        "causality": Fmi2Causality.parameter,
        "variability": Fmi2Variability.fixed,
        "description": describe(param),
        "getter": getter,
        "setter": setter,
    }
    if param.kind == "integer":
        return Integer(param.name, **common)
    if param.kind == "choice":
        return String(param.name, **common)
    return Real(param.name, **common)


def string_parameter(name: str, description: str, getter: Getter, setter: Setter) -> ScalarVariable:
    """A fixed String parameter that is not in a registry (the ``preset``)."""
    return String(
        name,
        causality=Fmi2Causality.parameter,
        variability=Fmi2Variability.fixed,
        description=description,
        getter=getter,
        setter=setter,
    )


def input_variable(name: str, description: str, getter: Getter, setter: Setter) -> ScalarVariable:
    """A continuous Real input (its start value is read through ``getter``)."""
    return Real(
        name,
        causality=Fmi2Causality.input,
        variability=Fmi2Variability.continuous,
        description=description,
        getter=getter,
        setter=setter,
    )


def output_variable(name: str, description: str, getter: Getter) -> ScalarVariable:
    """A continuous Real output with ``initial="exact"`` (its value before the
    first step is defined by the initial state)."""
    return Real(
        name,
        causality=Fmi2Causality.output,
        variability=Fmi2Variability.continuous,
        initial=Fmi2Initial.exact,
        description=description,
        getter=getter,
    )
