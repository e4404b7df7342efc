"""The 1-D layer: Jacobian, elastic limit, uniformity, conservation, stepping,
state restore, grid convergence and the yield-kink regularisation; the stepping
tests run with both engines."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stz_core.grid import Grid, diffusion, face_diffusivity
from stz_core.layer import GougeLayer, LayerState
from stz_core.registry import ParameterError, resolve
from stz_core.run import run
from stz_core.scenarios import get

SMALL = {"n_cells": 40}
ENGINES = pytest.mark.parametrize("engine", ["compiled", "scipy"])


def _layer(**over) -> GougeLayer:
    return GougeLayer(resolve(overrides={**SMALL, **over}))


@pytest.mark.parametrize("form", ["linear", "quadratic"])
@pytest.mark.parametrize("rho", [0.0, 5e-4])
def test_jacobian_matches_central_differences(form, rho):
    layer = _layer(diffusion_form=form, B=0.37, D0=50.0)
    g = np.random.default_rng(3)
    y = layer.get_state().y.copy()
    y[: layer.n] += g.uniform(-0.02, 0.02, layer.n)
    y[layer.n] = 0.32  # above yield, so plastic flow and diffusion are active
    J = layer.jacobian(y, 100.0, rho).toarray()
    f0 = layer.rhs(y, 100.0, rho)
    Jfd = np.empty_like(J)
    for j in range(y.size):
        h = 1e-7 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        Jfd[:, j] = (layer.rhs(yp, 100.0, rho) - layer.rhs(ym, 100.0, rho)) / (2 * h)
    scale = np.abs(Jfd).max(axis=1, keepdims=True) + np.abs(f0)[:, None] + 1e-30
    assert np.max(np.abs(J - Jfd) / scale) < 1e-5
    # the sparsity is the arrowhead-plus-tridiagonal pattern and nothing else
    n = layer.n
    mask = np.zeros_like(J, dtype=bool)
    for i in range(n):
        mask[i, max(0, i - 1): i + 2] = True
    mask[:n, n] = True
    mask[n, : n + 1] = True
    mask[n + 1, : n + 1] = True
    assert np.all(J[~mask] == 0.0)


def test_diffusion_conserves_total_compactivity():
    grid = Grid(0.02, 50)
    g = np.random.default_rng(5)
    chi = g.uniform(0.2, 0.4, 50)
    gdot = g.uniform(0.0, 1e3, 50)
    D = face_diffusivity(gdot, "linear", 1.0 * (350e-6) ** 2, 2.2e-6)
    d = diffusion(chi, D, grid.dy)
    assert abs(d.sum()) <= 1e-12 * np.abs(d).sum()
    # and a uniform field does not diffuse
    assert np.all(diffusion(np.full(50, 0.3), D, grid.dy) == 0.0)


@ENGINES
def test_elastic_slope_below_yield(engine):
    # unvibrated, below yield: no plastic flow, so d mu / d strain = G / p (eq. sdot)
    # rho_floor = 0: the exact kink, so no creep at all below yield
    p = resolve(overrides={**SMALL, "rho": 0.0, "strain_rate": 10.0, "strain_end": 0.05,
                           "output_interval": 0.005, "rho_floor": 0.0, "engine": engine})
    r = run(p)
    slope = float(p["shear_modulus"]) / float(p["pressure"])
    e = r["strain"]
    below = r["mu"] < 0.9 * 0.29  # well under mu0 ~ A
    assert below.sum() >= 5
    np.testing.assert_allclose(r["mu"][below], slope * e[below], rtol=1e-9, atol=1e-12)
    assert np.all(r["slip"][below] == 0.0)


@ENGINES
def test_yield_floor_creep_below_yield_is_as_predicted(engine):
    # With rho_floor = r0, T - m = (r0/2R0) T / (1 - kT) to first order below
    # yield, so the elastic slope is reduced by at most the mean creep rate.
    p = resolve(overrides={**SMALL, "rho": 0.0, "strain_rate": 10.0, "strain_end": 0.05,
                           "output_interval": 0.005, "engine": engine})
    r = run(p)
    slope = float(p["shear_modulus"]) / float(p["pressure"])
    below = r["mu"] < 0.9 * 0.29
    rel = 1.0 - r["mu"][below][1:] / (slope * r["strain"][below][1:])
    # creep share of the imposed rate: 4 eps0 R0 exp(-1/chi_max) (r0/2) T/(1-kT) / (tau gdot),
    # bounded with chi_max = 0.36, T <= 1, kT <= 0.9
    bound = 4 * 1.5 * np.exp(-1 / 0.36) * 0.5e-9 / (1 - 0.9) / (2.2136e-6 * 10.0)
    assert np.all(rel >= 0.0)
    assert np.all(rel < bound)


@ENGINES
def test_uniform_initial_compactivity_stays_uniform(engine):
    p = resolve(overrides={**SMALL, "init_amplitude": 0.0, "chi_init": 0.25, "strain_end": 2.0,
                           "rho": 5e-4, "B": 0.37, "engine": engine})
    r = run(p)
    spread = r.chi.max(axis=1) - r.chi.min(axis=1)
    assert np.max(spread) < 1e-10
    assert r.chi[-1, 0] != pytest.approx(0.25, abs=1e-3)  # it did evolve


@ENGINES
def test_state_copy_and_restore_reproduce_exactly(engine):
    layer = _layer(B=0.37, engine=engine)
    for _ in range(5):
        layer.advance(1e-4, 100.0, 0.0)
    saved = layer.get_state()
    first = [layer.advance(2e-4, 100.0, 5e-4) for _ in range(4)]
    layer.set_state(saved)
    second = [layer.advance(2e-4, 100.0, 5e-4) for _ in range(4)]
    for a, b in zip(first, second, strict=True):
        assert a.shear_stress == b.shear_stress
        assert np.array_equal(a.chi, b.chi)
    # through the JSON form too, into a fresh layer
    fresh = _layer(B=0.37, engine=engine)
    fresh.set_state(LayerState.from_dict(saved.to_dict()))
    third = [fresh.advance(2e-4, 100.0, 5e-4) for _ in range(4)]
    assert third[-1].shear_stress == first[-1].shear_stress
    assert np.array_equal(third[-1].chi, first[-1].chi)


@ENGINES
def test_many_small_advances_agree_with_one_long_solve(engine):
    p = resolve(overrides={**SMALL, "B": 0.37, "rho": 0.0, "strain_rate": 100.0,
                           "strain_end": 1.5, "output_interval": 0.05, "engine": engine})
    once = run(p)
    layer = GougeLayer(p)
    dt = 0.05 / 100.0
    stress = [0.0]
    for _ in range(30):
        stress.append(layer.advance(dt, 100.0, 0.0).shear_stress)
    stress = np.array(stress)
    scale = float(p["pressure"])
    # both solves hold rtol 1e-6 per step; allow a hundred times that globally
    assert np.max(np.abs(stress - once["shear_stress"])) / scale < 1e-4


@ENGINES
def test_tiny_steps_work_and_change_little(engine):
    layer = _layer(engine=engine)
    layer.advance(1e-3, 10.0, 0.0)
    before = layer.outputs()
    out = layer.advance(1e-15, 10.0, 0.0)
    assert out.time == before.time + 1e-15
    assert out.strain == pytest.approx(before.strain + 1e-14, rel=1e-9)
    # below yield the stress rate is G gdot: 109 MPa * 10/s * 1e-15 s = 1.09e-6 Pa
    assert out.shear_stress - before.shear_stress == pytest.approx(109e6 * 10.0 * 1e-15, rel=1e-3)


@pytest.mark.parametrize(
    ("dt", "rate", "rho", "word"),
    [
        (1e-3, float("nan"), 0.0, "strain_rate"),
        (1e-3, float("inf"), 0.0, "strain_rate"),
        (1e-3, -2e7, 0.0, "strain_rate"),  # beyond the registry bound; -1/s is reversed shear
        (1e-3, 10.0, -1e-3, "rho"),
        (0.0, 10.0, 0.0, "dt"),
        (float("nan"), 10.0, 0.0, "dt"),
    ],
)
def test_bad_inputs_are_refused_and_leave_the_state(dt, rate, rho, word):
    layer = _layer()
    layer.advance(1e-3, 10.0, 0.0)
    saved = layer.get_state()
    with pytest.raises(ParameterError, match=word):
        layer.advance(dt, rate, rho)
    after = layer.get_state()
    assert after.time == saved.time
    assert np.array_equal(after.y, saved.y)


def test_grid_refinement_changes_stress_little():
    # Stated bound: doubling n_cells from 100 changes the stress by less than
    # 1e-3 p anywhere on the run (measured: below 3e-4 p with B = 0.37).
    sc = get("r100-frictional-unvibrated")
    res = {}
    for n in (100, 200):
        p = sc.params(None, {"n_cells": n, "B": 0.37, "strain_end": 3.0})
        res[n] = run(p, sc.loading(p))
    diff = np.max(np.abs(res[100]["shear_stress"] - res[200]["shear_stress"]))
    assert diff / 40e6 < 1e-3
    assert abs(res[100].diagnostics.final_band_width - res[200].diagnostics.final_band_width) < 2 * 0.02 / 100


def test_yield_kink_regularisation_is_negligible():
    # rho_floor smooths m_eq at yield; results must not depend on it.  Compared
    # with the exact kink (rho_floor = 0, which the exact Jacobian also handles)
    # the default floor moves the stress by about 2e-6 p; bound 2e-5 p.
    sc = get("r10-frictionless-unvibrated")
    out = {}
    for floor in (1e-9, 1e-12, 0.0):
        p = sc.params(None, {"n_cells": 60, "B": 0.37, "strain_end": 2.0, "rho_floor": floor})
        out[floor] = run(p, sc.loading(p))
    for floor in (1e-12, 0.0):
        d = np.max(np.abs(out[1e-9]["shear_stress"] - out[floor]["shear_stress"])) / 40e6
        assert d < 2e-5
        peak = abs(out[1e-9].diagnostics.peak_stress - out[floor].diagnostics.peak_stress) / 40e6
        assert peak < 2e-5


@ENGINES
def test_work_counters_stay_bounded(engine):
    # a slowdown of the integrator (for example a lost Jacobian) fails here
    sc = get("r100-frictional-unvibrated")
    p = sc.params(None, {"B": 0.37, "engine": engine})
    r = run(p, sc.loading(p))
    assert r.counters.nfev < 20_000
    assert r.counters.njev < 2_000


def test_set_state_refuses_a_foreign_grid():
    a, b = _layer(), _layer(n_cells=41)
    with pytest.raises(ValueError, match="entries"):
        b.set_state(a.get_state())


@pytest.mark.parametrize("n_cells", [40, 100])
def test_stepping_under_held_inputs_takes_the_steps_of_one_run(n_cells):
    """300 advances of 1e-4 s at 100/s (compiled engine) continue the integrator across
    the communication points: the same steps as the one-shot run of the same 0.03 s (its
    outputs at the same points), and the same stress to the solver's tolerance."""
    p = resolve(overrides={"n_cells": n_cells, "strain_rate": 100.0, "rho": 0.0, "strain_end": 3.0,
                           "output_interval": 0.01})
    once = run(p)
    layer = GougeLayer(p, resolved=True)
    stress = [layer.advance(1e-4, 100.0, 0.0).shear_stress for _ in range(300)]
    assert abs(layer.counters.nsteps - once.counters.nsteps) <= 1
    assert layer.counters.njev == once.counters.njev
    d = np.abs(np.array(stress) - once["shear_stress"][1:]) / float(p["pressure"])
    assert d.max() < float(p["rtol"])


