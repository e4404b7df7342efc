"""The engine's own transcendental functions (:mod:`stz_core.detmath`): accurate against
80-digit decimal values over their whole range, the compiled functions the plain-Python
reference to the last bit, and a whole run the same bytes when numba compiles for a generic
x86-64 processor as for this one, with no call into the C library's exp, expm1, tanh, log
or pow left in the compiled code."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from decimal import Decimal, localcontext

import numpy as np
import pytest

from stz_core import detmath

TINY = 2.2250738585072014e-308  # smallest normal double
SUB = 5e-324  # smallest subnormal


def _exact(name: str, x: float) -> Decimal:
    """The function ``name`` at x to 80 significant digits (more where x is tiny, so that the
    cancellations of expm1 and tanh lose none of them), by Python's decimal module alone."""
    d = Decimal(x)
    with localcontext() as ctx:
        ctx.prec = 80 + max(0, -d.adjusted())
        ctx.Emin = -999999
        if name == "exp":
            return d.exp()
        if name == "expm1":
            return d.exp() - 1
        if name == "tanh":
            e = (2 * d).exp()
            return (e - 1) / (e + 1)
        if name == "log":
            return d.ln()
        if name == "cosh":
            e = d.exp()
            return (e + 1 / e) / 2
    raise ValueError(name)


def _ulps(got: float, exact: Decimal) -> float:
    """|got - exact| in units of the last place of the exact value (of the smallest
    subnormal where that is subnormal)."""
    f = abs(float(exact))
    unit = SUB if f < TINY else float(np.spacing(f))
    with localcontext() as ctx:
        ctx.prec = 80
        return float(abs(Decimal(got) - exact) / Decimal(unit))


def _max_ulps(name: str, xs: np.ndarray) -> float:
    fn = getattr(detmath, name)
    return max(_ulps(fn(float(x)), _exact(name, float(x))) for x in xs)


RNG = np.random.default_rng(20261217)
RANGES = {
    "exp": np.concatenate([RNG.uniform(-745.1, 709.78, 3000), RNG.uniform(-2.0, 2.0, 1500),
                           RNG.normal(0.0, 1e-7, 300), RNG.uniform(-745.1, -708.4, 500),
                           [-745.13, -708.4, -1e-300, 1e-300, 709.78, 0.3465, 1.0397]]),
    "expm1": np.concatenate([RNG.uniform(-40.0, 709.7, 2000), RNG.uniform(-2.0, 2.0, 1500),
                             10.0 ** RNG.uniform(-320, 0, 800), -(10.0 ** RNG.uniform(-320, 0, 800))]),
    "tanh": np.concatenate([RNG.uniform(-25.0, 25.0, 2000), 10.0 ** RNG.uniform(-320, 0.3, 800),
                            -(10.0 ** RNG.uniform(-320, 0.3, 400)), np.nextafter([1.0, 19.1], 0.0)]),
    "log": np.concatenate([10.0 ** RNG.uniform(-307, 308, 2000), RNG.uniform(0.5, 2.0, 1500),
                           RNG.uniform(0.0, 1e-309, 200), [SUB, TINY, 1.0, 2.0, 1e308]]),
    "cosh": np.concatenate([RNG.uniform(-709.7, 709.7, 2000), RNG.uniform(-3.0, 3.0, 1500),
                            RNG.normal(0.0, 1e-7, 200), [0.0, -0.0, 1e-300, 20.0, 709.78]]),
}
#: Bounds of the error in ulp (the measured maxima are stated in detmath's docstring and in
#: docs/model.md; fdlibm's own tanh reaches 2 ulp below |x| = 1).
BOUNDS = {"exp": 1.0, "expm1": 1.0, "tanh": 1.4, "log": 1.0, "cosh": 1.5}


@pytest.mark.parametrize("name", sorted(RANGES))
def test_accuracy_against_80_digit_values(name):
    """Within the bound of the exact value over the whole range, subnormal results too."""
    assert _max_ulps(name, RANGES[name]) < BOUNDS[name]


def test_tanh_from_one_on_within_one_ulp():
    assert _max_ulps("tanh", RNG.uniform(1.0, 20.0, 1500)) < 1.0


