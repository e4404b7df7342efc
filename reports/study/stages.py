"""The study's stages: each evaluates its points (one record per finished point, appended
at once, so that an interrupted stage resumes where it stopped) or writes the page.

:data:`STAGES` maps each stage's name on the command line to its function."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import numpy as np

from stz_core import results
from stz_core.diagnostics import stress_drops
from stz_core.io import json_text

from .. import claims
from .. import criteria as cr
from ..runs import DEFAULT_WORKERS, Evidence, Resolution, drop_series, gather, run_jobs
from . import figures, tables
from .grid import Plan, Point, machine_stiffness
from .record import (
    GridRow,
    Record,
    RobustRecord,
    RunSummary,
    append,
    drop_torn_line,
    load,
    load_robust,
    with_robust,
)
from .selection import best, finalists, rank_key, record_point, strength_finalists

#: The study's page, beside the folder of its records.
PAGE = Path(__file__).resolve().parents[1] / "study.md"
#: The Fig. 3 runs whose numbers a record summarizes.
SUMMARY_RUNS = ("r10-frictional-unvibrated", "r100-frictional-unvibrated", "r1000-frictional-unvibrated",
                "r10-frictionless-unvibrated")


#: A stage's record: a point's claims, or the robust stage's.
R = TypeVar("R", Record, RobustRecord)


class StageError(Exception):
    """A stage cannot run as asked (its message names the problem)."""


@dataclass(frozen=True)
class Study:
    """One invocation of the study: its plan, its folder of records and its options."""

    plan: Plan
    folder: Path
    workers: int = DEFAULT_WORKERS
    finalists: int = 3
    #: Screened points to confirm besides the finalists (their labels).
    points: Sequence[str] = ()
    page: Path = PAGE
    log: Callable[[str], None] = field(default=lambda s: None)

    def path(self, name: str) -> Path:
        """A file of the study's folder."""
        return self.folder / name


def summary(ev: Evidence) -> dict[str, RunSummary]:
    """Numbers a reader of the study needs beyond the verdicts."""
    out: dict[str, RunSummary] = {}
    for name in SUMMARY_RUNS:
        r = ev.runs[name]
        e, s = r.series["strain"], r.series["shear_stress"]
        events = cr.stick_slip_events(*drop_series(r))
        out[name] = {"events": len(events), "late": len(cr.late_events(*drop_series(r))),
                     "mean_drop_rel": float(np.mean(events) / np.max(s)) if events else 0.0,
                     "softening": cr.softening(e, s),
                     "strain_at_peak": float(e[int(np.argmax(s))])}
    return out


def evaluate_point(p: Point, res: Resolution, workers: int, convergence: bool) -> Record:
    """All claims for one point."""
    t0 = time.perf_counter()
    ev = gather([], res, workers=workers, extra={p.label: {"preset": "calibrated",
                                                          "overrides": p.overrides}},
                convergence=convergence)[p.label]
    verdicts = claims.judge({p.label: ev}, workers)[p.label]
    return {"label": p.label, "law": p.law, "init_amplitude": p.amplitude, "geff_ratio": p.ratio,
            "diffusion": p.diffusion, "D0": p.D0, "machine_stiffness": machine_stiffness(p.ratio),
            "n_cells": res.n_cells,
            "convergence": convergence,
            "passed": sum(1 for v in verdicts if v.passed),
            "verdicts": {v.key: v.status for v in verdicts},
            "values": {v.key: v.value for v in verdicts},
            "summary": summary(ev), "wall_time_s": time.perf_counter() - t0}


def evaluate_robust(p: Point, record: Record, plan: Plan, workers: int) -> RobustRecord:
    """The point's claims again at the plan's other settings (twice the grid, a tenth of
    the default tolerance, as ``stz_reports.confirm``); ``robust_passed`` counts the
    claims that pass at all of them."""
    t0 = time.perf_counter()
    words: dict[str, dict[str, str]] = {"base": dict(record["verdicts"])}
    for label, res, over in plan.settings[1:]:  # [0] is the record's own setting
        ev = gather([], res, workers=workers, extra={p.label: {"preset": "calibrated",
                                                              "overrides": {**p.overrides, **over}}},
                    convergence=False)[p.label]
        words[label] = {v.key: v.status for v in claims.evaluate(ev)}
    keys = [c.key for c in claims.CLAIMS]
    held = [k for k in keys if all(w[k] == "PASS" for w in words.values())]
    unsettled = [k for k in keys if len({w[k] for w in words.values()}) > 1]
    return {"label": p.label, "robust_passed": len(held), "unsettled": unsettled,
            "verdicts_by_setting": words, "wall_time_s": time.perf_counter() - t0}