def test_a_change_of_input_restarts_and_agrees_with_a_run_of_the_schedule():
    """The input changes at a point (rate 100 -> 50 /s): the stepper starts afresh there;
    the stress agrees with one run through the same schedule within the tolerance."""
    from stz_core.loading import LoadingHistory, Schedule

    p = resolve(overrides={**SMALL, "B": 0.37, "rho": 0.0, "strain_end": 1.5, "output_interval": 0.05})
    layer = GougeLayer(p)
    out = [layer.advance(5e-4, 100.0, 0.0) for _ in range(10)]
    out += [layer.advance(5e-4, 50.0, 0.0) for _ in range(10)]
    loading = LoadingHistory(Schedule((0.0, 5e-3, 5e-3, 1.0), (100.0, 100.0, 50.0, 50.0)),
                             Schedule.constant(0.0))
    ref = run({**p, "strain_end": 0.75, "output_interval": 0.025}, loading)
    got = np.array([o.shear_stress for o in out])
    times = np.array([o.time for o in out])
    idx = [int(np.argmin(np.abs(ref["time"] - t))) for t in times]
    assert np.allclose(ref["time"][idx], times, rtol=1e-9, atol=0.0)
    assert np.max(np.abs(got - ref["shear_stress"][idx])) / float(p["pressure"]) < 1e-6


