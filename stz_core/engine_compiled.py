"""The compiled engine (registry option ``engine = compiled``): the model of
:mod:`stz_core.kernels` integrated by the BDF of :mod:`stz_core.bdf`, all in
numba; this module only allocates the workspaces and runs the steps in chunks.
"""

from __future__ import annotations

import numpy as np

from . import bdf, kernels
from . import model as mdl
from .integrators import LinearInputs, OnStep, Solution, SolverError, WorkCounters

#: Steps per compiled call when progress is reported between calls.
CHUNK = 100

_ALPHA = np.ascontiguousarray(bdf.ALPHA)
_GAMMA = np.ascontiguousarray(bdf.GAMMA)
_ERROR_CONST = np.ascontiguousarray(bdf.ERROR_CONST)
_NO_TIMES = np.empty(0)


class CompiledIntegrator:
    """Variable-order BDF with the analytic Jacobian and the bordered-tridiagonal solve."""

    name = "compiled"

    def __init__(self, model: mdl.Model, rtol: float, atol: float) -> None:
        self.model = model
        self.rtol = float(rtol)
        self.atol = float(atol)
        self.c = kernels.constants_array(model)
        n = model.n
        n3 = model.size
        self._D = np.zeros((bdf.MAX_ORDER + 3, n3))
        self._fs = np.zeros(bdf.N_F)
        self._iv = np.zeros(bdf.N_I, dtype=np.int64)
        self._jac = np.zeros((6, n + 1))
        self._w = np.zeros((4, n))
        self._g = np.zeros(n)
        self._lu = np.zeros((7, n + 1))
        self._ipiv = np.zeros(n, dtype=np.int64)

    def integrate(
        self,
        x0: np.ndarray,
        t0: float,
        t1: float,
        inputs: LinearInputs,
        first_step: float | None,
        t_eval: np.ndarray | None = None,
        on_step: OnStep | None = None,
    ) -> Solution:
        """See :class:`stz_core.integrators.Integrator`."""
        x0 = np.ascontiguousarray(x0, dtype=float)
        fs0 = -1.0 if first_step is None else min(float(first_step), t1 - t0)
        D, fs, iv = self._D, self._fs, self._iv
        bdf.init(x0, float(t0), float(t1), fs0, self.rtol, self.atol, inputs.as_array(), self.c,
                 D, fs, iv, self._jac, self._w, self._g)
        times = _NO_TIMES if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
        samples = np.empty((times.size, x0.size))
        y = x0.copy()
        chunk = CHUNK if on_step is not None else 1 << 62
        while iv[bdf.I_STATUS] == bdf.RUNNING:
            bdf.steps(self.c, D, fs, iv, self._jac, self._w, self._g, self._lu, self._ipiv,
                      _ALPHA, _GAMMA, _ERROR_CONST, times, samples, chunk, y)
            if on_step is not None and iv[bdf.I_STATUS] != bdf.TOO_SMALL_STEP:
                on_step(float(fs[bdf.F_T]))
        counters = WorkCounters(int(iv[bdf.I_NFEV]), int(iv[bdf.I_NJEV]), int(iv[bdf.I_NLU]),
                                int(iv[bdf.I_NSTEPS]))
        if iv[bdf.I_STATUS] == bdf.TOO_SMALL_STEP:
            raise SolverError(
                f"integrator failed at t = {fs[bdf.F_T]:.6g} s: "
                "Required step size is less than spacing between numbers."
            )
        x = y
        if not np.all(np.isfinite(x)):
            raise SolverError(f"integrator produced a non-finite state at t = {t1:.6g} s")
        k = int(iv[bdf.I_KEVAL])
        samples[k:] = x
        return Solution(x, float(fs[bdf.F_H]) or None, None if t_eval is None else samples, counters)
