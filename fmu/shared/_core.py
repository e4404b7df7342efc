"""The core modules the FMU-side code uses, in one place.

In the repository these are the installed :mod:`stz_core`'s.  Inside an FMU the
build replaces this file by one that imports the private copy of the core
vendored next to it, so that a host process which imports another
``stz_core`` (or loads another build) still runs the code it was built with,
and that finds the FMU's native layer library (:func:`new_layer`).

Only ``registry`` is imported with this module; the others are imported on
first use, so that the CLI's parser, which reads only the loader's parameters,
starts without them, and an FMU whose layer runs in C never imports numba.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from stz_core import registry

if TYPE_CHECKING:
    from stz_core import bdf_state, grid, integrators, layer

__all__ = ["attach", "bdf_state", "compiled_engine", "grid", "integrators", "layer", "new_layer", "registry"]

#: The core modules imported on first use.
LAZY = frozenset({"bdf_state", "grid", "integrators", "layer"})


def __getattr__(name: str) -> Any:
    if name in LAZY:
        module = importlib.import_module(f"stz_core.{name}")
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def attach(resources: str | None) -> None:
    """Make the code of an instance's ``resources`` folder importable and find its native
    layer library (inside an FMU, see the vendored version); in the repository there is
    nothing to do."""


def compiled_engine() -> str:
    """Which implementation runs ``engine = compiled`` (for the FMU's log)."""
    return "numba (the repository's code, not an FMU's)"


def new_layer(params: Mapping[str, Any]) -> Any:
    """The gouge layer of a resolved parameter set: in the repository always
    :class:`stz_core.layer.GougeLayer` (inside an FMU the C layer where it can run)."""
    layer = importlib.import_module("stz_core.layer")
    return layer.GougeLayer(params, resolved=True)
