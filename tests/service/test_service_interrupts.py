"""The service under Ctrl-C and with bodies of no declared type (issue 16):
Ctrl-C of `stz serve` with an event stream open stops it with exit status 130
and one line, no CancelledError traceback in its output; a POST body without a
Content-Type is read as JSON, as docs/service.md says (it was answered 422)."""

from __future__ import annotations

import contextlib
import http.client
import json
import os
import signal
import threading
import time
import urllib.request

import pytest
from service_fixtures import TINY, Server, client


@pytest.mark.parametrize("group", [False, True], ids=["to-the-server", "to-the-process-group"])
def test_ctrl_c_with_an_open_event_stream_prints_no_traceback(tmp_path, group):
    s = Server(tmp_path / "data", "--workers", "1", "--runner", "stub", "--stub-delay", "60").start()
    try:
        rid = s.post("/runs", {"parameters": {"n_cells": 30}})[1]["id"]
        s.wait(rid, ("running",))
        stream = urllib.request.urlopen(f"{s.base}/runs/{rid}/events", timeout=60)

        def read_to_the_end() -> None:
            with contextlib.suppress(OSError, http.client.HTTPException):  # cut off at the stop
                stream.read()

        threading.Thread(target=read_to_the_end, daemon=True).start()
        time.sleep(0.5)
        (os.killpg if group else os.kill)(s.proc.pid, signal.SIGINT)
        code = s.proc.wait(20)
        stream.close()
    finally:
        s.stop()
    log = s.log.read_text()
    assert code == 130, log
    assert "Traceback" not in log and "CancelledError" not in log, log
    assert log.strip().splitlines()[-1] == "stz: interrupted", log


@pytest.mark.parametrize("path", ["/runs", "/steady"])
def test_a_body_without_content_type_is_read_as_json(tmp_path, path):
    body = {"scenario": "r100-frictional-unvibrated", "parameters": TINY} if path == "/runs" else {
        "rates": [1.0, 10.0]}
    with client(tmp_path) as c:
        r = c.post(path, content=json.dumps(body).encode())  # no Content-Type header at all
        assert "content-type" not in r.request.headers
        assert r.status_code in (200, 202), r.text
        bad = c.post(path, content=b"{not json")
        assert bad.status_code == 422 and bad.json()["detail"][0]["type"] == "json_invalid", bad.text
        plain = c.post(path, content=json.dumps(body).encode(), headers={"content-type": "text/plain"})
        assert plain.status_code == 422  # a declared other type stays refused
