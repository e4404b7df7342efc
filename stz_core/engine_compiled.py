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

import math
import time

import numpy as np

from . import bdf, bdf_state, kernels
from . import model as mdl
from .bdf_state import FIRST_CHUNK, SLICE, next_chunk  # noqa: F401  (SLICE: named in the docstring)
from .integrators import (
    MAX_STEPS,
    LinearInputs,
    OnStep,
    Solution,
    SolverError,
    StepBudgetError,
    WorkCounters,
)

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
        #: Whether the last integration finished normally, so that :meth:`resume` may continue it.
        self.resumable = False
        #: The time the stepper mode has reached (see :meth:`stepper`).
        self._target = 0.0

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
        self.resumable = False
        bdf.init(x0, float(t0), float(t1), fs0, self.rtol, self.atol, inputs.as_array(), self.c,
                 self._D, self._fs, self._iv, self._jac, self._w, self._g)
        return self._steps(x0, t0, t1, t_eval, on_step, max_steps, record, (0, 0, 0, 0))

    def stepper(self, x0: np.ndarray, dt: float, inputs: LinearInputs, first_step: float | None,
                max_steps: int | None = None) -> Solution:
        """Start the stepper mode of :meth:`stz_core.layer.GougeLayer.advance` at state ``x0``
        (time 0) under inputs held constant, and return the state at ``dt``.

        The integrator takes its own steps with no end time (nothing truncates a step at
        the communication point) and the state at ``dt`` comes from its dense output, as
        in a run; :meth:`resume` then continues the same steps to the next point, so that
        stepping through points under constant inputs takes the steps of one run.  The
        integrator may so have stepped up to one step beyond the point under the inputs
        held; when they change, the layer starts afresh from the state at the point."""
        x0 = np.ascontiguousarray(x0, dtype=float)
        fs0 = -1.0 if first_step is None else min(float(first_step), float(dt))
        self.resumable = False
        bdf.init(x0, 0.0, math.inf, fs0, self.rtol, self.atol, inputs.as_array(), self.c,
                 self._D, self._fs, self._iv, self._jac, self._w, self._g)
        self._iv[bdf.I_EVAL_STOP] = 1
        self._target = float(dt)
        return self._ahead(max_steps, (0, 0, 0, 0))

    def resume(self, dt: float, max_steps: int | None = None) -> Solution:
        """The state ``dt`` after the last point of the stepper mode, continuing its steps
        under the same inputs (no restart, no new Jacobian).  Only while :attr:`resumable`."""
        if not self.resumable:
            raise RuntimeError("nothing to resume: the last integration did not finish")
        iv = self._iv
        before = tuple(iv[bdf.I_NFEV:bdf.I_NSTEPS + 1].tolist())  # nfev, njev, nlu, nsteps
        self.resumable = False
        self._target = self._target + float(dt)
        return self._ahead(max_steps, before)

    def _ahead(self, max_steps: int | None, before: tuple[int, ...]) -> Solution:
        """Step (if the integrator is not already past it) to the stepper's target time and
        return the state there by dense output."""
        D, fs, iv = self._D, self._fs, self._iv
        target = self._target
        if fs[bdf.F_T] < target:
            if iv[bdf.I_STATUS] != bdf.NOT_FINITE:  # (a start that is not finite fails in _steps)
                iv[bdf.I_STATUS] = bdf.RUNNING
            iv[bdf.I_KEVAL] = 0
            sol = self._steps(D[0], float(fs[bdf.F_T]), target, np.array([target]), None, max_steps,
                              False, before)  # (_steps copies the state it starts from)
            assert sol.samples is not None
            return Solution(sol.samples[0].copy(), sol.next_step, None, sol.counters, None)
        out = np.empty(D.shape[1])  # already stepped past the target: dense output alone
        bdf._dense(D, int(iv[bdf.I_ORDER]), float(fs[bdf.F_T]), float(fs[bdf.F_H]), target, out)
        self.resumable = True
        return Solution(out, float(fs[bdf.F_H]) or None, None, WorkCounters(), None)

    def history(self) -> dict[str, np.ndarray]:
        """Copies of everything :meth:`resume` continues from."""
        return {"D": self._D.copy(), "fs": self._fs.copy(), "iv": self._iv.copy(), "jac": self._jac.copy(),
                "lu": self._lu.copy(), "ipiv": self._ipiv.copy(), "target": np.array([self._target])}

    def restore_history(self, h: dict[str, np.ndarray], strain_rate: float, rho: float) -> bool:
        """Install a :meth:`history` taken under the inputs ``strain_rate``, ``rho`` (True), or
        refuse one that is not such a history of this integrator (False: the next advance
        starts afresh; :func:`stz_core.bdf_state.plausible_history`)."""
        if not bdf_state.plausible_history(h, self.model.n, self.rtol, self.atol, strain_rate, rho):
            self.resumable = False
            return False
        for k, a in {"D": self._D, "fs": self._fs, "iv": self._iv, "jac": self._jac, "lu": self._lu,
                     "ipiv": self._ipiv}.items():
            a[...] = h[k]
        self._target = float(h["target"][0])
        self.resumable = True
        return True

    def _steps(self, x0: np.ndarray, t0: float, t1: float, t_eval: np.ndarray | None, on_step: OnStep | None,
               max_steps: int | None, record: bool, before: tuple[int, ...]) -> Solution:
        """The chunked step loop of :meth:`integrate` and :meth:`resume`; ``before`` holds the
        work counters (nfev, njev, nlu, nsteps) at the start of this integration."""
        budget = MAX_STEPS if max_steps is None else int(max_steps)
        D, fs, iv = self._D, self._fs, self._iv
        times = _NO_TIMES if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
        samples = np.empty((times.size, x0.size))
        y = x0.copy()
        blocks: list[np.ndarray] = []
        chunk = self.chunk or FIRST_CHUNK
        rec = np.empty((3, chunk)) if record else _NO_RECORD
        while iv[bdf.I_STATUS] == bdf.RUNNING:
            done = int(iv[bdf.I_NSTEPS] - before[3])
            if done >= budget:
                raise StepBudgetError(
                    f"integration stopped: the step budget of {budget} steps is spent at t = "
                    f"{fs[bdf.F_T]:.6g} s of {t1:.6g} s (step size {fs[bdf.F_H]:.3g} s)"
                )
            n = min(chunk, budget - done)
            if record and rec.shape[1] < n:
                rec = np.empty((3, n))
            start = time.perf_counter()
            taken = bdf.steps(self.c, D, fs, iv, self._jac, self._w, self._g, self._lu, self._ipiv,
                              _ALPHA, _GAMMA, _ERROR_CONST, times, samples, n, y, rec)
            elapsed = time.perf_counter() - start
            if record and taken:
                blocks.append(rec[:, :taken].copy())
            if self.chunk is None:  # the next chunk sized to take about SLICE seconds
                chunk = next_chunk(chunk, elapsed, taken)
            if on_step is not None and iv[bdf.I_STATUS] == bdf.RUNNING:
                on_step(float(fs[bdf.F_T]))
        counters = WorkCounters(int(iv[bdf.I_NFEV] - before[0]), int(iv[bdf.I_NJEV] - before[1]),
                                int(iv[bdf.I_NLU] - before[2]), int(iv[bdf.I_NSTEPS] - before[3]))
        if iv[bdf.I_STATUS] == bdf.NOT_FINITE:
            raise SolverError(f"integrator failed at t = {t0:.6g} s: the right-hand side is not finite")
        if iv[bdf.I_STATUS] == bdf.TOO_SMALL_STEP:
            raise SolverError(
                f"integrator failed at t = {fs[bdf.F_T]:.6g} s: "
                "Required step size is less than spacing between numbers."
            )
        x = y
        if not np.isfinite(x).all():
            raise SolverError(f"integrator produced a non-finite state at t = {t1:.6g} s")
        k = int(iv[bdf.I_KEVAL])
        samples[k:] = x
        steps = (np.concatenate(blocks, axis=1) if blocks else np.empty((3, 0))) if record else None
        self.resumable = True
        return Solution(x, float(fs[bdf.F_H]) or None, None if t_eval is None else samples, counters, steps)
