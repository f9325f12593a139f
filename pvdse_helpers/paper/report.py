"""The reproduction report: the ledger merged with every record, and its markdown."""
from __future__ import annotations

import pandas as pd

from ..numtext import symbol_text
from ..claimdata.ledger import (NOT_YET_NOTE, STATUSES, UnknownClaimError, _fmt, _fmt_measured, ledger_index,
                     load_ledger)
from ..claimdata.evidence import (FRAGILE, NOT_ASSESSED, ROBUST, criterion_text, margin_text, robustness_kind,
                       spread_text)
from ..claimdata.recorder import anchor_id, load_records, with_evidence_defaults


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
        kept (Table entries; else None), this book's value, unit, status, note, notebook,
        ledger (``"paper"``, or the claim's own ``ledger`` field, e.g.
        ``"extension"``), and the verdict's evidence as text (:mod:`.evidence`):
        criterion, spread, margin and robustness (``"not assessed"`` without evidence). A claim nobody recorded is ``not-reproduced-yet`` with note
        ``"no chapter reproduces this yet"``. When several notebooks record one claim,
        the record of the claim's own notebook wins.

    Raises
    ------
    UnknownClaimError
        When a record names a claim the ledger lacks (the message names it and its file).
    """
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
        rec = with_evidence_defaults(rec, index) if rec else None
        rows.append({
            "id": c["id"], "where": c["where"], "statement": c["statement"],
            "paper value": _fmt(c["paper_value"]), "kept": c.get("kept"),
            "this book's value": _fmt_measured(rec["value"]) if rec else "",
            "unit": c.get("unit", ""),
            "status": rec["status"] if rec else "not-reproduced-yet",
            "note": rec["note"] if rec else NOT_YET_NOTE,
            "notebook": c["notebook"], "ledger": c.get("ledger", "paper"),
            "criterion": (rec["criterion"] if rec else None) or criterion_text(c),
            "spread": spread_text(rec["spread"]) if rec else "",
            "margin": margin_text(rec["margin"], rec["margin_spreads"]) if rec else "",
            "robustness": rec["robustness"] if rec else "",
        })
    return pd.DataFrame(rows)


# symbols found in the common text fonts (DejaVu), so they render without emoji fonts
SYMBOLS = {"reproduced": "✓", "corrected": "✎", "differs": "⚠", "not-reproduced-yet": "○"}


def _cell(text) -> str:
    """Text for a markdown table cell: one line, ``|`` escaped, units and symbols in the
    book's one spelling (:func:`pvdse_helpers.numtext.symbol_text`: Ω, V², ω0)."""

    return symbol_text(str(text)).replace("|", "\\|").replace("\n", " ").strip()


def _plain(text) -> str:
    """Literal text for a cell: also ``*`` and ``$`` escaped, so that ``Iod*Vod/Vdc`` is
    not read as emphasis nor a price as math."""
    return _cell(text).replace("*", "\\*").replace("$", "\\$")


#: a note longer than this many characters shows its first clause, the rest on a click
REPORT_NOTE_SHORT = 220


def _note(text) -> str:
    """A claim's note for its cell: in full when short, else its first clause (up to the
    last "; " or ". " within :data:`REPORT_NOTE_SHORT` characters, else the last ", ") with the rest folded in a
    ``<details>`` element, so a long measured reason does not make a row a page long."""
    text = _cell(text)
    if len(text) <= REPORT_NOTE_SHORT:
        return _plain(text)
    cut = max(text.rfind("; ", 0, REPORT_NOTE_SHORT), text.rfind(". ", 0, REPORT_NOTE_SHORT))
    if cut < 40:                                   # no sentence or clause: a comma, else a word
        cut = text.rfind(", ", 0, REPORT_NOTE_SHORT)
    if cut < 40:
        cut = text.rfind(" ", 0, REPORT_NOTE_SHORT)
    head, rest = text[:cut + 1], text[cut + 1:].lstrip()
    # the summary names what the click shows (an ellipsis would read as a cut cell)
    return (f"<details><summary>{_plain(head)} <em>(more)</em></summary>{_plain(rest)}</details>")


def status_counts(table) -> dict:
    """``{status: count}`` over :data:`STATUSES` (zeros included)."""
    counts = table["status"].value_counts().to_dict() if len(table) else {}
    return {s: int(counts.get(s, 0)) for s in STATUSES}


def robustness_counts(table) -> dict:
    """``{"robust": n, "fragile": n, "not assessed": n}`` over the verdicts of ``table``:
    its rows with a record (a non-empty ``robustness``; a table without that column
    counts every row "not assessed")."""
    if "robustness" not in table:
        return {ROBUST: 0, FRAGILE: 0, NOT_ASSESSED: int(len(table))}
    given = table["robustness"].fillna("").astype(str)
    counts = given[given != ""].map(robustness_kind).value_counts().to_dict()
    return {k: int(counts.get(k, 0)) for k in (ROBUST, FRAGILE, NOT_ASSESSED)}


