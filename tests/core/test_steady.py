"""Homogeneous steady states against exact limits and against the dynamic layer."""

from __future__ import annotations

import numpy as np
import pytest

from stz_core import steady
from stz_core.rheology import Constants, local_rates
from stz_core.run import run

RATES = np.logspace(-1, 4, 11)


@pytest.fixture(scope="module")
def curves():
    return steady.steady_curves(steady.steady_params(), RATES)


def _case(curves, name):
    return [s for s in curves if s.case == name]


def test_frictionless_unvibrated_is_chi_hat_at_every_rate(curves):
    rows = _case(curves, "frictionless-unvibrated")
    assert len(rows) == RATES.size  # exactly one root per rate
    for s in rows:
        assert s.chi == pytest.approx(0.3, rel=1e-10)


def test_each_state_carries_the_imposed_rate_and_has_zero_chi_rate(curves):
    p = steady.steady_params()
    for s in curves:
        q = steady.case_params(p, s.case)
        q["rho_floor"] = 0.0
        c = Constants.from_params(q)
        lr = local_rates(np.array([s.chi]), s.mu, s.strain_rate, float(q["rho"]), c)
        assert lr.gdot_pl[0] == pytest.approx(s.strain_rate, rel=1e-9)
        # chi rate small against its shear part (relative balance)
        shear = abs(s.mu * c.tau * s.strain_rate / c.eps1)
        assert abs(lr.chi_rate[0] * c.tau) < 1e-9 * max(shear, 1e-30) + 1e-18


def test_frictional_unvibrated_obeys_gamma_over_gamma_plus_xi(curves):
    # Sec. IV: with friction and no vibration chi -> chi_hat Gamma / (Gamma + xi)
    p = steady.steady_params()
    c = Constants.from_params({**p, "rho_floor": 0.0})
    for s in _case(curves, "frictional-unvibrated"):
        lr = local_rates(np.array([s.chi]), s.mu, s.strain_rate, 0.0, c)
        expected = 0.3 * lr.Gamma[0] / (lr.Gamma[0] + lr.xi[0])
        assert s.chi == pytest.approx(expected, rel=1e-9)


def test_vibrated_low_rate_tends_to_chi_tilde_and_fluidizes(curves):
    rows = _case(curves, "frictionless-vibrated")
    low = rows[0]
    assert low.strain_rate == pytest.approx(0.1)
    assert low.chi == pytest.approx(0.18, rel=1e-3)
    assert low.mu < 0.02  # the paper's fluidized regime: stress near zero


def test_pressure_default_is_the_fig2_value():
    assert steady.steady_params()["pressure"] == 10e6


@pytest.mark.parametrize("case", steady.CASES)
@pytest.mark.parametrize("rate", [10.0, 1000.0])
def test_uniform_dynamic_run_ends_at_the_steady_state(case, rate):
    # At 10/s with friction the uniform state is rate weakening, hence unstable to
    # localization: a band grows from round-off (a loose tolerance hides it only because
    # the implicit steps are long enough to damp the growing mode).  Strong diffusion
    # (D0) suppresses every non-uniform mode and leaves the uniform dynamics unchanged.
    base = steady.case_params(
        steady.steady_params(overrides={"n_cells": 8, "init_amplitude": 0.0, "chi_init": 0.25, "D0": 1e4}),
        case,
    )
    (ss,) = steady.steady_states(base, rate)
    p = {**base, "strain_rate": rate, "strain_end": 30.0, "output_interval": 0.5}
    r = run(p)
    assert r.chi[-1].mean() == pytest.approx(ss.chi, rel=1e-6)
    # the dynamic solver's yield floor (rho_floor) shifts mu by ~1e-6
    assert r["mu"][-1] == pytest.approx(ss.mu, rel=1e-5)
    assert r["mean_plastic_strain_rate"][-1] == pytest.approx(rate, rel=1e-5)


def test_frictional_roots_are_unique_and_genuine():
    # Along the flow curve xi depends on the rate only and Gamma falls with chi,
    # so chi = chi_hat Gamma/(Gamma + xi) has exactly one root even for strong friction.
    p = steady.case_params(steady.steady_params(overrides={"xi0": 0.05}), "frictional-unvibrated")
    c = Constants.from_params({**p, "rho_floor": 0.0})
    for rate in np.logspace(0, 4, 21):
        (s,) = steady.steady_states(p, float(rate))
        lr = local_rates(np.array([s.chi]), s.mu, s.strain_rate, 0.0, c)
        assert s.chi == pytest.approx(0.3 * lr.Gamma[0] / (lr.Gamma[0] + lr.xi[0]), rel=1e-8)


