"""The reference engine: scipy's BDF on the numpy model, with the complex-step
Jacobian factorised by SuperLU (registry option ``engine = scipy``).

``scipy.integrate`` (about a quarter of a second to import, with the
``scipy.optimize`` it pulls in) is imported at this engine's first
integration, so that a process that only uses the compiled engine, an FMU
host above all, does not pay for it at start-up.  It comes from the host's
own environment, so importing it late is safe even after an FMU host has
deleted the folder the FMU was extracted to.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import model as mdl
from .integrators import MAX_STEPS, LinearInputs, OnStep, Solution, SolverError, StepBudgetError, WorkCounters

if TYPE_CHECKING:
    from scipy.sparse import csc_matrix


class ScipyIntegrator:
    """scipy.integrate.BDF with the model's exact sparse Jacobian."""

    name = "scipy"

    def __init__(self, model: mdl.Model, rtol: float, atol: float) -> None:
        self.model = model
        self.rtol = rtol
        self.atol = atol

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
        from scipy.integrate import BDF

        model = self.model

        def fun(t: float, x: np.ndarray) -> np.ndarray:
            return mdl.rhs(model, x, *inputs(t))

        def jac(t: float, x: np.ndarray) -> csc_matrix:
            return mdl.jacobian(model, x, *inputs(t))

        fs = None if first_step is None else min(first_step, t1 - t0)
        try:
            solver = BDF(fun, t0, x0, t1, rtol=self.rtol, atol=self.atol, jac=jac, first_step=fs)
        except ValueError as exc:  # a state that is not finite
            raise SolverError(f"integrator failed at t = {t0:.6g} s: {exc}") from None
        samples = None if t_eval is None else np.empty((len(t_eval), x0.size))
        counters = WorkCounters()
        budget = MAX_STEPS if max_steps is None else int(max_steps)
        n = model.n
        rec: list[tuple[float, float, float]] = []
        k = 0
        while solver.status == "running":
            if counters.nsteps >= budget:
                raise StepBudgetError(
                    f"integration stopped: the step budget of {budget} steps is spent at t = "
                    f"{solver.t:.6g} s of {t1:.6g} s (step size {solver.h_abs:.3g} s)"
                )
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                try:
                    msg = solver.step()
                except (ValueError, ArithmeticError, RuntimeError) as exc:  # e.g. a singular factor
                    raise SolverError(f"integrator failed at t = {solver.t:.6g} s: {exc}") from None
            if solver.status == "failed":
                raise SolverError(f"integrator failed at t = {solver.t:.6g} s: {msg}")
            counters.nsteps += 1
            if record:
                rec.append((solver.t, float(solver.y[n + 2]), float(solver.y[n])))
            if on_step is not None:
                on_step(solver.t)
            if samples is not None and t_eval is not None and k < len(t_eval) and t_eval[k] <= solver.t:
                dense = solver.dense_output()
                while k < len(t_eval) and t_eval[k] <= solver.t:
                    samples[k] = dense(t_eval[k])
                    k += 1
        counters.nfev, counters.njev, counters.nlu = solver.nfev, solver.njev, solver.nlu
        x = solver.y.copy()
        if not np.all(np.isfinite(x)):
            raise SolverError(f"integrator produced a non-finite state at t = {t1:.6g} s")
        if samples is not None:
            samples[k:] = x
        hint = getattr(solver, "h_abs", None)
        steps = np.array(rec, dtype=float).reshape(-1, 3).T.copy() if record else None
        return Solution(x, float(hint) if hint else None, samples, counters, steps)
