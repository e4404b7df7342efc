"""The web page in a real headless browser (Debian's chromium driven by
Playwright): load it, submit a small run, wait for its figure, read its
diagnostics and parameters, overlay it with a vibrated run, screenshot; the
form follows the preset and explains every field; older runs are listed page
by page."""

from __future__ import annotations

import csv
import io
import math
import os
import re
import shutil
from pathlib import Path

import playwright.sync_api as playwright_api
import pytest
from service_fixtures import TINY, server

from stz_core.registry import REGISTRY, resolve
from stz_core.scenarios import get as get_scenario

CHROMIUM = os.environ.get("STZ_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
#: Where the screenshot is kept (for people and CI artefacts); default: the test's tmp dir.
SHOT_DIR = os.environ.get("STZ_SCREENSHOT_DIR")

pytestmark = pytest.mark.timeout(180)


def _chromium() -> str:
    """The browser binary; a missing one is a failure (.ci/run installs it), not a skip."""
    path = CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")
    assert path, "Debian's chromium is not installed (apt-get install -y chromium); .ci/run installs it"
    return path


def test_page_submits_a_run_and_shows_its_figures(tmp_path):
    profile = tmp_path / "chromium-profile"
    profile.mkdir()
    shot = Path(SHOT_DIR or tmp_path) / "service-page.png"
    shot.parent.mkdir(parents=True, exist_ok=True)
    with server(tmp_path / "data", "--workers", "1") as s, playwright_api.sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(profile),
            executable_path=_chromium(),
            headless=True,
            args=CHROMIUM_ARGS,  # the fresh profile is passed as user_data_dir
            viewport={"width": 1280, "height": 1400},
        )
        try:
            page = context.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            missing: list[str] = []
            page.on("response", lambda r: missing.append(r.url) if r.status == 404 else None)
            page.goto(s.base + "/", wait_until="load")
            page.wait_for_selector("body[data-ready=true]", timeout=20_000)
            # the form is built from the registry, with its bounds
            n_cells = page.locator("#param-n_cells")
            assert n_cells.get_attribute("min") == "3" and n_cells.get_attribute("max") == "2000"
            assert page.locator("#scenario option").count() == 1 + 21
            page.select_option("#scenario", "r100-frictional-unvibrated")
            assert page.locator("#param-strain_rate").get_attribute("placeholder") == "100"
            n_cells.fill("30")
            page.fill("#param-strain_end", "0.5")
            page.click("#submit-button")
            page.wait_for_selector("#current:not([hidden])", timeout=10_000)
            img = page.wait_for_selector("img.figure-stress-strain", timeout=60_000)
            page.wait_for_function(
                "() => { const i = document.querySelector('img.figure-stress-strain');"
                " return i && i.complete && i.naturalWidth > 100; }",
                timeout=30_000,
            )
            page.wait_for_function(
                "() => document.querySelectorAll('#figures img').length === 3 && "
                "[...document.querySelectorAll('#figures img')]"
                ".every(i => i.complete && i.naturalWidth > 100)",
                timeout=30_000,
            )
            assert page.inner_text("#run-status") == "succeeded"
            assert "timeseries.csv" in page.inner_text("#downloads")
            assert img.get_attribute("src").endswith("/figures/stress-strain.png")
            page.wait_for_function("() => document.querySelectorAll('#runs-body tr').length >= 1")
            assert "r100-frictional-unvibrated" in page.inner_text("#runs-body")
            unvibrated = page.inner_text("#run-id")
            _assert_run_details(page, s, unvibrated)
            row = page.inner_text(f"#runs-body tr[data-run='{unvibrated}']")
            assert "table1 (default)" in row and "strain_end=0.5" in row and "n_cells=30" in row
            # compare it with the same run under vibration, picked from the list
            status, rec, _ = s.post("/runs", {"scenario": "r100-frictional-vibrated", "parameters": TINY})
            assert status == 202
            vibrated = s.wait(rec["id"], timeout=60)["id"]
            page.click("#refresh")
            page.wait_for_selector(f"#runs-body tr[data-run='{vibrated}'] input.compare-pick:not([disabled])")
            page.check(f"#runs-body tr[data-run='{unvibrated}'] input.compare-pick")
            page.check(f"#runs-body tr[data-run='{vibrated}'] input.compare-pick")
            page.wait_for_selector("body[data-compared='2']", timeout=20_000)
            assert page.inner_text("#run-id") == unvibrated  # ticking a box does not open the run
            legend = page.inner_text("#compare-legend")
            assert "r100-frictional-unvibrated" in legend and "r100-frictional-vibrated" in legend
            series = {rid: _csv(s, rid) for rid in (unvibrated, vibrated)}
            for svg, column, scale in (
                ("compare-stress", "shear_stress", 1e-6),
                ("compare-localization", "localization_fraction", 1.0),
            ):
                curves = _plotted(page, svg)
                assert set(curves) == {unvibrated, vibrated}, svg
                for rid, points in curves.items():
                    _assert_plots(points, series[rid], column, scale, f"{svg} {rid}")
            # the two runs differ (vibration lowers the stress): not one curve drawn twice
            assert series[unvibrated]["shear_stress"] != series[vibrated]["shear_stress"]
            page.screenshot(path=str(shot), full_page=True)
            page.uncheck(f"#runs-body tr[data-run='{unvibrated}'] input.compare-pick")
            page.wait_for_selector("body[data-compared='1']")
            assert set(_plotted(page, "compare-stress")) == {vibrated}
            # a refused request is shown, with the field named
            n_cells.fill("")
            page.fill("#param-strain_end", "")
            page.fill("#param-A", "0.001")
            page.fill("#param-B", "1")
            page.click("#submit-button")
            page.wait_for_function(
                "() => document.querySelector('#submit-message').textContent.includes('422')"
            )
            assert "parameters.A" in page.inner_text("#submit-message")
            assert not errors, errors
            assert not missing, missing  # no request of the page ended in 404
            # the page declares its icon, so browsers do not ask for /favicon.ico (and get a 404)
            icon = page.evaluate(
                """async () => { const link = document.querySelector("link[rel~='icon']");
                     if (!link) return null;
                     const r = await fetch(link.href);
                     return [r.status, r.headers.get('content-type'), (await r.text()).length]; }""")
            assert icon is not None, "no <link rel=icon>: browsers would request /favicon.ico"
            assert icon[0] == 200 and icon[1].startswith("image/svg+xml") and icon[2] > 50, icon
        finally:
            context.close()
    assert shot.stat().st_size > 20_000


