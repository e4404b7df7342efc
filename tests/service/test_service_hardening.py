"""Bad input to the service, each reproduction a test: malformed text in JSON,
deep nesting, the page's folder, the identical-request cache and Content-Type,
progress of stopped runs, the steady-state cache bound, the Host check."""

from __future__ import annotations

import json
import os
import re
import threading
import time
from pathlib import Path

import pytest
from service_fixtures import TINY, client, raw_request, server, wait_for
from stz_service.settings import Settings

from stz_core import results

JSON = {"content-type": "application/json"}
KEY = re.compile(r"^[0-9a-f]{24}$")


# --- malformed text ------------------------------------------------------------
@pytest.mark.parametrize(
    ("path", "body", "loc"),
    [
        ("/runs", rb'{"scenario": "\ud800"}', ["body", "scenario"]),
        ("/runs", rb'{"preset": "a\udfffb"}', ["body", "preset"]),
        ("/runs", rb'{"parameters": {"diffusion_form": "\ud83d"}}', ["body", "parameters", "diffusion_form"]),
        ("/runs", rb'{"\ud800": 1}', ["body"]),
        ("/steady", rb'{"cases": ["\udc00"]}', ["body", "cases", 0]),
    ],
)
def test_a_lone_surrogate_is_422_naming_the_field(api, path, body, loc):
    # JSON may escape a lone UTF-16 surrogate, which UTF-8 cannot encode: the answer must still be
    # written (it was a 500: the error message echoed the text back)
    r = api.post(path, content=body, headers=JSON)
    assert r.status_code == 422, r.text
    errors = r.json()["detail"]
    assert any(e["loc"][: len(loc)] == loc for e in errors), errors
    assert "\\u" in r.text  # the surrogate is shown as its escape, readable


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    with client(tmp_path_factory.mktemp("hardening"), stub_delay_s=0.0, workers=1) as c:
        yield c


def _nested(depth: int) -> bytes:
    return b'{"parameters": {"n_cells": ' + b"[" * depth + b"]" * depth + b"}}"


@pytest.mark.parametrize("depth", [40, 500, 990, 30_000])
def test_deeply_nested_json_is_422_saying_so(api, depth):
    # 500 levels was a 500 (recursion in the error handler), 990 and more was called "not valid UTF-8"
    r = api.post("/runs", content=_nested(depth), headers=JSON)
    assert r.status_code == 422, r.text[:300]
    (err,) = r.json()["detail"]
    assert err["type"] == "json_too_deep" and err["loc"] == ["body"]
    assert f"{depth + 2} levels deep" in err["msg"] and "at most 32" in err["msg"]


def test_nesting_within_the_limit_and_brackets_in_strings_are_ordinary_errors(api):
    r = api.post("/runs", content=_nested(25), headers=JSON)
    assert r.status_code == 422 and r.json()["detail"][0]["type"] == "int_type"
    text = b'{"scenario": "' + b"[{" * 5000 + b'"}'  # brackets inside a string are not nesting
    r = api.post("/runs", content=text, headers=JSON)
    assert r.status_code == 422 and r.json()["detail"][0]["type"] == "literal_error"
    r = api.post("/runs", content=b'{"scenario": "\xff"}', headers=JSON)
    assert r.status_code == 422 and r.json()["detail"][0]["msg"] == "the body is not valid UTF-8 JSON"


def test_json_depth_counts_brackets_outside_strings():
    from stz_service.middleware import json_depth

    assert json_depth(b"{}") == 1
    assert json_depth(b'{"a": [1, {"b": []}]}') == 4
    assert json_depth(b'{"a": "[[[[\\"[[[["}') == 1
    assert json_depth(b"[" * 100) == 100  # unclosed: still counted
    assert json_depth(b'"just a string"') == 0


# --- the page's folder -------------------------------------------------------------
def test_only_the_page_files_are_served(api):
    for name in ("app.js", "style.css", "index.html"):
        assert api.get(f"/static/{name}").status_code == 200
    for path in ("/static/__init__.py", "/static/__pycache__/__init__.cpython-311.pyc", "/static/nothing.js"):
        r = api.get(path)
        assert r.status_code == 404, path
        assert "detail" in r.json()