def test_restoring_a_state_continues_the_integrators_history_exactly():
    """A state taken while the stepper continues its history carries that history: restored
    (also through JSON, into a fresh layer) the layer takes the same steps to the last bit;
    a state without it restarts and agrees within the tolerance."""
    layer = _layer(B=0.37)
    for _ in range(7):
        layer.advance(1e-4, 100.0, 0.0)
    saved = layer.get_state()
    assert saved.history is not None
    first = [layer.advance(1e-4, 100.0, 0.0) for _ in range(20)]
    layer.set_state(saved)
    second = [layer.advance(1e-4, 100.0, 0.0) for _ in range(20)]
    fresh = _layer(B=0.37)
    fresh.set_state(LayerState.from_dict(json.loads(json.dumps(saved.to_dict()))))
    third = [fresh.advance(1e-4, 100.0, 0.0) for _ in range(20)]
    for a, b, c in zip(first, second, third, strict=True):
        assert a.shear_stress == b.shear_stress == c.shear_stress
        assert np.array_equal(a.chi, b.chi) and np.array_equal(a.chi, c.chi)
    bare = _layer(B=0.37)
    bare.set_state(LayerState(saved.time, saved.x, saved.next_step, saved.strain_rate, saved.rho))
    fourth = [bare.advance(1e-4, 100.0, 0.0) for _ in range(20)]
    assert abs(fourth[-1].shear_stress - first[-1].shear_stress) / 40e6 < 1e-7


