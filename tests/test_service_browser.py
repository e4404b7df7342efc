"""The web page in a real headless browser (Debian's chromium driven by
Playwright): load it, submit a small run, wait for its figure, screenshot."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import playwright.sync_api as playwright_api
import pytest
from service_fixtures import server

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
            page.screenshot(path=str(shot), full_page=True)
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
