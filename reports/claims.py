"""The paper's claims (sections IV and V): each is data plus one small function.

A claim is the paper's statement paraphrased, the section it comes from, its
criterion and a check (:mod:`stz_reports.checks`) that evaluates the criterion on
the :class:`stz_reports.runs.Evidence` of one preset.  The criterion's numbers are
the claim's parameters (:class:`Param`), each with the paper's words it reads
beside it; the criterion's text is written from them (:mod:`stz_reports.wording`),
and the check reads the same values, so that the prose and the verdict cannot
drift apart.  Claims of one shape share one check with their own parameters.
Thresholds shared by several claims are those of :mod:`stz_reports.criteria`
(:func:`shared`), whose words are quoted there.

Every verdict in ``claims.md`` comes from here (:func:`evaluate`, through
:mod:`stz_reports.verdicts`); none is written by hand.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace

from stz_core.diagnostics import DROP_THRESHOLD
from stz_core.registry import REGISTRY
from stz_core.scenarios import STEADY_PRESSURE
from stz_core.steady import CASES

from . import checks, claims_page, verdicts
from . import criteria as cr
from .reads import REF_IV, Measure, episode, fig3_runs
from .runs import DEFAULT_WORKERS, FIG3, STEADY_RATES, Evidence, MissingRunsError, fill_perturbed
from .verdicts import FAIL, INDETERMINATE, NA, PASS, UNCONVERGED, UNDER_RESOLVED, Verdict, is_dynamic
from .wording import render

__all__ = ["CLAIMS", "FAIL", "INDETERMINATE", "NA", "PASS", "UNCONVERGED", "UNDER_RESOLVED", "Claim", "Param",
           "Verdict", "evaluate", "is_dynamic", "judge", "markdown"]


@dataclass(frozen=True)
class Param:
    """One number (or set of runs) of a criterion, and the paper's words it is read from."""

    value: object
    #: The paper's words (quoted, with the section), or why the number is what it is
    #: where the paper gives none.
    paper: str


def shared(name: str) -> Param:
    """A threshold of :mod:`stz_reports.criteria`, shared by several claims (its reading is quoted there)."""
    return Param(getattr(cr, name), f"stz_reports.criteria.{name}")


#: The rule of the band claims, appended to their criteria, and its numbers.
RESOLVED_NOTE = (" Resolution: a band (localization fraction >= {some_band:g}) narrower than "
                 "{min_cells} cells (FWHM, tail median, to {cell_step:g} cell) makes a pass that reads it "
                 "UNDER-RESOLVED (not reproduced); a condition that fails on resolved bands makes the "
                 "claim FAIL.")
