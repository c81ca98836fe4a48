"""The report renders in headless Chromium: it draws, makes no external or failed request and
logs no console error; a screenshot is written (``build/report-screenshot.png``).

Without Chromium (Debian package ``chromium``) the test skips and says why, except under CI
(``CI=true``), where a missing browser is a failure: the test can never pass by skipping there.
"""

import os
import shutil
from pathlib import Path

import pytest

from verifiedrmpc.report import render_report

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _browser_or_skip():
    if CHROMIUM is None or not _has_playwright():
        why = "no Chromium (Debian package chromium)" if CHROMIUM is None else "no playwright (test extra)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI requires the browser test: {why}")
        pytest.skip(f"browser test skipped: {why}; install it to run this test")


def _has_playwright():
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return False
    return True


def test_report_draws_in_headless_chromium(small_certificate, tmp_path):
    _browser_or_skip()
    from playwright.sync_api import sync_playwright
    page_file = tmp_path / "report.html"
    page_file.write_text(render_report(small_certificate), encoding="utf-8")
    url = page_file.as_uri()
    external, failed, errors = [], [], []
    out = Path(__file__).resolve().parents[2] / "build"
    out.mkdir(exist_ok=True)
    shot = out / "report-screenshot.png"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.on("request", lambda r: None if r.url.startswith(("file:", "data:", "about:")) else external.append(r.url))
        page.on("requestfailed", lambda r: failed.append(r.url))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(url, wait_until="load")
        verdict = page.inner_text("#verdict")
        drawn = page.evaluate("""() => Array.from(document.querySelectorAll('svg')).map(s => {
            const r = s.getBoundingClientRect(); return [r.width, r.height]; })""")
        page.screenshot(path=str(shot), full_page=False)
        browser.close()
    assert external == [] and failed == [] and errors == [], (external, failed, errors)
    assert verdict.startswith("Certified under the ") and "scheme" in verdict, verdict
    assert len(drawn) >= 5 and all(w > 100 and h > 100 for w, h in drawn), drawn
    assert shot.stat().st_size > 20000
    print(f"screenshot: {shot}")
