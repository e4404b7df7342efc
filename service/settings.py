"""The one settings object of the service.

Every limit the service enforces lives here, next to the registry bounds it
tightens: the registry says what the model accepts, these say what one HTTP
request may ask a shared machine to do.
"""

from __future__ import annotations

import ipaddress
import math
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

#: Largest grid a request may ask for (the registry allows 20000 cells).
MAX_N_CELLS = 2000
#: Largest imposed strain of a run (the registry allows 1e4; the paper's runs go to 7).
MAX_STRAIN_END = 20.0
#: Most output rows of a run (strain_end / output_interval).
MAX_OUTPUTS = 20000
#: Most strain rates of one steady-state request.
MAX_STEADY_RATES = 200

#: Local worker processes per core at most (each is a Python process with the science stack).
MAX_WORKERS_PER_CORE = 4
#: Most runs in flight at once on a Dask cluster (its size is not known here).
MAX_DASK_IN_FLIGHT = 256
#: Largest queue length a service may be configured with.
MAX_QUEUE_LIMIT = 100_000
#: Longest per-run time limit (one week), so the limit is a real limit.
MAX_RUN_TIMEOUT_S = 7 * 24 * 3600.0
#: Longest stub run (tests and benchmarks).
MAX_STUB_DELAY_S = 3600.0
#: Deepest JSON nesting a request body may have (the API's bodies need 3 levels).
MAX_JSON_DEPTH = 32
#: Most cached steady-state requests kept on disk, and their most bytes (least recently used go first).
STEADY_CACHE_ENTRIES = 200
STEADY_CACHE_BYTES = 100 * 1024 * 1024

Runner = Literal["stz", "stub"]
_HOST_NAME = re.compile(r"^(\*\.)?(?!-)[A-Za-z0-9-]{1,63}(?<!-)(\.(?!-)[A-Za-z0-9-]{1,63}(?<!-))*\.?$")


class SettingsError(ValueError):
    """A setting out of its bounds; ``name`` is the field, the message says what is allowed."""

    def __init__(self, name: str, problem: str) -> None:
        super().__init__(f"{name} {problem}")
        self.name = name
        self.problem = problem


def max_workers(scheduler: str | None) -> int:
    """The most workers a service may have: a few per local core, or a fixed number on Dask."""
    if scheduler:
        return MAX_DASK_IN_FLIGHT
    return MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_host_name(host: str) -> str | None:
    """None if ``host`` is an IP address or a DNS name (``*.`` allowed as the first label), else why not."""
    if not isinstance(host, str) or not host:
        return "must be a host name or an IP address, not empty"
    try:
        ipaddress.ip_address(host.strip("[]"))
        return None
    except ValueError:
        pass
    if len(host) > 253 or not _HOST_NAME.match(host):
        return f"must be a host name or an IP address, not {host!r}"
    return None


def _integer(name: str, value: object, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SettingsError(name, f"must be an integer, not {value!r}")
    if not low <= value <= high:
        raise SettingsError(name, f"must be from {low} to {high}, not {value}")


def _seconds(name: str, value: object, high: float, *, zero_ok: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SettingsError(name, f"must be a number of seconds, not {value!r}")
    ok = math.isfinite(value) and (value >= 0 if zero_ok else value > 0) and value <= high
    if not ok:
        kind = "non-negative" if zero_ok else "positive"
        raise SettingsError(name, f"must be a {kind} finite number of seconds up to {high:g}, not {value!r}")


@dataclass(frozen=True)
class Settings:
    """Configuration of one service instance (``stz serve`` flags and test fixtures)."""

    data_dir: Path = field(default_factory=lambda: Path("stz-service-data"))
    """Folder holding the SQLite database ``runs.sqlite`` and the results ``runs/<id>/``."""
    workers: int = field(default_factory=lambda: os.cpu_count() or 1)
    """Worker processes of the local pool (also the most runs busy at once on Dask)."""
    scheduler: str | None = None
    """Dask distributed scheduler address; None runs on the local process pool."""
    runner: Runner = "stz"
    """``stz`` runs the model; ``stub`` writes placeholder results (tests, benchmarks)."""
    stub_delay_s: float = 0.0
    """Seconds a stub run takes (it reports progress meanwhile)."""
    max_body_bytes: int = 64 * 1024
    """Request bodies above this size are refused with 413."""
    max_queue: int = 200
    """Queued runs above this number make POST /runs answer 429 with Retry-After."""
    run_timeout_s: float = 900.0
    """A run still busy after this many seconds is stopped and marked failed."""
    max_attempts: int = 2
    """Times a run interrupted by a restart is started before it is marked failed."""
    max_n_cells: int = MAX_N_CELLS
    max_strain_end: float = MAX_STRAIN_END
    max_outputs: int = MAX_OUTPUTS
    max_steady_rates: int = MAX_STEADY_RATES
    progress_write_interval_s: float = 0.5
    """Progress is kept in memory at once and written to the database at most this often."""
    allowed_hosts: tuple[str, ...] = ()
    """Host names (or IP addresses) a request's Host header may name; empty: any (no check)."""
    max_json_depth: int = MAX_JSON_DEPTH
    """JSON bodies nested deeper than this are refused with 422 before they are parsed."""
    steady_cache_entries: int = STEADY_CACHE_ENTRIES
    steady_cache_bytes: int = STEADY_CACHE_BYTES
    """Bounds of the steady-state cache on disk (least recently used entries are removed)."""

    def __post_init__(self) -> None:
        if self.scheduler is not None and (
            not isinstance(self.scheduler, str) or not self.scheduler.strip() or len(self.scheduler) > 255
        ):
            raise SettingsError(
                "scheduler", f"must be an address such as tcp://host:8786, not {self.scheduler!r}"
            )
        _integer("workers", self.workers, 1, max_workers(self.scheduler))
        _integer("max_queue", self.max_queue, 1, MAX_QUEUE_LIMIT)
        _seconds("run_timeout_s", self.run_timeout_s, MAX_RUN_TIMEOUT_S)
        _seconds("stub_delay_s", self.stub_delay_s, MAX_STUB_DELAY_S, zero_ok=True)
        _seconds("progress_write_interval_s", self.progress_write_interval_s, 1e9, zero_ok=True)
        _integer("max_body_bytes", self.max_body_bytes, 1, 1 << 30)
        _integer("max_attempts", self.max_attempts, 1, 100)
        _integer("max_json_depth", self.max_json_depth, 1, 1000)
        _integer("steady_cache_entries", self.steady_cache_entries, 1, 10**6)
        _integer("steady_cache_bytes", self.steady_cache_bytes, 1, 1 << 40)
        if self.runner not in ("stz", "stub"):
            raise SettingsError("runner", f"must be 'stz' or 'stub', not {self.runner!r}")
        hosts = tuple(self.allowed_hosts)
        for host in hosts:
            problem = check_host_name(host)
            if problem:
                raise SettingsError("allowed_hosts", problem)
        object.__setattr__(self, "allowed_hosts", tuple(h.lower().rstrip(".").strip("[]") for h in hosts))
        object.__setattr__(self, "data_dir", Path(self.data_dir))

    @property
    def database(self) -> Path:
        """The SQLite file."""
        return self.data_dir / "runs.sqlite"

    @property
    def runs_dir(self) -> Path:
        """Parent of the result folders."""
        return self.data_dir / "runs"

    @property
    def steady_dir(self) -> Path:
        """Cached steady-state figures."""
        return self.data_dir / "steady"

    def with_(self, **changes: object) -> Settings:
        """A copy with some fields changed."""
        return replace(self, **changes)  # type: ignore[arg-type]
