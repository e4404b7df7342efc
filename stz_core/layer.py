"""The 1-D gouge layer as a stepper: a state that advances under inputs held over
a step, and can be copied out and restored exactly.

The equations are pure functions in :mod:`stz_core.model` (numpy reference) and
:mod:`stz_core.kernels` (compiled twin); the integrators sit behind
:mod:`stz_core.integrators` (registry option ``engine``).  State vector
``x = [chi_1 .. chi_N, mu, gamma_pl, gamma]``; time in seconds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from . import diagnostics
from . import model as mdl
from .integrators import (
    LinearInputs,
    OnStep,
    Solution,
    SolverError,
    WorkCounters,
    describe,
    make_integrator,
    step_budget,
)
from .registry import REGISTRY, ParameterError, resolve

if TYPE_CHECKING:
    from scipy.sparse import csc_matrix

__all__ = [
    "GougeLayer", "LayerOutputs", "LayerState", "SolverError", "WorkCounters", "check_input",
    "check_step_size",
]


@dataclass(frozen=True)
class LayerState:
    """Everything needed to continue a layer identically: time, state vector x,
    the step size the integrator would try next and the inputs last held."""

    time: float
    x: np.ndarray
    next_step: float | None
    strain_rate: float = 0.0
    rho: float = 0.0
    #: The compiled integrator's history (differences, order, step size, Jacobian and
    #: factors) when the layer would continue it at its next ``advance`` under the same
    #: inputs (:meth:`GougeLayer.advance`); None otherwise.  Restoring a state with it
    #: continues bit for bit; without it the next advance restarts the integrator.
    history: Mapping[str, np.ndarray] | None = field(default=None, repr=False, compare=False)

    @property
    def y(self) -> np.ndarray:
        """The state vector under its former name (kept for existing callers)."""
        return self.x

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly form (floats round-trip exactly through repr)."""
        d: dict[str, object] = {
            "time": self.time,
            "x": [float(v) for v in self.x],
            "next_step": self.next_step,
            "strain_rate": self.strain_rate,
            "rho": self.rho,
        }
        if self.history is not None:
            d["history"] = {k: np.asarray(v).tolist() for k, v in self.history.items()}
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> LayerState:
        """Inverse of :meth:`to_dict` (also reads the former key ``y``)."""
        ns = d.get("next_step")
        h = d.get("history")
        history = None
        if isinstance(h, Mapping):
            history = {k: np.array(v, dtype=np.int64 if k in ("iv", "ipiv") else float) for k, v in h.items()}
        return cls(
            float(d["time"]),  # type: ignore[arg-type]
            np.array(d["x"] if "x" in d else d["y"], dtype=float),
            None if ns is None else float(ns),  # type: ignore[arg-type]
            float(d.get("strain_rate", 0.0)),  # type: ignore[arg-type]
            float(d.get("rho", 0.0)),  # type: ignore[arg-type]
            history,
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


def check_input(name: str, value: float) -> float:
    """Validate an input held over a step against the registry range."""
    try:
        return float(REGISTRY[name].validate(value))
    except ParameterError as exc:
        raise ParameterError(f"input {exc}") from None


def check_step_size(dt: object) -> None:
    """Refuse a step size of :meth:`GougeLayer.advance` that is not a positive finite number."""
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0.0):
        raise ParameterError(f"step size dt = {dt!r} must be a positive finite number")


