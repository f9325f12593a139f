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

from conftest import require_system_packages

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
    require_system_packages([p for p in (CHROMIUM, CHROMEDRIVER) if not Path(p).exists()],
                            "chromium chromium-driver")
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
    base, pages = server
    driver.get(f"{base}/reproduction.html")
    _wait_images(driver)
    text = driver.find_element("tag name", "main").text
    assert "claims:" in text and "reproduced" in text
    from pvdse_helpers.paper import load_ledger

    ledger = load_ledger()
    # one table per chapter (in the chapter sections), one row per claim
    rows = driver.find_elements("css selector", "main section section table tbody tr")
    # claim rows carry their status; the extension section's own summary rows do not
    claim_rows = [r for r in rows if r.find_elements("css selector", "span[class^=claim-]")]
    assert len(claim_rows) == len(ledger)
    # every chapter section links to its chapter's page
    chapters = {c["notebook"] for c in ledger} & set(pages)
    links = {a.get_attribute("href").rsplit("/", 1)[-1].split("#")[0]
             for a in driver.find_elements("css selector", "main section section a")}
    assert {f"{n}.html" for n in chapters} <= links
    # long notes wrap inside the page: no table is wider than the article
    overflow = driver.execute_script(
        "const art = document.querySelector('article');"
        "return Array.from(art.querySelectorAll('table'))"
        ".filter(t => t.getBoundingClientRect().right > art.getBoundingClientRect().right + 1)"
        ".length")
    assert overflow == 0


def test_pages_show_no_debris_and_nav_math_renders(server, driver):
    """No progress bars or raw TeX in what a reader sees; the navigation's math (the
    sparsity chapter's title) is typeset on every page, not only on pages with math."""
    from selenium.webdriver.support.ui import WebDriverWait

    base, pages = server
    problems = []
    for name in pages:
        driver.get(f"{base}/{name}.html")
        WebDriverWait(driver, 30).until(lambda d: d.execute_script(
            "return !!(window.MathJax && MathJax.startup && MathJax.startup.promise)"))
        driver.execute_script("return MathJax.startup.promise")
        nav = driver.find_element("css selector", "nav.bd-docs-nav").text
        if "\\(" in nav or "$" in nav:
            problems.append(f"{name}: raw TeX in the navigation: {nav!r}")
        text = driver.find_element("tag name", "main").text
        for debris in ("TqdmWarning", "it/s]", "%|"):
            if debris in text:
                problems.append(f"{name}: {debris!r} shows in the page")
    assert not problems, "\n".join(problems)


# ------------------------------------------------------------------ the pages as readers see them
SCREENSHOTS = Path(__file__).resolve().parents[1] / "build" / "screenshots"
#: what must never show in a page's text: raw numpy reprs, papermill's injected cell, a
#: traceback
DEBRIS = ("np.float64(", "np.int64(", "# Parameters\n", "Traceback (most recent call last)",
          "injected-parameters")


def _emulate(drv, width, height=900):
    """A viewport of ``width`` CSS pixels (a phone's is narrower than headless Chromium's
    smallest window, so it is emulated)."""
    drv.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                        {"width": width, "height": height, "deviceScaleFactor": 1,
                         "mobile": width < 600})


def _full_page_screenshot(drv, path, width):
    height = drv.execute_script("return Math.max(document.documentElement.scrollHeight, 900)")
    _emulate(drv, width, min(int(height), 16000))
    drv.save_screenshot(str(path))
    _emulate(drv, width)


def test_pages_at_desktop_and_phone_width(server, driver):
    """Full-page screenshots of every page at 1280 px and at 390 px (build/screenshots/),
    and, on every page: no debris, no table cell cut with an ellipsis, every figure with
    alternative text, no horizontal overflow of the page body at phone width."""
    base, pages = server
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    problems = []
    for width in (1280, 390):
        for name in pages:
            _emulate(driver, width)
            driver.get(f"{base}/{name}.html")
            _wait_images(driver)
            _full_page_screenshot(driver, SCREENSHOTS / f"{name}-{width}.png", width)
            text = driver.find_element("tag name", "main").text
            for d in DEBRIS:
                if d in text:
                    problems.append(f"{name}: {d!r} shows in the page")
            cut = driver.execute_script(
                "return Array.from(document.querySelectorAll('main table td'))"
                ".filter(td => td.innerText.trim().endsWith('…') || td.innerText.trim().endsWith('...'))"
                ".map(td => td.innerText.slice(0, 60))")
            if cut:
                problems.append(f"{name}: table cells cut short: {cut[:3]}")
            no_alt = driver.execute_script(
                "return Array.from(document.querySelectorAll('main img'))"
                ".filter(i => !(i.getAttribute('alt') || '').trim()).map(i => i.getAttribute('src'))")
            if no_alt:
                problems.append(f"{name}: {len(no_alt)} figure(s) without alternative text")
            if width == 390:
                over = driver.execute_script(
                    "return document.documentElement.scrollWidth - document.documentElement.clientWidth")
                if over > 1:
                    problems.append(f"{name}: the page body overflows by {over} px at 390 px")
    driver.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})
    assert not problems, "\n".join(problems)


# ------------------------------------------------------------------ the report as a dashboard
def _report_page(server, driver):
    base, _ = server
    driver.get(f"{base}/reproduction.html")
    _wait_images(driver)
    return base


