"""The native layer's shared library from Python (ctypes), for the tests that
hold the C code against the compiled engine and for the benchmarks.

:class:`NativeLib` compiles the layer's numerics once into a folder
(:func:`fmu.native.compile.layer_library`) and exposes them;
:class:`NativeLayer` is the C stepper with the interface of
:class:`stz_core.layer.GougeLayer`'s ``advance``.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from stz_core import registry

from .compile import layer_library

_D = ctypes.POINTER(ctypes.c_double)
_L = ctypes.POINTER(ctypes.c_long)

#: Output names in the order of the C outputs (fmu/gouge_model.py's OUTPUTS).
OUTPUT_NAMES = ("shear_stress", "slip", "localization_fraction", "mu", "band_width", "chi_max", "chi_mean",
                "mean_plastic_strain_rate", "strain")


def _ptr(a: np.ndarray) -> Any:
    return a.ctypes.data_as(_L if a.dtype == np.int64 else _D)


def param_vector(params: Mapping[str, Any]) -> np.ndarray:
    """A resolved parameter set as the C layer takes it: registry order, choices by index."""
    out = np.empty(len(registry.REGISTRY))
    for i, (name, p) in enumerate(registry.REGISTRY.items()):
        v = params[name]
        out[i] = p.choices.index(v) if p.kind == "choice" else float(v)
    return out


class NativeLib:
    """The compiled layer library (built into ``work``)."""

    def __init__(self, work: Path) -> None:
        self.path = layer_library(Path(work))
        lib = ctypes.CDLL(str(self.path))
        self.lib = lib
        d, i, p = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
        lib.stzx_point.argtypes = [d, d, d, d, _D, _D]
        lib.stzx_rhs.argtypes = [i, _D, d, d, _D, _D, _D]
        lib.stzx_plastic_rates.argtypes = [i, _D, d, d, _D, _D]
        lib.stzx_jacobian.argtypes = [i, _D, d, d, _D, _D]
        lib.stzx_factor_solve.argtypes = [i, _D, d, _D, _L, _D]
        lib.stzx_localization_fraction.argtypes = [i, _D, _D, d, d]
        lib.stzx_localization_fraction.restype = d
        lib.stzx_band_width.argtypes = [i, _D, _D]
        lib.stzx_band_width.restype = d
        lib.stzx_coefficients.argtypes = [_D, _D, _D]
        lib.stzx_constants.argtypes = [_D, _D]
        lib.stzx_layer_new.argtypes = [_D]
        lib.stzx_layer_new.restype = p
        lib.stzx_layer_free.argtypes = [p]
        lib.stzx_layer_advance.argtypes = [p, d, d, d, ctypes.c_char_p, ctypes.c_size_t]
        lib.stzx_layer_advance.restype = i
        lib.stzx_layer_read.argtypes = [p, _D, _D, _D, _L, _D]

    def point(self, chi: float, mu: float, sr: float, rho: float, c: np.ndarray) -> np.ndarray:
        out = np.empty(6)
        self.lib.stzx_point(chi, mu, sr, rho, _ptr(c), _ptr(out))
        return out

    def rhs(self, x: np.ndarray, sr: float, rho: float, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = x.size - 3
        g, out = np.empty(n), np.empty(x.size)
        self.lib.stzx_rhs(n, _ptr(x), sr, rho, _ptr(c), _ptr(g), _ptr(out))
        return out, g

    def plastic_rates(self, x: np.ndarray, sr: float, rho: float, c: np.ndarray) -> np.ndarray:
        g = np.empty(x.size - 3)
        self.lib.stzx_plastic_rates(x.size - 3, _ptr(x), sr, rho, _ptr(c), _ptr(g))
        return g

    def jacobian(self, x: np.ndarray, sr: float, rho: float, c: np.ndarray) -> np.ndarray:
        n = x.size - 3
        jac = np.empty((6, n + 1))
        self.lib.stzx_jacobian(n, _ptr(x), sr, rho, _ptr(c), _ptr(jac))
        return jac

    def factor_solve(self, jac: np.ndarray, ch: float, b: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray]:
        n = jac.shape[1] - 1
        lu, ipiv, sol = np.zeros((7, n + 1)), np.zeros(n, dtype=np.int64), b.copy()
        jac = np.ascontiguousarray(jac)
        ok = self.lib.stzx_factor_solve(n, _ptr(jac), ch, _ptr(lu), _ptr(ipiv), _ptr(sol))
        return bool(ok), sol, ipiv

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, g, e = np.empty(6), np.empty(6), np.empty(6)
        self.lib.stzx_coefficients(_ptr(a), _ptr(g), _ptr(e))
        return a, g, e

    def constants(self, params: Mapping[str, Any]) -> np.ndarray:
        c = np.empty(18)
        self.lib.stzx_constants(_ptr(param_vector(params)), _ptr(c))
        return c


class NativeLayer:
    """The C layer stepped from Python: ``advance(dt, strain_rate, rho)`` as GougeLayer's."""

    def __init__(self, lib: NativeLib, params: Mapping[str, Any]) -> None:
        self._lib = lib
        self.params = dict(params)
        self.n = int(params["n_cells"])
        self._vec = param_vector(params)
        self._h = lib.lib.stzx_layer_new(_ptr(self._vec))
        if not self._h:
            raise MemoryError("the native layer could not be allocated")

    def __del__(self) -> None:
        h, self._h = getattr(self, "_h", None), None
        if h:
            self._lib.lib.stzx_layer_free(h)

    def advance(self, dt: float, strain_rate: float, rho: float) -> dict[str, float]:
        """One step; raises ValueError (bad input) or RuntimeError (solver) with the C message."""
        msg = ctypes.create_string_buffer(512)
        status = self._lib.lib.stzx_layer_advance(self._h, dt, strain_rate, rho, msg, 512)
        if status == 1:
            raise ValueError(msg.value.decode())
        if status == 2:
            raise RuntimeError(msg.value.decode())
        return self.outputs()

    def read(self) -> dict[str, Any]:
        """time, next_step, x, outputs, counters and plastic rates of the current state."""
        tn, x = np.empty(2), np.empty(self.n + 3)
        out, counters, gpl = np.empty(len(OUTPUT_NAMES)), np.zeros(4, dtype=np.int64), np.empty(self.n)
        self._lib.lib.stzx_layer_read(self._h, _ptr(tn), _ptr(x), _ptr(out), _ptr(counters), _ptr(gpl))
        return {"time": tn[0], "next_step": tn[1], "x": x,
                "outputs": dict(zip(OUTPUT_NAMES, out, strict=True)),
                "counters": counters, "plastic_strain_rate": gpl}

    def outputs(self) -> dict[str, float]:
        """The scalar outputs at the current state."""
        return self.read()["outputs"]
