"""``StzGouge3``: the gouge layer as an FMI 3.0 co-simulation slave (pythonfmu3).

The model, its variables, units and parameters are the FMI 2.0 slave's
(:class:`stz_fmu.pythonfmu.gouge_model.GougeModel`); the FMI side is
:class:`stz_fmu.pythonfmu.shell3.FmuShell3`, the FMI 3.0 binding of the same shell.  FMI 3.0
adds the profiles across the layer as array outputs whose length is the
structural parameter ``n_cells``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

from . import fmi3_variables
from .gouge_model import GougeModel, registry
from .shell3 import FmuShell3

#: The structural parameter that sizes the arrays.
SIZE_PARAMETER = "n_cells"

#: Array outputs: name, unit, description.
ARRAY_OUTPUTS: tuple[tuple[str, str, str], ...] = (
    ("chi", "1", "compactivity at each cell centre (n_cells values, from y = -thickness/2 upwards)"),
    ("plastic_strain_rate", "1/s", "plastic strain rate at each cell centre (n_cells values)"),
    ("y", "m", "position of each cell centre across the layer (n_cells values; fixed after initialization)"),
)


class StzGouge3(GougeModel, FmuShell3):
    """Sheared granular gouge layer (Kothari-Elbanna STZ model), FMI 3.0 co-simulation slave."""

    STATE_FORMAT = "stz-gouge-fmi3-state/1"
    STRUCTURAL: ClassVar[frozenset[str]] = frozenset({SIZE_PARAMETER})
    MAX_ARRAY_LENGTH: ClassVar[int] = int(registry.REGISTRY[SIZE_PARAMETER].maximum)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        size_vr = next(vr for vr, v in self.vars.items() if v.name == SIZE_PARAMETER)
        getters = {
            "chi": lambda: self._profile(self._out.chi),
            "plastic_strain_rate": lambda: self._profile(self._out.plastic_strain_rate),
            "y": lambda: self._profile(self._layer.grid.y),
        }
        for name, _unit, text in ARRAY_OUTPUTS:
            self.register_variable(fmi3_variables.array_output(name, text, getters[name], size_vr))

    def _profile(self, values: Any) -> list[float]:
        """A profile of the layer, as long as ``n_cells`` says.  Before
        initialization ``n_cells`` may already differ from the layer's grid,
        which is built at exitInitializationMode; the profile then reads NaN
        (as many as ``n_cells``, within its range)."""
        n = self._values[SIZE_PARAMETER]
        if len(values) == n:
            return [float(v) for v in values]
        p = registry.REGISTRY[SIZE_PARAMETER]
        return [math.nan] * min(max(int(n), 0), int(p.maximum))