def test_report_summary_counts_every_claim(server, driver):
    """The first table of the report is the summary: one row per chapter, the
    provenance either once above it (the same for every chapter) or as a column, a
    totals row whose claims cell is the paper's claims, and every status column's
    total equals the rows of that status further down (a status no claim has gets no
    column)."""
    from pvdse_helpers.paper import load_ledger

    _report_page(server, driver)
    summary = driver.find_element("css selector", "section#reproduction-report table")
    heads = [th.text for th in summary.find_elements("css selector", "thead th")]
    with_prov = heads[1] == "provenance"
    first = 3 if with_prov else 2
    assert heads[:first] == ["chapter"] + (["provenance"] if with_prov else []) + ["claims"], heads
    rows = summary.find_elements("css selector", "tbody tr")
    cells = [[td.text for td in r.find_elements("css selector", "td")] for r in rows]
    assert cells[-1][0] == "all chapters"
    paper_claims = [c for c in load_ledger() if c.get("ledger", "paper") != "extension"]
    assert int(cells[-1][first - 1]) == len(paper_claims)
    assert sum(int(c[first - 1]) for c in cells[:-1]) == len(paper_claims)
    if with_prov:
        assert all(c[1] for c in cells[:-1]), "a chapter without its provenance line"
    else:
        text = driver.find_element("css selector", "section#reproduction-report").text
        assert "Every chapter: " in text, "no provenance above the summary"
    statuses = [h.split(" ", 1)[1] for h in heads[first:]]
    total = 0
    for k, status in enumerate(statuses):
        shown = driver.execute_script(
            "const el = document.getElementById(arguments[0]);"
            "return el ? el.closest('section').querySelectorAll('td span.claim-' + arguments[1]).length : 0",
            f"claims-{status}", status)
        assert int(cells[-1][first + k]) == shown > 0, status
        total += shown
    assert total == len(paper_claims)


def test_report_groups_and_filters_by_status(server, driver):
    """Without a click every status section shows, the differing claims first; the
    filter's button for one status hides the other statuses' rows, and "all claims"
    brings them back."""
    _report_page(server, driver)
    ids = driver.execute_script(
        "return Array.from(document.querySelectorAll('section#reproduction-report [id^=claims-]'))"
        ".map(e => e.id)")
    order = [i for i in ("claims-differs", "claims-not-reproduced-yet", "claims-corrected",
                         "claims-reproduced") if i in ids]
    assert order and [i for i in ids if i in order] == order, ids
    visible_rows = ("return Array.from(document.querySelectorAll("
                    "'section#reproduction-report section tbody tr'))"
                    ".filter(r => r.offsetParent !== null && r.querySelector('span[class^=claim-]'))"
                    ".map(r => r.querySelector('span[class^=claim-]').className)")
    every = driver.execute_script(visible_rows)
    buttons = driver.find_elements("css selector", ".claims-filter button")
    assert [b.text for b in buttons][0] == "all claims"
    status = order[0].removeprefix("claims-")
    next(b for b in buttons if b.get_attribute("data-status") == status).click()
    only = driver.execute_script(visible_rows)
    assert only and set(only) == {f"claim-{status}"}
    assert len(only) == every.count(f"claim-{status}")
    buttons[0].click()
    assert driver.execute_script(visible_rows) == every


def test_report_claim_links_reach_their_cells(server, driver):
    """Every claim's link goes to a chapter page where an element carries its id (the
    recording cell's anchor)."""
    base = _report_page(server, driver)
    hrefs = driver.execute_script(
        "return Array.from(document.querySelectorAll('section#reproduction-report a.claim-link'))"
        ".map(a => a.getAttribute('href'))")
    assert hrefs, "no claim links in the report"
    by_page = {}
    for h in hrefs:
        page, _, target = h.partition("#")
        assert target, h
        by_page.setdefault(page, []).append(target)
    missing = []
    for page, targets in by_page.items():
        driver.get(f"{base}/{page}")
        found = driver.execute_script(
            "return arguments[0].filter(i => document.getElementById(i) !== null)", targets)
        missing += [f"{page}#{t}" for t in targets if t not in found]
    assert not missing, f"{len(missing)} claim links point nowhere: {missing[:5]}"


def test_phone_navigation_drawers_open(server, driver):
    """At 390 px, tapping the visible navigation button (☰) and the page-contents button
    opens their drawers on screen (book/_static/nav-toggles.js forwards the visible
    buttons to the theme's handlers)."""
    base, _ = server
    problems = []
    for cls, dialog in ((".primary-toggle", "pst-primary-sidebar-modal"),
                        (".secondary-toggle", "pst-secondary-sidebar-modal")):
        _emulate(driver, 390)
        driver.get(f"{base}/04_ukf.html")
        visible = [b for b in driver.find_elements("css selector", cls) if b.is_displayed()]
        if not visible:
            problems.append(f"no visible {cls} at 390 px")
            continue
        visible[0].click()
        state = driver.execute_script(
            "const d = document.getElementById(arguments[0]);"
            "if (!d) return null; const r = d.getBoundingClientRect();"
            "return {open: d.open, left: r.left, width: r.width, items: d.querySelectorAll('a').length};",
            dialog)
        if not state or not state["open"]:
            problems.append(f"{cls}: the drawer #{dialog} did not open")
        elif state["left"] < -1 or state["width"] < 100 or state["items"] == 0:
            problems.append(f"{cls}: the drawer is not on screen or empty: {state}")
    driver.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})
    assert not problems, "\n".join(problems)