RESOLUTION = {"some_band": shared("SOME_BAND"), "min_cells": shared("MIN_BAND_CELLS"),
              "cell_step": Param(10.0 ** -cr.BAND_CELLS_DECIMALS, "stz_reports.criteria.BAND_CELLS_DECIMALS")}


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and how this project tests it."""

    key: str
    section: str
    statement: str
    #: The criterion with a field for each of its numbers (:func:`stz_reports.wording.render`).
    template: str
    check: Callable[[Evidence, SimpleNamespace], Measure]
    params: Mapping[str, Param] = field(default_factory=dict)
    #: A claim about a band: its conditions are judged by the resolution rule, whose
    #: note and numbers its criterion carries.
    band: bool = False

    def __post_init__(self) -> None:
        if self.band:
            clash = [k for k, p in RESOLUTION.items() if k in self.params and self.params[k] != p]
            if clash:
                raise ValueError(f"claim {self.key}: parameters {clash} are the resolution rule's")

    @property
    def values(self) -> dict[str, object]:
        """The parameters' values, by name (with the resolution rule's for a band claim)."""
        params = {**RESOLUTION, **self.params} if self.band else self.params
        return {k: p.value for k, p in params.items()}

    @property
    def criterion(self) -> str:
        """The criterion in words, written from the parameters."""
        return render(self.template + (RESOLVED_NOTE if self.band else ""), self.values)

    def evaluate(self, ev: Evidence) -> Measure:
        """The measured value and the verdict (or, for a band claim, its conditions) on ``ev``."""
        return self.check(ev, SimpleNamespace(**self.values))


CLAIMS: list[Claim] = []


def claim(key: str, section: str, statement: str, template: str,
          check: Callable[[Evidence, SimpleNamespace], Measure], *, band: bool = False,
          **params: Param) -> Claim:
    """Declare a claim (appended to :data:`CLAIMS`, the table's order)."""
    c = Claim(key, section, statement, template, check, params, band)
    CLAIMS.append(c)
    return c


def evaluate(ev: Evidence) -> list[Verdict]:
    """Every claim's verdict for one preset's evidence (:func:`stz_reports.verdicts.evaluate`),
    whose perturbed runs, if any, are all there (else :class:`stz_reports.runs.MissingRunsError`:
    :func:`judge` computes them)."""
    return verdicts.evaluate(CLAIMS, ev)


def judge(evidence: Mapping[str, Evidence], workers: int = DEFAULT_WORKERS,
          on_done: Callable[[int, int], None] | None = None) -> dict[str, list[Verdict]]:
    """Every claim's verdict for each preset's evidence, computing on one pool the
    perturbed runs that the passing claims read (:func:`stz_reports.runs.fill_perturbed`)
    until none is missing."""
    while True:
        out: dict[str, list[Verdict]] = {}
        for label, ev in evidence.items():
            try:
                out[label] = evaluate(ev)
            except MissingRunsError:
                continue
        if len(out) == len(evidence):
            return out
        if not fill_perturbed(list(evidence.values()), workers, on_done):
            raise RuntimeError("a verdict asks for perturbed runs that were not recorded as missing")


def markdown(table: Mapping[str, Sequence[Verdict]], header: str = "") -> str:
    """The claims table for the verdicts of each preset (:func:`stz_reports.claims_page.markdown`)."""
    return claims_page.markdown(CLAIMS, table, header)


# --- parameters several claims read ---------------------------------------------------------------

#: The premise of the intermittent-vibration claims: the paper applies the
#: episodes "after the onset of stick-slip cycles" (IV.D).
PREMISE_IV = "Premise: the reference run {ref} shows stick-slip (else N/A). "
REF = Param(REF_IV, "'a series of simulations with intermittent vibrations were run on the frictional system "
                    "sheared at strain rate gammadot = 100/s' (IV.D): the same run without vibration")
#: The paper's words on medium-intensity episodes (IV.D), quoted by I3, I4, I5 and I11.
MEDIUM_WORDS = ("'Increasing the duration of vibration alters the stick slip response. The stress drop per "
                "slip event gradually increases ... and the stick-slip duration becomes progressively "
                "longer. ... However, on removal of vibrations, stick-slip continues. A similar trend is "
                "observed when the vibration is applied for a long duration. While the stick-slip cycles "
                "are modified by the vibration, there are no lasting rheological changes after the "
                "vibration is stopped since the shear band characteristics are only slightly affected' "
                "(IV.D). ")
LOW_RATE = Param(0.1, "'At low strain rates (gammadot < 1/s), the vibration effects dominate over mechanical "
                      "loading' (IV.A): a decade below 1/s")
#: The share of a run's strain over which final values are averaged.
TAIL = shared("TAIL_FRACTION")
#: Uniform flow's localization fraction: the width of the window, as a share of L.
UNIFORM = float(REGISTRY["band_window"].default)
WINDOW = Param(UNIFORM, "the localization fraction's window (registry band_window): uniform flow's fraction")
#: "To some degree" as a multiple of uniform flow.
SOME_BAND_TIMES = Param(cr.SOME_BAND / UNIFORM, "stz_reports.criteria.SOME_BAND over uniform flow's fraction")
STICK_SLIP_RATES = Param((10, 100), "the frictional unvibrated runs in which the paper shows stick-slip: "
                                    "'The stick-slip pattern observed in Fig. 3a is periodic' (IV.B, 10/s); "
                                    "'the frictional system show stick-slip cycles' (IV.B, 100/s)")
EARLY = Param(1.0,
    "'an initial localization of disorder that gradually spreads out' (IV.C, 100/s): the first strain, "
    "where the paper reads the spread at gamma = 1.0")


def _iv(intensity: str, *durations: str) -> tuple[str, ...]:
    return tuple(f"iv-{intensity}-{d}" for d in durations)


def _episode_windows(runs: Sequence[str]) -> tuple[tuple[float, float], ...]:
    return tuple(episode(r) for r in runs)


# --- section IV.A: steady states (Fig. 2) ---------------------------------------------------------

claim("S1", "IV.A", "At low strain rates (below 1/s) vibration fluidizes the layer: the normalised "
      "steady shear stress goes very close to zero.",
      "mu_ss(vibrated) / mu_ss(unvibrated) at {rate:g}/s, p = {pressure:g} MPa, below {limit:g} for "
      "frictionless and frictional grains.",
      checks.vibrated_stress_ratio,
      rate=LOW_RATE,
      pressure=Param(STEADY_PRESSURE / 1e6,
          "'We consider p=10 MPa to eliminate the possibility of stick-slip' (IV.A): the steady states' "
          "pressure"),
      limit=Param(0.1, "'we see that the normalised shear stress, goes very close to zero' (IV.A); the paper "
                       "gives no number: a tenth of the unvibrated value"))

claim("S2", "IV.A", "Vibration compacts the layer at low rates, pushing the compactivity close to "
      "chi_tilde.",
      "For both friction cases at {rate:g}/s: |chi_ss(vibrated) - chi_tilde| below {gap:g}, and "
      "chi_ss(vibrated) below chi_ss(unvibrated) (the paper's 'causing compaction': closer to "
      "chi_tilde than without vibration).",
      checks.vibrated_compaction,
      rate=LOW_RATE,
      gap=Param(0.01,
          "'vibrations fluidizes the system at low strain rates causing compaction of the granular system "
          "pushing the compactivity to be closer to chi_tilde(rho)' (IV.A); no number: a twentieth of "
          "chi_tilde"))

claim("S3", "IV.A", "The effect of vibration decreases as the strain rate increases at constant "
      "intensity.",
      "For frictionless grains, |chi_ss(vibrated) - chi_ss(unvibrated)| strictly decreases over "
      "{rates:list}/s.",
      checks.vibration_effect_falls,
      rates=Param((0.1, 10.0, 1000.0),
          "'This effect decreases as the strain rate increases at constant vibration intensity, rho' "
          "(IV.A): S1's low rate and two decades apart"))

claim("S4", "IV.A", "For frictionless grains, vibration gives a monotonic rate-strengthening steady "
      "response.",
      "mu_ss of frictionless vibrated grains strictly increases with rate over the whole computed "
      "range ({lowest:e} to {highest:e}/s).",
      checks.strengthening_everywhere,
      case=Param("frictionless-vibrated", "'For frictionless grains, vibrations provide a monotonic rate "
                                          "strengthening response' (IV.A)"),
      lowest=Param(float(STEADY_RATES[0]), "the lowest rate of the steady states computed (Fig. 2)"),
      highest=Param(float(STEADY_RATES[-1]), "the highest rate of the steady states computed (Fig. 2)"))

claim("S5", "IV.A", "Frictional grains are rate weakening for strain rates in [1e2, 4e3]/s (the "
      "origin of stick-slip).",
      "The main rate-weakening interval of mu_ss (frictional, unvibrated) overlaps [{interval[0]:e}, "
      "{interval[1]:e}]/s by at least {overlap:decades}.",
      checks.weakening_interval,
      case=Param("frictional-unvibrated", "'Perhaps, more interesting is the non-monotonicity exhibited by "
                                          "frictional grains' (IV.A)"),
      interval=Param((1e2, 4e3), "'At higher strain rates (gammadot in [10^2/s; 4x10^3/s]), we see strain "
                             "rate-weakening behaviour' (IV.A)"),
      overlap=Param(0.5, "no number in the paper: about a third of the stated interval's 1.6 decades"))

claim("S6", "IV.A", "At low strain rates frictional dissipation compacts the layer: a slightly lower "
      "steady compactivity than without friction.",
      "At {rate:g}/s, chi_ss(frictional, unvibrated) is lower than chi_ss(frictionless, unvibrated) by "
      "between {least:.1%} (more than numerical noise) and {most:.0%} ('slightly') of the latter.",
      checks.friction_compacts,
      rate=Param(1.0,
          "'At low strain rates, frictional dissipation allows for compaction' (IV.A): the edge of the "
          "paper's 'low strain rates (gammadot < 1/s)'"),
      least=Param(1e-3, "more than numerical noise: the steady states are solved to far below it"),
      most=Param(0.1, "'leading to a slightly lower compactivity' (IV.A); no number: at most a tenth"))

claim("S7", "IV.A", "At large strain rates all four systems converge to a rate-strengthening "
      "response.",
      "At the highest rate where all {cases:count} cases have a steady state, the relative spread of mu_ss "
      "is below {spread:g} and every curve rises over the last {span:decade} below it.",
      checks.curves_converge,
      cases=Param(tuple(CASES), "'all systems' (IV.A): the four cases of Fig. 2"),
      spread=Param(0.05, "'At large strain rates, all systems converge to a rate strengthening response' "
                         "(IV.A); no number: within 5%"),
      span=Param(0.5, "'a rate strengthening response' (IV.A): read over the last half decade of rates"))

# --- section IV.B: stress-strain (Fig. 3) ---------------------------------------------------------

claim("D1", "IV.B", "At 10/s the frictionless unvibrated layer reaches a peak stress, then the "
      "stress drops sharply (strain softening) to a steady value.",
      "Softening (peak - final) / peak of {run} at least {limit:g} (final: mean over the last {tail:.0%} of "
      "strain).",
      checks.softening,
      run=Param("r10-frictionless-unvibrated", "'For the reference case (frictionless un-vibrated grains)' "
                                               "(IV.B, 10/s)"),
      limit=Param(0.05, "'The sharp drop in the stress signifies a rapid increase in the plastic strain rate "
                        "which leads to strain softening' (IV.B); no number: 5% of the peak"),
      tail=TAIL)

#: The parameters of the stick-slip claims D2 and D3 (IV.B: "The stick-slip pattern observed in Fig.
#: 3a is periodic"; IV.C: the band "persists" and "its width remains approximately constant
#: throughout the simulation time"; D8's yardstick of stable sliding: no drop in the second half).
STICK_SLIP = {
    "min_events": shared("MIN_EVENTS"), "drop": Param(DROP_THRESHOLD, "stz_core.diagnostics.DROP_THRESHOLD"),
    "late": shared("PERSISTENT_FRACTION"), "cv": shared("PERIODIC_CV"),
    "coarse": Param(1.0 / cr.GRID_CHECK_FACTOR, "the convergence series N / f, N, f N of the report "
                                                "(stz_reports.runs.full_resolution)"),
    "fine": shared("GRID_CHECK_FACTOR"), "rtol": shared("TIGHT_RTOL"),
    "count_tol": shared("EVENT_COUNT_TOL"), "drop_tol": shared("MEAN_DROP_TOL"),
}
STICK_SLIP_CRITERION = (
    "{run} has persistent stick-slip: at least {min_events} stress drops (after the first, each above "
    "{drop:.1%} of the peak stress, measured on the integrator's accepted steps) in the {late:last} of the "
    "imposed strain; periodic (coefficient of variation of the strain intervals between events below "
    "{cv:g}); converged: at least {min_events} drops in the {late:last} also on {coarse:times} and on "
    "{fine:times} the report's grid and at rtol {rtol:g}, and on {fine:times} the grid and at rtol {rtol:g} "
    "the event count differs from the report-grid run's by less than {count_tol:.0%} and the mean drop by "
    "less than {drop_tol:.0%} (the grids are in the table's header).")

claim("D2", "IV.B", "At 10/s friction makes stick-slip apparent; the pattern is periodic and lasts "
      "(Figs. 3a, 4c).", STICK_SLIP_CRITERION, checks.confirmed_stick_slip,
      run=Param("r10-frictional-unvibrated",
          "'The introduction of frictional dissipation significantly alters the response beyond the first "
          "peak in stress. For one thing, stick-slip becomes apparent' (IV.B, 10/s)"),
      **STICK_SLIP)

claim("D3", "IV.B", "At 100/s the frictional unvibrated layer shows stick-slip cycles.",
      STICK_SLIP_CRITERION, checks.confirmed_stick_slip,
      run=Param("r100-frictional-unvibrated",
          "'the frictional system show stick-slip cycles with smaller stress drop amplitudes' (IV.B, "
          "100/s)"),
      **STICK_SLIP)

claim("D4", "IV.B, V", "Stick-slip occurs only in systems with frictional grains.",
      "Premise: a frictional unvibrated run at {premise:or}/s shows stick-slip (else N/A). Each of "
      "the {runs:count} frictionless runs ({runs:rates}/s, with and without vibration) has fewer than "
      "{min_events} stress drops after the first (no stick-slip).",
      checks.no_stick_slip,
      premise=STICK_SLIP_RATES,
      runs=Param(tuple(n for n in FIG3 if "frictionless" in n),
          "'Our results further suggest that stick-slip occurs only in systems with frictional grains' "
          "(V)"),
      min_events=shared("MIN_EVENTS"))

claim("D5", "IV.B", "At 1000/s no stick-slip occurs, even with friction.",
      "Premise: a frictional unvibrated run at {premise:or}/s shows stick-slip (else N/A; 'no "
      "stick-slip even with friction' contrasts with the lower rates). Each of the {runs:count} "
      "{runs:rate}/s runs has fewer than {min_events} stress drops after the first.",
      checks.no_stick_slip,
      premise=STICK_SLIP_RATES,
      runs=Param(tuple(n for n in FIG3 if n.startswith("r1000-")),
          "'No stick-slip occurs even in the presence of friction' (IV.B, 1000/s)"),
      min_events=shared("MIN_EVENTS"))

claim("D6", "IV.B", "At 1000/s all four cases give very similar stress-strain responses.",
      "The paper: 'the different cases yield very similar stress-slip response ... macroscopic "
      "stress values do not change considerably' (IV.B): the curves, not only their ends. At every "
      "output strain the {runs:count} {runs:rate}/s stresses lie within {similar:.0%} of their mean peak "
      "stress of one another.",
      checks.similar_curves,
      runs=Param(tuple(n for n in FIG3 if n.startswith("r1000-")),
          "'For the highest strain rate considered in this study, the different cases' (IV.B)"),
      similar=shared("SIMILAR_CURVES"))

claim("D7", "IV.B", "At 10/s vibration lowers the peak stress and the steady flow stress.",
      "For both friction cases at {rate}/s: peak and final stress of the vibrated run below those of "
      "the unvibrated run.",
      checks.vibration_lowers_stress,
      rate=Param(10, "'Vibrations lowers the peak stress and also the steady-state flow stress' (Fig. 3a "
                     "caption, 10/s)"))

claim("D8", "IV.B", "At 100/s vibration makes stick-slip of the frictional layer die out after a "
      "few short-lived cycles: sliding becomes stable.",
      "Premise: {ref} shows stick-slip (else N/A: there is nothing for vibration to suppress). {run} has no "
      "stress drop (after the first) in the {late:last} of the imposed strain.",
      checks.stick_slip_dies_out,
      ref=Param("r100-frictional-unvibrated", "the same layer without vibration"),
      run=Param("r100-frictional-vibrated",
          "'With the application of external vibration, stick-slip cycles diminish in the frictional "
          "system and the sliding becomes stable after a few short-lived stick-slip cycles' (IV.B, 100/s)"),
      late=shared("PERSISTENT_FRACTION"))

claim("D9", "IV.B", "At 100/s the stick-slip stress drops are smaller than at 10/s.",
      "Premise: both r{rates[0]}- and r{rates[1]}-frictional-unvibrated show stick-slip (>= {min_events} "
      "events; else N/A). The mean event size at {rates[1]}/s is below that at {rates[0]}/s.",
      checks.smaller_drops_faster,
      rates=Param((10, 100),
          "'the frictional system show stick-slip cycles with smaller stress drop amplitudes' (IV.B, "
          "100/s against 10/s)"),
      min_events=shared("MIN_EVENTS"))

# --- section IV.C: shear bands (Fig. 4) -----------------------------------------------------------

claim("B1", "IV.C, V", "At 10/s strain localizes without vibration, for frictional and frictionless "
      "grains, and the band persists.",
      "Final localization fraction (share of plastic flow in a {window:g} L window around the peak, mean "
      "over the last {tail:.0%} of strain) at least {threshold:g} for both unvibrated {runs:rate}/s runs.",
      checks.final_fraction_at_least, band=True,
      runs=Param(fig3_runs(10, "unvibrated"),
          "'Localization occurs only in the absence of vibration. The shear band persists for both the "
          "frictional and frictionless systems' (IV.C, 10/s)"),
      threshold=shared("LOCALIZED"), window=WINDOW, tail=TAIL)

claim("B2", "IV.C, V", "At 10/s vibration prevents the shear band: the strain does not localize.",
      "Localization fraction of both vibrated {runs:rate}/s runs stays below {localized:g} over the whole "
      "run (no band ever develops) and ends delocalized (final value below {delocalized:g}, the threshold "
      "of 'de-localize' in V1 and I7).",
      checks.no_band_ever, band=True,
      runs=Param(fig3_runs(10, "vibrated"), "'The strain does not localize and the shear band does not "
                                            "develop' (IV.C, 10/s with vibration)"),
      localized=shared("LOCALIZED"), delocalized=shared("DELOCALIZED"))

claim("B3", "IV.C", "At 10/s the frictionless band keeps an approximately constant width.",
      "{run} is localized (final fraction >= {localized:g}) and its band width (FWHM "
      "of the plastic strain rate) for strains >= {after:g} has a relative spread below {spread:g}.",
      checks.constant_width, band=True,
      run=Param("r10-frictionless-unvibrated", "'its width remains approximately constant throughout the "
                                               "simulation time' (IV.C, 10/s)"),
      localized=shared("LOCALIZED"),
      after=Param(1.0, "once the band has formed: the strain after the post-yield drop"),
      spread=Param(0.5, "'approximately constant' (IV.C); no number: (max - min) / mean below a half"))

claim("B4", "IV.C", "At 100/s a well localized band forms only without vibration; with vibration "
      "the degree of localization is reduced.",
      "At {rate}/s the final localization fraction is at least {localized:g} for both unvibrated runs, and "
      "each vibrated run's is below its unvibrated counterpart's.",
      checks.band_only_unvibrated, band=True,
      rate=Param(100,
          "'a well localized shear band only forms in the absence of vibration' and 'the effective degree "
          "of localization ... is reduced compared to the other cases' (IV.C, 100/s)"),
      localized=shared("LOCALIZED"))

claim("B5", "IV.B, IV.C", "A higher imposed strain rate gives a broader shear band.",
      "Final band width (FWHM, mean over the last {tail:.0%} of strain) of the frictionless unvibrated "
      "runs strictly increases over {runs:rates}/s, and each is a band (final localization "
      "fraction at least {some_band:g}, {times:g} times uniform flow).",
      checks.width_grows_with_rate, band=True,
      runs=Param(tuple(f"r{rate}-frictionless-unvibrated" for rate in (10, 100, 1000)),
                 "'As the imposed strain rate increases, a broader shear band is formed' (IV.B); 'The higher "
                 "imposed strain rate requires a broader shear band' (IV.C)"),
      tail=TAIL, times=SOME_BAND_TIMES)

claim("B6", "IV.C, V", "At 1000/s all cases localize to some degree (mechanical noise dominates).",
      "Final localization fraction of each {runs:rate}/s run at least {threshold:g} ({times:g} times uniform "
      "flow).",
      checks.final_fraction_at_least, band=True,
      runs=Param(tuple(n for n in FIG3 if n.startswith("r1000-")), "'In this limit of high strain rates, all "
                                                                   "cases exhibit strain localization to "
                                                                   "different degrees' (IV.C)"),
      threshold=shared("SOME_BAND"), times=SOME_BAND_TIMES)

claim("B7", "IV.C", "At 100/s the frictionless vibrated layer's initial localization spreads out: "
      "max - min compactivity is only 0.02 at strain 1.",
      "An early band forms (localization fraction of {run} reaches at least "
      "{localized:g} for strains <= {early:g}, as in V1) and it spreads out: max_y chi - min_y chi at strain "
      "{at:.1f} at most {chi_range:g}.",
      checks.early_band_spreads, band=True,
      run=Param("r100-frictionless-vibrated",
          "'For the frictionless system, we observe an initial localization of disorder that gradually "
          "spreads out' (IV.C, 100/s)"),
      localized=shared("LOCALIZED"), early=EARLY,
      at=Param(1.0, "'at gamma = 1.0' (IV.C)"),
      chi_range=Param(0.04,
          "'the difference between the maximum and minimum compactivity is just 0.02 at gamma = 1.0' "
          "(IV.C): twice the paper's value, for another reading of the same state"))

claim("B8", "IV.B, IV.C", "At 1000/s vibration raises the compactivity outside the shear band.",
      "Premise: both vibrated {rate}/s runs carry a band (final localization fraction at least "
      "{some_band:g}, as in B6; else N/A: 'outside the shear band' means nothing in a layer without one; the "
      "paper's Figs. 4j and 4l show 'the shear band remains well localized throughout'). For both "
      "friction cases at {rate}/s, final mean chi over |y| > {edge:g} L is higher with vibration.",
      checks.vibration_raises_chi_outside, band=True,
      rate=Param(1000, "'Vibrations tend to increase compactivity outside the shear band' (IV.B, 1000/s)"),
      edge=Param(0.3, "'outside the shear band' (IV.B); no number: beyond 0.3 L of the centre, where a band "
                      "of the 1000/s width does not reach"))

claim("V1", "V", "At intermediate rates vibration allows a band at low strain but delocalizes slip "
      "at larger strains.",
      "For both vibrated {runs:rate}/s runs ({runs:list}): "
      "localization fraction reaches at least {localized:g} for strains <= {early:g} and its final value is "
      "below {delocalized:g}.",
      checks.early_band_then_none, band=True,
      runs=Param(fig3_runs(100, "vibrated"),
          "'As the strain rates increases, the competition between shearing and vibration may allow shear "
          "band development at low strain but causes de-localization of slip at larger strains' (V)"),
      localized=shared("LOCALIZED"), delocalized=shared("DELOCALIZED"), early=EARLY)

# --- section IV.D: intermittent vibrations (Figs. 5 and 6) ----------------------------------------

claim("I1", "IV.D", "Low-intensity vibration (rho* = 5e-6) has very little effect on the shear "
      "response, whatever its duration; the stick-slip pattern does not change during or after the "
      "episode.",
      PREMISE_IV
      + "For each of the {runs:count} low-intensity runs, during and after the episode (each window against "
      "{ref} in the same strain window; phase-insensitive): event count within "
      "max({min_count}, {count_share:.0%}) of the reference's, mean drop within {drop_share:.0%} (where both "
      "windows have events), window-mean stress within {stress_share:.0%}.",
      checks.little_effect,
      ref=REF, runs=Param(_iv("low", "short", "medium", "long"),
                          "'Applying low intensity vibrations after the onset of stick-slip cycles has very "
                          "little effect on shear response independent of the vibration duration' (IV.D)"),
      min_count=shared("LITTLE_EFFECT_MIN_COUNT"), count_share=shared("LITTLE_EFFECT_COUNT"),
      drop_share=shared("LITTLE_EFFECT_DROP"), stress_share=shared("LITTLE_EFFECT_STRESS"))

claim("I2", "IV.D", "Under low-intensity vibration the stick-slip pattern does not change during or "
      "after the episode.",
      PREMISE_IV
      + "The reference run has stick-slip (>= {min_events} events) and each low-intensity run has the same "
      "number of events as the reference within max({min_count}, {count_share:.0%}).",
      checks.same_event_count,
      ref=REF, runs=Param(_iv("low", "short", "medium", "long"),
          "'In particular, the stick-slip pattern does not change during or after the vibration episode' "
          "(IV.D)"),
      min_events=shared("MIN_EVENTS"), min_count=shared("LITTLE_EFFECT_MIN_COUNT"),
      count_share=Param(0.2, "'does not change' (IV.D), over the whole run; no number: a fifth of the "
                             "reference's count, or one event"))

claim("I3", "IV.D", "Medium-intensity vibration (5e-4) leaves no lasting change: after it stops the "
      "original response is recovered, for all durations.",
      PREMISE_IV + MEDIUM_WORDS
      + "For the {runs:count} medium-intensity runs, final stress within {stress_share:.0%} and final "
      "localization fraction within {fraction_gap:g} of the reference run's.",
      checks.response_recovered, band=True,
      ref=REF, runs=Param(_iv("medium", "short", "medium", "long"),
          "'the original response of the system is recovered after the cessation of vibration' (Fig. 5b "
          "caption)"),
      stress_share=Param(0.05, "'no lasting rheological changes' (IV.D); no number: within 5%"),
      fraction_gap=Param(0.1,
          "'the shear band characteristics are only slightly affected' (IV.D); no number: uniform flow's "
          "fraction"))

claim("I4", "IV.D", "After medium-intensity vibration of medium or long duration is removed, "
      "stick-slip continues.",
      PREMISE_IV + MEDIUM_WORDS
      + "{runs:and} each have >= {min_events} stress drops with peaks after the end of "
      "the episode, not counting the first (the reloading peak). The drops occur in the band, so the "
      "resolution rule reads each run's final band.",
      checks.stick_slip_after, band=True,
      ref=REF, runs=Param(_iv("medium", "medium", "long"),
          "'However, on removal of vibrations, stick-slip continues. A similar trend is observed when the "
          "vibration is applied for a long duration' (IV.D)"),
      min_events=shared("MIN_EVENTS"))

claim("I5", "IV.D", "During medium-intensity vibration of medium duration stick-slip goes on, the "
      "stress drop per slip event increases and the stick-slip duration becomes longer.",
      PREMISE_IV + MEDIUM_WORDS
      + "The paper says both, so the criterion asks both. In the episode's window of {run} "
      "(strain {window:range}), against {ref} in the same window: at least {min_events} stress "
      "drops (stick-slip goes on; no share of the reference's count is asked, since 'progressively "
      "longer' cycles are fewer), a larger mean drop and a longer mean recurrence (strain between "
      "successive events).",
      checks.larger_longer_cycles,
      ref=REF, run=Param("iv-medium-medium",
          "'The stress drop per slip event gradually increases ... and the stick-slip duration becomes "
          "progressively longer' (IV.D)"),
      window=Param(_episode_windows(("iv-medium-medium",))[0], "the run's episode (stz_core.scenarios)"),
      min_events=shared("MIN_EVENTS"))

claim("I6", "IV.D", "High-intensity vibration (5e-2) causes an almost complete stress drop, even "
      "when applied only briefly.",
      "For the {runs:count} high-intensity runs, the minimum stress between the episode's start and "
      "{after:g} after its end is below {share:.0%} of the stress at its start.",
      checks.near_complete_drop,
      runs=Param(_iv("high", "short", "medium", "long"),
          "'there is an instantaneous and almost complete stress drop that occurs even if the vibrations "
          "are applied for only short period' (IV.D)"),
      after=Param(0.2, "the drop may follow the episode's end: 'instantaneous' read within 0.2 of strain"),
      share=Param(0.2, "'almost complete stress drop' (IV.D); no number: to below a fifth"))

claim("I7", "IV.D", "Under high-intensity vibration the shear band almost completely disappears.",
      "Localization fraction at the end of the episode below {delocalized:g} for {runs:and}.",
      checks.band_gone_at_episode_end, band=True,
      runs=Param(_iv("high", "medium", "long"), "'Furthermore, the shear band almost completely disappears' "
                                                "(IV.D): the episodes long enough to end a band"),
      delocalized=shared("DELOCALIZED"))

claim("I8", "IV.D, V", "Long high-intensity vibration brings a lasting change: the band does not "
      "return, stick-slip is eliminated, the original response is not recovered.",
      PREMISE_IV
      + "The paper: 'no stick-slip is observed following a long time application of transient "
      "vibrations. This is attributed to the complete disappearance of the shear band and the "
      "attainment of a new steady-state with uniform compactivity' (IV.D). The reference run is "
      "localized (final fraction >= {localized:g}); {run} ends without a band (final fraction below "
      "{delocalized:g}) and has fewer than {min_events} stress drops after the episode (not counting the "
      "reloading peak).",
      checks.lasting_change, band=True,
      ref=REF, run=Param("iv-high-long", "'If material is exposed for long enough duration, stick-slip is "
                                         "completely eliminated' (Fig. 5c caption)"),
      localized=shared("LOCALIZED"), delocalized=shared("DELOCALIZED"), min_events=shared("MIN_EVENTS"))

claim("I9", "IV.D", "After short or medium high-intensity vibration the residual heterogeneity grows "
      "into a new band.",
      "Final localization fraction of {runs:and} at least {threshold:g}.",
      checks.final_fraction_at_least, band=True,
      runs=Param(_iv("high", "short", "medium"),
          "'this perturbation eventually grows into a new band and the stick-slip pattern is repeated' "
          "(IV.D)"),
      threshold=shared("LOCALIZED"))

claim("I10", "IV.D, V", "After short high-intensity vibration stick-slip resumes once the layer has "
      "reloaded; the longer the vibration, the less likely stick-slip re-emerges.",
      PREMISE_IV
      + "The paper: 'For the short time vibration, the stick-slip pattern resumes shortly after the "
      "elastic reloading phase is over' (IV.D) and 'The longer the vibration period, the less "
      "probable that stick-slip will re-emerge' (V). {runs[0]} has >= {min_events} stress drops after the "
      "episode (not counting the reloading peak's), and the post-episode event counts do not "
      "increase from short to medium to long and are fewer for long than for short. The drops "
      "occur in a band, so the resolution rule reads each run's final band.",
      checks.stick_slip_resumes, band=True,
      ref=REF, runs=Param(_iv("high", "short", "medium", "long"), "the three high-intensity episodes, short "
                                                                  "to long"),
      min_events=shared("MIN_EVENTS"))

claim("I11", "IV.D", "In the intermittent (medium-intensity) vibration cases stick-slip is "
      "modified in amplitude and frequency but not diminished, unlike under the same vibration from "
      "the start.",
      PREMISE_IV
      + "The paper: 'In the continuous vibrations cases, no persistent stick-slip is observed. However, "
      "in the intermittent vibrations case, stick-slip characteristics are modified - in terms of its "
      "amplitude and frequency - but not diminished' (IV.D); with vibration from the start 'stick-slip "
      "cycles diminish ... and the sliding becomes stable after a few short-lived stick-slip cycles' "
      "(IV.B). During the episodes of {runs:and} (strain {windows:ranges}), "
      "each against {ref} in the same window: not diminished, i.e. stick-slip "
      "lasts the episode (at least {min_events} drops in the window, at least one of them in its "
      "{lasts:last}) and the mean drop is not smaller; modified in amplitude and in frequency, i.e. the mean "
      "drop and the mean recurrence each differ by more than {modified:.0%} (I1's margin of 'very little "
      "effect').",
      checks.modified_not_diminished,
      ref=REF, runs=Param(_iv("medium", "medium", "long"),
          "the medium-intensity episodes of a few cycles or more: 'Increasing the duration of vibration "
          "alters the stick slip response' (IV.D)"),
      windows=Param(_episode_windows(_iv("medium", "medium", "long")),
          "the runs' episodes (stz_core.scenarios)"),
      min_events=shared("MIN_EVENTS"), lasts=shared("LASTS_LATE_SHARE"), modified=shared("MODIFIED"))
