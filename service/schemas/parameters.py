"""Pydantic models generated from the parameter registry.

Each registry entry becomes one field with the registry's kind, bounds,
unit and description; the service limits of :mod:`stz_service.settings` tighten
the grid size and the strain.  Extra fields are refused, numbers are strict
(no strings, no booleans) and NaN or infinity are refused.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from stz_core.registry import PRESET_DESCRIPTIONS, PRESETS, REGISTRY, Parameter

from ..settings import MAX_N_CELLS, MAX_STRAIN_END

#: Upper bounds that the service puts on top of the registry's.
SERVICE_MAXIMA: dict[str, float] = {"n_cells": MAX_N_CELLS, "strain_end": MAX_STRAIN_END}

PresetName = Literal[tuple(PRESETS)]  # type: ignore[valid-type]


def _annotation(p: Parameter, *, limited: bool) -> Any:
    """The field type of one parameter, with its bounds as constraints."""
    if p.kind == "choice":
        return Literal[p.choices]
    bounds: dict[str, float] = {}
    maximum = p.maximum
    if limited and p.name in SERVICE_MAXIMA:
        maximum = SERVICE_MAXIMA[p.name] if maximum is None else min(maximum, SERVICE_MAXIMA[p.name])
    if p.minimum is not None:
        bounds["ge" if p.min_inclusive else "gt"] = p.minimum
    if maximum is not None:
        bounds["le" if p.max_inclusive else "lt"] = maximum
    if p.kind == "integer":
        return Annotated[int, Field(strict=True, **bounds)]
    return Annotated[
        float,
        Field(strict=True, allow_inf_nan=False, **bounds),
    ]


def _field(p: Parameter, default: Any) -> Any:
    """The field's documentation: description, unit, symbol, group, range, registry default."""
    extra = {
        "unit": p.unit,
        "symbol": p.symbol,
        "group": p.group,
        "range": p.range_text(),
        "registry_default": p.default,
    }
    return Field(default, description=f"{p.description} ({p.unit or 'choice'})", json_schema_extra=extra)


_STRICT = ConfigDict(extra="forbid")


def _overrides_model() -> type[BaseModel]:
    fields: dict[str, Any] = {
        name: (_annotation(p, limited=True) | None, _field(p, None)) for name, p in REGISTRY.items()
    }
    return create_model(
        "ParameterOverrides",
        __config__=_STRICT,
        __doc__="Values to override; unset names keep the scenario's, preset's or registry's value.",
        **fields,
    )


def _resolved_model() -> type[BaseModel]:
    fields: dict[str, Any] = {
        name: (_annotation(p, limited=False), _field(p, ...)) for name, p in REGISTRY.items()
    }
    return create_model(
        "ResolvedParameters",
        __config__=ConfigDict(extra="forbid"),
        __doc__="A full parameter set, as a run uses it.",
        **fields,
    )


ParameterOverrides = _overrides_model()
ResolvedParameters = _resolved_model()


def overrides_dict(model: BaseModel) -> dict[str, float | int | str]:
    """The values that were given (null counts as not given)."""
    return {k: v for k, v in model.model_dump(exclude_unset=True).items() if v is not None}


class ParameterPublic(BaseModel):
    """One registry entry."""

    name: str
    symbol: str
    unit: str
    default: float | int | str
    description: str
    group: str
    kind: Literal["real", "integer", "choice"]
    minimum: float | None = None
    maximum: float | None = None
    min_inclusive: bool
    max_inclusive: bool
    choices: list[str] = Field(default_factory=list)
    range: str = Field(description="the allowed range in interval notation")
    service_maximum: float | None = Field(None, description="the service's tighter upper bound, if any")


class PresetPublic(BaseModel):
    """A named set of overrides on top of the defaults."""

    name: str
    description: str
    values: dict[str, float | int | str]


class ParametersPublic(BaseModel):
    """The registry and the presets."""

    parameters: list[ParameterPublic]
    presets: list[PresetPublic]
    default_preset: str


def parameter_public(p: Parameter) -> ParameterPublic:
    """The public form of one registry entry."""
    return ParameterPublic(
        name=p.name,
        symbol=p.symbol,
        unit=p.unit,
        default=p.default,
        description=p.description,
        group=p.group,
        kind=p.kind,
        minimum=p.minimum,
        maximum=p.maximum,
        min_inclusive=p.min_inclusive,
        max_inclusive=p.max_inclusive,
        choices=list(p.choices),
        range=p.range_text(),
        service_maximum=SERVICE_MAXIMA.get(p.name),
    )


def presets_public() -> list[PresetPublic]:
    """Every preset."""
    return [
        PresetPublic(name=n, description=PRESET_DESCRIPTIONS.get(n, ""), values=dict(v))
        for n, v in PRESETS.items()
    ]
