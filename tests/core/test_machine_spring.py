"""The loading-machine spring in series with the layer (option ``machine_stiffness``)."""

from __future__ import annotations

import numpy as np
import pytest

from stz_core.layer import GougeLayer
from stz_core.registry import ParameterError, resolve
from stz_core.rheology import series_modulus
from stz_core.steady import linear_stability, steady_states


def test_series_modulus_hand_values():
    """1/G_eff = 1/G + 1/(k L), worked by hand; k = 0 is the rigid machine."""
    G, L = 109e6, 0.02
    assert series_modulus(G, 0.0, L) == G
    k = G / L  # a spring as stiff as the layer halves the modulus
    assert series_modulus(G, k, L) == pytest.approx(G / 2, rel=1e-15)
    assert series_modulus(G, 1e9, L) == pytest.approx(1.0 / (1.0 / 109e6 + 1.0 / 2e7), rel=1e-15)


@pytest.mark.parametrize("k", [0.0, 5e9, 2.5e9, 1e8])
def test_elastic_slope_is_g_eff_over_p(k):
    """Before yield the stress rises with the load-point strain at slope G_eff/p (exact kink)."""
    p = resolve(overrides={"n_cells": 20, "machine_stiffness": k, "rho": 0.0, "rho_floor": 0.0,
                           "rtol": 1e-10, "atol": 1e-14})
    layer = GougeLayer(p)
    rate, dt = 10.0, 1e-6
    out = layer.advance(dt, strain_rate=rate, rho=0.0)
    G, L, P = float(p["shear_modulus"]), float(p["thickness"]), float(p["pressure"])
    g_eff = G if k == 0.0 else 1.0 / (1.0 / G + 1.0 / (k * L))
    slope = out.mu / out.strain
    # the plastic rate far below yield is exp(-1/chi)-small but not zero: bound it by the loss it causes
    assert slope == pytest.approx(g_eff / P, rel=1e-6)


def test_rigid_default_and_refusals():
    """Rigid by default, as printed; negative or non-finite stiffness refused by name."""
    assert resolve()["machine_stiffness"] == 0.0
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ParameterError, match="machine_stiffness"):
            resolve(overrides={"machine_stiffness": bad})


def test_softer_machine_is_the_stiffness_factor_of_the_stability_analysis():
    """linear_stability with a machine spring equals the rigid analysis with
    stiffness_factor = G_eff/G (the same linear system, two routes to it)."""
    p = resolve(preset="calibrated", overrides={"rho": 0.0, "machine_stiffness": 3e9})
    st = steady_states(p, 100.0)[0]
    G, L = float(p["shear_modulus"]), float(p["thickness"])
    f = series_modulus(G, 3e9, L) / G
    rigid = resolve(preset="calibrated", overrides={"rho": 0.0, "machine_stiffness": 0.0})
    a = np.sort_complex(linear_stability(p, st))
    b = np.sort_complex(linear_stability(rigid, st, stiffness_factor=f))
    np.testing.assert_allclose(a, b, rtol=1e-12)