# --- identical requests and Content-Type ---------------------------------------------------
def test_an_identical_body_as_text_plain_is_not_answered_from_the_cache(api):
    body = json.dumps({"parameters": {**TINY, "n_cells": 44}}).encode()
    fresh = api.post("/runs", content=body, headers={"content-type": "text/plain"})
    assert fresh.status_code == 422
    first = api.post("/runs", content=body, headers=JSON)
    wait_for(api, first.json()["id"])
    again = api.post("/runs", content=body, headers=JSON)
    cached = api.post("/runs", content=body, headers=JSON)
    assert again.status_code == cached.status_code == 200
    # the same bytes as text/plain were answered 200 from the cache, unlike a fresh text/plain request
    plain = api.post("/runs", content=body, headers={"content-type": "text/plain"})
    assert plain.status_code == 422 and plain.json() == fresh.json()
    # JSON with parameters is still JSON
    charset = api.post("/runs", content=body, headers={"content-type": "application/json; charset=utf-8"})
    assert charset.status_code == 200 and charset.json()["id"] == first.json()["id"]


# --- progress never goes back -------------------------------------------------------------
@pytest.mark.parametrize("stop", ["cancel", "timeout"])
def test_a_stopped_run_keeps_the_progress_it_showed(tmp_path, stop):
    # progress is written to the database only now and then; a stopped run used to fall back to
    # the last written value, behind what the API had already shown
    extra = {"run_timeout_s": 4.0} if stop == "timeout" else {}
    with client(tmp_path, stub_delay_s=20.0, progress_write_interval_s=1e6, **extra) as c:
        rid = c.post("/runs", json={"parameters": TINY}).json()["id"]
        shown = 0.0
        deadline = time.monotonic() + 20
        while shown < 0.01 and time.monotonic() < deadline:
            rec = c.get(f"/runs/{rid}").json()
            assert rec["progress"] >= shown
            shown = rec["progress"]
            time.sleep(0.05)
        assert shown >= 0.01  # a few progress messages (the stub sends one per 0.05 s)
        if stop == "cancel":
            r = c.delete(f"/runs/{rid}")
            assert r.status_code == 200 and r.json()["progress"] >= shown
        end = wait_for(c, rid, timeout=20)
        assert end["status"] == ("cancelled" if stop == "cancel" else "failed")
        assert end["progress"] >= shown


# --- the steady-state cache is bounded -----------------------------------------------------
def _steady(c, rate: float):
    r = c.post("/steady", json={"rates": [rate], "cases": ["frictional-unvibrated"]})
    assert r.status_code == 200, r.text
    return r.json()


def _keys(root) -> set[str]:
    return {p.name for p in root.iterdir() if KEY.match(p.name)} if root.exists() else set()


@pytest.fixture
def fake_steady(monkeypatch):
    """Stand-ins for the steady-state maths and figure: these tests are about the cache."""
    from stz_core.steady import SteadyState

    def curves(params, rates, cases):
        return [SteadyState(case, float(r), 0.2, 0.1) for case in cases for r in rates]

    def figure(path, rows, title=""):
        for p in [path] if isinstance(path, Path) else path:  # one file or one per format
            p.write_bytes(b"\x89PNG fake " + title.encode())

    monkeypatch.setattr("stz_service.services.steady.steady_curves", curves)
    monkeypatch.setattr("stz_core.plotting.steady_figure", figure)


def test_the_steady_cache_keeps_the_least_recently_used_out(tmp_path, fake_steady):
    with client(tmp_path, steady_cache_entries=3) as c:
        root = tmp_path / "data" / "steady"
        made = [_steady(c, float(r)) for r in (1, 2, 3, 4)]
        assert _keys(root) == {m["key"] for m in made[1:]}  # at most 3: the oldest went
        assert c.get(made[0]["figures"]["png"]).status_code == 404
        # using an entry (its figure or the same request) makes it recent again
        time.sleep(0.02)
        assert c.get(made[1]["figures"]["png"]).status_code == 200
        newer = _steady(c, 5.0)
        assert _keys(root) == {made[1]["key"], made[3]["key"], newer["key"]}
        # an evicted request is computed again, with the same answer
        assert _steady(c, 1.0) == made[0]
        assert len(_keys(root)) == 3


