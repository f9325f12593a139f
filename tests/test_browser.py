"""The built book in a real browser: headless Chromium (Debian's chromium and
chromium-driver) over http on 127.0.0.1. Every page loads without a SEVERE console
message, every <img> decodes (naturalWidth > 0), and MathJax (served by the book
itself) typesets the math."""
import functools
import http.server
import json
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


def _main_text(drv):
    """The text a reader sees in the page's <main> (its innerText). Selenium's own
    ``element.text`` walks every node in Python-driven JavaScript and took 26 s for the
    book's 14 pages against 0.3 s for innerText; both gave the same debris verdicts
    (Selenium's adds the math's hidden assistive text)."""
    return drv.execute_script("return document.querySelector('main').innerText")


@pytest.fixture(scope="module")
def desktop_visits(server, driver):
    """Every page loaded once at 1280 px, its images decoded and MathJax done, and what the
    page checks read: ``{name: dict(severe, broken, title, nav, text, fit, cut, no_alt)}``
    (one visit serves the load, debris and layout checks below, which each loaded every
    page before)."""
    base, pages = server
    _emulate(driver, 1280)
    driver.get_log("browser")          # drop what came before the first page
    out = {}
    for name in pages:
        driver.get(f"{base}/{name}.html")
        _wait_images(driver)
        v = dict(severe=[e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"])
        v["broken"] = driver.execute_script(
            "return Array.from(document.images).filter(i => !(i.naturalWidth > 0))"
            ".map(i => i.getAttribute('src'))")
        v["title"] = driver.title
        v["fit"] = _fit_problems(driver, name, 1280)          # waits for MathJax
        v["nav"] = driver.find_element("css selector", "nav.bd-docs-nav").text
        v["text"] = _main_text(driver)
        v.update(_cell_problems(driver))
        out[name] = v
    driver.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})
    return out


def _cell_problems(driver) -> dict:
    """Table cells cut short with an ellipsis and figures without alternative text."""
    return dict(
        cut=driver.execute_script(
            "return Array.from(document.querySelectorAll('main table td'))"
            ".filter(td => td.innerText.trim().endsWith('…') || td.innerText.trim().endsWith('...'))"
            ".map(td => td.innerText.slice(0, 60))"),
        no_alt=driver.execute_script(
            "return Array.from(document.querySelectorAll('main img'))"
            ".filter(i => !(i.getAttribute('alt') || '').trim()).map(i => i.getAttribute('src'))"))


def test_every_page_loads_cleanly(desktop_visits):
    """No SEVERE console message, every image decodes, a title that is not a 404."""
    failures = []
    for name, v in desktop_visits.items():
        if v["severe"]:
            failures.append(f"{name}: {v['severe']}")
        if v["broken"]:
            failures.append(f"{name}: images that do not decode: {v['broken']}")
        if not v["title"] or "404" in v["title"]:
            failures.append(f"{name}: bad title {v['title']!r}")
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
    text = _main_text(driver)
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


def test_pages_show_no_debris_and_nav_math_renders(desktop_visits):
    """No progress bars or raw TeX in what a reader sees; the navigation's math (the
    sparsity chapter's title) is typeset on every page, not only on pages with math."""
    problems = []
    for name, v in desktop_visits.items():
        if "\\(" in v["nav"] or "$" in v["nav"]:
            problems.append(f"{name}: raw TeX in the navigation: {v['nav']!r}")
        for debris in ("TqdmWarning", "it/s]", "%|"):
            if debris in v["text"]:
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


