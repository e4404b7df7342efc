"""The app factory: settings in, a FastAPI app out.

On start the app opens the store, recovers from an unclean stop (runs that
were running are requeued or marked interrupted; half-written result
folders are removed), starts the pool and the dispatcher; on stop it ends
them.
"""

from __future__ import annotations

import gc
import json
import logging
import math
import shutil
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from .dispatcher import Dispatcher
from .middleware import BodySizeLimit, IdenticalSubmitCache, ServerTiming
from .pool import DaskPool, LocalPool
from .routes import meta, page, runs, steady
from .routes.page import STATIC
from .runner import is_complete
from .services.errors import InvalidRequestError, QueueFullError, ServiceError
from .services.versions import code_version
from .settings import Settings
from .store import Store

log = logging.getLogger("service")


class DataDirInUseError(RuntimeError):
    """Another service instance holds the data dir."""


def _lock_data_dir(settings: Settings):
    """Hold an exclusive lock on ``DATA_DIR/service.lock`` while the service runs: two
    instances on one data dir would both requeue each other's running runs. The
    kernel drops the lock when the process ends, even by kill -9."""
    import fcntl
    import os

    settings.data_dir.mkdir(parents=True, exist_ok=True)
    f = open(settings.data_dir / "service.lock", "a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        holder = f.read().strip() or "unknown"
        f.close()
        raise DataDirInUseError(
            f"the data dir {settings.data_dir} is in use by another stz serve (pid {holder})"
        ) from None
    f.seek(0)
    f.truncate()
    f.write(f"{os.getpid()}\n")
    f.flush()
    return f


def _recover(settings: Settings, store: Store) -> dict[str, int]:
    runs_dir = settings.runs_dir
    runs_dir.mkdir(parents=True, exist_ok=True)
    for partial in runs_dir.glob(".*.partial"):
        shutil.rmtree(partial, ignore_errors=True)
    finished: dict[str, dict] = {}
    recs, _ = store.list(status="running", limit=10**6)
    for rec in recs:
        folder = runs_dir / rec.id
        if is_complete(folder):
            try:
                summary = json.loads((folder / "summary.json").read_text())
            except (OSError, ValueError):
                continue
            finished[rec.id] = {
                "run_time_s": summary.get("run_time_s"),
                "diagnostics": summary.get("diagnostics"),
            }
    return store.recover(max_attempts=settings.max_attempts, finished=finished)


def _json_safe(value: object) -> object:
    """A JSON-encodable copy: non-finite floats and unknown objects as strings."""
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, str | int | bool) or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return str(value)


def make_pool(settings: Settings):
    """The backend the settings ask for."""
    if settings.scheduler:
        return DaskPool(settings.scheduler, settings.workers, settings.runner)
    return LocalPool(settings.workers, settings.runner)


def create_app(settings: Settings | None = None) -> FastAPI:
    """A service instance on ``settings`` (defaults: ./stz-service-data, one worker per core)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        lock = _lock_data_dir(settings)
        store = Store(settings.database, progress_write_interval_s=settings.progress_write_interval_s)
        counts = _recover(settings, store)
        if any(counts.values()):
            log.warning("recovered after an unclean stop: %s", counts)
        dispatcher = Dispatcher(settings=settings, store=store, pool=make_pool(settings))
        dispatcher.start()
        app.state.store = store
        app.state.dispatcher = dispatcher
        app.state.recovered = counts
        # the objects made at start-up (modules, models, schemas) live as long as the process:
        # moving them out of the collector's reach keeps full collections short
        gc.collect()
        gc.freeze()
        try:
            yield
        finally:
            dispatcher.stop()
            store.close()
            lock.close()

    app = FastAPI(
        title="STZ gouge service",
        version=code_version(),
        summary="Runs of the Kothari-Elbanna STZ model of a sheared granular fault gouge, over HTTP",
        lifespan=lifespan,
    )
    app.state.settings = settings

    @app.exception_handler(ServiceError)
    async def service_error(request: Request, exc: ServiceError) -> JSONResponse:
        headers = {}
        if isinstance(exc, QueueFullError):
            headers["Retry-After"] = str(exc.retry_after_s)
        if isinstance(exc, InvalidRequestError):
            detail = [
                {"type": "value_error", "loc": ["body", *f.split(".")], "msg": str(exc), "input": None}
                for f in exc.fields
            ]
            return JSONResponse({"detail": detail}, status_code=422)
        return JSONResponse({"detail": str(exc)}, status_code=exc.status_code, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        detail = []
        for err in exc.errors():
            item = {k: err[k] for k in ("type", "loc", "msg") if k in err}
            if "input" in err:
                item["input"] = _json_safe(err["input"])
            if "ctx" in err:
                item["ctx"] = {k: _json_safe(v) for k, v in err["ctx"].items()}
            detail.append(item)
        return JSONResponse({"detail": detail}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        headers = dict(exc.headers or {})
        if exc.status_code == 400 and "parsing the body" in str(exc.detail):
            # a body that is not even text (bad UTF-8): answered like any other malformed JSON
            detail = [{"type": "json_invalid", "loc": ["body"], "msg": "the body is not valid UTF-8 JSON"}]
            return JSONResponse({"detail": detail}, status_code=422)
        if exc.status_code == 405:
            # list every method of every route on this path, not just the first route's
            methods: set[str] = set()
            for route in request.app.routes:
                match, _ = route.matches({**request.scope, "method": "\0"})
                if match != Match.NONE and getattr(route, "methods", None):
                    methods |= set(route.methods)
            headers["Allow"] = ", ".join(sorted(methods))
        return JSONResponse({"detail": exc.detail}, status_code=exc.status_code, headers=headers)

    for module in (meta, runs, steady, page):
        app.include_router(module.router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.add_middleware(IdenticalSubmitCache)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(ServerTiming)
    return app
