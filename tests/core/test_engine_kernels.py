"""The compiled twin of the model against the numpy reference, pointwise.

The right-hand side, the plastic rates and the output diagnostics of
:mod:`stz_core.kernels` must equal those of :mod:`stz_core.model`,
:mod:`stz_core.rheology` and :mod:`stz_core.diagnostics` over random states
(negative stresses and strain rates included), the analytic Jacobian must equal
the complex-step Jacobian of the reference, and the O(N) bordered-tridiagonal
solve must equal a dense solve.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stz_core import diagnostics, kernels
from stz_core import model as mdl
from stz_core.registry import resolve

CASES = [
    {"diffusion_form": "linear", "B": 0.37, "D0": 50.0},
    {"diffusion_form": "quadratic", "B": 0.37, "D0": 5e4},
    {"diffusion_form": "none", "q_source": "imposed"},
    {"diffusion_form": "linear", "machine_stiffness": 3e9, "rho_floor": 0.0, "xi0": 0.05},
]


def _random_state(m: mdl.Model, rng: np.random.Generator, sign: float) -> np.ndarray:
    n = m.n
    x = np.empty(m.size)
    x[:n] = rng.uniform(0.15, 0.45, n)  # across chi_hat = 0.3, where mu0(chi) has its kink
    x[n] = sign * rng.uniform(0.2, 0.45)  # below and above yield
    x[n + 1:] = rng.uniform(0.0, 1.0, 2)
    return x


def _model(case: int) -> mdl.Model:
    return mdl.Model.from_params(resolve(overrides={"n_cells": 31, **CASES[case]}))


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("rho", [0.0, 5e-4, 0.3])
def test_rhs_and_plastic_rates_equal_the_reference(case, sign, rho):
    m = _model(case)
    c = kernels.constants_array(m)
    rng = np.random.default_rng(11 + case)
    for _ in range(5):
        x = _random_state(m, rng, sign)
        rate = sign * 10.0 ** rng.uniform(0, 3)
        ref = mdl.rhs(m, x, rate, rho)
        out = np.empty(m.size)
        g = np.empty(m.n)
        kernels.rhs(x, rate, rho, c, g, out)
        scale = np.abs(ref) + np.abs(ref[: m.n]).max() * 1e-12 + 1e-300
        np.testing.assert_array_less(np.abs(out - ref) / scale, 1e-11)
        # below yield the creep T - m is a difference of nearly equal numbers: its rounding is
        # relative to the flowing cells' rates, not to its own size
        g_ref = mdl.plastic_rates(m, x, rate, rho)[0]
        np.testing.assert_allclose(g, g_ref, rtol=1e-12, atol=1e-12 * np.abs(g_ref).max())


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("rho", [0.0, 5e-4])
def test_analytic_jacobian_equals_complex_step_jacobian(case, sign, rho):
    m = _model(case)
    c = kernels.constants_array(m)
    rng = np.random.default_rng(23 + case)
    for _ in range(4):
        x = _random_state(m, rng, sign)
        rate = sign * 100.0
        ref = mdl.jacobian(m, x, rate, rho).toarray()
        jac = np.empty((6, m.n + 1))
        kernels.jacobian(x, rate, rho, c, np.empty((4, m.n)), jac)
        J = kernels.dense_jacobian(jac, m.n)
        # structure: exactly the reference's nonzero pattern may be nonzero
        assert np.all(J[ref == 0.0] == 0.0)
        scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-300
        assert np.max(np.abs(J - ref) / scale) < 1e-10


@pytest.mark.parametrize("ch", [1e-7, 1e-4, 1e-2, 1.0])
@pytest.mark.parametrize("pivoting", [True, False])
def test_bordered_tridiagonal_solve_equals_dense_solve(ch, pivoting):
    m = _model(0)
    c = kernels.constants_array(m)
    rng = np.random.default_rng(5)
    x = _random_state(m, rng, 1.0)
    jac = np.empty((6, m.n + 1))
    kernels.jacobian(x, 100.0, 0.0, c, np.empty((4, m.n)), jac)
    if pivoting:
        # sub-diagonal entries of M larger than the diagonal, so that row pivoting is exercised
        jac[0] = rng.normal(0.0, 3.0, m.n + 1) / ch
    else:
        # a diagonally dominant M (off-diagonals below a third of the diagonal): no interchange
        jac[0] = rng.uniform(-0.3, 0.3, m.n + 1) / ch
        jac[2] = rng.uniform(-0.3, 0.3, m.n + 1) / ch
        jac[1] = -rng.uniform(0.0, 1.0, m.n + 1) / ch
    M = np.eye(m.size) - ch * kernels.dense_jacobian(jac, m.n)
    lu = np.empty((7, m.n + 1))
    ipiv = np.empty(m.n, dtype=np.int64)
    assert kernels.factor(jac, ch, lu, ipiv)
    b = rng.normal(size=m.size)
    sol = b.copy()
    kernels.solve(jac, lu, ipiv, sol)
    ref = np.linalg.solve(M, b)
    assert np.any(ipiv != np.arange(m.n)) == pivoting
    assert np.max(np.abs(sol - ref)) < 1e-14 * np.abs(ref).max() * np.linalg.cond(M)


def test_output_diagnostics_equal_the_reference():
    p = resolve(overrides={"n_cells": 40, "B": 0.37})
    m = mdl.Model.from_params(p)
    c = kernels.constants_array(m)
    rng = np.random.default_rng(9)
    k = 60
    xs = np.array([_random_state(m, rng, s) for s in rng.choice([-1.0, 1.0], k)])
    xs[:5, m.n] = 0.0  # no flow at all: the no-flow conventions
    rates = rng.uniform(-300, 300, k)
    rhos = rng.choice([0.0, 5e-4], k)
    gpl, loc, bw = np.empty((k, m.n)), np.empty(k), np.empty(k)
    y = m.grid.y
    kernels.outputs(xs, rates, rhos, c, y, 0.1, m.grid.thickness, gpl, loc, bw)
    ref = mdl.plastic_rates(m, xs, rates, rhos)
    np.testing.assert_allclose(gpl, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    for j in range(k):
        assert loc[j] == pytest.approx(diagnostics.localization_fraction(y, ref[j], 0.1, m.grid.thickness),
                                       rel=1e-12)
        assert bw[j] == pytest.approx(diagnostics.band_width(y, ref[j]), rel=1e-12)
    # a band narrower than the window, made by hand: the two agree on it too
    g = np.exp(-((y / 1e-3) ** 2))
    assert kernels.localization_fraction(y, g, 0.1, m.grid.thickness) == pytest.approx(
        diagnostics.localization_fraction(y, g, 0.1, m.grid.thickness), rel=1e-12)
    assert kernels.band_width(y, g) == pytest.approx(diagnostics.band_width(y, g), rel=1e-12)


def test_tanh_of_the_right_hand_side_is_detmaths():
    """The right-hand side's tanh, taken in two passes (the exp or expm1 of every cell, then
    the divisions), is :func:`stz_core.detmath.tanh` to the last bit, signed zeros,
    infinities and nan included (its accuracy is tested in test_engine_detmath.py)."""
    from stz_core import detmath

    rng = np.random.default_rng(3)
    xs = np.concatenate([
        rng.uniform(-30.0, 30.0, 800), rng.uniform(-2.5, 2.5, 800), 10.0 ** rng.uniform(-30, 0.5, 400),
        -(10.0 ** rng.uniform(-30, 0.5, 400)),
        [0.0, -0.0, 1.0, -1.0, 19.0616, 19.1, -19.1, 22.0, -22.0, 300.0, -300.0, math.inf, -math.inf],
        np.nextafter([1.0, 19.1], 0.0),
    ])
    got = np.array([kernels._tanh_end(x, kernels._tanh_lib(x)) for x in xs])
    ref = np.array([detmath.tanh(float(x)) for x in xs])
    assert np.array_equal(got.view(np.int64), ref.view(np.int64))
    assert math.isnan(kernels._tanh_end(math.nan, kernels._tanh_lib(math.nan)))