def test_pages_at_desktop_and_phone_width(server, driver, desktop_visits, request):
    """On every page at 1280 px (:func:`desktop_visits`) and at 390 px: no debris, no table
    cell cut with an ellipsis, every figure with alternative text, no horizontal overflow
    of the page body at phone width, tables and display equations that fit their column
    (:func:`_fit_problems`). With ``--screenshots`` (``make screenshots``) also a full-page
    screenshot of each (build/screenshots/): half of this test's time, and no check reads
    them, so they are taken when someone will look at them."""
    base, pages = server
    shots = request.config.getoption("--screenshots")
    if shots:
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    problems = []
    for width in (1280, 390):
        for name in pages:
            if width == 1280:
                v = desktop_visits[name]
                problems += v["fit"]
                # the page's text, the same at either width
                problems += [f"{name}: {d!r} shows in the page" for d in DEBRIS if d in v["text"]]
                if shots:
                    _emulate(driver, width)
                    driver.get(f"{base}/{name}.html")
                    _wait_images(driver)
                    _full_page_screenshot(driver, SCREENSHOTS / f"{name}-{width}.png", width)
            else:
                _emulate(driver, width)
                driver.get(f"{base}/{name}.html")
                _wait_images(driver)
                problems += _fit_problems(driver, name, width)
                if shots:
                    _full_page_screenshot(driver, SCREENSHOTS / f"{name}-{width}.png", width)
                v = _cell_problems(driver)
                over = driver.execute_script(
                    "return document.documentElement.scrollWidth - document.documentElement.clientWidth")
                if over > 1:
                    problems.append(f"{name}: the page body overflows by {over} px at 390 px")
            if v["cut"]:
                problems.append(f"{name} at {width}: table cells cut short: {v['cut'][:3]}")
            if v["no_alt"]:
                problems.append(f"{name}: {len(v['no_alt'])} figure(s) without alternative text")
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
    # the last column counts the results beyond the paper, and every chapter has a row
    from pvdse_helpers.paper.report import BEYOND

    beyond = heads[-1] == BEYOND
    if beyond:
        n_ext = sum(c.get("ledger") == "extension" for c in load_ledger())
        assert int(cells[-1][-1]) == n_ext and sum(int(c[-1]) for c in cells[:-1]) == n_ext
        heads, cells = heads[:-1], [c[:-1] for c in cells]
    shown = {a.get_attribute("href").rsplit("/", 1)[-1] for a in summary.find_elements(
        "css selector", "tbody td:first-child a")}
    _, pages = server
    chapters = {c["notebook"] for c in load_ledger()} & set(pages)
    assert {f"{n}.html" for n in chapters} <= shown, "a chapter without its row in the summary"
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
    """Every claim's link goes to a chapter page where an element carries its id (its row
    in the chapter's claims table)."""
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


# ------------------------------------------------------------------ links land on the claim's row
#: the background of a targeted row (book/_static/pvdse.css)
TARGET_BACKGROUND = "rgb(255, 241, 184)"

#: where the element a link targeted stands: the row it is (or is in), whether that row is
#: marked, on screen and not covered (the element at its top is inside it)
_LANDED = """
const t = document.querySelector(':target');
if (!t) return null;
const row = t.closest('tr');
if (!row) return {tag: t.tagName, id: t.id};
const r = row.getBoundingClientRect();
const x = r.left + Math.min(r.width / 2, 40), y = r.top + Math.min(r.height / 2, 12);
const top = document.elementFromPoint(x, y);
const cell = row.querySelector('td');
return {id: t.id, claim: row.dataset.claim || null,
        text: (row.querySelector('code') || row).innerText.trim(),
        background: cell ? getComputedStyle(cell).backgroundColor : null,
        top: r.top, height: r.height, inner: window.innerHeight,
        covered: !(top && row.contains(top))};
"""


def _follow_anchors(drv, anchors) -> list:
    """What each anchor of ``anchors`` lands on (:data:`_LANDED`), followed in turn on the
    loaded page in one call: setting ``location.hash`` moves the page and ``:target`` at
    once, so one round trip serves every anchor (one per anchor took most of this test)."""
    return drv.execute_script("const landed = () => {" + _LANDED + "};"
                              "return arguments[0].map(h => { window.location.hash = h; return landed(); })",
                              list(anchors))


def _landing_problems(landed, claim, expect_claim_attr=True) -> list:
    if not landed:
        return [f"{claim}: no element is targeted"]
    if "top" not in landed:
        return [f"{claim}: the target is a {landed['tag']}, not in a table row"]
    out = []
    if expect_claim_attr and landed["claim"] != claim:
        out.append(f"{claim}: landed on the row of {landed['claim']!r}")
    if not expect_claim_attr and landed["text"] != claim:
        out.append(f"{claim}: landed on the row of {landed['text']!r}")
    if landed["background"] != TARGET_BACKGROUND:
        out.append(f"{claim}: its row is not marked ({landed['background']})")
    if not (0 <= landed["top"] < landed["inner"]) or landed["covered"]:
        out.append(f"{claim}: its row is off screen or covered (top {landed['top']:.0f} px)")
    return out


