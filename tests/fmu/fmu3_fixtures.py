"""Shared set-up of the FMI 3.0 FMU tests: the session's one build (shared
with the FMI 2.0 tests) and the direct core, stepped with the same steps,
with its profiles as a reference.

A test module imports the fixtures it uses (``fmu3_fixture`` is the fixture
``fmu3``, ``fmu3_source_hash_fixture`` is ``fmu3_source_hash``)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmu_fixtures import OUTPUT_NAMES, build_once

from stz_core.layer import GougeLayer

#: The array outputs and the LayerOutputs fields they are.
PROFILES = ("chi", "plastic_strain_rate")


@pytest.fixture(scope="session", name="fmu3")
def fmu3_fixture(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """StzGouge3.fmu of the working tree, from the session's build."""
    result = build_once(tmp_path_factory)
    assert result.gouge3 is not None
    return result.gouge3


@pytest.fixture(scope="session", name="fmu3_source_hash")
def fmu3_source_hash_fixture(fmu3: Path) -> str:
    """The hash in the name of the FMI 3.0 unit's private package."""
    import zipfile

    with zipfile.ZipFile(fmu3) as z:
        names = {n.split("/")[1] for n in z.namelist() if n.startswith("resources/stzgouge3_")}
    packages = [n for n in names if n.endswith("_code")]
    assert len(packages) == 1, names
    return packages[0][len("stzgouge3_"):-len("_code")]


def step_core_profiles(params: Mapping[str, Any], steps: Sequence[float],
                       inputs: Iterable[tuple[float, float]] | None = None) -> dict[str, np.ndarray]:
    """The core layer stepped with ``steps``, holding (strain_rate, rho) over
    each; scalar outputs and profiles at every point (rows: points), and the
    grid's cell centres under ``y``."""
    layer = GougeLayer(params)
    if inputs is None:
        inputs = [(float(params["strain_rate"]), float(params["rho"]))] * len(steps)
    outs = [layer.outputs()]
    for h, (g, r) in zip(steps, inputs, strict=True):
        outs.append(layer.advance(h, g, r))
    ref = {name: np.array([getattr(o, name) for o in outs]) for name in (*OUTPUT_NAMES, *PROFILES)}
    ref["y"] = np.array(layer.grid.y)
    return ref
