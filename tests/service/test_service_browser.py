"""The web page in a real headless browser (Debian's chromium driven by
Playwright): load it, submit a small run, wait for its figure, overlay it with
a vibrated run, screenshot."""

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
        finally:
            context.close()
    assert shot.stat().st_size > 20_000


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