class GougeLayer:
    """A sheared gouge layer that can be stepped from outside.

    ``advance(dt, strain_rate, rho)`` holds the inputs constant over the step;
    :func:`stz_core.run.run` drives the same integrator through loading schedules.
    """

    def __init__(self, params: Mapping[str, object] | None = None, *, resolved: bool = False) -> None:
        """``params`` are resolved against the registry, unless ``resolved`` says
        they already are a full validated set (from :func:`stz_core.registry.resolve`
        or a :class:`stz_core.spec.ResolvedRun`), which is then used as given."""
        if resolved:
            if params is None:
                raise ValueError("resolved=True needs the resolved parameters")
            self.params = dict(params)
        else:
            self.params = resolve(base=params) if params is not None else resolve()
        p = self.params
        self.model = mdl.Model.from_params(p)
        self.constants = self.model.constants
        self.tau = self.model.tau
        self.grid = self.model.grid
        self.n = self.grid.n_cells
        self.rtol = float(p["rtol"])
        self.atol = float(p["atol"])
        self.window = float(p["band_window"])
        self.integrator = make_integrator(str(p["engine"]), self.model, self.rtol, self.atol)
        self._pressure = float(p["pressure"])
        self._c = getattr(self.integrator, "c", None)  # the kernels' constants (compiled engine)
        self._ow = np.empty((4, self.n))  # scratch of kernels.layer_outputs
        self._y = self.grid.y  # cell centres (a computed property of the grid)
        self.counters = WorkCounters()
        self._state = LayerState(0.0, mdl.initial_state(self.model, p), None, 0.0, 0.0)
        #: Whether the integrator holds the history of the last ``advance`` (compiled engine):
        #: the next advance under the same inputs continues it.
        self._continues = False
        #: The inputs the continued integration holds.
        self._held: LinearInputs | None = None
        #: The last inputs that passed validation (advance skips checking them again).
        self._validated: tuple[float, float] | None = None

    @property
    def engine(self) -> str:
        """The engine in use (``compiled`` or ``scipy``; see :mod:`stz_core.integrators`)."""
        return self.integrator.name

    # ----------------------------------------------------------------- model
    def rhs(self, x: np.ndarray, strain_rate: float, rho: float) -> np.ndarray:
        """dx/dt for held inputs (the numpy reference, :func:`stz_core.model.rhs`)."""
        return mdl.rhs(self.model, x, strain_rate, rho)

    def jacobian(self, x: np.ndarray, strain_rate: float, rho: float) -> csc_matrix:
        """Exact sparse Jacobian of :meth:`rhs` (:func:`stz_core.model.jacobian`)."""
        return mdl.jacobian(self.model, x, strain_rate, rho)

    # ----------------------------------------------------------------- state
    def get_state(self) -> LayerState:
        """A copy of the full state (restoring it continues identically)."""
        s = self._state
        history = self.integrator.history() if self._continues else None  # type: ignore[attr-defined]
        return LayerState(s.time, s.x.copy(), s.next_step, s.strain_rate, s.rho, history)

    def set_state(self, state: LayerState) -> None:
        """Restore a state taken by :meth:`get_state` from a layer of the same grid."""
        if state.x.shape != (self.model.size,):
            raise ValueError(
                f"state has {state.x.size} entries; this layer needs {self.model.size}"
            )
        self._state = LayerState(
            float(state.time), np.array(state.x, dtype=float), state.next_step,
            float(state.strain_rate), float(state.rho),
        )
        # continue the integrator's history only if the state carries one that fits, else restart
        self._continues = bool(
            state.history is not None and hasattr(self.integrator, "restore_history")
            and self.integrator.restore_history(  # type: ignore[attr-defined]
                dict(state.history), float(state.strain_rate), float(state.rho))
        )
        self._held = LinearInputs.constant(float(state.strain_rate), float(state.rho))

    @property
    def time(self) -> float:
        """Current time, s."""
        return self._state.time

    # ----------------------------------------------------------------- stepping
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
        through: bool = False,
    ) -> Solution:
        """Integrate from ``t0`` to ``t1`` (see :class:`stz_core.integrators.Integrator`),
        adding the work to :attr:`counters`.  A :class:`SolverError` names the parameters
        that differ from the registry's defaults.

        ``through`` is the stepping of :meth:`advance` (from t0 = 0 under constant
        inputs): with the compiled engine the integrator then steps through the end time
        as through an output of a run, and continues the steps of the previous ``through``
        integration if ``inputs`` are the ones it held and nothing came between."""
        continues, self._continues = self._continues, False
        it = self.integrator
        try:
            if through and hasattr(it, "stepper"):
                if continues and inputs == self._held:
                    sol = it.resume(t1, max_steps)  # type: ignore[attr-defined]
                else:
                    sol = it.stepper(x0, t1, inputs, first_step, max_steps)  # type: ignore[attr-defined]
                self._continues, self._held = True, inputs
            else:
                sol = it.integrate(x0, t0, t1, inputs, first_step, t_eval, on_step, max_steps, record)
        except SolverError as exc:  # the layer's state is unchanged; the next advance starts afresh
            raise type(exc)(f"{exc} ({describe(self.params)})") from None
        self.counters.add(sol.counters)
        return sol

    def advance(self, dt: float, strain_rate: float, rho: float) -> LayerOutputs:
        """Advance by ``dt`` seconds with the inputs held over the step.

        Bad inputs raise :class:`ParameterError` and a failed solve raises
        :class:`SolverError` (also when the step takes more than the step budget of
        the strain |strain_rate| dt, :func:`stz_core.integrators.step_budget`); in both
        cases the state is unchanged.
        """
        check_step_size(dt)
        s = self._state
        ok = self._validated
        if type(strain_rate) is float and type(rho) is float and ok is not None \
                and strain_rate == ok[0] and rho == ok[1]:
            g, r = ok  # the inputs of the step before, validated then
        else:
            g = check_input("strain_rate", strain_rate)
            r = check_input("rho", rho)
            self._validated = (g, r)
        budget = step_budget(abs(g) * float(dt))
        # Constant inputs make the system autonomous: the step is integrated from time 0,
        # so that steps far below the resolution of the absolute time still work.
        # with the compiled engine the layer steps through communication points as a run steps
        # through its outputs, continuing the integrator's steps (order, step size, Jacobian)
        # while the inputs stay those of the step before, else starting afresh from the state
        held = self._held
        inputs = held if held is not None and held.strain_rate == g and held.rho == r \
            else LinearInputs.constant(g, r)
        sol = self.integrate(s.x, 0.0, float(dt), inputs, s.next_step, max_steps=budget, through=True)
        self._state = LayerState(s.time + float(dt), sol.x, sol.next_step, g, r)
        return self.outputs()

    # ----------------------------------------------------------------- outputs
    def outputs_of(self, t: float, x: np.ndarray, strain_rate: float, rho: float) -> LayerOutputs:
        """Outputs for a given time, state vector and inputs (the plastic rate
        depends on rho through m_eq, and on the imposed rate if q_source = imposed)."""
        n = self.n
        chi = x[:n]
        mu = float(x[n])
        L = self.grid.thickness
        y = self._y
        if self.engine == "compiled":  # the compiled twins (kernels.layer_outputs)
            from . import kernels

            gpl = np.empty(n)
            loc, bw, chi_max, chi_mean, gmean = kernels.layer_outputs(
                np.ascontiguousarray(x, dtype=float), float(strain_rate), float(rho), self._c, y, self.window,
                L, gpl, self._ow)
        else:
            gpl = mdl.plastic_rates(self.model, x, strain_rate, rho)[0]
            loc = diagnostics.localization_fraction(y, gpl, self.window, L)
            bw = diagnostics.band_width(y, gpl)
            chi_max, chi_mean, gmean = float(chi.max()), float(chi.mean()), float(gpl.mean())
        return LayerOutputs(
            time=float(t),
            strain=float(x[n + 2]),
            shear_stress=mu * self._pressure,
            mu=mu,
            slip=L * float(x[n + 1]),
            localization_fraction=loc,
            band_width=bw,
            chi_max=chi_max,
            chi_mean=chi_mean,
            mean_plastic_strain_rate=gmean,
            chi=chi.copy(),
            plastic_strain_rate=gpl,
        )

    def outputs(self) -> LayerOutputs:
        """Outputs at the current state, with the inputs last held."""
        s = self._state
        return self.outputs_of(s.time, s.x, s.strain_rate, s.rho)