def grid_table(grids: Sequence[int], preset: str = "calibrated") -> list[GridRow]:
    """Stick-slip events and final localization fraction of r10-frictional-unvibrated
    at ``grids``, for the preset with each diffusion form."""
    forms = ("linear", "quadratic")
    jobs = [("r10-frictional-unvibrated", preset, {"diffusion_form": f, "n_cells": n})
            for f in forms for n in grids]
    rows: list[GridRow] = []
    for (_, _, over), r in zip(jobs, run_jobs(jobs, workers=DEFAULT_WORKERS), strict=True):
        e, s = r.series["strain"], r.series["shear_stress"]
        events = cr.stick_slip_events(e, s)
        peaks = [float(d.strain_peak) for d in stress_drops(e, s, cr.DROP_THRESHOLD * float(np.max(s)))]
        rows.append({"diffusion_form": str(over["diffusion_form"]), "n_cells": int(over["n_cells"]),
                     "events": len(events),
                     "mean_drop_rel": float(np.mean(events) / np.max(s)) if events else 0.0,
                     "last_event_strain": peaks[-1] if len(peaks) > 1 else None,
                     "final_fraction": cr.tail_mean(e, r.series["localization_fraction"])})
    return rows


def run_points(points: Sequence[Point], path: Path, evaluate: Callable[[Point], R],
               log: Callable[[str], None], what: str, said: Callable[[R], str]) -> float:
    """Evaluate the points not yet in ``path`` (``evaluate``), appending one line per
    point; returns the wall time spent.  ``what`` says at which setting they run,
    ``said`` what a finished point found."""
    drop_torn_line(path)
    done = load(path)
    todo = [p for p in points if p.label not in done]
    log(f"{len(done)} of {len(points)} points already done; {len(todo)} to run {what}")
    path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    for k, p in enumerate(todo, 1):
        rec = evaluate(p)
        append(path, rec)
        spent = time.perf_counter() - t0
        log(f"[{k}/{len(todo)}] {p.label}: {said(rec)} in {rec['wall_time_s']:.0f} s; "
            f"elapsed {spent / 60:.1f} min, about {spent / k * (len(todo) - k) / 60:.1f} min left")
    return time.perf_counter() - t0


def _evaluate_at(study: Study, points: Sequence[Point], res: Resolution, name: str,
                 convergence: bool) -> None:
    run_points(points, study.path(name), lambda p: evaluate_point(p, res, study.workers, convergence),
               study.log, f"at {res.n_cells} cells", lambda rec: f"{rec['passed']} passed")


def screen(study: Study) -> None:
    """Every point of the grid at the screening resolution, without convergence runs."""
    _evaluate_at(study, study.plan.screen_points, study.plan.screen, "screen.jsonl", False)


def confirm(study: Study) -> None:
    """The best screened points (and those asked for) at the report's grid, with its checks."""
    screened = load(study.path("screen.jsonl"))
    unknown = [lab for lab in study.points if lab not in screened]
    if unknown:
        raise StageError(f"not a screened point: {', '.join(unknown)}")
    todo = finalists(screened, study.finalists)
    todo += [record_point(screened[lab]) for lab in study.points if lab not in {p.label for p in todo}]
    _evaluate_at(study, todo, study.plan.full, "confirm.jsonl", True)


def diffusion(study: Study) -> None:
    """The quadratic form's points at the report's grid, then the grid table of the 10/s stick-slip."""
    _evaluate_at(study, study.plan.diffusion_points, study.plan.full, "diffusion.jsonl", True)
    grid_path = study.path("diffusion-grid.json")
    results.write_text(grid_path, json_text(grid_table(study.plan.diffusion_grids), indent=1) + "\n")
    study.log(f"wrote {grid_path}")


