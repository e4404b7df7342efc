"""The one settings object of the service.

Every limit the service enforces lives here, next to the registry bounds it
tightens: the registry says what the model accepts, these say what one HTTP
request may ask a shared machine to do.
"""

from __future__ import annotations

import os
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

Runner = Literal["stz", "stub"]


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

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError("workers must be at least 1")
        if self.max_queue < 1:
            raise ValueError("max_queue must be at least 1")
        if self.run_timeout_s <= 0:
            raise ValueError("run_timeout_s must be positive")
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
