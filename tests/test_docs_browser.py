"""The built site in a browser: the leaderboard and gallery pages, served over HTTP on 127.0.0.1 and loaded in
headless Debian Chromium (``/usr/bin/chromium``, which ``make test`` installs where it is missing; playwright
drives it and downloads no browser), render their tables and images with no failed request and no JavaScript
error, and a screenshot of each is saved."""

from __future__ import annotations

import functools
import http.server
import shutil
import tempfile
import threading
from pathlib import Path

import pytest
from playwright.sync_api import sync_playwright
from test_docs import build_site

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: Page -> (least number of content tables, least number of images).
PAGES = {"leaderboard/": (2, 4), "gallery/": (1, 9)}


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 - the signature of the base class
        pass


@pytest.fixture(scope="module")
def server():
    """The built site served on a free port of 127.0.0.1; its base URL."""
    site, _ = build_site()
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(QuietHandler, directory=str(site)))
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="module")
def browser():
    assert Path(CHROMIUM).is_file(), f"{CHROMIUM} is missing: `make test` installs Debian's chromium package"
    profile = tempfile.mkdtemp(prefix="uav-docs-chromium-")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True,
                                                                args=FLAGS, viewport={"width": 1400, "height": 900})
        context.set_default_timeout(120_000)  # a loaded shared machine, not a slow page
        yield context
        context.close()
    shutil.rmtree(profile, ignore_errors=True)


@pytest.mark.parametrize("path", PAGES)
def test_page_renders_tables_and_images_without_errors(server, browser, path, tmp_path):
    page = browser.new_page()
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"JavaScript error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url} ({r.failure})"))
    page.on("response", lambda r: problems.append(f"HTTP {r.status}: {r.url}") if r.status >= 400 else None)
    page.goto(server + path, wait_until="load")
    page.wait_for_load_state("networkidle")
    tables, images = PAGES[path]
    shape = page.evaluate("""() => Array.from(document.querySelectorAll('article table'))
        .map(t => [t.rows.length, t.rows[0].cells.length, t.getBoundingClientRect().height])""")
    assert len(shape) >= tables, shape
    assert all(rows >= 2 and cells >= 2 and height > 20 for rows, cells, height in shape), shape
    state = page.evaluate("""() => Array.from(document.querySelectorAll('article img'))
        .map(i => [i.getAttribute('src'), i.complete, i.naturalWidth, i.naturalHeight])""")
    assert len(state) >= images, state
    broken = [src for src, complete, width, height in state if not (complete and width > 0 and height > 0)]
    assert not broken, f"images that did not load: {broken}"
    assert not problems, problems
    shot = tmp_path / f"{path.strip('/')}.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
    page.close()


def test_a_missing_image_is_caught(server, browser, tmp_path):
    """The check fails where it should: a page whose image does not exist shows it as not loaded."""
    page = browser.new_page()
    statuses: list[int] = []
    page.on("response", lambda r: statuses.append(r.status))
    page.goto(server + "leaderboard/", wait_until="load")
    page.set_content(f'<img src="{server}figures/no-such-figure.png">')
    page.wait_for_load_state("networkidle")
    width = page.evaluate("() => document.images[0].naturalWidth")
    assert width == 0 and 404 in statuses
    page.close()