def test_every_claim_link_lands_on_its_row(server, driver):
    """Every claim link of the report goes to its claim's row in a chapter's claims table:
    the first link to each chapter is clicked, the others followed by their anchor on the
    page it loaded; the landed element is that claim's row (``data-claim``), marked, on
    screen and under no header. And every claim's row in the report has its own anchor,
    which lands on it the same way."""
    base = _report_page(server, driver)
    links = driver.execute_script(
        "return Array.from(document.querySelectorAll('section#reproduction-report a.claim-link'))"
        ".map(a => [a.getAttribute('href'), a.innerText.trim(), a.id])")
    assert links, "no claim links in the report"
    from pvdse_helpers.paper import load_ledger

    ids = [c["id"] for c in load_ledger()]
    anchored = [rid for _, _, rid in links if rid]
    assert len(anchored) == len(set(anchored)), "a report anchor repeats"
    # every claim's row in the report, followed by its anchor
    problems = []
    # each row's anchor by the claim id it shows (the first, as a search from the top
    # would find it), read in one call rather than one page-wide search per claim
    row_ids = driver.execute_script(
        "const m = {}; for (const e of document.querySelectorAll("
        "'section#reproduction-report [id^=report-claim-]')) {"
        "const k = e.innerText.trim(); if (!(k in m)) m[k] = e.id; } return m")
    problems += [f"{cid}: no anchor on its row in the report" for cid in ids if cid not in row_ids]
    found = [cid for cid in ids if cid in row_ids]
    for cid, landed in zip(found, _follow_anchors(driver, [row_ids[c] for c in found])):
        problems += _landing_problems(landed, cid, expect_claim_attr=False)
    assert not problems, f"{len(problems)} report rows: " + "; ".join(problems[:8])
    # every link to a chapter's row: one click per chapter, then the page's own anchors
    by_page = {}
    for href, cid, _ in links:
        page, _, target = href.partition("#")
        by_page.setdefault(page, []).append((cid, target))
    for page, targets in by_page.items():
        _report_page(server, driver)
        first_cid, first_target = targets[0]
        link = driver.find_element("css selector", f'a.claim-link[href="{page}#{first_target}"]')
        driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", link)
        link.click()
        _wait_images(driver)
        assert driver.current_url.endswith(f"{page}#{first_target}"), driver.current_url
        problems += _landing_problems(driver.execute_script(_LANDED), first_cid)
        rest = targets[1:]
        for (cid, _), landed in zip(rest, _follow_anchors(driver, [t for _, t in rest])):
            problems += _landing_problems(landed, cid)
    assert not problems, f"{len(problems)} of {len(links)} claim links: " + "; ".join(problems[:8])
    assert base


def test_report_counts_link_to_their_filtered_lists(server, driver):
    """A count of the report (the counts line, the summary's totals) links to its status
    section, and following it shows that status's claims only; a claim's anchor then
    shows them all again."""
    _report_page(server, driver)
    counts = driver.execute_script(
        "const r = document.querySelector('section#reproduction-report');"
        "return Array.from(r.querySelectorAll('p a[href^=\"#claims-\"], table a[href^=\"#claims-\"] strong'))"
        ".map(e => (e.closest('a') || e).getAttribute('href'))")
    statuses = sorted({h[len("#claims-"):] for h in counts} - {"fragile"})
    assert statuses, "the report's counts are not links"
    visible = ("return Array.from(document.querySelectorAll("
               "'section#reproduction-report section tbody tr'))"
               ".filter(r => r.offsetParent !== null && r.querySelector('span[class^=claim-]'))"
               ".map(r => r.querySelector('span[class^=claim-]').className)")
    for status in statuses:
        link = driver.find_element("css selector", f'section#reproduction-report p a[href="#claims-{status}"]')
        driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", link)
        link.click()
        shown = driver.execute_script(visible)
        assert shown and set(shown) == {f"claim-{status}"}, (status, set(shown))
        pressed = driver.execute_script(
            "return Array.from(document.querySelectorAll('.claims-filter button[aria-pressed=true]'))"
            ".map(b => b.dataset.status)")
        assert pressed == [status]
    # a claim's own anchor brings every status back (its row must be on the page)
    rid = driver.execute_script("return document.querySelector('[id^=report-claim-]').id")
    driver.execute_script("window.location.hash = arguments[0]", rid)
    assert len(set(driver.execute_script(visible))) == len(statuses)


