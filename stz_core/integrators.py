"""The one small interface behind which the layer's time integrators sit, and the
choice between them (registry option ``engine``).

An integrator advances the state vector of a :class:`stz_core.model.Model` over
one smooth piece of the loading, on which the inputs are linear in time
(:class:`LinearInputs`), optionally sampling the solution by dense output.
``scipy`` is scipy's BDF with the numpy model and SuperLU (the reference);
``compiled`` is the same algorithm compiled with numba, with the analytic
Jacobian and an O(N) solve.  Without numba the ``compiled`` engine falls back
to ``scipy`` with a one-line warning.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .model import Model

OnStep = Callable[[float], None]


class SolverError(RuntimeError):
    """The time integrator could not complete a step; the layer state is unchanged."""


@dataclass
class WorkCounters:
    """Cumulative integrator work, counted as scipy's solvers count it."""

    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    nsteps: int = 0

    def add(self, other: WorkCounters) -> None:
        """Accumulate another count into this one."""
        self.nfev += other.nfev
        self.njev += other.njev
        self.nlu += other.nlu
        self.nsteps += other.nsteps


@dataclass(frozen=True)
class LinearInputs:
    """Inputs on one piece: strain_rate = g + gs (t - t_ref), rho = max(0, r + rs (t - t_ref))."""

    t_ref: float
    strain_rate: float
    strain_rate_slope: float = 0.0
    rho: float = 0.0
    rho_slope: float = 0.0

    @classmethod
    def constant(cls, strain_rate: float, rho: float) -> LinearInputs:
        """Inputs held constant."""
        return cls(0.0, float(strain_rate), 0.0, float(rho), 0.0)

    @classmethod
    def of_piece(cls, a: float, b: float, at: Callable[[float], tuple[float, float]]) -> LinearInputs:
        """The linear inputs through ``at`` (a function linear on [a, b]) at the
        thirds of the piece, where :meth:`stz_core.loading.LoadingHistory.piece`
        anchors its own line."""
        t1, t2 = a + (b - a) / 3.0, a + 2.0 * (b - a) / 3.0
        g1, r1 = at(t1)
        g2, r2 = at(t2)
        return cls(t1, g1, (g2 - g1) / (t2 - t1), r1, (r2 - r1) / (t2 - t1))

    def __call__(self, t: float) -> tuple[float, float]:
        """(strain_rate, rho) at time t."""
        dt = t - self.t_ref
        return self.strain_rate + self.strain_rate_slope * dt, max(0.0, self.rho + self.rho_slope * dt)

    def as_array(self) -> np.ndarray:
        """(g, gs, t_ref, r, rs) for the compiled integrator."""
        return np.array([self.strain_rate, self.strain_rate_slope, self.t_ref, self.rho, self.rho_slope])


@dataclass
class Solution:
    """The end of one integration: final state, next step size, samples, work."""

    x: np.ndarray
    next_step: float | None
    samples: np.ndarray | None
    counters: WorkCounters


class Integrator(Protocol):
    """Integrates the model's ODE over one piece of the loading."""

    name: str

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
        """Integrate from ``t0`` to ``t1``; raise :class:`SolverError` on failure.

        ``on_step`` is called with the time reached, at least every 0.5 % of
        progress for the run's progress bar; an exception it raises stops the
        integration.
        """
        ...


ENGINES = ("compiled", "scipy")
_warned = [False]


def make_integrator(name: str, model: Model, rtol: float, atol: float) -> Integrator:
    """The integrator of engine ``name`` for ``model`` (``compiled`` falls back to
    ``scipy`` with a warning when numba is missing)."""
    if name == "compiled":
        try:
            from .engine_compiled import CompiledIntegrator
        except Exception as exc:  # numba missing (ImportError) or unable to set up its cache
            if not _warned[0]:
                _warned[0] = True
                warnings.warn(
                    f"stz_core: compiled engine unavailable ({exc}); using the scipy engine",
                    RuntimeWarning, stacklevel=3,
                )
        else:
            return CompiledIntegrator(model, rtol, atol)
    elif name != "scipy":
        raise ValueError(f"unknown engine {name!r} (known: {', '.join(ENGINES)})")
    from .engine_scipy import ScipyIntegrator

    return ScipyIntegrator(model, rtol, atol)
