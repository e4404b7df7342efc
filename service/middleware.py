"""ASGI middleware: a limit on request body size (413) and a Server-Timing header."""

from __future__ import annotations

import hashlib
import json
import time
from collections import OrderedDict


def replay_body(body: bytes, receive):
    """An ASGI ``receive`` that hands the app the already-read ``body`` once,
    then defers to the real ``receive`` (for the disconnect message)."""
    replayed = False

    async def replay():
        nonlocal replayed
        if not replayed:
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay


class BodySizeLimit:
    """Refuse bodies over ``max_bytes`` with 413: at once by Content-Length, and
    for a body sent without one (chunked) by reading it, up to the limit,
    before the app sees it."""

    def __init__(self, app, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS", "DELETE"):
            return await self.app(scope, receive, send)
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    size = int(value)
                except ValueError:
                    size = 0
                if size > self.max_bytes:
                    return await self._refuse(send)
        chunks: list[bytes] = []
        seen = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            body = message.get("body", b"")
            seen += len(body)
            if seen > self.max_bytes:
                return await self._refuse(send)
            chunks.append(body)
            if not message.get("more_body", False):
                break
        whole = b"".join(chunks)
        await self.app(scope, replay_body(whole, receive), send)

    async def _refuse(self, send) -> None:
        body = json.dumps({"detail": f"request body larger than {self.max_bytes} bytes"}).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


class ServerTiming:
    """Add ``Server-Timing: app;dur=MS``: the time the app took to start its answer
    (splits the service's own latency from the network and the client's)."""

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        t0 = time.perf_counter()

        async def timed_send(message):
            if message["type"] == "http.response.start":
                ms = (time.perf_counter() - t0) * 1e3
                message = {
                    **message,
                    "headers": [
                        *message.get("headers", []),
                        (b"server-timing", f"app;dur={ms:.3f}".encode()),
                    ],
                }
            await send(message)

        await self.app(scope, receive, timed_send)


class IdenticalSubmitCache:
    """Answer a POST /runs whose exact body was answered before with a succeeded run.

    Identical bytes validate and resolve to the same parameters, and a succeeded
    run stays succeeded, so such a request gets the same 200 answer without
    being parsed and validated again (the service's hottest repeated request).
    Everything else passes through; a 200 answer of POST /runs is remembered.
    """

    MAX_ENTRIES = 10_000

    def __init__(self, app) -> None:
        self.app = app
        self.bodies: OrderedDict[bytes, str] = OrderedDict()

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] != "POST" or scope["path"] != "/runs":
            return await self.app(scope, receive, send)
        chunks = []
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        digest = hashlib.sha256(body).digest()
        store = scope["app"].state.store
        run_id = self.bodies.get(digest)
        cached = store.public_cache.get(run_id) if run_id is not None else None
        if cached is not None:
            await send(
                {
                    "type": "http.response.start",
                    "status": 200,
                    "headers": [
                        (b"content-type", b"application/json"),
                        (b"content-length", str(len(cached)).encode()),
                        (b"location", f"/runs/{run_id}".encode()),
                        (b"x-run-reused", b"true"),
                    ],
                }
            )
            await send({"type": "http.response.body", "body": cached})
            return
        replay = replay_body(body, receive)

        async def watch(message):
            if message["type"] == "http.response.start" and message["status"] == 200:
                for name, value in message.get("headers", []):
                    if name == b"location":
                        self.bodies[digest] = value.decode().rsplit("/", 1)[1]
                        while len(self.bodies) > self.MAX_ENTRIES:
                            self.bodies.popitem(last=False)
            await send(message)

        await self.app(scope, replay, watch)
