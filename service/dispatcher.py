"""The dispatcher: one thread that owns the pool.

It moves queued runs onto free workers in submission order, turns worker
events into store updates, stops runs that exceed the per-run timeout and
carries out cancellations.  Only this thread touches the pool, so a run can
never be claimed and cancelled at the same time.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from .runner import is_complete
from .settings import Settings
from .store import RunRecord, Store

log = logging.getLogger("stz_service.dispatcher")

POLL_S = 0.02
#: Seconds between looks at the queue when nothing woke the dispatcher.
QUEUE_LOOK_S = 0.5


def job_of(rec: RunRecord, out_dir: Path, settings: Settings) -> dict:
    """The plain dict a worker gets for one run (see :mod:`stz_service.runner`)."""
    return {
        "id": rec.id,
        "scenario": rec.scenario,
        "preset": rec.preset,
        "parameters": rec.params,
        "run": rec.run,
        "out_dir": str(out_dir),
        "stub_delay_s": settings.stub_delay_s,
    }


@dataclass
class _Cancel:
    run_id: str
    done: threading.Event = field(default_factory=threading.Event)
    result: bool = False


class Dispatcher:
    """Feeds the pool from the store."""

    def __init__(self, *, settings: Settings, store: Store, pool) -> None:
        self.settings = settings
        self.store = store
        self.pool = pool
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._cancels: queue.SimpleQueue[_Cancel] = queue.SimpleQueue()
        self._running: dict[str, float] = {}
        self._thread = threading.Thread(target=self._loop, name="stz-dispatcher", daemon=True)
        self.error: str | None = None

    def start(self) -> None:
        self._thread.start()

    def wake(self) -> None:
        """A run was queued: look at the queue now."""
        self._wake.set()

    def cancel(self, run_id: str, timeout: float = 10.0) -> bool:
        """Cancel a queued or running run; True if it was cancelled by this call."""
        req = _Cancel(run_id)
        self._cancels.put(req)
        self._wake.set()
        if not req.done.wait(timeout):
            return False
        return req.result

    def alive(self) -> bool:
        return self._thread.is_alive()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(10.0)
        self.pool.shutdown()

    # --- the loop ------------------------------------------------------------
    def _loop(self) -> None:
        last_look = 0.0
        while not self._stop.is_set():
            try:
                self._do_cancels()
                now = time.monotonic()
                if self.pool.free() > 0 and (self._wake.is_set() or now - last_look >= QUEUE_LOOK_S):
                    self._wake.clear()
                    last_look = now
                    self._fill()
                for event in self.pool.poll(POLL_S):
                    self._handle(*event)
                self._check_timeouts()
            except Exception as exc:  # keep serving; the error shows in /health
                log.exception("dispatcher error")
                self.error = f"{type(exc).__name__}: {exc}"
                time.sleep(0.2)

    def _fill(self) -> None:
        for rec in self.store.next_queued(self.pool.free()):
            out_dir = self.settings.runs_dir / rec.id
            if rec.resumed and is_complete(out_dir):
                # killed after its files were written but before it was recorded
                self.store.claim(rec.id)
                self.store.finish(rec.id, status="succeeded")
                continue
            if not self.store.claim(rec.id):
                continue
            job = job_of(rec, out_dir, self.settings)
            self._running[rec.id] = time.monotonic()
            self.pool.start(job)

    def _handle(self, kind: str, run_id: str, payload: object) -> None:
        if kind in ("done", "failed"):
            self._wake.set()  # a slot is free: look at the queue on this turn
        if kind == "started":
            self.store.mark_started(run_id, float(payload))  # type: ignore[arg-type]
        elif kind == "progress":
            self.store.set_progress(run_id, min(1.0, max(0.0, float(payload))))  # type: ignore[arg-type]
        elif kind == "done":
            info = dict(payload)  # type: ignore[call-overload]
            self._running.pop(run_id, None)
            self.store.finish(
                run_id,
                status="succeeded",
                run_time_s=info.get("run_time_s"),
                diagnostics=info.get("diagnostics"),
                finished_at=info.get("finished_at"),
            )
        elif kind == "failed":
            self._running.pop(run_id, None)
            self.store.finish(run_id, status="failed", error=str(dict(payload).get("error")))  # type: ignore[call-overload]

    def _check_timeouts(self) -> None:
        limit = self.settings.run_timeout_s
        now = time.monotonic()
        for run_id, t0 in list(self._running.items()):
            if now - t0 > limit:
                self.pool.stop(run_id)
                self._running.pop(run_id, None)
                self._wake.set()
                self.store.finish(
                    run_id,
                    status="failed",
                    error=f"timed out: the run was stopped after {limit:g} s (the per-run limit)",
                )

    def _do_cancels(self) -> None:
        while True:
            try:
                req = self._cancels.get_nowait()
            except queue.Empty:
                return
            if req.run_id in self._running:
                self.pool.stop(req.run_id)
                self._running.pop(req.run_id, None)
            req.result = self.store.finish(req.run_id, status="cancelled", error=None)
            req.done.set()
            self._wake.set()
