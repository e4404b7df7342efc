"""The pointwise laws against hand-derived values and exact identities."""

from __future__ import annotations

import numpy as np
import pytest

from stz_core import rheology as rh
from stz_core.registry import resolve
from stz_core.rheology import Constants, local_rates


@pytest.fixture(scope="module")
def c() -> Constants:
    return Constants.from_params(resolve())


def test_inertial_time_matches_table1():
    # Table I prints tau = 2.2e-6 s for p = 40 MPa, a = 350 um, rho_G = 1600 kg/m^3.
    tau = rh.inertial_time(40e6, 350e-6, 1600.0)
    assert tau == pytest.approx(350e-6 * (1600.0 / 40e6) ** 0.5, rel=1e-15)
    assert tau == pytest.approx(2.2e-6, rel=0.01)
    # and 4.4e-6 s at the 10 MPa of the steady-state figure
    assert rh.inertial_time(10e6, 350e-6, 1600.0) == pytest.approx(4.4e-6, rel=0.01)


def test_orientation_bias_hand_value():
    # eps0 mu / (eps_z chi) = 1.5 * 0.3 / (0.5 * 0.3) = 3
    assert rh.orientation_bias(0.3, 0.3, 1.5, 0.5) == pytest.approx(np.tanh(3.0), rel=1e-15)
    assert rh.orientation_bias(-0.3, 0.3, 1.5, 0.5) == pytest.approx(-np.tanh(3.0), rel=1e-15)


def test_yield_parameter_is_piecewise_and_continuous():
    A, B, chi0 = 0.30, 0.37, 0.3
    assert rh.yield_parameter(0.2, A, B, chi0) == pytest.approx(0.30 - 0.37 * 0.2)
    assert rh.yield_parameter(0.5, A, B, chi0) == pytest.approx(0.30 - 0.37 * 0.3)
    below = rh.yield_parameter(chi0 - 1e-12, A, B, chi0)
    above = rh.yield_parameter(chi0 + 1e-12, A, B, chi0)
    assert below == pytest.approx(above, abs=1e-11)


def _random_inputs(seed: int, n: int = 2000):
    g = np.random.default_rng(seed)
    mu = g.uniform(0.01, 1.0, n)
    mu0 = g.uniform(0.05, 0.6, n)
    T = np.tanh(g.uniform(0.01, 6.0, n))
    rho = 10.0 ** g.uniform(-9, 0, n)
    R0 = 10.0 ** g.uniform(-1, 1, n)
    return mu, mu0, T, rho, R0


def test_m_eq_solves_its_quadratic_and_is_the_smaller_root():
    mu, mu0, T, rho, R0 = _random_inputs(1)
    m = rh.orientation_eq(mu, mu0, T, rho, R0)
    k = mu / mu0
    b = 1.0 + k * T + rho / (2.0 * R0)
    residual = k * m**2 - b * m + T
    scale = np.abs(b * m) + np.abs(T)
    assert np.max(np.abs(residual) / scale) < 1e-13
    # product of roots is T/k, so the other root is T/(k m); ours is the smaller
    other = T / (k * m)
    assert np.all(m <= other * (1 + 1e-12))
    # and it satisfies the steady orientation balance of eq. meq_first with
    # Gamma from eq. mechnoise: 2 R0 (T - m) - (Gamma + rho) m = 0
    Gamma = rh.mechanical_noise(mu, mu0, T, m, R0)
    balance = 2 * R0 * (T - m) - (Gamma + rho) * m
    assert np.max(np.abs(balance) / (2 * R0 * T)) < 1e-12


def test_m_eq_reduces_to_min_T_mu0_over_mu_without_vibration():
    mu, mu0, T, _, R0 = _random_inputs(2)
    m = rh.orientation_eq(mu, mu0, T, 0.0, R0)
    np.testing.assert_allclose(m, np.minimum(T, mu0 / mu), rtol=1e-14)


def test_m_eq_has_no_cancellation_for_tiny_rho():
    # The printed form b/(2k) - sqrt(b^2 - 4kT)/(2k) loses all digits when rho is
    # tiny below yield; the rationalised form keeps the creep T - m ~ r T/(1 - kT).
    mu, mu0, T, R0 = 0.2, 0.3, 0.9, 1.0  # kT = 0.6 < 1: below yield
    rho = 1e-14
    m = rh.orientation_eq(mu, mu0, T, rho, R0)
    r = rho / (2 * R0)
    kT = mu / mu0 * T
    expected_gap = r * T / (1 - kT)  # first order in r
    assert (T - m) == pytest.approx(expected_gap, rel=1e-6)


