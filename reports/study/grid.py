"""The study's grid: its points (yield law, initial amplitude, machine stiffness,
diffusion form and strength) and the resolutions and stage sizes of a plan.

The points are fixed before the search; :class:`Plan` gathers what one run of the
study evaluates, so that a smaller plan (a test's) runs the same stages."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from stz_core.registry import REGISTRY, resolve

from ..confirm import variants
from ..runs import Resolution, full_resolution

#: The yield laws of the search, as (A, B) overrides of the calibrated preset.
LAWS: Mapping[str, dict[str, float]] = {
    "A=0.98,B=1.6": {"A": 0.98, "B": 1.6},
    "Table I": {"A": REGISTRY["A"].default, "B": REGISTRY["B"].default},
    "B=0.37": {"A": REGISTRY["A"].default, "B": 0.37},
}

#: Initial amplitudes: the admissible range is a < chi_hat / chi_init - 1 = 2/3.
AMPLITUDES = (0.05, 0.1, 0.25, 0.6)

#: Machine stiffness as the effective-modulus ratio G_eff / G (1 = rigid).
STIFFNESS_RATIOS = (1.0, 0.75, 0.5, 0.3)

#: Below the critical stiffness: the uniform frictional layer at 100/s loses
#: stability at G_eff/G = 0.19 with the related code's yield law (linear
#: analysis, docs/calibration.md).  Run at one amplitude only (a soft
#: machine's stick-slip runs are the study's slowest).
SOFTEST_RATIO = 0.15

#: Refinement between G_eff/G = 0.75 and 0.5 where the first screened points
#: changed verdicts (D8 passes at 0.75 and fails at 0.5; I4, I5 the reverse),
#: at the two amplitudes with stick-slip at 10/s; run first.
REFINED = ((0.05, 0.6), (0.1, 0.6))

#: A second refinement, after the first: D8 passes at G_eff/G = 0.3 and 0.6 and
#: fails at 0.5, I4 passes at 0.3 and 0.5 and fails at 0.6, I5 passes only at
#: 0.5 (screen.jsonl).  A finer stiffness grid over 0.3-0.75 at the two
#: amplitudes with stick-slip at 10/s looks for D8 together with I4 and I5.
FINE_RATIOS = (0.35, 0.4, 0.45, 0.55, 0.65, 0.7)

#: Then, where D8 changes verdict (0 late events at 0.45, 7 at 0.5) and I5
#: the reverse, every 0.01.
FINEST_RATIOS = (0.46, 0.47, 0.48, 0.49)

FINE = tuple((a, r) for r in FINE_RATIOS + FINEST_RATIOS for a in (0.05, 0.1))

#: The amplitude of that point and of the other yield laws' points: the one at
#: which the related code's law shows stick-slip at 10/s on a rigid machine.
CORNER_AMPLITUDE = 0.05

SCREEN = Resolution("screen", 100, None, (50, 100, 200))

#: Stage ``report-grid`` (after the criteria were read a third time and the report
#: moved to 800 cells): the quadratic form's points at Table I's D0 screened at 200
#: cells without checks, then the best :data:`REPORT_GRID_FINALISTS` by the selection
#: rule confirmed at the report's grid with every check of the report (twice the
#: grid, the tight tolerance, the rounding-size perturbations).
REPORT_SCREEN = Resolution("report-screen", 200, None, (100, 200, 400))

REPORT_GRID_FINALISTS = 4


def machine_stiffness(ratio: float) -> float:
    """k (Pa/m) giving G_eff = ratio * G for the registry's G and L (0 = rigid)."""
    if ratio >= 1.0:
        return 0.0
    g = float(REGISTRY["shear_modulus"].default)
    L = float(REGISTRY["thickness"].default)
    return g * ratio / (L * (1.0 - ratio))


@dataclass(frozen=True)
class Point:
    """One point of the study: a label and the overrides of the calibrated preset."""

    label: str
    law: str
    amplitude: float
    ratio: float
    diffusion: str = str(REGISTRY["diffusion_form"].default)
    #: The diffusion strength D0 (Table I: 1); for the quadratic form it scales
    #: the form's time scale D0 tau.
    D0: float = float(REGISTRY["D0"].default)

    @property
    def overrides(self) -> dict[str, object]:
        """The point's parameter overrides."""
        out: dict[str, object] = dict(LAWS[self.law])
        out["init_amplitude"] = self.amplitude
        out["machine_stiffness"] = machine_stiffness(self.ratio)
        out["diffusion_form"] = self.diffusion  # always: the preset may set another one
        out["D0"] = self.D0  # always, likewise
        return out

    @property
    def departures(self) -> int:
        """How many of the five open quantities differ from the paper as printed."""
        return (int(self.law != "Table I") + int(self.ratio < 1.0)
                + int(self.amplitude != REGISTRY["init_amplitude"].default)
                + int(self.diffusion != PRINTED_DIFFUSION)
                + int(self.D0 != REGISTRY["D0"].default))


def point(law: str, amplitude: float, ratio: float,
          diffusion: str = str(REGISTRY["diffusion_form"].default),
          D0: float = float(REGISTRY["D0"].default)) -> Point:
    """A study point with its canonical label."""
    label = f"{law} a={amplitude:g} Geff/G={ratio:g}"
    if diffusion != REGISTRY["diffusion_form"].default:
        label += f" diffusion={diffusion}"
    if D0 != REGISTRY["D0"].default:
        label += f" D0={D0:g}"
    return Point(label, law, amplitude, ratio, diffusion, D0)


