"""``stz serve``: the HTTP service."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``stz serve``."""
    p = sub.add_parser("serve", help="run the HTTP service (API and web page)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument(
        "--data-dir",
        type=Path,
        default=Path("stz-service-data"),
        metavar="DIR",
        help="database and results folder (default ./stz-service-data)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes, or runs at once on Dask (default: the number of cores)",
    )
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on this Dask scheduler")
    p.add_argument("--run-timeout", type=float, default=None, metavar="SECONDS", help="per-run time limit")
    p.add_argument("--max-queue", type=int, default=None, help="queued runs before 429 (default 200)")
    p.add_argument(
        "--runner",
        choices=("stz", "stub"),
        default="stz",
        help="'stub' writes placeholder results (for tests and benchmarks)",
    )
    p.add_argument("--stub-delay", type=float, default=0.0, metavar="SECONDS", help=argparse.SUPPRESS)
    p.add_argument("--log-level", default="warning", help="uvicorn log level")
    p.set_defaults(func=cmd_serve)


def cmd_serve(args: argparse.Namespace) -> int:
    """Start uvicorn on the app."""
    try:
        import uvicorn

        from .app import create_app
        from .settings import Settings
    except ImportError as exc:
        from stz_core.cli import CLIError

        raise CLIError(f"the service needs its extras: pip install 'stz-gouge[service]' ({exc})") from None
    from stz_core.cli import CLIError

    if args.workers is not None and args.workers < 1:
        raise CLIError("--workers must be at least 1")
    changes: dict[str, object] = {
        "data_dir": args.data_dir,
        "workers": args.workers or os.cpu_count() or 1,
        "scheduler": args.scheduler,
        "runner": args.runner,
        "stub_delay_s": args.stub_delay,
    }
    if args.run_timeout is not None:
        changes["run_timeout_s"] = args.run_timeout
    if args.max_queue is not None:
        changes["max_queue"] = args.max_queue
    try:
        settings = Settings(**changes)  # type: ignore[arg-type]
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    app = create_app(settings)
    uvicorn.run(app, host=args.host, port=args.port, log_level=args.log_level, access_log=False)
    return 0
