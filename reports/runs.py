"""The runs a report needs, computed in parallel through the sweep engine.

One :class:`Evidence` per preset: the twelve Fig. 3/4 runs, the nine
intermittent-vibration runs, a grid-convergence series and the Fig. 2 steady
states.  Runs go through :func:`stz_core.sweep.compute_point` on a process pool
(pure computation; results travel back to this process).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np

from stz_core.registry import resolve
from stz_core.run import RunResult
from stz_core.scenarios import SCENARIOS
from stz_core.spec import RunSpec
from stz_core.steady import CASES, SteadyState, figure2_rates, steady_curves, steady_params
from stz_core.sweep import compute_point, process_pool

from .criteria import GRID_CHECK_FACTOR, PERTURBATIONS, TIGHT_RTOL

RATES = (10, 100, 1000)
FIG3 = tuple(f"r{rate}-{case}" for rate in RATES for case in CASES)
IV = tuple(name for name in SCENARIOS if name.startswith("iv-"))
#: The frictional, unvibrated runs in which the paper shows stick-slip: their
#: event counts are confirmed at twice the grid and at a tighter tolerance.
STICK_SLIP = ("r10-frictional-unvibrated", "r100-frictional-unvibrated")
#: Scenarios of the grid-convergence study: a band without friction and the
#: frictional runs in which stick-slip is looked for.
CONVERGENCE = ("r10-frictionless-unvibrated", *STICK_SLIP)
#: Worker processes: the machine is shared, so two at most unless told.
DEFAULT_WORKERS = 2
#: The imposed rates of the steady states (Fig. 2, claims S1-S7).
STEADY_RATES = figure2_rates()


#: The report's grid: the band and stick-slip quantities of the claims are
#: converged there (docs/calibration.md: bands of 14-114 cells, event counts within
#: a few per cent of twice the grid's), while the registry's default (200 cells)
#: stays what a single run uses.
REPORT_CELLS = 800


@dataclass(frozen=True)
class Resolution:
    """Grid and strain settings of a report: full or quick."""

    name: str
    n_cells: int
    strain_end: float | None  # None: each scenario's own
    convergence_cells: tuple[int, int, int]
    #: Further grids on which the :data:`STICK_SLIP` runs alone are repeated
    #: (claims D2, D3: stick-slip converged over N/2, N, 2N and these).
    persistence_cells: tuple[int, ...] = ()
    #: Whether every run is repeated at ``GRID_CHECK_FACTOR`` times the grid and at
    #: the tight tolerance, so that every dynamic verdict is checked there
    #: (UNCONVERGED where it differs); the quick report's coarse verdicts are not.
    checked: bool = False

    def overrides(self) -> dict[str, float | int]:
        """Overrides every run of the report gets."""
        out: dict[str, float | int] = {"n_cells": self.n_cells}
        if self.strain_end is not None:
            out["strain_end"] = self.strain_end
        return out

    @property
    def fine_cells(self) -> int:
        """The grid of the convergence check: :data:`GRID_CHECK_FACTOR` times the report's."""
        return GRID_CHECK_FACTOR * self.n_cells

    def describe(self) -> str:
        """The grid in words, for the claims table's header."""
        text = f"{self.n_cells} cells"
        if self.checked:
            text += (f"; every verdict about dynamics checked at {self.fine_cells} cells and at rtol "
                     f"{TIGHT_RTOL:g}")
        else:
            text += (f" (coarse: these verdicts are not checked at twice the grid or a tighter tolerance; "
                     f"the full report's are, at {REPORT_CELLS} cells)")
        return text


