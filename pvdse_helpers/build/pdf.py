"""The PDF of the staged pages (:func:`build_pdf`), built by LaTeX through Jupyter Book."""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from .contents import BuildError, Paths
from .html import run_jupyter_book


def build_pdf(staging: Path, paths: Paths) -> Path:
    """The PDF of the staged pages, swapped into ``build/pdf/pvdse.pdf`` only when the
    LaTeX build succeeded."""
    tmp = Path(tempfile.mkdtemp(prefix=".pdf-", dir=paths.build))
    try:
        run_jupyter_book(staging, tmp, paths.logs / "jupyter-book-pdf.log", builder="pdflatex")
        found = sorted((tmp / "_build" / "latex").glob("*.pdf"))
        if not found:
            raise BuildError(f"the LaTeX build wrote no PDF (log: {paths.logs / 'jupyter-book-pdf.log'})")
        dest = paths.build / "pdf" / "pvdse.pdf"
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(found[0], dest)
        return dest
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
