"""The native layer (fmu/native/src, C99) against the compiled engine.

The C kernels must equal the numba kernels (stz_core/kernels.py) pointwise over
random states, to the last bit: the C code is a transcription, operation by
operation, compiled without contraction of multiplications and additions.  The
C stepper must take the same steps as GougeLayer on the compiled engine (equal
work counters) and reach the same stresses.  The C parameter tables, generated
from the registries at build time, must hold every registry parameter and
preset exactly.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from native_fixtures import CParam, CPreset, native_lib
from stz_fmu.native.clayer import OUTPUT_NAMES
from stz_fmu.shared.loader_params import LOADER_REGISTRY

from stz_core import bdf, kernels
from stz_core import model as mdl
from stz_core.layer import GougeLayer
from stz_core.registry import PRESETS, REGISTRY, ParameterError, resolve

CASES = [
    {"diffusion_form": "linear", "B": 0.37, "D0": 50.0},
    {"diffusion_form": "quadratic", "B": 0.37, "D0": 5e4},
    {"diffusion_form": "none", "q_source": "imposed"},
    {"diffusion_form": "linear", "machine_stiffness": 3e9, "rho_floor": 0.0, "xi0": 0.05},
]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return native_lib(tmp_path_factory)


def _random_state(m: mdl.Model, rng: np.random.Generator, sign: float) -> np.ndarray:
    n = m.n
    x = np.empty(m.size)
    x[:n] = rng.uniform(0.15, 0.45, n)  # across chi_hat = 0.3, the kink of mu0(chi)
    x[n] = sign * rng.uniform(0.0, 0.45)  # from no stress to above yield
    x[n + 1:] = rng.uniform(0.0, 1.0, 2)
    return x


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("rho", [0.0, 5e-4, 0.3])
def test_c_kernels_equal_the_numba_kernels_to_the_last_bit(lib, case, sign, rho):
    m = mdl.Model.from_params(resolve(overrides={"n_cells": 31, **CASES[case]}))
    c = kernels.constants_array(m)
    rng = np.random.default_rng(100 + case)
    for _ in range(6):
        x = _random_state(m, rng, sign)
        rate = sign * 10.0 ** rng.uniform(-1, 4)
        out, g = lib.rhs(x, rate, rho, c)
        ref, g_ref = np.empty(m.size), np.empty(m.n)
        kernels.rhs(x, rate, rho, c, g_ref, ref)
        assert np.array_equal(out, ref) and np.array_equal(g, g_ref)
        assert np.array_equal(lib.plastic_rates(x, rate, rho, c), g_ref)
        jac = lib.jacobian(x, rate, rho, c)
        jac_ref = np.empty((6, m.n + 1))
        kernels.jacobian(x, rate, rho, c, np.empty((4, m.n)), jac_ref)
        assert np.array_equal(jac, jac_ref)
        for i in rng.integers(0, m.n, 3):
            assert np.array_equal(lib.point(x[i], x[m.n], rate, rho, c),
                                  np.array(kernels.point(x[i], x[m.n], rate, rho, c)))
        # the Newton system's solve, with and without row interchanges
        for ch in (1e-6, 1e-2, 10.0):
            b = rng.normal(size=m.size)
            ok, sol, ipiv = lib.factor_solve(jac, ch, b)
            lu, ipiv_ref, sol_ref = np.zeros((7, m.n + 1)), np.zeros(m.n, dtype=np.int64), b.copy()
            assert ok == kernels.factor(jac_ref, ch, lu, ipiv_ref)
            kernels.solve(jac_ref, lu, ipiv_ref, sol_ref)
            assert np.array_equal(ipiv, ipiv_ref) and np.array_equal(sol, sol_ref)


def test_row_interchanges_of_the_solve_equal_the_numba_kernels(lib):
    m = mdl.Model.from_params(resolve(overrides={"n_cells": 31}))
    c = kernels.constants_array(m)
    rng = np.random.default_rng(5)
    jac = lib.jacobian(_random_state(m, rng, 1.0), 100.0, 0.0, c)
    jac[0] = rng.normal(0.0, 3.0, m.n + 1) / 1e-3  # sub-diagonal larger than the diagonal
    b = rng.normal(size=m.size)
    ok, sol, ipiv = lib.factor_solve(jac, 1e-3, b)
    lu, ipiv_ref, sol_ref = np.zeros((7, m.n + 1)), np.zeros(m.n, dtype=np.int64), b.copy()
    kernels.factor(jac, 1e-3, lu, ipiv_ref)
    kernels.solve(jac, lu, ipiv_ref, sol_ref)
    assert ok and np.any(ipiv != np.arange(m.n))
    assert np.array_equal(ipiv, ipiv_ref) and np.array_equal(sol, sol_ref)


def test_output_diagnostics_equal_the_numba_twins(lib):
    p = resolve(overrides={"n_cells": 40, "B": 0.37})
    m = mdl.Model.from_params(p)
    y = m.grid.y
    rng = np.random.default_rng(9)
    f = lib.lib
    for k in range(30):
        g = rng.uniform(0.0, 1.0, m.n) * 10.0 ** rng.uniform(-5, 3)
        if k < 3:
            g[:] = 0.0  # no flow: the no-flow conventions
        if k == 3:
            g = np.exp(-((y / 1e-3) ** 2))  # a band narrower than the window
        dp = ctypes.POINTER(ctypes.c_double)
        yp, gp = y.ctypes.data_as(dp), g.ctypes.data_as(dp)
        assert f.stzx_localization_fraction(m.n, yp, gp, 0.1, m.grid.thickness) == \
            kernels.localization_fraction(y, g, 0.1, m.grid.thickness)
        assert f.stzx_band_width(m.n, yp, gp) == kernels.band_width(y, g)


def test_bdf_coefficients_and_model_constants_equal_the_engines(lib):
    a, g, e = lib.coefficients()
    assert np.array_equal(a, bdf.ALPHA) and np.array_equal(g, bdf.GAMMA)
    assert np.array_equal(e, bdf.ERROR_CONST)
    for case in [{}, *CASES, {"preset": "calibrated"}]:
        case = dict(case)
        p = resolve(preset=case.pop("preset", None), overrides=case)
        assert np.array_equal(lib.constants(p), kernels.constants_array(mdl.Model.from_params(p)))


def _params(table) -> list[CParam]:
    return [ctypes.cast(table(i), ctypes.POINTER(CParam)).contents for i in range(len(REGISTRY) + 50)
            if table(i)]


@pytest.mark.parametrize("which", ["gouge", "loader"])
def test_generated_c_tables_hold_every_registry_parameter(lib, which):
    f = lib.lib
    getter = f.stzx_param if which == "gouge" else f.stzx_loader_param
    count = f.stzx_param_count() if which == "gouge" else f.stzx_loader_param_count()
    getter.restype = ctypes.c_void_p
    reg = REGISTRY if which == "gouge" else LOADER_REGISTRY
    table = [ctypes.cast(getter(i), ctypes.POINTER(CParam)).contents for i in range(count)]
    by_name = {t.name.decode(): t for t in table}
    missing = set(reg) - set(by_name)
    assert not missing, f"registry parameters missing in the generated C: {sorted(missing)}"
    assert len(table) == len(reg)
    for name, p in reg.items():
        t = by_name[name]
        assert t.unit.decode() == p.unit and t.description.decode() == p.description
        assert t.kind == ("real", "integer", "choice").index(p.kind)
        if p.kind == "choice":
            assert [t.choices[j].decode() for j in range(t.n_choices)] == list(p.choices)
            assert t.default == p.choices.index(p.default)
        else:
            assert t.default == p.default
        assert bool(t.has_min) == (p.minimum is not None) and bool(t.has_max) == (p.maximum is not None)
        assert (t.min if t.has_min else None) == p.minimum and (t.max if t.has_max else None) == p.maximum
        assert bool(t.min_inclusive) == p.min_inclusive and bool(t.max_inclusive) == p.max_inclusive


def test_generated_c_presets_equal_the_registry_presets(lib):
    f = lib.lib
    f.stzx_preset.restype = ctypes.c_void_p
    names = list(REGISTRY)
    seen = {}
    for i in range(f.stzx_preset_count()):
        pr = ctypes.cast(f.stzx_preset(i), ctypes.POINTER(CPreset)).contents
        values = {}
        for j in range(pr.n_values):
            v = pr.values[j]
            p = REGISTRY[names[v.index]]
            values[p.name] = p.choices[int(v.value)] if p.kind == "choice" else v.value
        seen[pr.name.decode()] = values
    assert seen == {k: dict(v) for k, v in PRESETS.items()}


RUNS = {
    "r10-frictional": ({"n_cells": 10}, [(100.0, 0.0)] * 200),
    "r100-vibrated": ({"n_cells": 24}, [(100.0, 5e-4)] * 200),
    "r1000-frictional": ({"n_cells": 16}, [(1000.0, 0.0)] * 150),
    "machine-spring-reversal": ({"n_cells": 20, "machine_stiffness": 2e9},
                                [(100.0, 0.0)] * 120 + [(-100.0, 0.0)] * 120),
    "calibrated-frictionless": ({"preset": "calibrated", "n_cells": 12, "xi0": 0.0}, [(10.0, 1e-3)] * 100),
}


@pytest.mark.parametrize("run", sorted(RUNS))
def test_c_stepper_takes_the_compiled_engines_steps_to_the_last_bit(lib, run):
    """The C stepper (the compiled engine of the pythonfmu FMUs, stz_fmu.shared.c_layer)
    against GougeLayer on the numba engine: equal outputs, profiles, states, next step
    sizes and work counters at every communication point, bit for bit."""
    over, inputs = RUNS[run]
    over = dict(over)
    p = resolve(preset=over.pop("preset", None), overrides=over)
    core = GougeLayer(p, resolved=True)
    assert core.engine == "compiled"
    native = lib.layer(p)
    for g, r in inputs:
        o = core.advance(1e-4, g, r)
        got = native.advance(1e-4, g, r)
        for name in (*OUTPUT_NAMES, "time"):
            assert getattr(got, name) == getattr(o, name), name
        assert np.array_equal(got.chi, o.chi)
        assert np.array_equal(got.plastic_strain_rate, o.plastic_strain_rate)
        a, b = native.get_state(), core.get_state()
        assert np.array_equal(a.x, b.x) and a.next_step == b.next_step and a.time == b.time
    assert native.counters == core.counters


def test_c_stepper_refuses_bad_inputs_with_the_cores_messages_and_keeps_its_state(lib):
    p = resolve(overrides={"n_cells": 8})
    native, core = lib.layer(p), GougeLayer(p, resolved=True)
    native.advance(1e-4, 100.0, 0.0)
    core.advance(1e-4, 100.0, 0.0)
    before = native.get_state()
    for dt, g, r, text in [(0.0, 100.0, 0.0, "dt"), (1e-4, float("nan"), 0.0, "strain_rate"),
                           (1e-4, 1e12, 0.0, "strain_rate"), (1e-4, 100.0, -1.0, "rho"),
                           (float("inf"), 100.0, 0.0, "dt"), ("1e-4", 100.0, 0.0, "dt"),
                           (1e-4, "100", 0.0, "strain_rate")]:
        with pytest.raises(ParameterError, match=text) as mine:
            native.advance(dt, g, r)
        with pytest.raises(ParameterError) as theirs:
            core.advance(dt, g, r)
        assert str(mine.value) == str(theirs.value)
    after = native.get_state()
    assert np.array_equal(before.x, after.x) and before.time == after.time
    assert native.advance(1e-4, 100.0, 0.0).shear_stress == core.advance(1e-4, 100.0, 0.0).shear_stress


def test_c_elementary_functions_equal_detmath_to_the_last_bit(lib):
    """stz_math.c against stz_core/detmath.py (the engine's own exp, expm1, tanh, log and
    powr, in plain double arithmetic): the same bits over the whole range."""
    import math

    from stz_core import detmath

    f = lib.lib
    for name in ("stzx_exp", "stzx_expm1", "stzx_tanh", "stzx_log"):
        getattr(f, name).restype = ctypes.c_double
        getattr(f, name).argtypes = [ctypes.c_double]
    f.stzx_powr.restype = ctypes.c_double
    f.stzx_powr.argtypes = [ctypes.c_double, ctypes.c_double]
    rng = np.random.default_rng(17)
    xs = np.concatenate([rng.uniform(-750.0, 715.0, 4000), rng.uniform(-3.0, 3.0, 4000),
                         10.0 ** rng.uniform(-30, 2.5, 2000) * rng.choice([-1.0, 1.0], 2000),
                         [0.0, -0.0, math.inf, -math.inf, math.nan, 709.78, -745.1, 19.1, -19.1, 1.0, -1.0]])

    def same(a: float, b: float) -> bool:
        return (a == b and math.copysign(1.0, a) == math.copysign(1.0, b)) or (a != a and b != b)

    for x in map(float, xs):
        assert same(f.stzx_exp(x), detmath.exp(x)), x
        assert same(f.stzx_expm1(x), detmath.expm1(x)), x
        assert same(f.stzx_tanh(x), detmath.tanh(x)), x
        if x >= 0.0:
            assert same(f.stzx_log(x), detmath.log(x)), x
            y = float(rng.uniform(-1.0, -0.1))
            assert same(f.stzx_powr(x, y), detmath.powr(x, y)), (x, y)

