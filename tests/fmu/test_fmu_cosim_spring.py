"""The core's machine spring against the co-simulation of the gouge FMU on the
spring-block loader FMU: in the limit of a light block the two are the same system.

The co-simulation is an explicit exchange of stress and block velocity between two
FMUs; the core integrates the layer with 1/G_eff = 1/G + 1/(k L) implicitly.  They
share no code for the spring, so agreement checks both.
"""

from __future__ import annotations

import math

import pytest

from fmu.cosim import cosimulate
from stz_core.diagnostics import run_diagnostics
from stz_core.registry import resolve
from stz_core.run import run

#: A soft machine (k below the layer's G/L = 5.45e9 Pa/m) on which the calibrated yield
#: law sticks and slips at 100/s; a coarse grid, the comparison is model against model.
STIFFNESS = 2.5e9
BASE = {"n_cells": 30, "rho": 0.0, "strain_rate": 100.0}


@pytest.mark.slow
def test_light_block_cosimulation_has_the_stick_slip_of_the_core_spring(fmus):
    gouge = {**BASE, "machine_stiffness": 0.0}  # the spring is the loader's
    p = resolve(preset="calibrated", overrides=gouge)
    h, G, P = float(p["thickness"]), float(p["shear_modulus"]), float(p["pressure"])
    stop = 0.02  # load-point strain 2
    core = run(resolve(preset="calibrated", overrides={
        **BASE, "machine_stiffness": STIFFNESS, "strain_end": 100.0 * stop, "output_interval": 1e-3}))
    ref = core.diagnostics
    assert ref.stick_slip_events >= 5  # the premise: the core's soft machine sticks and slips

    # A block of period 20 steps, critically damped on spring and elastic layer (without
    # damping the explicit exchange rings); halving the step at this mass changes the drops
    # by about 0.1 % (measured), so what remains is the block's inertia and dashpot.
    dt = 5e-7
    k_total = STIFFNESS + G / h
    mass = k_total * (20 * dt / (2 * math.pi)) ** 2
    res = cosimulate(fmus.gouge, fmus.loader, {**gouge, "preset": "calibrated"}, {
        "stiffness": STIFFNESS, "block_mass": mass, "damping": 2.0 * math.sqrt(k_total * mass),
        "load_velocity": h * 100.0, "initial_velocity_fraction": STIFFNESS / k_total,
    }, stop_time=stop, step_size=dt)
    load_strain = res["time"] * 100.0
    got = run_diagnostics(load_strain, res["shear_stress"], res["localization_fraction"],
                          res["localization_fraction"])
    assert got.stick_slip_events == ref.stick_slip_events
    assert got.peak_stress == pytest.approx(ref.peak_stress, rel=1e-3)
    for a, b in zip(got.event_sizes, ref.event_sizes, strict=True):
        assert a == pytest.approx(b, rel=0.05)
    assert abs(got.event_sizes[-1] - ref.event_sizes[-1]) / P < 0.005
