"""The study's command line, ``python -m stz_reports.study STAGE``: one stage per call
(:data:`stz_reports.study.stages.STAGES`)."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from stz_core import interrupts

from ..runs import DEFAULT_WORKERS
from .grid import Plan, default_plan
from .stages import PAGE, STAGES, StageError, Study

#: The study's records: the package's own folder.
STUDY_DIR = Path(__file__).resolve().parent


def main(argv: list[str] | None = None, plan: Plan | None = None, page: Path = PAGE) -> int:
    """Command-line entry (``plan`` and ``page``: the study as committed, unless given)."""
    from . import __doc__ as description

    ap = argparse.ArgumentParser(prog="python -m stz_reports.study", description=description,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("stage", choices=tuple(STAGES))
    ap.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    ap.add_argument("--finalists", type=int, default=3)
    ap.add_argument("--dir", type=Path, default=STUDY_DIR)
    ap.add_argument("--point", action="append", default=[], metavar="LABEL",
                    help="confirm this screened point too (repeatable; its label as in screen.jsonl)")
    args = ap.parse_args(argv)
    if args.workers < 1:
        print("study: --workers must be at least 1", file=sys.stderr)
        return 2
    study = Study(plan or default_plan(), args.dir, args.workers, args.finalists, tuple(args.point), page,
                  lambda s: print(s, file=sys.stderr, flush=True))
    try:
        with interrupts.handled():
            STAGES[args.stage](study)
    except StageError as exc:
        print(f"study: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, interrupts.Terminated) as exc:
        sig = interrupts.signal_behind(exc) or signal.SIGINT
        words = "terminated" if sig == signal.SIGTERM else "interrupted"
        print(f"study: {words}; the points finished so far are kept in {args.dir} and a new call resumes "
              "after them", file=sys.stderr)
        return interrupts.EXIT_STATUS[sig]
    return 0