def test_footer_links_to_the_report(server, driver):
    """The footer's "see the reproduction report" is a link, and it reaches the report."""
    base, pages = server
    driver.get(f"{base}/{pages[0]}.html")
    link = driver.find_element("css selector", ".extra_footer a")
    assert link.text == "reproduction report"
    driver.execute_script("arguments[0].scrollIntoView()", link)
    link.click()
    _wait_images(driver)
    assert driver.current_url.rsplit("/", 1)[-1] == "reproduction.html"
    assert driver.find_elements("css selector", "section#reproduction-report")


# ------------------------------------------------------------------ tables and equations that fit
#: every table of the article, the column it stands in, and the nearest scroll container
_TABLE_FIT = """
const art = document.querySelector('article.bd-article') || document.querySelector('article');
const col = art.getBoundingClientRect();
const vw = document.documentElement.clientWidth;
return JSON.stringify(Array.from(art.querySelectorAll('table')).filter(t => t.offsetParent !== null).map(t => {
  const r = t.getBoundingClientRect();
  let box = t.parentElement, scroller = null;
  while (box && box !== art) {
    const ox = getComputedStyle(box).overflowX;
    if (ox === 'auto' || ox === 'scroll') { scroller = box; break; }
    box = box.parentElement;
  }
  const s = scroller ? scroller.getBoundingClientRect() : null;
  const head = t.querySelector('th, td');
  return {width: r.width, right: r.right, colRight: col.right, vw: vw,
          scroller: s ? {left: s.left, right: s.right, client: scroller.clientWidth,
                         scroll: scroller.scrollWidth} : null,
          what: (t.querySelector('caption') || head || t).innerText.slice(0, 50)};
}));
"""

#: every display equation: its width, whether it scrolls, and the column's right edge
_MATH_FIT = """
const art = document.querySelector('article.bd-article') || document.querySelector('article');
const col = art.getBoundingClientRect();
return JSON.stringify(Array.from(art.querySelectorAll('mjx-container[display="true"]')).map(m => {
  const r = m.getBoundingClientRect();
  return {right: r.right, colRight: col.right, scroll: m.scrollWidth, client: m.clientWidth,
          overflow: getComputedStyle(m).overflowX, tex: (m.closest('.math') || m).textContent.slice(0, 40)};
}));
"""


def _fit_problems(driver, name, width) -> list:
    """At 1280 px no table is wider than the article's column; at 390 px a table wider
    than the screen scrolls inside its own container, which stays on screen (the page
    itself never scrolls sideways). At both widths a display equation wider than the
    column scrolls inside its block instead of being cut (MathJax has typeset it)."""
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(driver, 30).until(lambda d: d.execute_script(
        "return !!(window.MathJax && MathJax.startup && MathJax.startup.promise)"))
    driver.execute_script("return MathJax.startup.promise")
    problems = []
    for t in json.loads(driver.execute_script(_TABLE_FIT)):
        if width == 1280 and t["right"] > t["colRight"] + 1:
            problems.append(f"{name} at 1280: table {t['what']!r} runs {t['right'] - t['colRight']:.0f} px "
                            "past its column")
        if width == 390 and t["right"] > t["vw"] + 1:
            sc = t["scroller"]
            if sc is None or sc["right"] > t["vw"] + 1 or sc["scroll"] <= sc["client"]:
                problems.append(f"{name} at 390: table {t['what']!r} ({t['width']:.0f} px) "
                                "leaves the screen without scrolling inside its container")
    for m in json.loads(driver.execute_script(_MATH_FIT)):
        cut = m["scroll"] > m["client"] + 1 and m["overflow"] not in ("auto", "scroll")
        if cut or m["right"] > m["colRight"] + 1:
            problems.append(f"{name} at {width}: equation {m['tex']!r} is cut at the column's edge")
    return problems
