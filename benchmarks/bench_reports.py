"""Wall time of `stz report`: the quick report with 1 and 2 worker processes
(side by side, median of repeats), and optionally one full report.

    python benchmarks/bench_reports.py [--repeats 3] [--full]

Prints a Markdown table for docs/benchmarks.md (section "Reports").
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from reports.build import build_report
from reports.runs import full_resolution, quick_resolution


def timed(res, workers: int) -> float:
    """Seconds for one report build into a throw-away folder (no co-simulation)."""
    with tempfile.TemporaryDirectory(prefix="bench_report_") as tmp:
        t0 = time.perf_counter()
        build_report(Path(tmp), res, workers=workers, cosim=False)
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--full", action="store_true", help="also time one full report (minutes)")
    args = ap.parse_args()
    rows = []
    quick = {w: [] for w in (1, 2)}
    for _ in range(args.repeats):
        for w in (1, 2):  # interleaved, so both see the same machine load
            quick[w].append(timed(quick_resolution(), w))
    m1, m2 = statistics.median(quick[1]), statistics.median(quick[2])
    rows.append(f"| quick, 1 worker | {m1:.1f} | {args.repeats} |")
    rows.append(f"| quick, 2 workers | {m2:.1f} | {args.repeats} |")
    if args.full:
        rows.append(f"| full, 2 workers | {timed(full_resolution(), 2):.1f} | 1 |")
    print("| report | median wall time (s) | repeats |")
    print("|---|---|---|")
    print("\n".join(rows))
    print(f"\nspeed-up of 2 workers over 1 (quick): {m1 / m2:.2f}x")


if __name__ == "__main__":
    main()
