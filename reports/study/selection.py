"""The selection rule of the study (fixed before the search, amended twice, each time
with its reason in docs/calibration.md; see the package's description): the sort key of
a point and its record, and the finalists of the stages."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from stz_core.registry import REGISTRY

from .. import claims
from .grid import Point, point
from .record import Record

#: The claims the paper states as its findings, each in more than one place
#: and in its conclusions (section V), which the study's targets named before
#: the search: post-peak softening of the frictionless layer (D1, IV.B);
#: periodic stick-slip of the frictional unvibrated layer at 10/s and 100/s
#: (D2, D3; abstract "Stick-slip is only observed for frictional grains");
#: none without friction and none at 1000/s (D4, D5; abstract "At high strain
#: rates, stick-slip disappears"); no persistent stick-slip with vibration from
#: the start at 100/s (D8; Fig. 3b caption "Stick-slip is observed only in
#: absence of vibration", IV.D "In the continuous vibrations cases, no
#: persistent stick-slip is observed", V "If vibrations are applied during the
#: early elastic loading phase ... the stick-slip may completely diminish
#: resulting in long-term stable sliding").  Step 0 of the selection rule.
HEADLINE = ("D1", "D2", "D3", "D4", "D5", "D8")


def finalists(screen: Mapping[str, Record], n: int = 3) -> list[Point]:
    """The ``n`` best screened points by the selection rule."""
    pts = [record_point(r) for r in screen.values()]
    return sorted(pts, key=lambda p: rank_key(p, screen[p.label]))[:n]


def headline_passed(record: Record) -> int:
    """How many of the ``HEADLINE`` claims a study record reproduces."""
    verdicts: Mapping[str, str] = record["verdicts"]
    return sum(1 for k in HEADLINE if verdicts[k] == "PASS")


def rank_key(p: Point, record: Record) -> tuple[float, ...]:
    """Sort key of the selection rule (smaller is better) for a point and its record."""
    passed = record.get("robust_passed", record["passed"])
    return (-headline_passed(record), -int(passed), p.departures,
            -p.ratio, -p.amplitude)


def record_point(record: Record) -> Point:
    """The study point of a record."""
    return point(str(record["law"]), float(record["init_amplitude"]),
                 float(record["geff_ratio"]),
                 str(record.get("diffusion", REGISTRY["diffusion_form"].default)),
                 float(record.get("D0", REGISTRY["D0"].default)))


def strength_finalists(records: Sequence[Record], n: int) -> list[Point]:
    """The best screened point (by the rule) of each (diffusion form, D0), the best
    ``n`` of those: the 100-cell screen cannot rank across D0 by the band claims
    (a band of the weaker diffusion is narrower than 10 cells there), so the
    confirmation covers the diffusion strengths rather than the neighbours of one."""
    best: dict[tuple[str, float], Record] = {}
    for r in sorted(records, key=lambda r: rank_key(record_point(r), r)):
        best.setdefault((str(r.get("diffusion")), float(r["D0"])), r)
    top = sorted(best.values(), key=lambda r: rank_key(record_point(r), r))[:n]
    return [record_point(r) for r in top]


def eligible(record: Record) -> bool:
    """Step 0 of the rule as amended for issue 15: every headline claim reproduced."""
    return headline_passed(record) == len(HEADLINE)


#: Verdicts that are labels, not judgements: a claim whose quantity is not converged at
#: the report's grid (or whose band it does not resolve) is neither reproduced nor not.
UNJUDGED = (claims.UNCONVERGED, claims.UNDER_RESOLVED)


def judged(record: Record) -> bool:
    """Amendment 4, for the report's grid: every verdict of the point is a judgement
    (none UNCONVERGED or UNDER-RESOLVED), so that the preset's claims table has none."""
    return not any(v in UNJUDGED for v in record["verdicts"].values())


def best(records: Sequence[Record], headline: bool = True) -> Record:
    """The record the selection rule picks (``headline=False``: the rule without step 0)."""
    return sorted(records, key=lambda r: rank_key(record_point(r), r)[0 if headline else 1:])[0]


def robustness(records: Sequence[Record]) -> dict[str, float]:
    """For each claim, the share of the records in which it passes."""
    keys = [c.key for c in claims.CLAIMS]
    n = len(records)
    return {k: sum(1 for r in records if r["verdicts"].get(k) == "PASS") / n for k in keys}
