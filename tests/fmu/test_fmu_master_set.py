"""A master that sets a variable means it (issue 18): the gouge FMUs apply over
the preset exactly the parameters the master set before the end of
initialization, whatever their values; the others keep the preset's values.
The case of the issue: machine_stiffness = 0 (the registry default, a rigid
machine) under preset calibrated (a machine spring) ran with the spring."""

from __future__ import annotations

import pytest
from stz_fmu.hosts import host, host3

from stz_core.layer import GougeLayer
from stz_core.registry import DEFAULTS, PRESETS, resolve

N = 20
RATE, DT, STEPS = 100.0, 2e-5, 5


def _load(fmus, version: int, start: dict):
    if version == 2:
        return host.load(fmus.gouge, "g", start)
    return host3.load3(fmus.gouge3, "g", start)


def _read(slave, version: int, names: list[str]) -> list[float]:
    return slave.get_reals(names) if version == 2 else slave.get_floats(names)


def _core_stress(params: dict) -> float:
    layer = GougeLayer(params)
    out = None
    for _ in range(STEPS):
        out = layer.advance(DT, RATE, 0.0)
    return out.shear_stress


def _fmu_stress(slave, version: int) -> float:
    t = 0.0
    for _ in range(STEPS):
        slave.fmu.doStep(t, DT)
        t += DT
    return _read(slave, version, ["shear_stress"])[0]


@pytest.mark.parametrize("version", [2, 3])
def test_a_default_value_set_under_a_preset_that_changes_it_is_applied(fmus, version):
    assert PRESETS["calibrated"]["machine_stiffness"] != DEFAULTS["machine_stiffness"] == 0.0
    start = {"preset": "calibrated", "machine_stiffness": 0.0, "n_cells": N, "strain_rate": RATE, "rho": 0.0}
    slave = _load(fmus, version, start)
    try:
        assert _read(slave, version, ["machine_stiffness", "A"]) == [0.0, PRESETS["calibrated"]["A"]]
        got = _fmu_stress(slave, version)
    finally:
        slave.close()
    rigid = _core_stress(resolve("calibrated", {"machine_stiffness": 0.0, "n_cells": N}))
    spring = _core_stress(resolve("calibrated", {"n_cells": N}))
    assert abs(rigid - spring) > 1e-3 * abs(rigid)  # the two machines differ measurably here
    assert got == pytest.approx(rigid, rel=1e-9)


@pytest.mark.parametrize("version", [2, 3])
def test_parameters_the_master_did_not_set_keep_the_presets_values(fmus, version):
    slave = _load(fmus, version, {"preset": "calibrated", "n_cells": N})
    try:
        names = ["machine_stiffness", "A", "B", "init_amplitude", "pressure"]
        expected = resolve("calibrated", {"n_cells": N})
        assert _read(slave, version, names) == [expected[n] for n in names]
    finally:
        slave.close()


@pytest.mark.parametrize("version", [2, 3])
def test_a_master_that_writes_every_start_value_sets_them_all(fmus, version):
    """A master that writes every parameter's start value (the registry's defaults, as the
    model description lists them) sets them all: the preset then changes nothing it covers."""
    slave = _load(fmus, version, {"preset": "calibrated", "A": DEFAULTS["A"], "B": DEFAULTS["B"],
                                  "n_cells": N})
    try:
        assert _read(slave, version, ["A", "B", "machine_stiffness"]) == [
            DEFAULTS["A"], DEFAULTS["B"], PRESETS["calibrated"]["machine_stiffness"]]
    finally:
        slave.close()