#: The diffusion form closest to the paper as printed: ``chidot_final`` writes
#: ``d/dy(D gdot_pl^2 dchi/dy)``; ``quadratic`` keeps that power of the plastic
#: rate and adds only the time scale ``tau`` that makes it dimensional, the
#: registry's ``linear`` (the related code's form) changes the power
#: (docs/model.md, ``diffusion_form``).
PRINTED_DIFFUSION = "quadratic"

#: The stiffness grid of the quadratic form (stage ``diffusion``), at the
#: confirmation grid with its convergence checks: added after the finalists
#: of the linear form, whose 10/s stick-slip count does not settle with the
#: grid (``grid_table``), while the report's check compares 200 with 400 cells
#: only.
DIFFUSION_RATIOS = (1.0, 0.75, 0.7, 0.65, 0.6, 0.55, 0.5, 0.45, 0.4, 0.3)

#: Grids of the diffusion stage's convergence table of the 10/s stick-slip.
DIFFUSION_GRIDS = (100, 200, 400, 800)


def diffusion_points() -> list[Point]:
    """The quadratic diffusion form over the stiffness grid at the two amplitudes
    with stick-slip at 10/s."""
    return [point("A=0.98,B=1.6", a, r, "quadratic") for a in (0.05, 0.1) for r in DIFFUSION_RATIOS]


def screen_points() -> list[Point]:
    """The screening grid: the full (amplitude, stiffness) grid for the related
    code's law; its corners for Table I and B = 0.37."""
    out = [point("A=0.98,B=1.6", a, r) for a, r in REFINED]
    out += [point("A=0.98,B=1.6", a, r) for a in AMPLITUDES for r in STIFFNESS_RATIOS]
    out.append(point("A=0.98,B=1.6", CORNER_AMPLITUDE, SOFTEST_RATIO))
    out += [point("A=0.98,B=1.6", a, r) for a, r in FINE]
    for law in ("Table I", "B=0.37"):
        out += [point(law, CORNER_AMPLITUDE, r) for r in (STIFFNESS_RATIOS[0], SOFTEST_RATIO)]
    for p in out:
        resolve("calibrated", p.overrides)  # every point is a valid parameter set
    return out


#: Stage ``strength`` (issue 15, after the second hardening of the criteria):
#: the diffusion strength D0 as a search dimension, log-spaced over 0.01-1 for
#: the registry's linear form (Table I's D0 = 1 at the top), jointly with the
#: initial amplitude, the machine stiffness and the yield law; for the paper's
#: quadratic form D0 scales its time scale D0 tau, over 0.01-10.
STRENGTH_D0 = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)

STRENGTH_QUADRATIC_D0 = (0.01, 0.1, 1.0, 10.0)

STRENGTH_RATIOS = (1.0, 0.75, 0.6, 0.5, 0.45, 0.4, 0.3)

STRENGTH_QUADRATIC_RATIOS = (1.0, 0.6, 0.45, 0.3)

STRENGTH_AMPLITUDES = (0.05, 0.1)

#: How many of the best screened strength points are confirmed at 200 cells
#: (with the 100-800-cell, tight-tolerance and perturbation checks).
STRENGTH_FINALISTS = 6


def strength_points() -> list[Point]:
    """The strength stage's grid: D0 x k x a for the related code's law (both
    forms), and the corners (a = 0.05, rigid and G_eff/G = 0.3, D0 0.01 and 0.1)
    for Table I's law and B = 0.37."""
    out = [point("A=0.98,B=1.6", a, r, "linear", d) for d in STRENGTH_D0 for r in STRENGTH_RATIOS
           for a in STRENGTH_AMPLITUDES]
    out += [point("A=0.98,B=1.6", a, r, "quadratic", d) for d in STRENGTH_QUADRATIC_D0
            for r in STRENGTH_QUADRATIC_RATIOS for a in STRENGTH_AMPLITUDES]
    out += [point(law, CORNER_AMPLITUDE, r, "linear", d) for law in ("Table I", "B=0.37")
            for r in (1.0, 0.3) for d in (0.01, 0.1)]
    for p in out:
        resolve("calibrated", p.overrides)
    return out


#: How many of the best confirmed points the ``robust`` stage re-evaluates.
ROBUST_FINALISTS = 6


#: One evaluation of the ``robust`` stage: (label, resolution, overrides).
Setting = tuple[str, Resolution, dict[str, object]]


@dataclass(frozen=True)
class Plan:
    """What one run of the study evaluates: the screening and confirmation grids, the
    settings of the ``robust`` stage, its points and the sizes of its stages."""

    screen: Resolution
    full: Resolution
    #: The robust stage's settings; the first is the records' own.
    settings: Sequence[Setting]
    screen_points: Sequence[Point]
    diffusion_points: Sequence[Point]
    strength_points: Sequence[Point]
    robust_finalists: int = ROBUST_FINALISTS
    diffusion_grids: Sequence[int] = field(default=DIFFUSION_GRIDS)
    report_screen: Resolution = REPORT_SCREEN
    report_grid_finalists: int = REPORT_GRID_FINALISTS


def default_plan() -> Plan:
    """The study as run for the committed outputs."""
    return Plan(SCREEN, full_resolution(), variants("calibrated"), screen_points(), diffusion_points(),
                strength_points())
