"""The compiled engine (registry option ``engine = compiled``): the model of
:mod:`stz_core.kernels` integrated by the BDF of :mod:`stz_core.bdf`, all in
numba; this module only allocates the workspaces and runs the steps in chunks.

The compiled steps return to Python after every chunk, and a chunk is sized to
take about :data:`SLICE` seconds of wall time (the number of steps adapts to the
measured time per step), so that signals (SIGINT, SIGTERM), the progress callback
(through which the service cancels and times out a run) and the step budget act
within a fraction of a second even on a run whose steps have become tiny.
Chunking does not change the results: the integrator's whole state lives in the
arrays that persist between chunks (tested at two chunk sizes).
"""

from __future__ import annotations

import time

import numpy as np

from . import bdf, kernels
from . import model as mdl
from .integrators import (
    MAX_STEPS,
    LinearInputs,
    OnStep,
    Solution,
    SolverError,
    StepBudgetError,
    WorkCounters,
)

#: Wall time a chunk of compiled steps aims at, s.
SLICE = 0.05
#: Steps of the first chunk, and the largest chunk.
FIRST_CHUNK = 16
MAX_CHUNK = 1 << 16

_ALPHA = np.ascontiguousarray(bdf.ALPHA)
_GAMMA = np.ascontiguousarray(bdf.GAMMA)
_ERROR_CONST = np.ascontiguousarray(bdf.ERROR_CONST)
_NO_TIMES = np.empty(0)
_NO_RECORD = np.empty((3, 0))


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
        #: Fixed chunk size (steps per compiled call) instead of the wall-time slices; for tests.
        self.chunk: int | None = None

    def integrate(
        self,
        x0: np.ndarray,
        t0: float,
        t1: float,
        inputs: LinearInputs,
        first_step: float | None,
        t_eval: np.ndarray | None = None,
        on_step: OnStep | None = None,
        max_steps: int | None = None,
        record: bool = False,
    ) -> Solution:
        """See :class:`stz_core.integrators.Integrator`."""
        x0 = np.ascontiguousarray(x0, dtype=float)
        fs0 = -1.0 if first_step is None else min(float(first_step), t1 - t0)
        budget = MAX_STEPS if max_steps is None else int(max_steps)
        D, fs, iv = self._D, self._fs, self._iv
        bdf.init(x0, float(t0), float(t1), fs0, self.rtol, self.atol, inputs.as_array(), self.c,
                 D, fs, iv, self._jac, self._w, self._g)
        times = _NO_TIMES if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
        samples = np.empty((times.size, x0.size))
        y = x0.copy()
        blocks: list[np.ndarray] = []
        chunk = self.chunk or FIRST_CHUNK
        rec = np.empty((3, chunk)) if record else _NO_RECORD
        while iv[bdf.I_STATUS] == bdf.RUNNING:
            if iv[bdf.I_NSTEPS] >= budget:
                raise StepBudgetError(
                    f"integration stopped: the step budget of {budget} steps is spent at t = "
                    f"{fs[bdf.F_T]:.6g} s of {t1:.6g} s (step size {fs[bdf.F_H]:.3g} s)"
                )
            n = min(chunk, budget - int(iv[bdf.I_NSTEPS]))
            if record and rec.shape[1] < n:
                rec = np.empty((3, n))
            start = time.perf_counter()
            taken = bdf.steps(self.c, D, fs, iv, self._jac, self._w, self._g, self._lu, self._ipiv,
                              _ALPHA, _GAMMA, _ERROR_CONST, times, samples, n, y, rec)
            elapsed = time.perf_counter() - start
            if record and taken:
                blocks.append(rec[:, :taken].copy())
            if self.chunk is None:  # the next chunk sized to take about SLICE seconds
                per = elapsed / max(taken, 1)
                chunk = int(min(MAX_CHUNK, max(1, SLICE / per if per > 0.0 else 2 * chunk)))
            if on_step is not None and iv[bdf.I_STATUS] == bdf.RUNNING:
                on_step(float(fs[bdf.F_T]))
        counters = WorkCounters(int(iv[bdf.I_NFEV]), int(iv[bdf.I_NJEV]), int(iv[bdf.I_NLU]),
                                int(iv[bdf.I_NSTEPS]))
        if iv[bdf.I_STATUS] == bdf.NOT_FINITE:
            raise SolverError(f"integrator failed at t = {t0:.6g} s: the right-hand side is not finite")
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
        steps = (np.concatenate(blocks, axis=1) if blocks else np.empty((3, 0))) if record else None
        return Solution(x, float(fs[bdf.F_H]) or None, None if t_eval is None else samples, counters, steps)
