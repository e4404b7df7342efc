"""The native layer's shared library from Python (ctypes), for the tests that
hold the C code against the compiled engine and for the benchmarks.

:class:`NativeLib` compiles the layer's numerics once into a folder
(:func:`stz_fmu.native.compile.layer_library`) and exposes them; its ``layers``
builds the C stepper with the interface of :class:`stz_core.layer.GougeLayer`
(:class:`stz_fmu.shared.c_layer.CLayer`, the compiled engine of the pythonfmu FMUs);
:class:`NativeIntegrator` is the C integrator behind a whole run.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..shared.c_layer import OUTPUT_NAMES, CLayer, LayerLibrary, param_vector
from ..shared.c_layer import as_pointer as _ptr
from .compile import layer_library

__all__ = ["OUTPUT_NAMES", "CLayer", "NativeIntegrator", "NativeLib", "param_vector"]

_D = ctypes.POINTER(ctypes.c_double)
_L = ctypes.POINTER(ctypes.c_long)


class NativeLib:
    """The compiled layer library (built into ``work``)."""

    def __init__(self, work: Path) -> None:
        self.path = layer_library(Path(work))
        #: the layer functions, as the pythonfmu FMUs load them
        self.layers = LayerLibrary(self.path)
        lib = self.lib = self.layers.lib
        d, i = ctypes.c_double, ctypes.c_int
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

    def layer(self, params: Mapping[str, Any]) -> CLayer:
        """The C stepper of a resolved parameter set."""
        return CLayer(self.layers, params)

    def constants(self, params: Mapping[str, Any]) -> np.ndarray:
        c = np.empty(18)
        self.lib.stzx_constants(_ptr(param_vector(params)), _ptr(c))
        return c


class NativeIntegrator:
    """The C integrator behind :class:`stz_core.integrators.Integrator`'s interface (the
    compiled engine's :class:`~stz_core.engine_compiled.CompiledIntegrator`, step for step),
    so that a whole run of :func:`stz_core.run.run` can be integrated by the C code."""

    #: The outputs of a run are then computed as the compiled engine's are.
    name = "compiled"

    def __init__(self, lib: NativeLib, model: Any, rtol: float, atol: float) -> None:
        from stz_core import kernels

        f = lib.lib
        d, p = ctypes.c_double, ctypes.c_void_p
        f.stzx_bdf_new.argtypes, f.stzx_bdf_new.restype = [ctypes.c_int], p
        f.stzx_bdf_free.argtypes = [p]
        f.stzx_bdf_init.argtypes = [p, _D, d, d, d, d, d, _D, _D]
        f.stzx_bdf_steps.argtypes = [p, _D, _D, ctypes.c_long, _D, ctypes.c_long, _D]
        f.stzx_bdf_steps.restype = ctypes.c_long
        f.stzx_bdf_read.argtypes = [p, _D, _L]
        self._lib, self.model, self.rtol, self.atol = lib, model, float(rtol), float(atol)
        self.c = kernels.constants_array(model)
        self._h = f.stzx_bdf_new(model.n)
        if not self._h:
            raise MemoryError("the native integrator could not be allocated")

    def __del__(self) -> None:
        h, self._h = getattr(self, "_h", None), None
        if h:
            self._lib.lib.stzx_bdf_free(h)

    def integrate(self, x0: np.ndarray, t0: float, t1: float, inputs: Any, first_step: float | None,
                  t_eval: np.ndarray | None = None, on_step: Any = None, max_steps: int | None = None,
                  record: bool = False) -> Any:
        """See :class:`stz_core.integrators.Integrator`.  The C steps are taken one per call
        when the accepted steps are recorded (``record``), else all in one call; the
        integrator's state persists between calls, so this changes no result."""
        from stz_core import bdf
        from stz_core.integrators import MAX_STEPS, Solution, SolverError, StepBudgetError, WorkCounters

        f = self._lib.lib
        x0 = np.ascontiguousarray(x0, dtype=float)
        n3 = x0.size
        fs0 = -1.0 if first_step is None else min(float(first_step), t1 - t0)
        budget = MAX_STEPS if max_steps is None else int(max_steps)
        ins = np.ascontiguousarray(inputs.as_array(), dtype=float)
        f.stzx_bdf_init(self._h, _ptr(x0), float(t0), float(t1), fs0, self.rtol, self.atol, _ptr(ins),
                        _ptr(self.c))
        times = np.empty(0) if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
        samples = np.empty((max(times.size, 1), n3))
        y = x0.copy()
        fs, iv = np.empty(bdf.N_F), np.zeros(32, dtype=np.int64)  # room for the C integrator's counters
        f.stzx_bdf_read(self._h, _ptr(fs), _ptr(iv))
        steps: list[tuple[float, float, float]] = []
        while iv[bdf.I_STATUS] == bdf.RUNNING:
            if iv[bdf.I_NSTEPS] >= budget:
                raise StepBudgetError(f"integration stopped: the step budget of {budget} steps is spent "
                                      f"at t = {fs[bdf.F_T]:.6g} s of {t1:.6g} s "
                                      f"(step size {fs[bdf.F_H]:.3g} s)")
            chunk = 1 if record else budget - int(iv[bdf.I_NSTEPS])
            taken = f.stzx_bdf_steps(self._h, _ptr(self.c), _ptr(times), times.size, _ptr(samples),
                                     chunk, _ptr(y))
            f.stzx_bdf_read(self._h, _ptr(fs), _ptr(iv))
            if record and taken:
                steps.append((float(fs[bdf.F_T]), float(y[n3 - 1]), float(y[n3 - 3])))
        if on_step is not None and iv[bdf.I_STATUS] == bdf.FINISHED:
            on_step(float(fs[bdf.F_T]))
        counters = WorkCounters(int(iv[bdf.I_NFEV]), int(iv[bdf.I_NJEV]), int(iv[bdf.I_NLU]),
                                int(iv[bdf.I_NSTEPS]))
        if iv[bdf.I_STATUS] == bdf.NOT_FINITE:
            raise SolverError(f"integrator failed at t = {t0:.6g} s: the right-hand side is not finite")
        if iv[bdf.I_STATUS] == bdf.TOO_SMALL_STEP:
            raise SolverError(f"integrator failed at t = {fs[bdf.F_T]:.6g} s: "
                              "Required step size is less than spacing between numbers.")
        if not np.all(np.isfinite(y)):
            raise SolverError(f"integrator produced a non-finite state at t = {t1:.6g} s")
        samples = samples[: times.size]
        samples[int(iv[bdf.I_KEVAL]):] = y
        rec = (np.array(steps).T.reshape(3, -1) if steps else np.empty((3, 0))) if record else None
        return Solution(y, float(fs[bdf.F_H]) or None, None if t_eval is None else samples, counters, rec)