def full_resolution() -> Resolution:
    """The report's grid N (:data:`REPORT_CELLS`) and the scenarios' strains; the
    stick-slip convergence series N/f, N, fN (f = :data:`GRID_CHECK_FACTOR`: 400, 800,
    1600 cells); every run checked at fN and at the tight tolerance."""
    n = REPORT_CELLS
    return Resolution("full", n, None, (n // GRID_CHECK_FACTOR, n, GRID_CHECK_FACTOR * n), (), checked=True)


def quick_resolution() -> Resolution:
    """Coarse grid and short strains, for CI: 40 cells to strain 4 (the long
    vibration episode of the intermittent runs ends at strain 3.5)."""
    return Resolution("quick", 40, 4.0, (20, 40, 80), (160,))


@dataclass
class Evidence:
    """Everything the figures and the claims of one preset are computed from."""

    preset: str
    resolution: Resolution
    runs: dict[str, RunResult]
    convergence: dict[tuple[str, int], RunResult]
    steady: list[SteadyState]
    extra_overrides: dict[str, object] = field(default_factory=dict)
    #: The resolved parameters of the steady states (the preset at the Fig. 2 pressure).
    steady_parameters: dict[str, object] = field(default_factory=dict)
    #: The :data:`STICK_SLIP` runs at the main grid and the tighter tolerance
    #: :data:`stz_reports.criteria.TIGHT_RTOL` (empty when convergence is skipped).
    tolerance: dict[str, RunResult] = field(default_factory=dict)
    #: The same evidence with one input perturbed by a rounding-size factor
    #: (:data:`stz_reports.criteria.PERTURBATIONS`), by label ("init_amplitude x
    #: (1+1e-09)"): a verdict that differs there is indeterminate.  The
    #: perturbed evidences share this one's convergence and tolerance runs.
    perturbed: dict[str, Evidence] = field(default_factory=dict)
    #: The same runs at twice the grid and at the tight tolerance, by label ("1600
    #: cells", "rtol 1e-09"): a dynamic verdict that differs there is unconverged
    #: (empty unless the resolution is ``checked``).
    checks: dict[str, Evidence] = field(default_factory=dict)

    def steady_curve(self, case: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rates, chi, mu) of one case, one root per rate: the lowest-chi root
        where several exist (the curves of the paper's Fig. 2 are single-valued)."""
        best: dict[float, SteadyState] = {}
        for s in self.steady:
            if s.case == case and (s.strain_rate not in best or s.chi < best[s.strain_rate].chi):
                best[s.strain_rate] = s
        rates = np.array(sorted(best))
        return (rates, np.array([best[g].chi for g in rates]), np.array([best[g].mu for g in rates]))


def drop_series(r: object) -> tuple[np.ndarray, np.ndarray]:
    """Strain and stress on which stress drops and recurrences are measured, for the
    claims, the figures and their captions alike: the integrator's accepted steps
    (``RunResult.steps``) where the run has them, so that a drop's peak and trough
    are not cut, nor a recurrence quantized, by the output grid; the output samples
    where no step record exists (e.g. a run recorded through an FMU)."""
    steps = getattr(r, "steps", None)
    if steps:
        return np.asarray(steps["strain"]), np.asarray(steps["shear_stress"])
    return r.series["strain"], r.series["shear_stress"]  # type: ignore[attr-defined]


Job = tuple[str, str, dict[str, object]]
T = TypeVar("T")
R = TypeVar("R")


def variant_values(scenario: str, values: Mapping[str, object]) -> dict[str, object]:
    """A variant's values as overrides of one scenario, acting like a preset:
    what the scenario itself sets (friction off, vibration off, rate) wins, so
    a variant's ``xi0`` does not make a frictionless run frictional."""
    settings = SCENARIOS[scenario].settings
    return {k: v for k, v in values.items() if k not in settings}


def parallel_map(
    function: Callable[[T], R],
    items: Sequence[T],
    workers: int = DEFAULT_WORKERS,
    on_done: Callable[[int, int], None] | None = None,
    meanwhile: Callable[[], object] | None = None,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[object, ...] = (),
) -> list[R]:
    """``[function(x) for x in items]`` on a pool of ``workers`` processes, in order.

    ``meanwhile`` is called in this process once the items are handed out, so
    that its work overlaps theirs; ``initializer(*initargs)`` runs in each
    worker first (and here, when ``workers <= 1`` runs everything in this
    process).  The workers ignore Ctrl-C, and an error or a signal here ends
    them at once (:func:`stz_core.sweep.process_pool`)."""
    out: list[R] = []
    if workers <= 1 or len(items) <= 1:
        if initializer is not None:
            initializer(*initargs)
        if meanwhile is not None:
            meanwhile()
        for k, item in enumerate(items, 1):
            out.append(function(item))
            if on_done:
                on_done(k, len(items))
        return out
    with process_pool(min(workers, len(items)), initializer, initargs) as pool:
        futures = [pool.submit(function, item) for item in items]
        if meanwhile is not None:
            meanwhile()
        for k, future in enumerate(futures, 1):
            out.append(future.result())
            if on_done:
                on_done(k, len(items))
    return out


def run_jobs(jobs: Sequence[Job], workers: int = DEFAULT_WORKERS,
             on_done: Callable[[int, int], None] | None = None,
             meanwhile: Callable[[], object] | None = None) -> list[RunResult]:
    """Run ``(scenario, preset, overrides)`` jobs on a process pool, in order.

    Each job is resolved once, here, before any work; the workers get the resolved
    runs' dict form (:class:`stz_core.spec.ResolvedRun`) and resolve nothing.
    ``meanwhile``: work of this process that overlaps the runs (:func:`parallel_map`)."""
    payloads = [RunSpec(s, p, o).resolve().to_dict() for s, p, o in jobs]
    return parallel_map(compute_point, payloads, workers, on_done, meanwhile)


def gather(
    presets: Sequence[str],
    resolution: Resolution,
    workers: int = DEFAULT_WORKERS,
    extra: Mapping[str, Mapping[str, object]] | None = None,
    on_done: Callable[[int, int], None] | None = None,
    convergence: bool = True,
    perturb: bool | None = None,
    meanwhile: Callable[[], object] | None = None,
) -> dict[str, Evidence]:
    """Compute the evidence of every preset (all runs of all presets share one pool).

    ``extra`` maps a label to ``{"preset": name, "overrides": {...}}`` for
    variants that are not preset files (the calibration's sensitivity study);
    ``convergence=False`` skips the grid-convergence and tolerance runs;
    ``perturb`` (default: as ``convergence``) adds an evidence for each
    rounding-size perturbation of :data:`stz_reports.criteria.PERTURBATIONS` that
    changes an input (a rigid machine's k = 0 is not perturbed), whose runs are
    computed on demand (:class:`PerturbedRuns`, :func:`fill_perturbed`): only a
    PASS can become INDETERMINATE, so only the runs that passing claims read are
    needed (:func:`stz_reports.claims.judge`).  ``meanwhile`` is work of this process
    that overlaps the runs, after the steady states.
    """
    if perturb is None:
        perturb = convergence
    labels: dict[str, tuple[str, dict[str, object]]] = {p: (p, {}) for p in presets}
    for label, spec in (extra or {}).items():
        labels[label] = (str(spec["preset"]), dict(spec.get("overrides", {})))  # type: ignore[arg-type]
    jobs: list[Job] = []
    keys: list[tuple[str, str, int | str | None]] = []
    base = resolution.overrides()
    checked = convergence and resolution.checked
    fine = resolution.fine_cells
    for label, (preset, over) in labels.items():
        for name in (*FIG3, *IV):
            jobs.append((name, preset, {**variant_values(name, over), **base}))
            keys.append((label, name, None))
            if checked:
                jobs.append((name, preset, {**variant_values(name, over), **base, "n_cells": fine}))
                keys.append((label, name, f"check:{fine} cells"))
                jobs.append((name, preset, {**variant_values(name, over), **base, "rtol": TIGHT_RTOL}))
                keys.append((label, name, f"check:rtol {TIGHT_RTOL:g}"))
        if not convergence:
            continue
        for name in CONVERGENCE:
            for n in resolution.convergence_cells:
                if n == resolution.n_cells or (checked and n == fine):
                    continue  # the main run, or the check's, is that grid already
                jobs.append((name, preset, {**variant_values(name, over), **base, "n_cells": n}))
                keys.append((label, name, n))
        for name in STICK_SLIP:
            for n in resolution.persistence_cells:
                jobs.append((name, preset, {**variant_values(name, over), **base, "n_cells": n}))
                keys.append((label, name, n))
            if not checked:
                jobs.append((name, preset, {**variant_values(name, over), **base, "rtol": TIGHT_RTOL}))
                keys.append((label, name, "rtol"))
    evidence: dict[str, Evidence] = {}

    def steady_states() -> None:  # in this process, while the pool computes the runs
        for label, (preset, over) in labels.items():
            sp = steady_params(preset, {k: v for k, v in over.items() if k not in ("n_cells",)})
            curves = steady_curves(sp, STEADY_RATES)
            evidence[label] = Evidence(label, resolution, {}, {}, curves, over, sp)
        if meanwhile is not None:
            meanwhile()

    results = run_jobs(jobs, workers, on_done, meanwhile=steady_states)
    for (label, name, n), result in zip(keys, results, strict=True):
        ev = evidence[label]
        if n is None:
            ev.runs[name] = result
            if name in CONVERGENCE:
                ev.convergence[(name, resolution.n_cells)] = result
        elif n == "rtol":
            ev.tolerance[name] = result
        elif isinstance(n, str) and n.startswith("check:"):
            tag = n.split(":", 1)[1]
            if tag not in ev.checks:
                ev.checks[tag] = Evidence(label, resolution, {}, {}, ev.steady, ev.extra_overrides,
                                          ev.steady_parameters)
            ev.checks[tag].runs[name] = result
            if tag.endswith("cells") and name in CONVERGENCE:
                ev.convergence[(name, fine)] = result
            elif tag.startswith("rtol") and name in STICK_SLIP:
                ev.tolerance[name] = result
        else:
            ev.convergence[(name, n)] = result
    for label, ev in evidence.items():
        for tag, ce in ev.checks.items():
            # a check at 2N is the same report at that grid; at the tight tolerance, at the report's
            ce.resolution = replace(resolution, n_cells=fine) if tag.endswith("cells") else resolution
            ce.tolerance, ce.convergence = ev.tolerance, ev.convergence
        if perturb:
            preset, over = labels[label]
            # the other grids' convergence runs and the tolerance runs are shared; the main
            # grid's are the perturbed runs themselves, so they are left out here
            shared = {k: r for k, r in ev.convergence.items() if k[1] != resolution.n_cells}
            for tag, values in perturbations(preset, over).items():
                ev.perturbed[tag] = Evidence(label, resolution, PerturbedRuns(preset, values, base), shared,
                                             ev.steady, values, ev.steady_parameters, ev.tolerance)
    return evidence


class MissingRunsError(LookupError):
    """Perturbed runs that a verdict needs have not been computed yet
    (:func:`fill_perturbed` computes them)."""


class PerturbedRuns(dict[str, RunResult]):
    """The runs of one perturbed evidence, computed only when a claim needs them.

    Reading a run that is not there records its name in :attr:`missing` and raises
    :class:`MissingRunsError`; :func:`fill_perturbed` then computes every missing
    run of one preset's perturbation with the same settings as the main runs."""

    def __init__(self, preset: str, values: Mapping[str, object], base: Mapping[str, object]) -> None:
        super().__init__()
        self.preset, self.values, self.base = preset, dict(values), dict(base)
        self.missing: set[str] = set()

    def __missing__(self, name: str) -> RunResult:
        self.missing.add(name)
        raise MissingRunsError(f"perturbed run {name!r} not computed yet")

    def request(self, names: Sequence[str] | set[str]) -> bool:
        """Record the runs of ``names`` not computed yet; whether any was missing."""
        new = set(names) - set(self)
        self.missing |= new
        return bool(new)

    def job(self, name: str) -> Job:
        """The job that computes the perturbed run ``name``."""
        return (name, self.preset, {**variant_values(name, self.values), **self.base})


def fill_perturbed(evidence: Sequence[Evidence], workers: int = DEFAULT_WORKERS,
                   on_done: Callable[[int, int], None] | None = None) -> int:
    """Compute, on one pool, every perturbed run that a verdict has asked for; how many."""
    wanted = [(pe.runs, name) for ev in evidence for pe in ev.perturbed.values()
              if isinstance(pe.runs, PerturbedRuns) for name in sorted(pe.runs.missing)]
    results = run_jobs([runs.job(name) for runs, name in wanted], workers, on_done)
    for (runs, name), result in zip(wanted, results, strict=True):
        runs[name] = result
        runs.missing.discard(name)
    return len(wanted)


def perturbations(preset: str, overrides: Mapping[str, object]) -> dict[str, dict[str, object]]:
    """The preset's overrides with one input scaled by each factor of
    :data:`stz_reports.criteria.PERTURBATIONS`, by label; perturbations that leave
    the value unchanged (k = 0 of a rigid machine) are left out."""
    params = resolve(preset, {k: v for k, v in overrides.items()})
    out: dict[str, dict[str, object]] = {}
    for name, factor in PERTURBATIONS:
        value = float(params[name])  # type: ignore[arg-type]
        if value * factor == value:
            continue
        out[f"{name} x (1{factor - 1.0:+.0e})"] = {**overrides, name: value * factor}
    return out