#: a criterion or robustness text longer than this folds, its start shown
FOLD_SHORT = 40


def _fold(text, short=FOLD_SHORT) -> str:
    """Literal text for a narrow cell: in full when short, else its first words with the
    rest behind a click (a ``<details>`` element)."""
    text = _cell(text)
    if len(text) <= short:
        return _plain(text)
    cut = text.rfind("; ", 0, short) + 1          # a clause, else a word
    if cut < 10:
        cut = text.rfind(" ", 0, short)
    cut = cut if cut > 10 else short
    return (f"<details><summary>{_plain(text[:cut])} <em>(more)</em></summary>"
            f"{_plain(text[cut:].lstrip())}</details>")


def _robustness_cell(text) -> str:
    """``robust``, ``not assessed``, or ``fragile`` with its reason behind a click
    (empty without a record)."""
    text = _cell(text or "")
    if not text:
        return ""
    if robustness_kind(text) != FRAGILE:
        return _plain(text)
    why = text.split(":", 1)[1].strip() if ":" in text else ""
    return (f'<details class="claim-fragile"><summary>{FRAGILE}</summary>{_plain(why)}</details>'
            if why else FRAGILE)


def _counts_text(counts, prefix=None) -> str:
    """``✓ 80 reproduced, ...``; with ``prefix``, each count that has claims links to its
    status section (the report's status filter then shows those claims only)."""
    return ", ".join(f'<a href="#{section_id(s, prefix)}">{SYMBOLS[s]} {n} {s}</a>'
                     if prefix and n else f"{SYMBOLS[s]} {n} {s}" for s, n in counts.items())


def _status_cell(status) -> str:
    return f'<span class="claim-{status}">{SYMBOLS[status]} {status}</span>'


def _chapter_ref(notebook, chapters, linked, label=None) -> str:
    """A MyST link to a chapter page when it is part of the book, else plain text."""
    title = _cell(label or (chapters or {}).get(notebook) or notebook)
    if linked is not None and notebook in linked:
        return f"[{title}]({notebook}.ipynb)"   # markdown link: math in the title renders
    return title


#: the order of the status sections: the claims that need a reader's attention first
STATUS_ORDER = ("differs", "not-reproduced-yet", "corrected", "reproduced")
#: the ``ledger`` value of the rows that extend the paper (their own section)
EXTENSION = "extension"


def is_extension(table):
    """Boolean Series: the rows of ``table`` that extend the paper (``ledger`` column
    ``"extension"``; none when the table has no such column)."""
    if "ledger" in table:
        return table["ledger"] == EXTENSION
    return pd.Series(False, index=table.index)


def section_id(status, prefix="claims") -> str:
    """The HTML id of a status section of the report (``claims-differs``, ...)."""
    return f"{prefix}-{status}"


def row_id(claim_id) -> str:
    """The HTML id of a claim's row in the report (on the claim's id, in its status
    section): ``report-`` and the chapter row's id
    (:func:`pvdse_helpers.claimdata.recorder.anchor_id`)."""
    return "report-" + anchor_id(claim_id)


#: the heading of the summary's column of the results beyond the paper
BEYOND = "beyond the paper"


def _summary(table, order, chapters, linked, provenance, prefix, beyond=None) -> list:
    """The one-screen table: rows chapters (with their provenance line), columns statuses
    (each heading links to its section when it has rows), a totals row whose counts link
    to their sections. With ``beyond`` (the rows that extend the paper), every chapter of
    either table has a row, a chapter with only such results marked so, and a last
    column counts them (its heading links to their section)."""
    counts = status_counts(table)
    if beyond is not None and len(beyond):
        keys = list(chapters or {})
        order = sorted(order + [n for n in dict.fromkeys(beyond["notebook"]) if n not in order],
                       key=lambda n: keys.index(n) if n in keys else len(keys))
        ext_of = beyond["notebook"].value_counts().to_dict()
    else:
        beyond, ext_of = None, {}
    # a status no claim has gets no column (the counts line above names every status)
    shown = [s for s in STATUSES if counts[s]]
    heads = [f'<a href="#{section_id(s, prefix)}">{SYMBOLS[s]} {s}</a>' for s in shown]
    if beyond is not None:
        heads.append(f'<a href="#extension-results">{BEYOND}</a>')
    # one provenance line for all when every chapter has the same, else one per row
    provs = {nb: _plain((provenance or {}).get(nb) or "no provenance recorded") for nb in order}
    common = provenance is not None and len(set(provs.values())) == 1
    with_prov = provenance is not None and not common
    lines = ([f"Every chapter: {next(iter(provs.values()))}.", ""] if common and provs else [])
    lines += ["| chapter | " + ("provenance | " if with_prov else "") + "claims | "
              + " | ".join(heads) + " |",
              "| --- | " + ("--- | " if with_prov else "") + "---: | "
              + " | ".join("---:" for _ in heads) + " |"]
    for nb in order:
        sub = status_counts(table[table["notebook"] == nb])
        prov = [provs.get(nb, "")] if with_prov else []
        name = _chapter_ref(nb, chapters, linked)
        if not sum(sub.values()) and ext_of.get(nb):
            name += f" <small>({BEYOND})</small>"
        lines.append("| " + " | ".join([name] + prov + [str(sum(sub.values()))]
                                       + [str(sub[s]) for s in shown]
                                       + ([str(ext_of.get(nb, 0))] if beyond is not None else []))
                     + " |")
    lines.append("| " + " | ".join(
        ["**all chapters**"] + ([""] if with_prov else []) + [f"**{len(table)}**"]
        + [f'<a href="#{section_id(s, prefix)}"><strong>{counts[s]}</strong></a>' for s in shown]
        + ([f'<a href="#extension-results"><strong>{len(beyond)}</strong></a>']
           if beyond is not None else [])) + " |")
    return lines


