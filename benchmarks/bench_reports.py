"""Wall time of `stz report` and of the calibration study, for one source tree or
for two side by side (e.g. before and after a change of the core).

Each job runs as a fresh process (``python -m stz_core.cli report ...`` or
``python -m stz_reports.calibration ...``) with ``PYTHONPATH`` set to the tree,
into a throw-away folder, so the repository's ``reports/`` is never written.
Trees and repeats are interleaved (the order of the trees alternates), so that
both see the same machine load; medians and the ratio of the medians are
printed as Markdown for docs/benchmarks.md (section "Reports").  One untimed
``stz report --quick`` per tree first fills the byte-code caches (and a numba-era
tree's compile cache), so the timed runs are later processes (left out
with ``--skip-quick``, for caches already filled).

A tree whose packages are installed in an environment of its own (the reports'
package ``stz_reports`` is the folder ``reports/``, which ``PYTHONPATH`` alone does
not map) is run by that environment's interpreter: ``--before-python``.  With
``--cold`` every timed job starts with an empty home folder and empty caches
(byte code aside), as a first report on a fresh machine does.

    python benchmarks/bench_reports.py [--before DIR] [--before-python EXE] [--repeats 3]
                                       [--workers 2] [--full] [--full-repeats 1] [--cold]
                                       [--calibration] [--full-calibration] [--skip-quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE_TREE = Path(__file__).resolve().parents[1]


def command(job: str, out: Path, workers: int) -> list[str]:
    """The command line of one job, writing only below ``out``."""
    if job.startswith("calibration"):
        doc = out / "doc.md"  # the full study updates a table in this document: an empty one here
        doc.write_text("")
        return [sys.executable, "-m", "stz_reports.calibration", "--workers", str(workers),
                "--out", str(out / "calibration.md"), "--doc", str(doc)] + (
                    ["--quick"] if job == "calibration --quick" else [])
    args = [sys.executable, "-m", "stz_core.cli", "report", "--out", str(out / "report"),
            "--workers", str(workers)]
    return args + (["--quick"] if job == "report --quick" else [])


def timed(tree: Path, job: str, workers: int, timeout: float, python: str | None = None,
          cold: bool = False) -> float:
    """Wall seconds of one job run from ``tree`` in a fresh process (by ``python``, an
    interpreter with ``tree`` installed, else this one with ``PYTHONPATH``); ``cold``:
    in an empty home folder with empty caches."""
    env = dict(os.environ) if python else {**os.environ, "PYTHONPATH": str(tree)}
    with tempfile.TemporaryDirectory(prefix="bench_report_") as tmp:
        if cold:
            home = Path(tmp) / "home"
            env.update(HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"), MPLCONFIGDIR=str(home / "mpl"),
                       NUMBA_CACHE_DIR=str(home / "numba"))
        cmd = command(job, Path(tmp), workers)
        if python:
            cmd[0] = python
        t0 = time.perf_counter()
        done = subprocess.run(cmd, env=env, cwd=tmp, timeout=timeout, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{job} from {tree} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, default=None,
                    help="a second source tree (e.g. a worktree of an older commit) timed side by side")
    ap.add_argument("--before-python", default=None,
                    help="the interpreter of an environment in which the --before tree is installed")
    ap.add_argument("--repeats", type=int, default=3, help="repeats of stz report --quick")
    ap.add_argument("--full-repeats", type=int, default=1, help="repeats of the full stz report")
    ap.add_argument("--cold", action="store_true", help="every timed job in an empty home with empty caches")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--full", action="store_true", help="also one full `stz report` per tree (minutes)")
    ap.add_argument("--calibration", action="store_true",
                    help="also `python -m stz_reports.calibration --quick`, --repeats times per tree")
    ap.add_argument("--full-calibration", action="store_true",
                    help="also one full calibration study per tree (many minutes)")
    ap.add_argument("--skip-quick", action="store_true", help="leave out stz report --quick")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds allowed for one job")
    args = ap.parse_args()
    trees = {"after": HERE_TREE}
    if args.before is not None:
        trees = {"before": args.before.resolve(), **trees}
    jobs = [] if args.skip_quick else [("report --quick", args.repeats)]
    if args.calibration:
        jobs.append(("calibration --quick", args.repeats))
    if args.full:
        jobs.append(("report (full)", args.full_repeats))
    if args.full_calibration:
        jobs.append(("calibration (full)", 1))
    pythons = {"before": args.before_python}
    for label, tree in trees.items() if not args.skip_quick else ():  # untimed: caches
        timed(tree, "report --quick", args.workers, args.timeout, pythons.get(label))
    walls: dict[tuple[str, str], list[float]] = {}
    for job, repeats in jobs:
        for i in range(repeats):
            order = list(trees.items()) if i % 2 == 0 else list(trees.items())[::-1]
            for label, tree in order:
                w = timed(tree, job, args.workers, args.timeout, pythons.get(label), args.cold)
                walls.setdefault((job, label), []).append(w)
                print(f"{job} [{label}] {w:.1f} s", file=sys.stderr, flush=True)
    labels = list(trees)
    columns = [f"job ({args.workers} workers)", *(f"{lb} (s)" for lb in labels)]
    columns += ["before / after"] if len(labels) == 2 else []
    columns += ["repeats", "each"]
    print("| " + " | ".join(columns) + " |")
    print("|---" * len(columns) + "|")
    for job, repeats in jobs:
        med = [statistics.median(walls[job, lb]) for lb in labels]
        each = "; ".join(", ".join(f"{w:.1f}" for w in walls[job, lb]) for lb in labels)
        ratio = f" {med[0] / med[1]:.2f}x |" if len(labels) == 2 else ""
        print(f"| {job} | " + " | ".join(f"{m:.1f}" for m in med) + f" |{ratio} {repeats} | {each} |")
    for label, tree in trees.items():
        print(f"\n{label}: {tree}" + (f" (run by {pythons[label]})" if pythons.get(label) else ""))


if __name__ == "__main__":
    main()