def test_plastic_rate_hand_value():
    # 2 eps0 Lambda R0 (T - m) / tau with Lambda = 2 exp(-1/0.25)
    g = rh.plastic_rate(0.25, 0.9, 0.8, 1.5, 1.0, 2e-6)
    assert g == pytest.approx(2 * 1.5 * 2 * np.exp(-4.0) * 1.0 * 0.1 / 2e-6, rel=1e-14)
    assert g == pytest.approx(5494.68, rel=1e-5)


def test_mechanical_noise_is_plastic_work_rate():
    # (2 eps0 mu0 exp(-1/chi)/eps1) Gamma = tau mu gdot_pl / eps1 (the plastic work rate,
    # eq. mechnoise with Lambda_eq = 2 exp(-1/chi)).
    chi, mu, mu0, T, m, eps0, eps1, R0, tau = 0.27, 0.31, 0.29, 0.97, 0.93, 1.5, 0.3, 1.0, 2.2e-6
    Gamma = rh.mechanical_noise(mu, mu0, T, m, R0)
    g = rh.plastic_rate(chi, T, m, eps0, R0, tau)
    lhs = 2 * eps0 * mu0 * np.exp(-1 / chi) / eps1 * Gamma
    assert lhs == pytest.approx(tau * mu * g / eps1, rel=1e-13)


def test_friction_noise_limits():
    xi0, tau_fr = 0.004, 0.013
    assert rh.friction_noise(1.0 / tau_fr, xi0, tau_fr) == pytest.approx(xi0 * np.tanh(1.0))
    small = 1e-3 / tau_fr
    assert rh.friction_noise(small, xi0, tau_fr) == pytest.approx(xi0 * 1e-6, rel=1e-6)
    assert rh.friction_noise(1e3 / tau_fr, xi0, tau_fr) == pytest.approx(xi0, rel=1e-12)


def test_chi_source_fixed_points():
    kw = dict(eps0=1.5, eps1=0.3, chi_hat=0.3, chi_tilde=0.18, A0=0.01)
    # shear only: zero at chi_hat
    assert rh.chi_source(0.3, 0.29, 1e-3, 0.0, 0.0, 0.0, **kw) == pytest.approx(0.0, abs=1e-20)
    # vibration only, no shear (q = 0): zero at chi_tilde
    assert rh.chi_source(0.18, 0.29, 0.0, 0.0, 5e-4, 0.0, **kw) == pytest.approx(0.0, abs=1e-20)
    # shear and friction: chi_ss = chi_hat Gamma / (Gamma + xi) (text of Sec. IV)
    Gamma, xi = 2e-3, 3e-3
    chi_ss = 0.3 * Gamma / (Gamma + xi)
    assert rh.chi_source(chi_ss, 0.29, Gamma, xi, 0.0, 0.0, **kw) == pytest.approx(0.0, abs=1e-18)
    # dilation below the fixed point, compaction above
    assert rh.chi_source(0.2, 0.29, 1e-3, 0.0, 0.0, 0.0, **kw) > 0
    assert rh.chi_source(0.4, 0.29, 1e-3, 0.0, 0.0, 0.0, **kw) < 0


def test_vibration_factor_interpolates():
    assert rh.vibration_factor(0.0, 5e-4) == 1.0
    assert rh.vibration_factor(1.0, 5e-4) == pytest.approx(0.0, abs=1e-300)
    assert rh.vibration_factor(0.01, 1e-4) == pytest.approx(np.exp(-1.0))
    assert rh.vibration_factor(0.5, 0.0) == 0.0


def test_local_rates_floor_applies_to_m_only(c):
    # with rho = 0 the vibration term is absent even though m sees rho_floor
    lr = local_rates(np.array([0.3]), 0.1, 10.0, 0.0, c)
    assert c.rho_floor > 0
    shear_only = rh.chi_source(0.3, lr.mu0, lr.Gamma, lr.xi, 0.0, 0.0,
                               eps0=c.eps0, eps1=c.eps1, chi_hat=c.chi_hat,
                               chi_tilde=c.chi_tilde, A0=c.A0) / c.tau
    assert lr.chi_rate[0] == pytest.approx(float(np.squeeze(shear_only)), rel=1e-14, abs=1e-300)
