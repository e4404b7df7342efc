"""The 1-D gouge layer in time: method of lines, stiff implicit stepping, and a
state that can be copied out and restored exactly.

State vector ``[chi_1 .. chi_N, mu, gamma_pl, gamma]``: the compactivity of
each cell, the uniform stress ratio mu = s / p, the layer-mean plastic strain
(slip = L gamma_pl) and the imposed strain.  Time is in seconds.

The Jacobian is exact: the pointwise rheology and the diffusion operator are
differentiated by the complex step, with three colours for the tridiagonal
chi-chi block (each row meets each colour once), and the arrowhead row and
column of the uniform stress assembled from the per-cell derivatives.  Four
complex evaluations give the whole Jacobian.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import BDF
from scipy.sparse import csc_matrix

from . import diagnostics
from .grid import Grid, diffusion, face_diffusivity, initial_chi
from .registry import REGISTRY, ParameterError, resolve
from .rheology import Constants, local_rates, series_modulus

#: Complex-step size for the Jacobian (exact to rounding for analytic functions).
COMPLEX_STEP = 1e-30

Inputs = Callable[[float], tuple[float, float]]


class SolverError(RuntimeError):
    """The time integrator could not complete a step; the layer state is unchanged."""


@dataclass(frozen=True)
class LayerState:
    """Everything needed to continue a layer identically: time, state vector,
    and the step size the integrator would try next."""

    time: float
    y: np.ndarray
    next_step: float | None
    strain_rate: float = 0.0
    rho: float = 0.0

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly form (floats round-trip exactly through repr)."""
        return {
            "time": self.time,
            "y": [float(v) for v in self.y],
            "next_step": self.next_step,
            "strain_rate": self.strain_rate,
            "rho": self.rho,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> LayerState:
        """Inverse of :meth:`to_dict`."""
        ns = d.get("next_step")
        return cls(
            float(d["time"]),  # type: ignore[arg-type]
            np.array(d["y"], dtype=float),
            None if ns is None else float(ns),  # type: ignore[arg-type]
            float(d.get("strain_rate", 0.0)),  # type: ignore[arg-type]
            float(d.get("rho", 0.0)),  # type: ignore[arg-type]
        )


@dataclass(frozen=True)
class LayerOutputs:
    """Readable outputs of the layer at its current time, SI units."""

    time: float
    strain: float
    shear_stress: float
    mu: float
    slip: float
    localization_fraction: float
    band_width: float
    chi_max: float
    chi_mean: float
    mean_plastic_strain_rate: float
    chi: np.ndarray = field(repr=False)
    plastic_strain_rate: np.ndarray = field(repr=False)


@dataclass
class WorkCounters:
    """Cumulative integrator work, as scipy's solvers count it."""

    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    nsteps: int = 0


def check_input(name: str, value: float) -> float:
    """Validate an input held over a step against the registry range."""
    try:
        return float(REGISTRY[name].validate(value))
    except ParameterError as exc:
        raise ParameterError(f"input {exc}") from None


class GougeLayer:
    """A sheared gouge layer that can be stepped from outside.

    ``advance(dt, strain_rate, rho)`` holds the inputs constant over the step;
    :func:`stz_core.run.run` drives the same engine through loading schedules.
    """

    def __init__(self, params: Mapping[str, object] | None = None) -> None:
        self.params = resolve(base=params) if params is not None else resolve()
        p = self.params
        self.constants = Constants.from_params(p)
        self.tau = self.constants.tau
        self.grid = Grid(float(p["thickness"]), int(p["n_cells"]))
        self.n = self.grid.n_cells
        self._y_cells = self.grid.y
        g_eff = series_modulus(
            float(p["shear_modulus"]), float(p["machine_stiffness"]), float(p["thickness"])
        )
        self._G_over_p = g_eff / float(p["pressure"])
        self._D0a2 = float(p["D0"]) * float(p["grain_size"]) ** 2
        self._form = str(p["diffusion_form"])
        self.rtol = float(p["rtol"])
        self.atol = float(p["atol"])
        self.window = float(p["band_window"])
        self.counters = WorkCounters()
        self._build_colouring()
        chi0 = initial_chi(self.grid, float(p["chi_init"]), float(p["init_k"]), float(p["init_amplitude"]))
        y0 = np.concatenate([chi0, [float(p["initial_stress"]) / float(p["pressure"]), 0.0, 0.0]])
        self._state = LayerState(0.0, y0, None, 0.0, 0.0)

    # ----------------------------------------------------------------- physics
    def _rates(self, chi: np.ndarray, mu, gdot: float, rho: float):
        """dchi/dt per cell, dmu/dt, mean plastic rate and the cell plastic rates."""
        lr = local_rates(chi, mu, rho, gdot, self.constants, self.tau)
        dchi = lr.chi_rate
        if self._form != "none" and self._D0a2 > 0.0:
            D = face_diffusivity(lr.gdot_pl, self._form, self._D0a2, self.tau)
            dchi = dchi + diffusion(chi, D, self.grid.dy)
        mean_pl = lr.gdot_pl.mean()
        dmu = self._G_over_p * (gdot - mean_pl)  # eq. sdot (G_eff: machine spring), divided by p
        return dchi, dmu, mean_pl, lr.gdot_pl

    def rhs(self, y: np.ndarray, gdot: float, rho: float) -> np.ndarray:
        """Time derivative of the state vector for inputs held at (gdot, rho).

        Newton trial states may leave the physical domain (chi <= 0); the
        resulting overflow is expected there and rejected by the solver.
        """
        n = self.n
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            dchi, dmu, mean_pl, _ = self._rates(y[:n], y[n], gdot, rho)
        out = np.empty(n + 3)
        out[:n] = dchi
        out[n] = dmu
        out[n + 1] = mean_pl
        out[n + 2] = gdot
        return out

    def _build_colouring(self) -> None:
        n = self.n
        rows, cols = [], []
        for c in range(3):
            r_c, c_c = [], []
            for i in range(n):
                for j in (i - 1, i, i + 1):
                    if 0 <= j < n and j % 3 == c:
                        r_c.append(i)
                        c_c.append(j)
            rows.append(np.array(r_c))
            cols.append(np.array(c_c))
        self._colour_rows = rows
        self._colour_cols = cols
        self._colour_masks = [(np.arange(n) % 3 == c) for c in range(3)]

    def jacobian(self, y: np.ndarray, gdot: float, rho: float) -> csc_matrix:
        """Exact sparse Jacobian of :meth:`rhs` (complex step, see module doc)."""
        n = self.n
        chi = y[:n].astype(complex)
        mu = y[n]
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return self._jacobian(chi, mu, y, gdot, rho)

    def _jacobian(self, chi: np.ndarray, mu: float, y: np.ndarray, gdot: float, rho: float) -> csc_matrix:
        n = self.n
        h = COMPLEX_STEP
        rows, cols, vals = [], [], []
        dg_dchi = np.zeros(n)
        for c in range(3):
            pert = chi.copy()
            pert[self._colour_masks[c]] += 1j * h
            dchi_c, _, _, g_c = self._rates(pert, mu, gdot, rho)
            d = np.imag(dchi_c) / h
            r = self._colour_rows[c]
            rows.append(r)
            cols.append(self._colour_cols[c])
            vals.append(d[r])
            mask = self._colour_masks[c]
            dg_dchi[mask] = np.imag(g_c[mask]) / h
        dchi_m, dmu_m, mean_m, _ = self._rates(y[:n], mu + 1j * h, gdot, rho)
        idx = np.arange(n)
        rows += [idx, np.full(n, n), np.full(n, n + 1), np.array([n, n + 1])]
        cols += [np.full(n, n), idx, idx, np.array([n, n])]
        vals += [
            np.imag(dchi_m) / h,
            -self._G_over_p * dg_dchi / n,
            dg_dchi / n,
            np.array([np.imag(dmu_m) / h, np.imag(mean_m) / h]),
        ]
        return csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n + 3, n + 3),
        )

    # ----------------------------------------------------------------- state
    def get_state(self) -> LayerState:
        """A copy of the full state (restoring it continues identically)."""
        s = self._state
        return LayerState(s.time, s.y.copy(), s.next_step, s.strain_rate, s.rho)

    def set_state(self, state: LayerState) -> None:
        """Restore a state taken by :meth:`get_state` from a layer of the same grid."""
        if state.y.shape != (self.n + 3,):
            raise ValueError(
                f"state has {state.y.size} entries; this layer needs {self.n + 3}"
            )
        self._state = LayerState(
            float(state.time), np.array(state.y, dtype=float), state.next_step,
            float(state.strain_rate), float(state.rho),
        )

    @property
    def time(self) -> float:
        """Current time, s."""
        return self._state.time

    # ----------------------------------------------------------------- stepping
    def integrate(
        self,
        y0: np.ndarray,
        t0: float,
        t1: float,
        inputs: Inputs,
        first_step: float | None,
        t_eval: np.ndarray | None = None,
        on_step: Callable[[float], None] | None = None,
    ) -> tuple[np.ndarray, float | None, np.ndarray | None]:
        """Integrate from ``t0`` to ``t1`` with inputs ``inputs(t) -> (gdot, rho)``.

        Returns the final state, the next step size the solver would take, and
        the states at ``t_eval`` (by the solver's dense output).  ``on_step``
        is called with the time after each accepted step (an exception it raises
        stops the integration).  Raises :class:`SolverError` if the integrator
        fails.
        """

        def fun(t: float, y: np.ndarray) -> np.ndarray:
            g, r = inputs(t)
            return self.rhs(y, g, r)

        def jac(t: float, y: np.ndarray) -> csc_matrix:
            g, r = inputs(t)
            return self.jacobian(y, g, r)

        span = t1 - t0
        fs = None if first_step is None else min(first_step, span)
        solver = BDF(fun, t0, y0, t1, rtol=self.rtol, atol=self.atol, jac=jac, first_step=fs)
        samples = None if t_eval is None else np.empty((len(t_eval), y0.size))
        k = 0
        while solver.status == "running":
            with np.errstate(over="ignore", invalid="ignore"):
                msg = solver.step()
            if solver.status == "failed":
                self._count(solver)
                raise SolverError(f"integrator failed at t = {solver.t:.6g} s: {msg}")
            self.counters.nsteps += 1
            if on_step is not None:
                on_step(solver.t)
            if t_eval is not None and samples is not None:
                if k < len(t_eval) and t_eval[k] <= solver.t:
                    dense = solver.dense_output()
                    while k < len(t_eval) and t_eval[k] <= solver.t:
                        samples[k] = dense(t_eval[k])
                        k += 1
        self._count(solver)
        y = solver.y.copy()
        if not np.all(np.isfinite(y)):
            raise SolverError(f"integrator produced a non-finite state at t = {t1:.6g} s")
        if t_eval is not None and samples is not None:
            while k < len(t_eval):
                samples[k] = y
                k += 1
        hint = getattr(solver, "h_abs", None)
        return y, (float(hint) if hint else None), samples

    def _count(self, solver: BDF) -> None:
        self.counters.nfev += solver.nfev
        self.counters.njev += solver.njev
        self.counters.nlu += solver.nlu

    def advance(self, dt: float, strain_rate: float, rho: float) -> LayerOutputs:
        """Advance by ``dt`` seconds with the inputs held over the step.

        Bad inputs raise :class:`ParameterError` and a failed solve raises
        :class:`SolverError`; in both cases the state is unchanged.
        """
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0.0):
            raise ParameterError(f"step size dt = {dt!r} must be a positive finite number")
        g = check_input("strain_rate", strain_rate)
        r = check_input("rho", rho)
        s = self._state
        # Constant inputs make the system autonomous: integrate on [0, dt] so
        # that steps far below the resolution of the absolute time still work.
        y, hint, _ = self.integrate(s.y, 0.0, float(dt), lambda _t: (g, r), s.next_step)
        self._state = LayerState(s.time + float(dt), y, hint, g, r)
        return self.outputs()

    # ----------------------------------------------------------------- outputs
    def outputs_of(self, t: float, y: np.ndarray, rho: float, strain_rate: float) -> LayerOutputs:
        """Outputs for a given time and state vector."""
        n = self.n
        chi = y[:n]
        mu = float(y[n])
        gpl = local_rates(chi, mu, rho, strain_rate, self.constants, self.tau).gdot_pl
        L = self.grid.thickness
        return LayerOutputs(
            time=float(t),
            strain=float(y[n + 2]),
            shear_stress=mu * float(self.params["pressure"]),
            mu=mu,
            slip=L * float(y[n + 1]),
            localization_fraction=diagnostics.localization_fraction(self._y_cells, gpl, self.window, L),
            band_width=diagnostics.band_width(self._y_cells, gpl),
            chi_max=float(chi.max()),
            chi_mean=float(chi.mean()),
            mean_plastic_strain_rate=float(gpl.mean()),
            chi=chi.copy(),
            plastic_strain_rate=np.asarray(gpl, dtype=float).copy(),
        )

    def outputs(self) -> LayerOutputs:
        """Outputs at the current state, with the inputs last held (the plastic
        rate depends on rho through m_eq)."""
        s = self._state
        return self.outputs_of(s.time, s.y, s.rho, s.strain_rate)
