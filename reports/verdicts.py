"""From a claim's measure to its verdict: the resolution rule, the convergence and the
rounding checks.

A claim (:class:`stz_reports.claims.Claim`) measures one preset's evidence; this
module turns that measure into a :class:`Verdict` with one of the table's words,
the same way for every claim:

* a premise that the runs do not show makes the claim N/A, and so does a quantity
  that cannot be computed ("not evaluable");
* a band claim's conditions are judged by the resolution rule (:func:`judge_parts`);
* a dynamic verdict that differs on twice the grid or at the tight tolerance is
  UNCONVERGED, a PASS that flips under a rounding-size perturbation INDETERMINATE.

Only PASS counts as reproduced.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Protocol

from . import criteria as cr
from .reads import Measure, Part, PremiseAbsentError, unresolved
from .runs import Evidence, MissingRunsError, PerturbedRuns

#: The words of the claims table.  Only PASS counts as reproduced.
PASS, FAIL, NA, INDETERMINATE, UNDER_RESOLVED, UNCONVERGED = (
    "PASS", "FAIL", "N/A", "INDETERMINATE", "UNDER-RESOLVED", "UNCONVERGED")


@dataclass(frozen=True)
class Verdict:
    """A claim evaluated for one preset."""

    key: str
    value: str
    passed: bool | None  # None: N/A, premise absent or not evaluable (the value says which)
    #: PASS, FAIL, N/A, INDETERMINATE, UNDER-RESOLVED or UNCONVERGED; derived from ``passed``
    #: when not given.
    status: str = ""

    def __post_init__(self) -> None:
        if not self.status:
            object.__setattr__(self, "status", NA if self.passed is None else (PASS if self.passed else FAIL))
        if self.status != PASS and self.passed:
            raise ValueError(f"a {self.status} verdict cannot count as passed")


class Judged(Protocol):
    """What a verdict needs of a claim: its key, its section and its measure."""

    @property
    def key(self) -> str: ...

    @property
    def section(self) -> str: ...

    def evaluate(self, ev: Evidence) -> Measure: ...


def judge_parts(ev: Evidence, parts: Sequence[Part]) -> tuple[bool, str | None]:
    """The verdict of a band claim made of ``parts``: (passed, reason it is
    under-resolved or None).  A pass that reads an unresolved band is
    under-resolved (the grid, not the model, may set it); a failure is FAIL as
    soon as one failing part reads only resolved bands (the resolution rule never
    hides a failure), and under-resolved if every failing part reads an
    unresolved one."""
    narrow = {(n, at): unresolved(ev, n, at) for p in parts for n, at in p.reads}
    passed = all(p.ok for p in parts)
    if passed:
        bad = sorted({t for t in narrow.values() if t})
        return True, (", ".join(bad) if bad else None)
    failing = [p for p in parts if not p.ok]
    if any(all(narrow[r] is None for r in p.reads) for p in failing):
        return False, None
    bad = sorted({text for p in failing for r in p.reads if (text := narrow[r])})
    return False, ", ".join(bad)


def _evaluate_once(claims: Sequence[Judged], ev: Evidence) -> list[Verdict]:
    out = []
    for c in claims:
        try:
            value, result = c.evaluate(ev)
            if isinstance(result, list):
                passed, narrow = judge_parts(ev, result)
                if narrow:
                    out.append(Verdict(c.key, f"{value}; band narrower than {cr.MIN_BAND_CELLS} cells: "
                                       f"{narrow}", False, UNDER_RESOLVED))
                    continue
                result = passed
            out.append(Verdict(c.key, value, bool(result)))
        except PremiseAbsentError as exc:
            out.append(Verdict(c.key, f"N/A: {exc}", None))
        except (LookupError, ValueError) as exc:
            out.append(Verdict(c.key, f"not evaluable: {exc}", None))
    return out


def is_dynamic(claim: Judged) -> bool:
    """A claim about dynamics (every section but IV.A's homogeneous steady states):
    its verdict is checked at twice the grid and at the tight tolerance."""
    return not claim.section.startswith("IV.A")


class _Reading(dict):  # type: ignore[type-arg]
    """A preset's runs that remember which of them were read."""

    def __init__(self, runs: dict) -> None:  # type: ignore[type-arg]
        super().__init__(runs)
        self.read: set[str] = set()

    def __getitem__(self, name: str) -> object:
        self.read.add(name)
        return super().__getitem__(name)


def reads(claim: Judged, ev: Evidence) -> set[str]:
    """The names of the runs that ``claim`` reads on ``ev``."""
    seen = _Reading(ev.runs)
    try:
        claim.evaluate(replace(ev, runs=seen))  # type: ignore[arg-type]
    except (PremiseAbsentError, LookupError, ValueError):
        pass  # what it read before it stopped is what it reads
    return seen.read


def evaluate(claims: Sequence[Judged], ev: Evidence) -> list[Verdict]:
    """Every claim's verdict for one preset's evidence.

    With checking evidence (``ev.checks``: the same runs at twice the grid and at
    the tight tolerance :data:`stz_reports.criteria.TIGHT_RTOL`), a dynamic verdict
    that differs under any of them is UNCONVERGED (an UNDER-RESOLVED one stays
    what it is: the grid is too coarse for it).  With perturbed evidence
    (``ev.perturbed``, the same runs with one input changed by a rounding-size
    factor, :data:`stz_reports.criteria.PERTURBATIONS`), a PASS that becomes
    anything else under one of them is INDETERMINATE: set by rounding, not by the
    model.  Neither counts as reproduced.

    Only the claims that pass here are evaluated on the perturbed evidence (no other
    verdict can become INDETERMINATE).  Where its runs are computed on demand
    (:class:`stz_reports.runs.PerturbedRuns`) and some that these claims read are not
    there yet, they are recorded as missing and :class:`MissingRunsError` is raised:
    :func:`stz_reports.claims.judge` computes them and asks again."""
    base = _evaluate_once(claims, ev)
    checks = {tag: _evaluate_once(claims, ce) for tag, ce in ev.checks.items()}
    out: list[Verdict] = []
    for i, (c, v) in enumerate(zip(claims, base, strict=True)):
        differ = [f"{vs[i].status} at {tag}" for tag, vs in checks.items() if vs[i].status != v.status]
        if differ and is_dynamic(c) and v.status != UNDER_RESOLVED:
            out.append(Verdict(v.key, f"{v.status} at the report grid but {', '.join(differ)}: {v.value}",
                               False, UNCONVERGED))
        else:
            out.append(v)
    passing = [i for i, v in enumerate(out) if v.status == PASS]
    if not ev.perturbed or not passing:
        return out
    on_demand = [pe.runs for pe in ev.perturbed.values() if isinstance(pe.runs, PerturbedRuns)]
    if on_demand:
        names = set().union(*(reads(claims[i], ev) for i in passing))
        if any([runs.request(names) for runs in on_demand]):
            raise MissingRunsError(f"{ev.preset}: perturbed runs not computed yet")
    chosen = [claims[i] for i in passing]
    others = {tag: _evaluate_once(chosen, pe) for tag, pe in ev.perturbed.items()}
    if any(runs.missing for runs in on_demand):  # a claim read other runs once perturbed
        raise MissingRunsError(f"{ev.preset}: perturbed runs not computed yet")
    for j, i in enumerate(passing):
        v = out[i]
        flips = [f"{vs[j].status} under {tag}" for tag, vs in others.items() if vs[j].status != v.status]
        if flips:
            out[i] = Verdict(v.key, f"PASS here but {'; '.join(flips)}: {v.value}", False, INDETERMINATE)
    return out
