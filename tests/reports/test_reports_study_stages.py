"""The calibration study's stages write what they wrote before the study became a
package: every stage on the small plan of ``tests/reports/data/study-small/`` (its
README says where the reference came from and how it was made), then the tables,
compared file by file, byte for byte.

The stages run in a process of their own, as each runs from the command line: the study's
figures are drawn in matplotlib's default style, which a figure drawn earlier in the same
process in the project's style (``stz_core.plotting``) would change."""

from __future__ import annotations

import contextlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from stz_reports import study
from stz_reports.runs import Resolution
from stz_reports.study.cli import main

REFERENCE = Path(__file__).resolve().parent / "data" / "study-small"
#: The stages before the tables, as the reference ran them.
STAGES = (["screen"], ["confirm", "--finalists", "1", "--point", "Table I a=0.05 Geff/G=1"], ["diffusion"],
          ["robust"], ["strength"], ["strength-confirm", "--finalists", "1"])


def small_plan() -> study.Plan:
    """The reference's plan: three screened points at 20 cells to strain 2, the report's grid 24 cells."""
    full = Resolution("full", 24, 2.0, (12, 24, 48), (), checked=True)
    fine = Resolution("48 cells", 48, 2.0, (12, 24, 48))
    p = study.point
    return study.Plan(
        screen=Resolution("screen", 20, 2.0, (10, 20, 40)), full=full,
        settings=[("24 cells", full, {}), ("48 cells", fine, {}), ("rtol 1e-09", full, {"rtol": 1e-9})],
        screen_points=[p("A=0.98,B=1.6", 0.05, 0.5), p("A=0.98,B=1.6", 0.1, 1.0), p("Table I", 0.05, 1.0)],
        diffusion_points=[p("A=0.98,B=1.6", 0.05, 0.5, "quadratic")],
        strength_points=[p("A=0.98,B=1.6", 0.05, 1.0, "linear", 0.1),
                         p("A=0.98,B=1.6", 0.05, 0.5, "linear", 1.0),
                         p("A=0.98,B=1.6", 0.1, 0.5, "quadratic", 0.1)],
        robust_finalists=2, diffusion_grids=(16, 24))


def run_stages(out: Path, page: Path) -> None:
    """Every stage on the small plan into ``out`` (wall times set to 0 before the tables,
    as in the reference), the page at ``page``."""
    plan = small_plan()
    args = ["--dir", str(out), "--workers", "1"]
    for argv in STAGES:
        assert main(argv + args, plan, page) == 0, argv
    for path in sorted(out.glob("*.jsonl")):  # wall times are not reproducible
        records = [json.loads(line) for line in path.read_text().splitlines()]
        path.write_text("".join(json.dumps({**r, "wall_time_s": 0.0}) + "\n" for r in records))
    assert main(["table", *args], plan, page) == 0


@pytest.mark.slow
def test_every_stage_writes_the_reference_outputs_on_a_small_plan(tmp_path: Path) -> None:
    out, page = tmp_path / "study", tmp_path / "study.md"
    subprocess.run([sys.executable, __file__, str(out), str(page)], check=True, timeout=900)
    shutil.copyfile(page, out / "study.md")
    want = sorted(p.name for p in REFERENCE.iterdir() if p.name != "README.md")
    assert sorted(p.name for p in out.iterdir()) == want
    for name in want:
        assert (out / name).read_bytes() == (REFERENCE / name).read_bytes(), name


if __name__ == "__main__":
    run_stages(Path(sys.argv[1]), Path(sys.argv[2]))


def test_report_grid_stage_screens_then_confirms_the_best_at_the_report_grid(tmp_path: Path) -> None:
    """Stage ``report-grid``: every quadratic point at the screen's grid without checks, the
    best by the rule at the report's grid with its checks, each record what a direct
    evaluation of that point gives, and its table."""
    from dataclasses import replace

    from stz_reports import claims
    from stz_reports.runs import gather

    plan = replace(small_plan(), report_screen=Resolution("report-screen", 20, 2.0, (10, 20, 40)),
                   report_grid_finalists=1,
                   diffusion_points=[study.point("A=0.98,B=1.6", 0.05, 0.5, "quadratic"),
                                     study.point("A=0.98,B=1.6", 0.05, 1.0, "quadratic")])
    out, page = tmp_path / "study", tmp_path / "study.md"
    args = ["--dir", str(out), "--workers", "2"]
    assert main(["report-grid", *args], plan, page) == 0
    screened = [json.loads(line) for line in (out / "report-screen.jsonl").read_text().splitlines()]
    confirmed = [json.loads(line) for line in (out / "report-grid.jsonl").read_text().splitlines()]
    assert [r["label"] for r in screened] == [p.label for p in plan.diffusion_points]
    assert {r["n_cells"] for r in screened} == {20} and not any(r["convergence"] for r in screened)
    assert len(confirmed) == 1 and confirmed[0]["n_cells"] == 24 and confirmed[0]["convergence"]
    best = study.finalists({r["label"]: r for r in screened}, 1)[0]
    assert confirmed[0]["label"] == best.label
    ev = gather([], plan.full, workers=2, extra={best.label: {"preset": "calibrated",
                                                              "overrides": best.overrides}})
    direct = claims.judge(ev, workers=2)[best.label]
    assert confirmed[0]["verdicts"] == {v.key: v.status for v in direct}
    assert main(["report-grid", *args], plan, page) == 0  # resumes: nothing is run again
    assert len((out / "report-grid.jsonl").read_text().splitlines()) == 1
    from stz_reports.study import tables

    text = tables.report_grid_markdown(screened, confirmed)
    assert text.startswith("# Joint calibration study\n") and "Stage `report-grid`" in text
    assert "## Confirmed at the report's grid (24 cells, every check)" in text
    assert f"| passed | {confirmed[0]['passed']} |" in text
    assert tables.report_grid_markdown([], []) == ""  # not run: the page is as before


@pytest.mark.parametrize(("sig", "status", "word"), [(15, 143, "terminated"), (2, 130, "interrupted")])
def test_a_signal_ends_a_stage_with_one_line_and_keeps_the_finished_points(tmp_path: Path, sig, status,
                                                                           word) -> None:
    """SIGTERM or Ctrl-C during a stage: exit 128 + signal, one line saying the finished points
    are kept, every record line whole, no worker left (a new call resumes after them)."""
    import os
    import signal as signals
    import time

    out = tmp_path / "study"
    proc = subprocess.Popen([sys.executable, "-m", "stz_reports.study", "report-grid", "--dir", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            start_new_session=True)
    try:
        for text in proc.stderr:
            if text.startswith("[1/"):
                break
        if sig == signals.SIGINT:
            os.killpg(proc.pid, sig)  # the whole group, as a terminal's Ctrl-C
        else:
            proc.send_signal(sig)
        rest = proc.communicate(timeout=30)[1]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signals.SIGKILL)
        proc.wait()
    assert proc.returncode == status
    lines = [ln for ln in rest.splitlines() if not ln.startswith("[")]
    assert len(lines) == 1, rest
    assert lines[0].startswith(f"study: {word}; the points finished so far are kept"), rest
    records = [json.loads(line) for line in (out / "report-screen.jsonl").read_text().splitlines()]
    assert len(records) >= 1
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        raise AssertionError("a worker outlived the stage")
