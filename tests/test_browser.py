"""The built book in a real browser: headless Chromium (Debian's chromium and
chromium-driver) over http on 127.0.0.1. Every page loads without a SEVERE console
message, every <img> decodes (naturalWidth > 0), and MathJax (served by the book
itself) typesets the math."""
import functools
import http.server
import shutil
import tempfile
import threading
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def server(real_book):
    paths, result = real_book
    assert result.index_html.exists()
    handler = functools.partial(_QuietHandler, directory=str(paths.html))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}", result.pages
    httpd.shutdown()
    httpd.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def driver():
    if not (Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists()):
        pytest.fail(f"headless browser checks need {CHROMIUM} and {CHROMEDRIVER} "
                    "(apt-get install chromium chromium-driver; .ci/run does it)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="pvdse-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
                 "--window-size=1280,900"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    drv.set_page_load_timeout(60)
    yield drv
    drv.quit()
    shutil.rmtree(profile, ignore_errors=True)


def _wait_images(drv, timeout=20):
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(drv, timeout).until(lambda d: d.execute_script(
        "return document.readyState === 'complete' && "
        "Array.from(document.images).every(i => i.complete)"))


def test_every_page_loads_cleanly(server, driver):
    base, pages = server
    failures = []
    for name in pages:
        driver.get(f"{base}/{name}.html")
        _wait_images(driver)
        severe = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        if severe:
            failures.append(f"{name}: {severe}")
        broken = driver.execute_script(
            "return Array.from(document.images).filter(i => !(i.naturalWidth > 0))"
            ".map(i => i.getAttribute('src'))")
        if broken:
            failures.append(f"{name}: images that do not decode: {broken}")
        title = driver.title
        if not title or "404" in title:
            failures.append(f"{name}: bad title {title!r}")
    assert not failures, "\n".join(failures)


def test_math_is_typeset_offline(server, driver):
    from selenium.webdriver.support.ui import WebDriverWait

    base, _ = server
    driver.get(f"{base}/intro.html")
    WebDriverWait(driver, 30).until(lambda d: d.execute_script(
        "return !!(window.MathJax && MathJax.startup) && "
        "document.querySelectorAll('mjx-container').length > 0"))
    severe = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not severe, severe


def test_reproduction_page_shows_counts(server, driver):
    base, _ = server
    driver.get(f"{base}/reproduction.html")
    text = driver.find_element("tag name", "main").text
    assert "claims:" in text and "reproduced" in text
    rows = driver.find_elements("css selector", "main table tbody tr")
    from pvdse_helpers.claims import load_ledger

    assert len(rows) == len(load_ledger())