def test_special_values():
    """Overflow, underflow, subnormal results, infinities, signed zeros and nan."""
    inf, nan = math.inf, math.nan
    assert detmath.exp(inf) == inf and detmath.exp(-inf) == 0.0 and math.isnan(detmath.exp(nan))
    assert detmath.exp(709.79) == inf and detmath.exp(-745.2) == 0.0
    assert detmath.exp(0.0) == 1.0 and detmath.exp(-0.0) == 1.0
    assert detmath.exp(709.782712893384) == float(_exact("exp", 709.782712893384))  # near DBL_MAX
    assert detmath.exp(-745.13) == SUB  # the smallest subnormal
    assert 0.0 < detmath.exp(-720.0) < TINY
    assert detmath.expm1(inf) == inf and detmath.expm1(-inf) == -1.0 and math.isnan(detmath.expm1(nan))
    assert detmath.expm1(-50.0) == -1.0 and detmath.expm1(710.0) == inf
    assert math.copysign(1.0, detmath.expm1(-0.0)) == -1.0 and detmath.expm1(SUB) == SUB
    assert detmath.tanh(inf) == 1.0 and detmath.tanh(-inf) == -1.0 and math.isnan(detmath.tanh(nan))
    assert math.copysign(1.0, detmath.tanh(-0.0)) == -1.0 and detmath.tanh(-SUB) == -SUB
    assert detmath.log(0.0) == -inf and math.isnan(detmath.log(-1.0)) and detmath.log(inf) == inf
    assert detmath.log(1.0) == 0.0 and math.isnan(detmath.log(nan))
    assert detmath.powr(0.0, 0.5) == 0.0 and detmath.powr(0.0, -0.5) == inf
    for k in (-1022, -1, 0, 1, 1023):
        assert detmath.pow2(k) == 2.0**k


def test_compiled_functions_are_the_reference_to_the_last_bit():
    """The numba-compiled functions (as the kernels call them) give the bits of the
    plain-Python source over every range above and the special values."""
    from numba import njit

    @njit
    def compiled(xs, out):
        for i in range(xs.size):
            x = xs[i]
            out[0, i] = detmath.exp(x)
            out[1, i] = detmath.expm1(x)
            out[2, i] = detmath.tanh(x)
            out[3, i] = detmath.log(abs(x))
            out[4, i] = detmath.powr(abs(x), -1.0 / 3.0)

    xs = np.concatenate([*RANGES.values(), -RANGES["log"], RNG.uniform(-800.0, 800.0, 5000),
                         [0.0, -0.0, math.inf, -math.inf, math.nan, SUB, -SUB, 709.782712893384]])
    out = np.empty((5, xs.size))
    compiled(xs, out)
    ref = np.array([[detmath.exp(x) for x in xs], [detmath.expm1(x) for x in xs],
                    [detmath.tanh(x) for x in xs], [detmath.log(abs(x)) for x in xs],
                    [detmath.powr(abs(x), -1.0 / 3.0) for x in xs]])
    assert np.array_equal(out.view(np.int64), ref.view(np.int64))


#: The run of the processor-independence test, and what the subprocess prints of it.
_RUN = """
import hashlib, json, re, sys
import numpy as np
from stz_core.run import run
from stz_core.spec import RunSpec
r = run(RunSpec("r100-frictional-vibrated", "calibrated",
                {"n_cells": 40, "strain_end": 0.6}).resolve())
h = hashlib.sha256()
for k in sorted(r.series):
    h.update(np.ascontiguousarray(r.series[k]).tobytes())
h.update(np.ascontiguousarray(r.chi).tobytes())
print(json.dumps({"digest": h.hexdigest(), "steps": r.counters.nsteps}))
if len(sys.argv) > 1:  # list what the freshly compiled code calls
    from stz_core import bdf, kernels
    calls = set()
    for f in (bdf.steps, bdf.init, kernels.rhs, kernels.jacobian, kernels.outputs):
        for ir in f.inspect_llvm().values():
            calls.update(re.findall(r'call [^@]*@"?([A-Za-z0-9_.$]+)', ir))
    print(json.dumps(sorted(calls)))
"""


def _run_digest(env: dict[str, str], *args: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", _RUN, *args], env=env, capture_output=True, text=True,
                         timeout=600, check=True)
    return out.stdout.strip().splitlines()


@pytest.mark.slow
def test_generic_processor_gives_the_same_run_bytes(tmp_path):
    """The kernels compiled for a generic x86-64 processor (no FMA, no AVX: numba's
    ``NUMBA_CPU_NAME=generic``) and for this machine's give a run of the same bytes
    (series and chi); the generic code, freshly compiled, calls no transcendental function
    of the C library (nor LLVM's intrinsics that lower to them).  About a minute: the
    generic code is compiled afresh."""
    host = _run_digest(dict(os.environ))  # the host's code, from the user's cache
    generic_env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "generic"), "NUMBA_CPU_NAME": "generic",
                   "NUMBA_CPU_FEATURES": ""}
    generic = _run_digest(generic_env, "calls")
    assert json.loads(host[0]) == json.loads(generic[0])
    calls = json.loads(generic[1])
    banned = ("exp", "expm1", "tanh", "log", "pow", "llvm.exp", "llvm.pow", "llvm.log", "llvm.fma",
              "llvm.fmuladd", "stz_gouge_libm_exp")
    assert not [c for c in calls if c.split(".f64")[0].split(".v")[0] in banned], calls