def _js4(value: float) -> str:
    """A number as the page prints measured values: 4 significant digits, JavaScript's String()."""
    text = repr(float(f"{value:.4g}"))
    return text[:-2] if text.endswith(".0") else text


def _assert_run_details(page, s, run_id: str) -> None:
    """The run view shows the record's diagnostics and every parameter that differs from table1."""
    status, rec = s.get(f"/runs/{run_id}")
    assert status == 200
    d = rec["diagnostics"]
    facts = {r["key"]: r["text"] for r in page.evaluate(
        "() => [...document.querySelectorAll('#run-diagnostics tr')]"
        ".map(t => ({key: t.dataset.key, text: t.querySelector('td').textContent}))")}
    assert facts["peak_stress"] == f"{_js4(d['peak_stress'] / 1e6)} MPa at strain {_js4(d['strain_at_peak'])}"
    assert facts["steady_stress"] == f"{_js4(d['steady_stress'] / 1e6)} MPa"
    assert facts["stick_slip_events"] == str(d["stick_slip_events"])
    assert facts["final_localization_fraction"].startswith(_js4(d["final_localization_fraction"]))
    assert "uniform flow: 0.1" in facts["final_localization_fraction"]
    if d["stick_slip_events"]:
        assert facts["mean_event_size"].startswith(f"{_js4(d['mean_event_size'] / 1e6)} MPa")
        assert facts["recurrence_strain"] == f"{_js4(d['recurrence_strain'])} in strain"
    table1 = resolve("table1")
    want = {k for k, v in rec["parameters"].items() if v != table1[k]}
    shown = page.evaluate("() => [...document.querySelectorAll('#run-parameters tbody tr')]"
                          ".map(t => [...t.children].map(c => c.textContent))")
    assert {r[0] for r in shown} == want and {"n_cells", "strain_end", "rho"} <= want
    for name, value, ref, _unit in shown:
        assert float(value) == pytest.approx(rec["parameters"][name], rel=1e-6)
        assert float(ref) == pytest.approx(table1[name], rel=1e-6)


