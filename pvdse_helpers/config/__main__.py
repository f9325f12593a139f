"""``python -m pvdse_helpers.config sync|check|show NB``: keep the notebooks' ``parameters``
cells equal to the schemas (``sync`` rewrites them, ``check`` lists the ones that differ),
or print one chapter's parameters (``show``)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import nbformat

from . import CHAPTERS, chapter

NOTEBOOK_DIR = Path(__file__).resolve().parents[2] / "notebooks"


def _parameters_cell(nb):
    for cell in nb.cells:
        if cell.cell_type == "code" and "parameters" in cell.metadata.get("tags", []):
            return cell
    raise SystemExit("no cell tagged 'parameters'")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pvdse_helpers.config", description=__doc__)
    ap.add_argument("action", choices=("sync", "check", "show"))
    ap.add_argument("notebook", nargs="?", help="chapter for 'show', e.g. 04_ukf")
    ap.add_argument("--notebooks", type=Path, default=NOTEBOOK_DIR)
    a = ap.parse_args(argv)
    if a.action == "show":
        print(chapter(a.notebook).help_text())
        return 0
    stale = []
    for name, schema in CHAPTERS.items():
        path = a.notebooks / f"{name}.ipynb"
        nb = nbformat.read(str(path), as_version=4)
        cell = _parameters_cell(nb)
        if cell.source != schema.parameters_cell():
            stale.append(path.name)
            if a.action == "sync":
                cell.source = schema.parameters_cell()
                nbformat.write(nb, str(path))
    verb = "rewrote" if a.action == "sync" else "differ from their schema"
    print(f"{len(stale)} parameters cell(s) {verb}: {', '.join(stale) or '-'}")
    return 1 if stale and a.action == "check" else 0


if __name__ == "__main__":
    sys.exit(main())
