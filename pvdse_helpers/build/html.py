"""The HTML book: ``jupyter-book build`` of the staged pages (:func:`run_jupyter_book`)
and the checks of its result (:func:`verify_html`, :func:`notebook_errors`)."""
from __future__ import annotations

import base64
import html.parser
import json
import os
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urlparse

from .. import guard
from .contents import BuildError
from .execution import THREAD_VARS


def run_jupyter_book(staging: Path, out: Path, log: Path, strict=False, builder="html"):
    """``jupyter-book build staging --path-output out`` (``builder``: "html", or "pdflatex"
    for the PDF, which needs a TeX installation); raises on failure."""
    cmd = [sys.executable, "-c", "from jupyter_book.cli.main import main; main()", "build",
           str(staging), "--path-output", str(out), "--builder", builder, "--all"]
    if strict:
        cmd += ["-W", "--keep-going"]
    env = dict(os.environ)
    for var in THREAD_VARS:
        env[var] = "1"
    with open(log, "w") as fh:
        proc = guard.PROCESSES.start(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True)
        try:
            proc.wait()
        except BaseException:
            guard.stop_tree(proc)
            raise
        finally:
            guard.PROCESSES.done(proc)
    text = log.read_text(errors="replace")
    warnings = [ln for ln in text.splitlines() if "WARNING" in ln or "ERROR" in ln]
    if proc.returncode != 0:
        lines = text.strip().splitlines()
        causes = [ln for ln in lines if any(k in ln for k in (
            "Extension error", "Exception occurred", "Error:", "ERROR", "error:"))][:8]
        raise BuildError(f"jupyter-book build failed (log: {log}):\n"
                         + "\n".join(causes or lines[-15:]))
    return warnings


class _PageParser(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.images = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs).get("src", ""))


def verify_html(html_dir, page_names, executed=()) -> list:
    """Check a built book; returns the list of problems (empty when sound).

    Checks: ``index.html`` and every toc page exist; every ``<img>`` of every page
    resolves to a local, non-empty file (or non-empty data URI; no remote images);
    no error output (``ename``/traceback, or ``Traceback`` on stderr) in the executed
    notebooks nor in any page.
    """
    html_dir = Path(html_dir)
    problems = []
    if not html_dir.is_dir() or not any(html_dir.glob("*.html")):
        return [f"no HTML pages in {html_dir}: the build produced nothing"]
    if not (html_dir / "index.html").exists():
        problems.append("index.html is missing")
    for name in page_names:
        page = html_dir / f"{name}.html"
        if not page.exists():
            problems.append(f"toc page {name!r} has no HTML ({page})")
            continue
        text = page.read_text(encoding="utf-8", errors="replace")
        if "Traceback (most recent call last)" in text or "ansi-red-fg\">Traceback" in text:
            problems.append(f"page {name!r} shows a Python traceback")
        parser = _PageParser()
        parser.feed(text)
        for src in parser.images:
            if src.startswith("data:"):
                try:
                    ok = len(base64.b64decode(src.split(",", 1)[1])) > 0
                except Exception:
                    ok = False
                if not ok:
                    problems.append(f"page {name!r}: an inline image is empty or corrupt")
                continue
            url = urlparse(src)
            if url.scheme or url.netloc:
                problems.append(f"page {name!r}: remote image {src!r} (the book must work offline)")
                continue
            target = (page.parent / unquote(url.path)).resolve()
            if not target.is_file() or target.stat().st_size == 0:
                problems.append(f"page {name!r}: image {src!r} is missing or empty")
    for nb in executed:
        problems += notebook_errors(nb)
    return problems


def notebook_errors(path) -> list:
    """Error outputs in an executed notebook (cells tagged ``raises-exception`` excepted)."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    out = []
    for i, cell in enumerate(nb.get("cells", [])):
        if "raises-exception" in cell.get("metadata", {}).get("tags", []):
            continue
        for o in cell.get("outputs", []):
            if o.get("output_type") == "error" or "ename" in o or "traceback" in o:
                out.append(f"{Path(path).name}: cell {i} has an error output ({o.get('ename')})")
            elif o.get("output_type") == "stream" and o.get("name") == "stderr" and \
                    "Traceback" in "".join(o.get("text", "")):
                out.append(f"{Path(path).name}: cell {i} printed a traceback on stderr")
    return out