def _launch(pw, tmp_path: Path, viewport: dict[str, int] | None = None):
    profile = tmp_path / "chromium-profile"
    profile.mkdir(exist_ok=True)
    return pw.chromium.launch_persistent_context(
        str(profile), executable_path=_chromium(), headless=True, args=CHROMIUM_ARGS,
        viewport=viewport or {"width": 1280, "height": 1400},
    )


def test_form_follows_the_preset_and_explains_every_field(tmp_path):
    scenario = "r100-frictional-unvibrated"
    with server(tmp_path / "data", "--workers", "1") as s, playwright_api.sync_playwright() as pw:
        context = _launch(pw, tmp_path)
        try:
            page = context.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(s.base + "/", wait_until="load")
            page.wait_for_selector("body[data-ready=true]", timeout=20_000)
            # every field shows its unit, description and range beside it, not only in a tooltip
            for p in REGISTRY.values():
                help_text = page.inner_text(f"#help-{p.name}")
                assert p.description in help_text and p.range_text() in help_text, p.name
                name_text = page.inner_text(f"#param-{p.name} >> xpath=.. >> .field-name")
                if p.unit and p.unit != "1":
                    assert f"in {p.unit}" in name_text, p.name
            assert page.is_visible("#help-eps_z") or page.is_visible("#help-D0")
            for preset in ("calibrated", "table1", "calibrated"):
                page.select_option("#scenario", scenario)
                page.select_option("#preset", preset)
                want = resolve(preset, base=get_scenario(scenario).settings)
                for p in REGISTRY.values():
                    field = page.locator(f"#param-{p.name}")
                    if p.kind == "choice":
                        first = page.inner_text(f"#param-{p.name} option >> nth=0")
                        assert first == f"(keep: {want[p.name]})"
                    else:
                        shown = float(field.get_attribute("placeholder"))
                        assert shown == pytest.approx(want[p.name], rel=1e-6, abs=0.0), (preset, p.name)
                assert preset in page.inner_text("#preset-description")
            # and what the server resolves for that selection is what the placeholders said
            page.fill("#param-n_cells", "30")
            page.fill("#param-strain_end", "0.2")
            page.click("#submit-button")
            page.wait_for_function(
                "() => document.querySelector('#submit-message').textContent === 'submitted'")
            run_id = page.inner_text("#run-id")
            rec = s.get(f"/runs/{run_id}")[1]
            assert rec["preset"] == "calibrated"
            for p in REGISTRY.values():
                if p.name in ("n_cells", "strain_end") or p.kind == "choice":
                    continue
                shown = float(page.locator(f"#param-{p.name}").get_attribute("placeholder"))
                assert shown == pytest.approx(rec["parameters"][p.name], rel=1e-6), p.name
            # a value the form refuses replaces the old "submitted" message
            page.fill("#param-n_cells", "2")
            page.click("#submit-button")
            page.wait_for_function(
                "() => document.querySelector('#submit-message').textContent.includes('refused by the form')")
            message = page.inner_text("#submit-message")
            assert "n_cells" in message and "submitted" not in message
            assert not errors, errors
        finally:
            context.close()