#: the columns of a claims table (``{}``: the reference, the paper's value or a target)
CLAIM_COLUMNS = ("claim", "{}", "this book's value", "spread", "criterion", "margin", "status",
                 "robustness", "note")


def _claim_cell(r, chapters, linked, anchors, anchored=False) -> str:
    """The claim's id (a link to its row in its chapter's claims table when known),
    statement, and beneath, where it stands in the paper and its chapter. ``anchored``:
    the id carries the row's anchor in the report (:func:`row_id`)."""
    href = (anchors or {}).get(r["id"])
    rid = f' id="{row_id(r["id"])}"' if anchored else ""
    ident = (f'<a href="{href}" class="claim-link"{rid}><code>{r["id"]}</code></a>' if href
             else (f'<code{rid}>{r["id"]}</code>' if anchored else f"`{r['id']}`"))
    nb = str(r["notebook"])
    short = f"ch. {nb[:2]}" if nb[:2].isdigit() else None    # the summary gives the titles
    return (f"{ident}<br>{_plain(r['statement'])}<br><small>{_plain(r['where'])}, "
            f"{_chapter_ref(nb, chapters, linked, label=short)}</small>")


def _row(r, chapters, linked, anchors) -> str:
    unit = f" {r['unit']}" if r["unit"] and r["unit"] != "1" else ""   # "1": a pure number
    paper = f"{r['paper value']}{unit}"
    if r.get("kept") is False:
        paper += " → 0 (removed)"
    mine = r["this book's value"]
    book = f"{mine}{unit}" if mine else "—"
    return "| " + " | ".join((
        _claim_cell(r, chapters, linked, anchors, anchored=True), _plain(paper), _plain(book),
        _fold(r.get("spread") or ""), _fold(r.get("criterion") or ""),
        _plain(r.get("margin") or ""), _status_cell(r["status"]),
        _robustness_cell(r.get("robustness")), _note(r["note"]))) + " |"


def _fragile_part(table, chapters, linked, anchors, level, prefix) -> list:
    """The section of the fragile verdicts (id ``<prefix>-fragile``): each with its
    status, why it is fragile, its margin and spread. The status is plain text here, so
    that the page's status filter leaves this list alone."""
    sub = table[table["robustness"].map(robustness_kind) == FRAGILE] if "robustness" in table \
        else table.iloc[:0]
    lines = ["", f"({prefix}-{FRAGILE})=", f"{'#' * level} Fragile verdicts ({len(sub)})", ""]
    if not len(sub):
        return lines + ["No verdict flips under the seeds and alternatives its chapter ran, "
                        "nor lies within one spread of its threshold."]
    lines += ["A verdict is fragile when an alternative the chapter runs, or some of its "
              "seeds, give the other verdict, or when its margin to the threshold is within "
              "one spread (the standard deviation over the seeds).", "",
              "| claim | status | why fragile | margin | spread |", "| --- | --- | --- | --- | --- |"]
    for _, r in sub.iterrows():
        why = str(r["robustness"]).split(":", 1)[-1].strip()
        lines.append("| " + " | ".join((
            _claim_cell(r, chapters, linked, anchors), f"{SYMBOLS[r['status']]} {r['status']}",
            _plain(why), _plain(r.get("margin") or "—"), _fold(r.get("spread") or "—"))) + " |")
    return lines


