"""The parameter registry: validation, presets, parsing, generated tables."""

from __future__ import annotations

import math

import pytest

from stz_core import registry as reg


def test_table1_values_as_printed():
    d = reg.resolve("table1")
    printed = {
        "pressure": 40e6, "grain_size": 350e-6, "grain_density": 1600.0, "shear_modulus": 109e6,
        "D0": 1.0, "chi_hat": 0.3, "chi_tilde": 0.18, "A": 0.30, "B": 3.7e-3, "R0": 1.0,
        "A0": 0.01, "eps0": 1.5, "eps_z": 0.5, "eps1": 0.3, "xi0": 0.004, "tau_fr": 0.013,
        "rho": 5e-4,
    }
    for k, v in printed.items():
        assert d[k] == v, k


def test_required_names_exist_with_units():
    for name in ["pressure", "grain_size", "grain_density", "shear_modulus", "D0", "chi_hat",
                 "chi_tilde", "A", "B", "R0", "A0", "eps0", "eps_z", "eps1", "xi0", "tau_fr",
                 "strain_rate", "rho", "thickness", "n_cells", "strain_end", "band_window"]:
        p = reg.REGISTRY[name]
        assert p.description and p.unit is not None
        p.validate(p.default)


@pytest.mark.parametrize(
    ("name", "value", "fragment"),
    [
        ("pressure", -1.0, "outside the allowed range"),
        ("pressure", math.nan, "not a finite number"),
        ("rho", math.inf, "not a finite number"),
        ("n_cells", 10.5, "not an integer"),
        ("n_cells", "12", "not a number"),
        ("diffusion_form", "cubic", "not one of"),
        ("A", 0.0, "outside the allowed range"),
    ],
)
def test_validation_messages_name_the_parameter(name, value, fragment):
    with pytest.raises(reg.ParameterError, match=fragment) as err:
        reg.resolve(overrides={name: value})
    assert f"'{name}'" in str(err.value)


def test_unknown_names_and_presets():
    with pytest.raises(reg.ParameterError, match=r"unknown parameter 'presure'.*pressure"):
        reg.resolve(overrides={"presure": 1e6})
    with pytest.raises(reg.ParameterError, match="unknown preset"):
        reg.resolve("nope")


def test_cross_check_on_the_yield_parameter():
    with pytest.raises(reg.ParameterError, match="mu0"):
        reg.resolve(overrides={"A": 0.1, "B": 1.0})


def test_parse_assignments():
    got = reg.parse_assignments(["n_cells=64", "rho=1e-3", "diffusion_form=quadratic"])
    assert got == {"n_cells": 64, "rho": 1e-3, "diffusion_form": "quadratic"}
    for bad in ["n_cells", "rho=abc", "rho=nan", "x=1"]:
        with pytest.raises(reg.ParameterError):
            reg.parse_assignments([bad])


def test_precedence_preset_then_base_then_overrides(tmp_path, monkeypatch):
    d = reg.resolve(None, {"rho": 1e-3}, base={"rho": 0.0, "xi0": 0.0})
    assert d["rho"] == 1e-3 and d["xi0"] == 0.0


def test_every_preset_file_is_valid_and_explained():
    for name, values in reg.PRESETS.items():
        reg.resolve(name)
        assert reg.PRESET_DESCRIPTIONS[name]
        for key in values:
            assert key in reg.PRESET_REASONS[name], f"preset {name} gives no reason for {key}"


def test_markdown_table_lists_every_parameter():
    table = reg.markdown_table()
    for name in reg.REGISTRY:
        assert f"`{name}`" in table
