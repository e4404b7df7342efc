"""The compiled engine against the scipy engine (the reference), mirror symmetry
under reversed shear, the fallback without numba, and the compile cache across
fresh processes (including a copy of the core under another package name, as the
FMU vendors it)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from stz_core.integrators import LinearInputs
from stz_core.layer import GougeLayer
from stz_core.registry import resolve
from stz_core.run import run
from stz_core.scenarios import get

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", ["r100-frictional-unvibrated", "r10-frictionless-vibrated"])
def test_compiled_engine_gives_the_scipy_engines_answer(name):
    # Same algorithm, same tolerances: at a tight tolerance both are within their
    # own error of the solution, so they agree to about that error.
    sc = get(name)
    out = {}
    for engine in ("compiled", "scipy"):
        p = sc.params(None, {"n_cells": 40, "B": 0.37, "strain_end": 2.0, "rtol": 1e-9, "atol": 1e-12,
                             "engine": engine})
        out[engine] = run(p, sc.loading(p))
    a, b = out["compiled"], out["scipy"]
    assert np.max(np.abs(a["mu"] - b["mu"])) < 1e-7
    assert np.max(np.abs(a.chi - b.chi)) < 1e-7
    assert np.max(np.abs(a["slip"] - b["slip"])) < 1e-9
    # and it takes the same steps to within a few per cent
    assert abs(a.counters.nsteps - b.counters.nsteps) <= 0.05 * b.counters.nsteps


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
def test_reversed_shear_is_the_mirror_image(engine):
    # The equations are odd in (mu, strain_rate) at fixed chi: shearing the other
    # way from the mirrored state gives the mirrored solution, chi unchanged.
    p = resolve(overrides={"n_cells": 30, "B": 0.37, "rho": 0.0, "engine": engine,
                           "rtol": 1e-9, "atol": 1e-12})
    layer = GougeLayer(p)
    x0 = layer.get_state().x.copy()
    x0[layer.n] = 0.25
    mirrored = x0.copy()
    mirrored[layer.n] = -0.25
    t_eval = np.linspace(1e-4, 5e-3, 20)
    fwd = layer.integrate(x0, 0.0, 5e-3, LinearInputs.constant(100.0, 5e-4), None, t_eval)
    bwd = layer.integrate(mirrored, 0.0, 5e-3, LinearInputs.constant(-100.0, 5e-4), None, t_eval)
    n = layer.n
    assert fwd.samples is not None and bwd.samples is not None
    assert np.ptp(fwd.samples[:, n]) > 0.01  # it flowed: the stress moved ...
    assert np.max(np.abs(fwd.samples[-1, :n] - x0[:n])) > 1e-3  # ... and so did chi
    np.testing.assert_allclose(bwd.samples[:, :n], fwd.samples[:, :n], rtol=1e-12, atol=0)
    np.testing.assert_allclose(bwd.samples[:, n:], -fwd.samples[:, n:], rtol=1e-12, atol=1e-300)


def _python(code: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    full = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env=full, timeout=600, check=False)


def test_without_numba_the_scipy_engine_runs_with_one_warning():
    r = _python("""
        import sys, warnings
        sys.modules["numba"] = None  # makes `import numba` fail, as on a machine without it
        warnings.simplefilter("always")
        from stz_core.layer import GougeLayer
        from stz_core.registry import resolve
        with warnings.catch_warnings(record=True) as w:
            a = GougeLayer(resolve(overrides={"n_cells": 10}))
            b = GougeLayer(resolve(overrides={"n_cells": 10}))
        out = a.advance(1e-4, 100.0, 0.0)
        print(a.engine, b.engine, len(w), out.shear_stress > 0)
        print(w[0].message)
    """)
    assert r.returncode == 0, r.stderr
    first, message = r.stdout.strip().splitlines()
    assert first == "scipy scipy 1 True"
    assert "compiled engine unavailable" in message and "scipy" in message


_PROBE = """
    import numpy as np
    from {pkg}.layer import GougeLayer
    from {pkg}.registry import resolve
    from {pkg} import bdf, kernels
    layer = GougeLayer(resolve(overrides={{"n_cells": 12}}))
    assert layer.engine == "compiled"
    out = layer.advance(1e-3, 100.0, 0.0)
    from {pkg}.run import run
    run(resolve(overrides={{"n_cells": 12, "strain_end": 0.02}}))
    disp = [f for m in (bdf, kernels) for f in vars(m).values() if hasattr(f, "stats")]
    hits = sum(sum(f.stats.cache_hits.values()) for f in disp)
    misses = sum(sum(f.stats.cache_misses.values()) for f in disp)
    print(hits, misses, repr(out.shear_stress))
"""


@pytest.mark.slow
def test_compile_cache_serves_fresh_processes_and_each_vendored_copy(tmp_path):
    # A private cache base, so that the first process compiles for certain.
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first = _python(_PROBE.format(pkg="stz_core"), env)
    assert first.returncode == 0, first.stderr
    _, misses1, stress1 = first.stdout.split()
    assert int(misses1) > 0  # it compiled
    second = _python(_PROBE.format(pkg="stz_core"), env)
    assert second.returncode == 0, second.stderr
    hits2, misses2, stress2 = second.stdout.split()
    assert int(misses2) == 0 and int(hits2) > 0  # loaded everything from the cache
    assert stress2 == stress1
    # a copy of the core under another package name and path, with fresh file times
    vend = tmp_path / "vendored" / "stzgouge_abc123_code"
    vend.mkdir(parents=True)
    (vend / "__init__.py").write_text("")
    shutil.copytree(ROOT / "stz_core", vend / "stz_core", ignore=shutil.ignore_patterns("__pycache__"))
    third = _python(_PROBE.format(pkg="stzgouge_abc123_code.stz_core"),
                    {**env, "PYTHONPATH": str(tmp_path / "vendored")})
    assert third.returncode == 0, third.stderr
    _, misses3, stress3 = third.stdout.split()
    # its own cache entries: numba's code names the modules it calls by their import name
    assert int(misses3) > 0
    assert stress3 == stress1
    fourth = _python(_PROBE.format(pkg="stzgouge_abc123_code.stz_core"),
                     {**env, "PYTHONPATH": str(tmp_path / "vendored")})
    assert fourth.returncode == 0, fourth.stderr
    hits4, misses4, stress4 = fourth.stdout.split()
    assert int(misses4) == 0 and int(hits4) > 0  # served from the copy's cache
    assert stress4 == stress1