def _ledger_part(table, chapters, linked, anchors, provenance, level, prefix,
                 reference="paper value", beyond=None) -> list:
    """Counts (of statuses and of robust and fragile verdicts), the summary table, the
    list of fragile verdicts (``<prefix>-fragile``) and one section per status
    (:data:`STATUS_ORDER`) of one ledger's rows; ``reference`` heads the column of the value each claim is judged
    against (the paper's value, or an extension claim's own target); ``beyond``: the
    rows that extend the paper, counted in the summary beside this ledger's
    (:func:`_summary`). Each count links to its status section."""
    order = list(chapters) + [n for n in dict.fromkeys(table["notebook"]) if n not in chapters]
    order = [n for n in order if (table["notebook"] == n).any()]
    robust = robustness_counts(table)
    lines = [f"**{len(table)} claims:** " + _counts_text(status_counts(table), prefix), "",
             f"**Verdicts recorded:** {robust[ROBUST]} robust, {robust[FRAGILE]} fragile "
             f'(<a href="#{prefix}-{FRAGILE}">listed below</a>), {robust[NOT_ASSESSED]} not '
             "assessed (no seeds, spread or alternative recorded with them).", ""]
    lines += _summary(table, order, chapters, linked, provenance, prefix, beyond=beyond)
    lines += _fragile_part(table, chapters, linked, anchors, level, prefix)
    rank = {n: i for i, n in enumerate(order)}
    for status in STATUS_ORDER:
        sub = table[table["status"] == status]
        if not len(sub):
            continue
        sub = sub.iloc[sub["notebook"].map(rank).argsort(kind="stable")]   # by chapter
        lines += ["", f"({section_id(status, prefix)})=",
                  f"{'#' * level} {SYMBOLS[status]} {status.capitalize()} ({len(sub)})", "",
                  "| " + " | ".join(CLAIM_COLUMNS).format(reference) + " |",
                  "| " + " | ".join("---" for _ in CLAIM_COLUMNS) + " |"]
        lines += [_row(r, chapters, linked, anchors) for _, r in sub.iterrows()]
    return lines


def render_markdown(table, chapters=None, linked=None, anchors=None, notes=None,
                    provenance=None) -> str:
    """The report as MyST markdown, a dashboard: the counts and a one-screen summary
    (rows chapters, columns statuses, totals), then one section per status, the
    differing claims first, then the results that extend the paper, then each
    chapter's full provenance.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`report`. Rows whose ``ledger`` column (when there is one) is
        ``"extension"`` are results that extend the paper: they get their own section,
        "Results that extend the paper", with the same columns and their own counts.
    chapters : dict, optional
        ``{notebook: title}``: the order and names of the chapters (notebooks of
        ``table`` missing here follow, named by themselves).
    linked : collection of str, optional
        Notebooks that are pages of this book: their names become links. Default: none
        (a link to a page the build left out would be a broken reference).
    anchors : dict, optional
        ``{claim id: href}``: the claim's id links there (its row in its chapter's claims table).
    notes : dict, optional
        ``{notebook: markdown}``: each chapter's full provenance, in the last section.
    provenance : dict, optional
        ``{notebook: one line}``: each chapter's provenance in the summary table (a
        column shown when given).

    Returns
    -------
    str
        Each row (columns :data:`CLAIM_COLUMNS`) shows the claim's id (a link when
        ``anchors`` has it), statement, where it stands in the paper and its chapter, the
        paper's value and this book's (with units), the spread over seeds, the criterion
        as an expression, the margin to the threshold (and in spreads), the status (a
        symbol and a CSS class ``claim-<status>``), the robustness (a fragile verdict's
        reason behind a click) and the note, which says why a claim differs; long
        texts fold (:func:`_fold`). The fragile verdicts are also listed in their own
        section (``claims-fragile``, ``ext-fragile``), before the status sections. The status sections carry the ids of
        :func:`section_id` (``claims-<status>``; ``ext-<status>`` for the extension).
    """
    chapters = dict(chapters or {})
    is_ext = is_extension(table)
    paper, ext = table[~is_ext], table[is_ext]
    lines = _ledger_part(paper, chapters, linked, anchors, provenance, 2, "claims",
                         beyond=ext if len(ext) else None)
    if len(ext):
        lines += ["", "(extension-results)=", "## Results that extend the paper", "",
                  "Results of this book that go beyond the paper (ids `ext.*`), each "
                  "judged by its own rule, counted apart from the paper's claims.", ""]
        lines += _ledger_part(ext, chapters, linked, anchors, provenance, 3, "ext", reference="target")
    shown = [n for n in list(chapters) + list(notes or {}) if (notes or {}).get(n)]
    if shown:
        lines += ["", "(chapter-provenance)=", "## Provenance of each chapter"]
        for nb in dict.fromkeys(shown):
            lines += ["", f"### {_cell(chapters.get(nb, nb))}", "",
                      f"Computed in {_chapter_ref(nb, chapters, linked, label='this chapter')} "
                      f"(`notebooks/{nb}.ipynb`).", "", notes[nb].rstrip("\n")]
    return "\n".join(lines) + "\n"
