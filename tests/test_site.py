"""The results site in a real browser (headless Chromium through Playwright): no console errors, the
tables hold the Markdown report's numbers, the viewer loads a track, steps through it and marks its
failure at the logged time, the gallery links failed tracks, and screenshots are not blank."""

from __future__ import annotations

import gzip
import io
import json
import shutil

import numpy as np
import pytest

from larl.evaluate import main as evaluate
from larl.report import build

BROWSER = shutil.which("chromium")
SHORT = ["--scenario", "lane-3-density-3.0", "--tracks", "2", "--duration", "3"]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    if BROWSER is None:
        pytest.fail("no Chromium for the site's browser tests: install it with `apt-get install -y chromium` "
                    "(`make setup` does)")
    root = tmp_path_factory.mktemp("site")
    runs = root / "runs"
    for sim, decider in (("sumo", "keep"), ("highway", "keep"), ("sumo", "rule")):
        evaluate(["--sim", sim, "--decider", decider, *SHORT, "--out", str(runs / f"{sim}__{decider}")])
    build(runs, root / "report", readme=None, shortened=True)
    return root


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=BROWSER, args=["--no-sandbox"])
        yield chromium
        chromium.close()


def open_page(browser, path, fragment: str = ""):
    page = browser.new_page(viewport={"width": 1280, "height": 1000})
    errors = []
    page.on("console", lambda message: errors.append(message.text) if message.type == "error" else None)
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(path.as_uri() + fragment)
    return page, errors


def not_blank(png: bytes) -> bool:
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    return len(np.unique(pixels, axis=0)) > 20 and pixels.std() > 10


def markdown_rows(path) -> list[list[str]]:
    lines = [line for line in path.read_text().splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines[2:]]


def test_the_tables_hold_the_reports_numbers_and_sort(site, browser):
    page, errors = open_page(browser, site / "report" / "site" / "index.html")
    report = site / "report"
    for name in ("cross_sim", "table2_sumo", "taxonomy_highway"):
        rows = page.eval_on_selector_all(f"#table-{name} tbody tr",
                                         "rows => rows.map(r => Array.from(r.cells).map(c => c.textContent.trim()))")
        assert rows == markdown_rows(report / f"{name}.md")
    assert page.locator("img").count() >= 4 and page.locator("code", has_text="make report").count() >= 1
    header = page.locator("#table-cross_sim thead th").nth(1)
    header.click()
    assert header.get_attribute("aria-sort") == "ascending"
    assert not_blank(page.screenshot()) and errors == []


def test_the_viewer_replays_a_failed_track_beside_the_other_simulator(site, browser):
    track = json.load(gzip.open(site / "runs" / "sumo__keep" / "tracks" / "lane-3-density-3.0" / "000.json.gz"))
    assert not track["metrics"]["success"]  # a spawn conflict in SUMO: the test's failed track
    key = "sumo-Lane_keep_MPC-lane-3-density-3.0-000"
    page, errors = open_page(browser, site / "report" / "site" / "viewer.html", f"#{key}")
    page.wait_for_selector(f"body[data-loaded='{key}']")
    marker = page.locator("#failure-marker")
    assert float(marker.get_attribute("data-time")) == pytest.approx(
        track["steps"]["time"][track["metrics"]["failure_step"]])
    assert marker.is_visible() and track["metrics"]["failure_class"] in marker.text_content()
    assert page.evaluate(f"LARL.load('{key}').then(t => t.plan[0].length)") == 5  # every other point of the horizon
    for _ in range(3):
        page.click("#step")
    assert page.locator("#clock").get_attribute("data-frame") == "3"
    page.fill("#time", "0")  # the slider moves the replay back
    page.dispatch_event("#time", "input")
    assert page.locator("#clock").get_attribute("data-frame") == "0"
    assert "highway" in page.locator("#other-sim-caption").text_content()  # the same seed in highway-env
    page.select_option("#pick-other-method", "Rule (gap acceptance) + MPC")
    page.wait_for_function("document.getElementById('other-method-caption').textContent.includes('Rule')")
    page.click("#play")
    page.wait_for_function("Number(document.getElementById('clock').dataset.frame) > 2")
    assert not_blank(page.locator("#main").screenshot()) and page.locator(".uplot").count() == 1
    assert errors == []


def test_the_gallery_links_each_failed_track_to_the_viewer(site, browser):
    page, errors = open_page(browser, site / "report" / "site" / "gallery.html")
    link = page.locator("a.thumb").first
    link.wait_for()
    assert link.get_attribute("href").startswith("viewer.html#sumo-")
    page.wait_for_timeout(300)  # thumbnails draw once their track has loaded
    assert not_blank(page.screenshot()) and errors == []