@pytest.mark.parametrize("tamper", ["order", "ipiv", "nan", "inputs", "rtol"])
def test_a_tampered_history_is_not_continued(tamper):
    """A restored history that is not one of this integrator under the state's inputs (an
    order out of range, row interchanges out of range, a nan, other inputs, another
    tolerance) is refused: the layer restarts from the state, as without a history, and
    never indexes out of its arrays."""
    layer = _layer(B=0.37)
    for _ in range(5):
        layer.advance(1e-4, 100.0, 0.0)
    saved = layer.get_state()
    h = {k: np.array(v, copy=True) for k, v in saved.history.items()}
    if tamper == "order":
        h["iv"][0] = 99
    elif tamper == "ipiv":
        h["ipiv"][3] = 10**9
    elif tamper == "nan":
        h["D"][2, 1] = np.nan
    elif tamper == "inputs":
        h["fs"][7] = 50.0
    else:
        h["fs"][4] = 1e-3
    bad = LayerState(saved.time, saved.x, saved.next_step, saved.strain_rate, saved.rho, h)
    bare = LayerState(saved.time, saved.x, saved.next_step, saved.strain_rate, saved.rho)
    a, b = _layer(B=0.37), _layer(B=0.37)
    a.set_state(bad)
    b.set_state(bare)
    assert a.get_state().history is None
    ra = [a.advance(1e-4, 100.0, 0.0).shear_stress for _ in range(5)]
    rb = [b.advance(1e-4, 100.0, 0.0).shear_stress for _ in range(5)]
    assert ra == rb