def robust(study: Study) -> None:
    """The best confirmed points of both diffusion forms again at every other setting of the plan."""
    pool = {**load(study.path("confirm.jsonl")), **load(study.path("diffusion.jsonl"))}
    top = sorted(pool.values(), key=lambda r: rank_key(record_point(r), r))[:study.plan.robust_finalists]
    run_points([record_point(r) for r in top], study.path("robust.jsonl"),
               lambda p: evaluate_robust(p, pool[p.label], study.plan, study.workers), study.log,
               "at every setting",
               lambda rec: f"{rec['robust_passed']} hold at 2N and rtol/10 (unsettled: "
                           f"{', '.join(rec['unsettled']) or 'none'})")


def strength(study: Study) -> None:
    """The strength stage's grid at the screening resolution."""
    _evaluate_at(study, study.plan.strength_points, study.plan.screen, "strength.jsonl", False)


def strength_confirm(study: Study) -> None:
    """The best screened strength point of each (diffusion form, D0) at the report's grid."""
    screened = load(study.path("strength.jsonl"))
    labels = {p.label for p in study.plan.strength_points}
    todo = strength_finalists([r for r in screened.values() if r["label"] in labels], study.finalists)
    todo += [record_point(screened[lab]) for lab in study.points
             if lab in screened and lab not in {p.label for p in todo}]
    _evaluate_at(study, todo, study.plan.full, "strength-confirm.jsonl", True)


def report_grid(study: Study) -> None:
    """The quadratic form's points (Table I's D0) screened at 200 cells with the criteria as
    read now, then the best by the selection rule (and those asked for) at the report's
    grid with every check the report makes."""
    _evaluate_at(study, study.plan.diffusion_points, study.plan.report_screen, "report-screen.jsonl", False)
    screened = load(study.path("report-screen.jsonl"))
    unknown = [lab for lab in study.points if lab not in screened]
    if unknown:
        raise StageError(f"not a point of the report-grid screen: {', '.join(unknown)}")
    todo = finalists(screened, study.plan.report_grid_finalists)
    todo += [record_point(screened[lab]) for lab in study.points if lab not in {p.label for p in todo}]
    _evaluate_at(study, todo, study.plan.full, "report-grid.jsonl", True)


def table(study: Study) -> None:
    """The page and the figures from the records of every stage."""
    labels = {p.label for p in study.plan.screen_points}
    screened = [r for r in load(study.path("screen.jsonl")).values() if r["label"] in labels]
    confirmed = list(load(study.path("confirm.jsonl")).values())
    quadratic = list(load(study.path("diffusion.jsonl")).values())
    grid_path = study.path("diffusion-grid.json")
    grid: list[GridRow] = json.loads(grid_path.read_text()) if grid_path.is_file() else []
    robust_recs = load_robust(study.path("robust.jsonl"))
    pool = [with_robust(r, robust_recs[r["label"]]) for r in confirmed + quadratic
            if r["label"] in robust_recs] or confirmed + quadratic or screened
    chosen = str(best(pool)["label"]) if pool else None
    figures.region_figure(screened, study.folder)
    strength_recs = list(load(study.path("strength.jsonl")).values())
    strength_confirmed = list(load(study.path("strength-confirm.jsonl")).values())
    if strength_recs:
        figures.tradeoff_figure(strength_recs, study.folder)
    report = (list(load(study.path("report-screen.jsonl")).values()),
              list(load(study.path("report-grid.jsonl")).values()))
    results.write_text(study.page, tables.page(strength_recs, strength_confirmed, screened, confirmed, chosen,
                                               pool, quadratic, grid, list(robust_recs.values()), report))
    study.log(f"wrote {study.page}")


#: The stages by their names on the command line, in the order they are run.
STAGES: Mapping[str, Callable[[Study], None]] = {
    "screen": screen, "confirm": confirm, "diffusion": diffusion, "robust": robust, "strength": strength,
    "strength-confirm": strength_confirm, "report-grid": report_grid, "table": table}
