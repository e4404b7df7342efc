"""Perturbed runs computed on demand give the verdicts of computing them all.

Only a PASS can become INDETERMINATE, so the report computes the perturbed runs
that the passing claims read (:func:`stz_reports.claims.judge`).  The reference
here is the other method: every perturbed run present before the claims are
evaluated (:func:`stz_reports.claims.evaluate`), on the synthetic worlds of
``claims_worlds`` (which meet every outcome, INDETERMINATE included) and on real
runs of a small grid.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import pytest
from claims_worlds import worlds
from stz_reports import claims, verdicts
from stz_reports import runs as runs_module
from stz_reports.runs import FIG3, IV, Evidence, MissingRunsError, PerturbedRuns, Resolution, gather

#: The on-demand runs of a test by ``id``: what the pool's replacement looks up.
_SOURCES: dict[int, _Sourced] = {}


class _Sourced(PerturbedRuns):
    """On-demand runs whose "computation" looks them up in a complete evidence."""

    def __init__(self, source: dict[str, object]) -> None:
        super().__init__("calibrated", {}, {})
        self.source = source
        _SOURCES[id(self)] = self

    def job(self, name: str) -> tuple[str, str, dict[str, object]]:
        return (name, "source", {"id": id(self)})


@pytest.fixture
def lookup(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Replace the pool by a look-up in each :class:`_Sourced`; the names asked for, in order."""
    asked: list[str] = []

    def run_jobs(jobs, workers=2, on_done=None, meanwhile=None):
        asked.extend(name for name, _, _ in jobs)
        return [_SOURCES[int(over["id"])].source[name] for name, _, over in jobs]

    monkeypatch.setattr(runs_module, "run_jobs", run_jobs)
    _SOURCES.clear()
    return asked


def _on_demand(ev: Evidence) -> Evidence:
    """``ev`` with each perturbed evidence's runs made on-demand copies of its own."""
    return replace(ev, perturbed={tag: replace(pe, runs=_Sourced(dict(pe.runs)))
                                  for tag, pe in ev.perturbed.items()})


def test_on_demand_verdicts_equal_the_verdicts_of_every_run_computed(lookup: list[str]) -> None:
    everything = worlds()
    with_perturbed = {label: ev for label, ev in everything.items() if ev.perturbed}
    assert len(with_perturbed) >= 6
    eager = {label: claims.evaluate(ev) for label, ev in with_perturbed.items()}
    assert any(v.status == claims.INDETERMINATE for vs in eager.values() for v in vs)
    lazy = claims.judge({label: _on_demand(ev) for label, ev in with_perturbed.items()})
    assert lazy == eager
    # fewer runs than all of them, and each asked for once per perturbed evidence
    every = sum(len(ev.perturbed) * len((*FIG3, *IV)) for ev in with_perturbed.values())
    assert 0 < len(lookup) < every


def test_a_run_read_only_once_perturbed_is_computed_in_a_further_round(lookup: list[str]) -> None:
    base = SimpleNamespace(value=1.0)

    class Branching:
        key, section = "X1", "IV.B"

        def evaluate(self, ev: Evidence) -> tuple[str, bool]:
            a = ev.runs["a"].value
            if a == 1.0:
                return "a only", True
            return "a and b", ev.runs["b"].value == 1.0  # read only where a differs

    res = Resolution("tiny", 10, 1.0, (5, 10, 20))
    ev = Evidence("p", res, {"a": base, "b": base}, {}, [], {}, {})
    source = {"a": SimpleNamespace(value=2.0), "b": SimpleNamespace(value=3.0)}
    runs = _Sourced(source)
    ev.perturbed["k x (1+1e-03)"] = Evidence("p", res, runs, {}, [], {}, {})
    with pytest.raises(MissingRunsError):
        verdicts.evaluate([Branching()], ev)  # never a provisional verdict
    assert runs.missing == {"a"}
    runs_module.fill_perturbed([ev])
    with pytest.raises(MissingRunsError):
        verdicts.evaluate([Branching()], ev)
    assert runs.missing == {"b"}
    runs_module.fill_perturbed([ev])
    (v,) = verdicts.evaluate([Branching()], ev)
    assert v.status == claims.INDETERMINATE and "FAIL under k x (1+1e-03)" in v.value
    assert lookup == ["a", "b"]


def test_real_runs_on_demand_equal_every_run_computed() -> None:
    """Calibrated on a small grid: the runs computed are those the passing claims read."""
    tiny = Resolution("tiny", 20, 1.5, (10, 20, 40))
    lazy_ev = gather(["calibrated"], tiny, workers=2)["calibrated"]
    lazy = claims.judge({"calibrated": lazy_ev}, workers=2)["calibrated"]
    eager_ev = gather(["calibrated"], tiny, workers=2)["calibrated"]
    for pe in eager_ev.perturbed.values():
        pe.runs.request((*FIG3, *IV))
    runs_module.fill_perturbed([eager_ev], workers=2)
    eager = claims.evaluate(eager_ev)
    assert lazy == eager
    passing = [c for c, v in zip(claims.CLAIMS, lazy, strict=True)
               if v.status in (claims.PASS, claims.INDETERMINATE)]
    read = set().union(*(verdicts.reads(c, lazy_ev) for c in passing))
    assert read, "no passing claim reads a run: nothing is compared"
    for pe in lazy_ev.perturbed.values():
        assert read <= set(pe.runs) < {*FIG3, *IV}