def test_every_root_of_a_multi_root_source_is_returned(monkeypatch):
    # The bracketing must return all sign changes: a source with three known
    # zeros (0.1, 0.2, 0.4) in place of the physical one.
    def fake_source(chi, rate, rho, c):
        chi = np.asarray(chi, dtype=float) * np.ones_like(np.asarray(rate, dtype=float))
        return (chi - 0.1) * (chi - 0.2) * (chi - 0.4), np.ones_like(chi)

    monkeypatch.setattr(steady, "_source", fake_source)
    monkeypatch.setattr(steady, "_mu_for_rate", lambda chi, rate, rho, c: np.ones_like(chi))
    states = steady.steady_states(steady.steady_params(), 100.0)
    assert [round(s.chi, 12) for s in states] == [0.1, 0.2, 0.4]


@pytest.mark.parametrize(("rate", "case"), [(10.0, "frictional-unvibrated"), (100.0, "frictional-vibrated")])
def test_linear_stability_predicts_the_decay_of_a_perturbation(rate, case):
    # Second method: the dynamic layer, started a little off the steady state,
    # relaxes at the slowest eigenvalue of the 2x2 linearisation.
    from stz_core.layer import GougeLayer, LayerState

    p = steady.case_params(steady.steady_params(overrides={
        "n_cells": 3, "init_amplitude": 0.0, "rho_floor": 0.0, "rtol": 1e-10, "atol": 1e-14}), case)
    (s,) = steady.steady_states(p, rate)
    ev = steady.linear_stability(p, s)
    lam = ev.real.max()
    assert lam < 0
    layer = GougeLayer(p)
    y = layer.get_state().y.copy()
    y[:3] = s.chi * (1 + 1e-5)
    y[3] = s.mu
    layer.set_state(LayerState(0.0, y, None, rate, float(p["rho"])))
    dt = 0.2 / abs(lam)
    dev = np.array([layer.advance(dt, rate, float(p["rho"])).chi_mean - s.chi for _ in range(15)])
    t = dt * np.arange(1, 16)
    slope = np.polyfit(t[3:], np.log(np.abs(dev[3:])), 1)[0]
    assert slope == pytest.approx(lam, rel=0.01)


def test_no_stress_carries_a_rate_above_the_saturated_plastic_rate():
    """Independent of the root search: at chi = chi_hat (the frictionless,
    unvibrated steady compactivity) the plastic rate of eq. gammadot saturates
    with mu, so a rate above that bound has no steady state."""
    p = {**steady.steady_params(), "xi0": 0.0, "rho": 0.0, "rho_floor": 0.0}
    c = Constants.from_params(p)
    top = local_rates(np.array([0.3]), steady.MU_BOUNDS[1], 1e5, 0.0, c).gdot_pl[0]
    assert top < 1e5
    assert steady.steady_states(p, 1e5) == []
    assert steady.missing_states(steady.steady_curves(p, [1.0, 1e5]), [1.0, 1e5]) == [
        (case, 1e5) for case in steady.CASES
    ]


def test_stz_steady_reports_the_rates_without_a_steady_state(tmp_path, capsys, monkeypatch):
    """A row with status no-steady-state per case, a mark in the figure, the count in the CLI line."""
    import csv

    from stz_core import io, plotting
    from stz_core.cli import main

    drawn: list[object] = []
    figure = plotting.steady_figure

    def spy(path, rows, title="", missing=()):
        drawn.append(list(missing))
        figure(path, rows, title, missing=missing)

    monkeypatch.setattr(plotting, "steady_figure", spy)
    out = tmp_path / "steady"
    assert main(["steady", "--rates", "1,1e5", "--out", str(out)]) == 0
    with open(out / "steady.csv", newline="") as f:
        table = list(csv.DictReader(f))
    none = [r for r in table if r["status"] == io.STEADY_NONE]
    found = [r for r in table if r["status"] == io.STEADY_FOUND]
    assert [(r["case"], float(r["strain_rate"]), r["chi"], r["mu"]) for r in none] == [
        (case, 1e5, "", "") for case in steady.CASES
    ]
    assert found and all(float(r["strain_rate"]) == 1.0 for r in found)
    assert [r["case"] for r in table] == sorted((r["case"] for r in table), key=steady.CASES.index)
    line = capsys.readouterr().out.strip()
    assert line.startswith(
        f"{len(found)} steady states at 2 rates; 1 rate without a steady state (above 1 /s)")
    assert drawn == [[(case, 1e5) for case in steady.CASES]]
    assert io.read_missing(out) == [(case, 1e5) for case in steady.CASES]
    assert len(io.read_steady(out)) == len(found)
