"""The reproduction report: the ledger merged with every record, and its markdown."""
from __future__ import annotations

from .ledger import NOT_YET_NOTE, STATUSES, UnknownClaimError, _fmt, ledger_index, load_ledger
from .recorder import load_records


def report(ledger=None, records=None, directory=None):
    """Merge the ledger with all records into the reproduction table.

    Parameters
    ----------
    ledger : list of dict, optional
        Default :func:`load_ledger`.
    records : list of dict, optional
        Default: :func:`load_records` from ``directory``.
    directory : path, optional
        The claims directory (see :func:`claims_dir`).

    Returns
    -------
    pandas.DataFrame
        One row per ledger claim, in ledger order: id, where, statement, paper value,
        kept (Table entries; else None), this book's value, unit, status, note, notebook. A claim nobody recorded is
        ``not-reproduced-yet`` with note ``"no chapter reproduces this yet"``. When
        several notebooks record one claim, the record of the claim's own notebook wins.

    Raises
    ------
    UnknownClaimError
        When a record names a claim the ledger lacks (the message names it and its file).
    """
    import pandas as pd

    ledger = load_ledger() if ledger is None else ledger
    index = ledger_index(ledger)
    records = load_records(directory) if records is None else records
    chosen = {}
    for rec in records:
        cid = rec["id"]
        if cid not in index:
            where = rec.get("_file") or rec.get("notebook") or "?"
            raise UnknownClaimError(f"record of unknown claim id {cid!r} (from {where}): "
                                    "add it to data/paper_claims.yaml or fix the id")
        if rec.get("status") not in STATUSES:
            raise ValueError(f"record of {cid!r} has status {rec.get('status')!r}; "
                             f"allowed: {list(STATUSES)}")
        own = rec.get("notebook") == index[cid]["notebook"]
        if cid not in chosen or own or chosen[cid].get("notebook") != index[cid]["notebook"]:
            chosen[cid] = rec
    rows = []
    for c in ledger:
        rec = chosen.get(c["id"])
        rows.append({
            "id": c["id"], "where": c["where"], "statement": c["statement"],
            "paper value": _fmt(c["paper_value"]), "kept": c.get("kept"),
            "this book's value": _fmt(rec["value"]) if rec else "",
            "unit": c.get("unit", ""),
            "status": rec["status"] if rec else "not-reproduced-yet",
            "note": rec["note"] if rec else NOT_YET_NOTE,
            "notebook": c["notebook"],
        })
    return pd.DataFrame(rows)


# symbols found in the common text fonts (DejaVu), so they render without emoji fonts
SYMBOLS = {"reproduced": "✓", "corrected": "✎", "differs": "⚠", "not-reproduced-yet": "○"}


def _cell(text) -> str:
    """Text for a markdown table cell: one line, ``|`` escaped."""
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


def _plain(text) -> str:
    """Literal text for a cell: also ``*`` and ``$`` escaped, so that ``Iod*Vod/Vdc`` is
    not read as emphasis nor a price as math."""
    return _cell(text).replace("*", "\\*").replace("$", "\\$")


def status_counts(table) -> dict:
    """``{status: count}`` over :data:`STATUSES` (zeros included)."""
    counts = table["status"].value_counts().to_dict() if len(table) else {}
    return {s: int(counts.get(s, 0)) for s in STATUSES}


def _counts_text(counts) -> str:
    return ", ".join(f"{SYMBOLS[s]} {n} {s}" for s, n in counts.items())


def _status_cell(status) -> str:
    return f'<span class="claim-{status}">{SYMBOLS[status]} {status}</span>'


def _chapter_ref(notebook, chapters, linked, label=None) -> str:
    """A MyST link to a chapter page when it is part of the book, else plain text."""
    title = _cell(label or (chapters or {}).get(notebook) or notebook)
    if linked is not None and notebook in linked:
        return f"[{title}]({notebook}.ipynb)"   # markdown link: math in the title renders
    return title


def render_markdown(table, chapters=None, linked=None, anchors=None, notes=None) -> str:
    """The report as MyST markdown: counts per status and per chapter, then one table
    per chapter with one row per claim.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`report`.
    chapters : dict, optional
        ``{notebook: title}``: the order and headings of the chapter sections (notebooks
        of ``table`` missing here follow, headed by their name).
    linked : collection of str, optional
        Notebooks that are pages of this book: their names become links. Default: none
        (a link to a page the build left out would be a broken reference).
    anchors : dict, optional
        ``{claim id: href}``: the claim's id links there (the cell that computed it).
    notes : dict, optional
        ``{notebook: markdown}`` shown under the chapter's heading (its provenance).

    Returns
    -------
    str
        Each row shows the claim's id and statement, where it stands in the paper, the
        paper's value and this book's (with units), the status (a symbol and a CSS class
        ``claim-<status>``) and the note, which says why a claim differs. Rows carry the
        CSS hook of the report (``claims-report`` wraps the page's tables).
    """
    chapters = dict(chapters or {})
    order = list(chapters) + [n for n in dict.fromkeys(table["notebook"]) if n not in chapters]
    order = [n for n in order if (table["notebook"] == n).any()]
    counts = status_counts(table)
    lines = [f"**{len(table)} claims:** " + _counts_text(counts), "",
             "| chapter | claims | " + " | ".join(f"{SYMBOLS[s]} {s}" for s in STATUSES) + " |",
             "| --- | ---: | " + " | ".join("---:" for _ in STATUSES) + " |"]
    for nb in order:
        sub = status_counts(table[table["notebook"] == nb])
        lines.append(f"| {_chapter_ref(nb, chapters, linked)} | {sum(sub.values())} | "
                     + " | ".join(str(sub[s]) for s in STATUSES) + " |")
    for nb in order:
        sub = table[table["notebook"] == nb]
        lines += ["", f"## {_cell(chapters.get(nb, nb))}", "",
                  f"{len(sub)} claims, computed in "
                  f"{_chapter_ref(nb, chapters, linked, label='this chapter')} "
                  f"(`notebooks/{nb}.ipynb`): {_counts_text(status_counts(sub))}.", ""]
        if (notes or {}).get(nb):
            lines += [notes[nb].rstrip("\n"), ""]
        lines += ["| claim | where | paper value | this book's value | status | note |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for _, r in sub.iterrows():
            unit = f" {r['unit']}" if r["unit"] else ""
            paper = f"{r['paper value']}{unit}"
            if r.get("kept") is False:
                paper += " → 0 (removed)"
            mine = r["this book's value"]
            book = f"{mine}{unit}" if mine else "—"
            href = (anchors or {}).get(r["id"])
            ident = (f'<a href="{href}"><code>{r["id"]}</code></a>' if href else f"`{r['id']}`")
            claim = f"{ident}<br>{_plain(r['statement'])}"
            lines.append("| " + " | ".join((claim, _plain(r["where"]), _plain(paper),
                                            _plain(book), _status_cell(r["status"]),
                                            _plain(r["note"]))) + " |")
    return "\n".join(lines) + "\n"