def test_the_steady_cache_is_bounded_in_bytes(tmp_path):
    with client(tmp_path, steady_cache_bytes=1) as c:
        root = tmp_path / "data" / "steady"
        first = _steady(c, 1.0)
        assert _keys(root) == {first["key"]}  # the one just made stays, even over the bound
        second = _steady(c, 2.0)
        assert _keys(root) == {second["key"]}
        assert c.get(second["figures"]["svg"]).status_code == 200


def test_concurrent_steady_requests_stay_within_the_bound(tmp_path, fake_steady):
    with client(tmp_path, steady_cache_entries=2, workers=1) as c:
        root = tmp_path / "data" / "steady"
        statuses: list[int] = []
        lock = threading.Lock()

        def worker(k: int) -> None:
            for i in range(4):
                rate = 1.0 + k + 10 * i  # distinct requests
                r = c.post("/steady", json={"rates": [rate], "cases": ["frictional-unvibrated"]})
                got = [r.status_code]
                if r.status_code == 200:
                    got.append(c.get(r.json()["figures"]["png"]).status_code)
                with lock:
                    statuses.extend(got)

        threads = [threading.Thread(target=worker, args=(k,)) for k in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        assert all(s in (200, 404) for s in statuses), statuses
        assert statuses.count(200) >= 24  # every POST answered
        assert len(_keys(root)) <= 2


def _entry(root, key: str, size: int, used_at: float) -> None:
    folder = root / key
    folder.mkdir(parents=True)
    (folder / results.STEADY_TABLE).write_bytes(b"x" * size)
    os.utime(folder, (used_at, used_at))


def test_prune_removes_oldest_first_by_count_and_bytes(tmp_path):
    from stz_service.services import steady_cache

    keys = [f"{i:024x}" for i in range(5)]
    for i, k in enumerate(keys):
        _entry(tmp_path, k, 100, 1000.0 + i)
    (tmp_path / ".tmp-in-progress").mkdir()  # not a key: never touched
    (tmp_path / ("f" * 24)).mkdir()  # no table: incomplete, never touched
    assert steady_cache.prune(tmp_path, max_entries=3, max_bytes=10**6) == keys[:2]
    assert steady_cache.prune(tmp_path, max_entries=3, max_bytes=150, keep=keys[3]) == [keys[2], keys[4]]
    assert {p.name for p in tmp_path.iterdir()} == {keys[3], ".tmp-in-progress", "f" * 24}


# --- allowed hosts --------------------------------------------------------------------------
def test_allowed_hosts_refuse_other_host_headers(tmp_path):
    with client(tmp_path, allowed_hosts=("localhost", "127.0.0.1", "::1", "*.example.org")) as c:
        for host in (
            "localhost",
            "localhost:8000",
            "LocalHost.",
            "127.0.0.1:1",
            "[::1]:8000",
            "a.example.org",
        ):
            assert c.get("/health", headers={"host": host}).status_code == 200, host
        for host in ("testserver", "evil.example", "example.org", "localhost.evil.example", "127.0.0.2"):
            r = c.get("/health", headers={"host": host})
            assert r.status_code == 400 and "is not allowed" in r.json()["detail"], host
            assert "localhost" not in r.text.replace(host, "")  # the allowed names are not disclosed
        # refused before anything else: a POST with a good body
        r = c.post("/runs", json={"parameters": TINY}, headers={"host": "evil.example"})
        assert r.status_code == 400
    with client(tmp_path) as c:  # without the setting any Host is answered
        assert c.get("/health", headers={"host": "anything.example"}).status_code == 200


@pytest.mark.parametrize("host", ["", "bad host", "a/b", "*", "-x.org", "x" * 300])
def test_bad_allowed_hosts_are_refused(tmp_path, host):
    from stz_service.settings import SettingsError

    with pytest.raises(SettingsError, match="allowed_hosts"):
        Settings(data_dir=tmp_path, allowed_hosts=(host,))


def test_a_real_server_checks_the_host_header(tmp_path):
    args = (
        "--workers",
        "1",
        "--runner",
        "stub",
        "--allowed-host",
        "127.0.0.1",
        "--allowed-host",
        "localhost",
    )
    with server(tmp_path / "data", *args) as s:
        assert s.get("/health")[0] == 200  # urllib sends Host: 127.0.0.1:PORT
        assert raw_request(s.port, "GET", "/health", headers={"Host": f"localhost:{s.port}"})[0] == 200
        status, body = raw_request(s.port, "GET", "/health", headers={"Host": "rebound.example"})
        assert status == 400 and b"rebound.example" in body
        assert raw_request(s.port, "GET", "/", headers={})[0] == 400  # no Host at all


# --- all of it at once -------------------------------------------------------------------------
#: Clients at once, and requests each, of the concurrent test.
ABUSE_CLIENTS, ABUSE_REQUESTS_PER_CLIENT = 8, 60


def test_concurrent_good_and_bad_requests_get_their_status_and_never_5xx(tmp_path):
    """Many clients at once, each sending every kind of request in turn, against a real
    ``stz serve``: each kind gets its documented status, no answer is a 5xx and the log
    has no traceback."""
    from collections import Counter

    n_threads, per_thread = ABUSE_CLIENTS, ABUSE_REQUESTS_PER_CLIENT
    args = ("--workers", "1", "--runner", "stub", "--stub-delay", "0.02", "--max-queue", "10000")
    args += ("--allowed-host", "127.0.0.1")
    with server(tmp_path / "data", *args) as s:
        done = s.post("/runs", {"parameters": TINY})[1]
        s.wait(done["id"], ("succeeded",))
        good = json.dumps({"parameters": TINY}).encode()
        host = {"Host": f"127.0.0.1:{s.port}"}
        js = {**host, "Content-Type": "application/json"}
        kinds = {
            "health": ("GET", "/health", b"", host, 200),
            "poll": ("GET", f"/runs/{done['id']}", b"", host, 200),
            "identical": ("POST", "/runs", good, js, 200),
            "identical as text/plain": ("POST", "/runs", good, {**host, "Content-Type": "text/plain"}, 422),
            "lone surrogate": ("POST", "/runs", rb'{"scenario": "\ud800"}', js, 422),
            "deep nesting": ("POST", "/runs", _nested(5000), js, 422),
            "malformed JSON": ("POST", "/runs", b'{"parameters": ', js, 422),
            "bad UTF-8": ("POST", "/runs", b'{"scenario": "\xff"}', js, 422),
            "NaN": ("POST", "/runs", b'{"parameters": {"rho": NaN}}', js, 422),
            "too large": ("POST", "/runs", b'{"pad": "' + b"x" * 70_000 + b'"}', js, 413),
            "package file": ("GET", "/static/__init__.py", b"", host, 404),
            "wrong host": ("GET", "/health", b"", {"Host": "rebound.example"}, 400),
            "cancel ended": ("DELETE", f"/runs/{done['id']}", b"", host, 409),
            "new run": ("POST", "/runs", None, js, 202),
        }
        names = list(kinds)
        seen: Counter = Counter()
        wrong: list[str] = []
        lock = threading.Lock()

        def client_thread(k: int) -> None:
            for i in range(per_thread):
                name = names[(k + i) % len(names)]
                method, path, body, headers, want = kinds[name]
                if body is None:  # a distinct new run
                    strain_end = 0.5 + 1e-4 * (k * per_thread + i)
                    body = json.dumps({"parameters": {**TINY, "strain_end": strain_end}}).encode()
                status, _ = raw_request(s.port, method, path, body, headers)
                with lock:
                    seen[status] += 1
                    if status != want:
                        wrong.append(f"{name}: {status} (want {want})")

        threads = [threading.Thread(target=client_thread, args=(k,)) for k in range(n_threads)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        assert s.get("/health")[1]["status"] == "ok"
    total = sum(seen.values())
    print(f"\n{total} requests from {n_threads} clients at once: {dict(sorted(seen.items()))}")
    assert total == n_threads * per_thread
    assert not wrong, wrong
    assert not [c for c in seen if c >= 500]
    assert "Traceback" not in s.log.read_text()