def test_older_runs_are_listed_page_by_page(tmp_path):
    with server(tmp_path / "data", "--workers", "1") as s, playwright_api.sync_playwright() as pw:
        ids = []
        for k in range(5):  # distinct requests (an identical one returns the existing run)
            status, rec, _ = s.post("/runs", {"parameters": {"n_cells": 10, "strain_end": 0.05 * (k + 1)}})
            assert status == 202
            ids.append(rec["id"])
        for run_id in ids:
            s.wait(run_id, timeout=60)
        newest_first = [r["id"] for r in s.get("/runs?limit=100")[1]["items"]]
        assert sorted(newest_first) == sorted(ids)
        context = _launch(pw, tmp_path)
        try:
            page = context.new_page()
            page.goto(s.base + "/?page_size=2", wait_until="load")
            page.wait_for_selector("body[data-ready=true]", timeout=20_000)
            for shown in (2, 4, 5):
                page.wait_for_selector(f"body[data-runs-shown='{shown}']", timeout=10_000)
                rows = page.evaluate(
                    "() => [...document.querySelectorAll('#runs-body tr')].map(t => t.dataset.run)")
                assert rows == newest_first[:shown]
                assert page.inner_text("#runs-count") == f"{shown} of 5 runs shown"
                if shown < 5:
                    assert page.is_visible("#load-more")
                    page.click("#load-more")
            assert not page.is_visible("#load-more")
            # the oldest run, reachable only after paging, opens like any other
            page.click(f"#runs-body tr[data-run='{newest_first[-1]}'] td >> nth=2")
            page.wait_for_function(
                f"() => document.querySelector('#run-id').textContent === '{newest_first[-1]}'")
        finally:
            context.close()


def _csv(s, run_id: str) -> dict[str, list[float]]:
    """A run's time series, fetched by the test itself."""
    status, body = s.get(f"/runs/{run_id}/timeseries.csv")
    assert status == 200
    rows = list(csv.DictReader(io.StringIO(body.decode())))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def _plotted(page, svg_id: str) -> dict[str, list[tuple[float, float]]]:
    """The curves of one comparison chart, turned back from pixels into data by the chart's
    own axis range and plot box."""
    got = page.evaluate(
        """(id) => { const svg = document.getElementById(id);
             return { box: {...svg.dataset},
                      curves: [...svg.querySelectorAll('path.curve')]
                        .map(p => [p.dataset.run, p.getAttribute('d')]) }; }""",
        svg_id,
    )
    b = {k: float(v) for k, v in got["box"].items()}
    out = {}
    for run_id, d in got["curves"]:
        pixels = [tuple(map(float, m)) for m in re.findall(r"[ML]([-\d.]+) ([-\d.]+)", d)]
        out[run_id] = [
            (
                b["xmin"] + (x - b["left"]) / b["width"] * (b["xmax"] - b["xmin"]),
                b["ymin"] + (b["top"] + b["height"] - y) / b["height"] * (b["ymax"] - b["ymin"]),
            )
            for x, y in pixels
        ]
    return out


def _assert_plots(points, series, column: str, scale: float, what: str) -> None:
    """Every finite row of the CSV is one point of the curve, where the CSV puts it."""
    want = [
        (x, y * scale)
        for x, y in zip(series["strain"], series[column], strict=True)
        if math.isfinite(x) and math.isfinite(y)
    ]
    assert len(points) == len(want) > 10, what
    xs = [x for x, _ in want]
    ys = [y for _, y in want]
    tol_x = 1e-3 * (max(xs) - min(xs))
    tol_y = 1e-3 * (max(ys) - min(0.0, min(ys))) + 1e-12
    for (px, py), (x, y) in zip(points, want, strict=True):
        assert abs(px - x) <= tol_x and abs(py - y) <= tol_y, (what, (px, py), (x, y))
