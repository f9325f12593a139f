"""The values each chapter records: :class:`Recorder` and the records on disk.

A notebook recomputes a claim and records its own value through a :class:`Recorder`;
the status follows from the ledger's compare rule (:func:`.ledger.compare`) unless it is
given. Each notebook's records are written to ``$PVDSE_CLAIMS_DIR/<notebook>.json``
(default ``<repo>/build/claims/``).
"""
from __future__ import annotations

import functools
import json
import math
import os
import re
from html import escape
from pathlib import Path

from ..numtext import symbol_text

from .evidence import NOT_ASSESSED, criterion_text, evidence
from .ledger import (NOTEBOOKS, REPO_ROOT, STATUSES, UnknownClaimError, _fmt, _fmt_measured,
                     compare, ledger_index, to_plain)


def claims_dir(directory=None) -> Path:
    """Where records go: ``directory``, else ``$PVDSE_CLAIMS_DIR``, else ``build/runs/claims``
    (outside what the build publishes: only the build's own records reach the book)."""
    if directory is not None:
        return Path(directory)
    env = os.environ.get("PVDSE_CLAIMS_DIR")
    return Path(env) if env else REPO_ROOT / "build" / "runs" / "claims"


def anchor_id(claim_id: str) -> str:
    """The HTML id of the row of ``claim_id`` in its chapter's claims table (the table
    :meth:`Recorder.table` shows), which the reproduction report links to."""
    return "claim-" + re.sub(r"[^A-Za-z0-9_.-]", "-", claim_id)


#: the ``DataFrame.attrs`` key that marks a table of claim records (a column ``id``): its
#: HTML gives every row the claim's anchor (:func:`anchor_rows`)
CLAIMS_TABLE_ATTR = "pvdse_claim_rows"


def anchor_rows(html: str, ids) -> str:
    """``html`` (one table) with its body rows, in order, carrying the anchors of ``ids``:
    ``id`` (:func:`anchor_id`), ``data-claim`` (the claim id) and the class ``claim-row``,
    so that a link to the claim lands on its row (and the page's ``:target`` style marks
    it). Rows beyond ``ids`` are left alone."""
    ids = [str(i) for i in ids]
    head, sep, body = html.partition("<tbody")
    if not sep:
        return html
    parts = re.split(r"<tr(?=[\s>])", body)
    out = [parts[0]]
    for k, part in enumerate(parts[1:]):
        if k < len(ids):
            cid = ids[k]
            attrs = f' id="{anchor_id(cid)}" data-claim="{escape(cid)}" class="claim-row"'
            # a class the row already has joins the anchor's
            m = re.match(r'([^>]*?)\sclass="([^"]*)"', part)
            if m:
                part = m.group(1) + part[m.end():]
                attrs = attrs[:-1] + " " + m.group(2) + '"'
            part = attrs + part
        out.append(part)
    return head + sep + "<tr".join(out)


@functools.cache
def _claims_table_type():
    """The DataFrame type of :meth:`Recorder.table` (made once, when pandas is first needed)."""
    # pandas takes about 0.5 s (python -X importtime), which importing the plots needs not
    import pandas as pd

    class ClaimsTable(pd.DataFrame):
        """A table of claim records (:meth:`Recorder.table`): a DataFrame shown by
        :func:`claims_table_html` (each row with its claim's
        anchor); the book's own table printer,
        :func:`pvdse_helpers.plots.style.table_html`, does the same by ``attrs``."""

        @property
        def _constructor(self):
            return ClaimsTable

        def _repr_html_(self):
            if "id" not in self:
                return super()._repr_html_()
            return claims_table_html(self)

    return ClaimsTable


class ClaimRecord(dict):
    """One record (a plain dict, as written to JSON) that shows as a single line.

    A notebook cell ending in ``rec.record(...)`` then shows
    ``table1.x1.dx1: reproduced (this book -133.6, paper -133.58)`` (values as the claims
    tables write them: yes/no, the plants' names in words) instead of the whole dictionary.
    """

    def __repr__(self) -> str:
        unit = f" {self['unit']}" if self.get("unit") else ""
        robust = self.get("robustness")
        tail = f"; {robust}" if robust and robust != NOT_ASSESSED else ""
        return (f"{self['id']}: {self['status']} (this book {_fmt_measured(self['value'])}{unit}, "
                f"paper {_fmt(self['paper_value'])}{unit}{tail})")

    def _repr_pretty_(self, printer, cycle):  # IPython's text/plain display
        printer.text(repr(self))


class Recorder:
    """Collects one notebook's reproduced values of ledger claims.

    Parameters
    ----------
    notebook : str
        The notebook's name without extension (e.g. ``"02_identification"``); one of
        :data:`NOTEBOOKS`.
    ledger : list of dict, optional
        A ledger already loaded (default: :func:`load_ledger`).

    Examples
    --------
    >>> rec = Recorder("01_models")                                   # doctest: +SKIP
    >>> rec.record("model.b_columns", True, note="B rebuilt with 6 columns")  # doctest: +SKIP
    >>> path = rec.save()                                              # doctest: +SKIP
    """

    def __init__(self, notebook: str, ledger=None):
        if notebook not in NOTEBOOKS:
            raise ValueError(f"notebook must be one of {list(NOTEBOOKS)}, got {notebook!r}")
        self.notebook = notebook
        self._ledger = ledger_index(ledger)
        self._records = {}

    def claim(self, id: str) -> dict:
        """The ledger entry of claim ``id`` that :meth:`record` judges by."""
        claim = self._ledger.get(id)
        if claim is None:
            raise UnknownClaimError(f"unknown claim id {id!r}: not in data/paper_claims.yaml "
                                    "nor data/extension_claims.yaml")
        return claim

    def record(self, id: str, value, status: str | None = None, note: str = "", *,
               samples=None, spread=None, alternatives=None, quantity=None) -> "ClaimRecord":
        """Record this book's ``value`` for claim ``id`` with the evidence of its verdict;
        returns the record.

        Parameters
        ----------
        id : str
            A claim id of the ledger.
        value : number, bool, str, list or numpy scalar/array
            The value the chapter computed, in the claim's unit.
        status : {'reproduced', 'differs', 'not-reproduced-yet'}, optional
            Default: from the ledger's compare rule. ``differs`` needs a ``note``.
        note : str
            Why it differs, or how the value was obtained. A computed ``differs`` gets
            the comparison's finding appended.
        samples : sequence, optional
            The per-seed (or per-draw) values ``value`` summarises, each of the value's
            shape (bools for a qualitative claim, or numbers of its ``quantity``). The
            record keeps their spread (n, min, max, mean, standard deviation, 95 %
            t-interval of the mean for n >= 3) and how many of them flip the verdict.
        spread : number or list, optional
            The standard deviation over seeds [claim's unit], when the samples are not
            at hand (not with ``samples``).
        alternatives : mapping, optional
            ``{label: value}``: the same quantity under each alternative the chapter
            runs (another measurement stream, method variant, excitation, seed set);
            each is judged by the same compare rule.
        quantity : mapping or str, optional
            For a qualitative claim, what was measured: ``{"name", "value"}`` and
            optionally ``"unit"`` and a threshold ``"at_most"`` or ``"at_least"`` (which
            gives the verdict a margin); or the measurement in words (no margin).

        The record then holds ``criterion``, ``quantity``, ``spread``, ``margin``,
        ``margin_spreads``, ``alternatives``, ``samples_flip`` and ``robustness``
        (:func:`.evidence.evidence` defines each).

        Raises
        ------
        UnknownClaimError
            When the ledger has no claim ``id``.
        ValueError
            For an unknown status, a ``differs`` without a note, or a value that
            cannot be serialised.
        """
        claim = self.claim(id)
        try:
            plain = to_plain(value)
        except TypeError as err:
            raise ValueError(f"claim {id!r}: {err}") from None
        note = str(note or "")
        if status is None:
            status, reason = compare(claim, plain)
            if status == "differs" and reason:
                note = f"{note} ({reason})" if note else reason
        elif status not in STATUSES:
            raise ValueError(f"status must be one of {list(STATUSES)}, got {status!r}")
        elif status == "differs" and not note.strip():
            raise ValueError(f"claim {id!r}: a 'differs' status needs the reason in note")
        try:
            proof = evidence(claim, plain, status, samples=samples, spread=spread,
                             alternatives=alternatives, quantity=quantity)
        except (TypeError, ValueError) as err:
            raise ValueError(f"claim {id!r}: {err}") from None
        rec = ClaimRecord(id=id, value=plain, status=status, note=note,
                          paper_value=claim["paper_value"], unit=claim.get("unit", ""),
                          where=claim["where"], notebook=self.notebook,
                          ledger=claim.get("ledger", "paper"), **proof)
        if samples is not None:                # the draws themselves, beside their spread
            rec["samples"] = to_plain(list(samples))
        self._records[id] = rec
        return rec

    @property
    def records(self) -> list:
        """The records so far, in recording order."""
        return list(self._records.values())

    def table(self):
        """The records as a pandas DataFrame: id, where, paper value, this book's value, unit
        (left out when no record has one), status, robustness (left out when no record
        carries evidence, :mod:`.evidence`), note. In a notebook each row carries its
        claim's anchor (:func:`anchor_rows`), the target of the report's links."""
        # pandas takes about 0.5 s (python -X importtime), which importing the plots needs not
        import pandas as pd

        cols = ["id", "where", "paper value", "this book's value", "unit", "status", "robustness",
                "note"]
        rows = [[r["id"], r["where"], _fmt(r["paper_value"]), _fmt_measured(r["value"]), r["unit"],
                 r["status"], r.get("robustness", NOT_ASSESSED), r["note"]]
                for r in self._records.values()]
        table = pd.DataFrame(rows, columns=cols)
        if not table["unit"].astype(str).str.strip().any():
            table = table.drop(columns="unit")
        if (table["robustness"] == NOT_ASSESSED).all():
            table = table.drop(columns="robustness")
        table = _claims_table_type()(table)
        table.attrs[CLAIMS_TABLE_ATTR] = True
        return table

    def save(self, directory=None) -> Path:
        """Write the records to ``<directory>/<notebook>.json`` and return the path.

        ``directory`` defaults to ``$PVDSE_CLAIMS_DIR``, else ``<repo>/build/runs/claims``.
        """
        out = claims_dir(directory)
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"{self.notebook}.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.records, indent=1, allow_nan=False) + "\n", encoding="utf-8")
        os.replace(tmp, path)
        return path


def load_records(directory=None) -> list:
    """Every record of every ``*.json`` file in the claims directory (sorted by file name).

    A record written before the evidence fields existed reads with their defaults
    (:data:`EVIDENCE_DEFAULTS`; its criterion generated from the ledger's rule)."""
    d = claims_dir(directory)
    out, index = [], None
    for path in sorted(d.glob("*.json")) if d.is_dir() else []:
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, list):
            raise ValueError(f"{path}: a claims file must hold a JSON list")
        for rec in data:
            if not isinstance(rec, dict) or not {"id", "value", "status", "note"} <= set(rec):
                raise ValueError(f"{path}: every record needs id, value, status and note")
            if index is None and "criterion" not in rec:     # an old record: the ledger's rule
                index = ledger_index()
            out.append({**with_evidence_defaults(rec, index), "_file": path.name})
    return out


#: the evidence fields of a record and their value in a record written before them
EVIDENCE_DEFAULTS = {"criterion": None, "quantity": None, "spread": None, "margin": None,
                     "margin_spreads": None, "alternatives": None, "samples_flip": None,
                     "robustness": NOT_ASSESSED}


def with_evidence_defaults(rec: dict, index=None) -> dict:
    """``rec`` with the evidence fields a record written before them lacks: none of
    the evidence, ``robustness`` "not assessed", and the criterion generated from the
    claim's rule when ``index`` (``{id: claim}``, :func:`ledger_index`) has it."""
    out = {**EVIDENCE_DEFAULTS, **rec}
    claim = (index or {}).get(rec.get("id"))
    if out["criterion"] is None and claim:
        out["criterion"] = criterion_text(claim)
    return out


#: a note longer than this many characters shows its first clause, the rest on a click
CLAIMS_NOTE_SHORT = 160


def fold_html(text, short=CLAIMS_NOTE_SHORT) -> str:
    """A note as HTML: in full when short, else its first clause (up to the last "; "
    within ``short`` characters, else the last ", " or space) with the rest in a
    ``<details>`` element; the text escaped."""
    text = str(text)
    if len(text) <= short:
        return escape(text)
    cut = text.rfind("; ", 0, short)
    if cut < 40:
        cut = text.rfind(", ", 0, short)
    if cut < 40:
        cut = text.rfind(" ", 0, short)
    head, rest = text[:cut + 1], text[cut + 1:].lstrip()
    return f"<details><summary>{escape(head)} <em>(more)</em></summary>{escape(rest)}</details>"


def claims_table_html(df) -> str:
    """A chapter's claim records (:meth:`pvdse_helpers.paper.Recorder.table`) as HTML for
    the page's column, in five columns: the claim (its id, broken at its dots, and where
    it stands in the paper), the paper's value, this book's (each with the unit), the
    status with the robustness beneath it, and the note; a long note or robustness shows
    its first clause, the rest on a click (:func:`fold_html`). Each row carries its
    claim's anchor (:func:`anchor_rows`); the sentences are
    in the book's spelling (:func:`claims_text`)."""
    df = claims_text(df)

    def get(r, col):
        v = r.get(col, "")
        return "" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)

    rows = []
    for _, r in df.iterrows():
        ident = escape(get(r, "id")).replace(".", ".<wbr>").replace("_", "_<wbr>")
        unit = get(r, "unit")
        unit = f" {escape(unit)}" if unit and unit != "1" else ""
        robust = get(r, "robustness")
        robust = f"<br><small>{fold_html(robust, 40)}</small>" if robust else ""
        where = f"<br><small>{escape(get(r, 'where'))}</small>" if get(r, "where") else ""
        cells = (f"<code>{ident}</code>{where}", escape(get(r, "paper value")) + unit,
                 escape(get(r, "this book's value")) + unit,
                 f'<span class="claim-{escape(get(r, "status"))}">{escape(get(r, "status"))}</span>'
                 + robust,
                 fold_html(get(r, "note")))
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    head = "".join(f"<th>{h}</th>" for h in ("claim", "paper value", "this book's value",
                                             "status", "note"))
    html = (f'<table class="dataframe claims-table"><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table>")
    return anchor_rows(html, df["id"])


def claims_text(df):
    """A table of claim records with :func:`symbol_text` on every text column but the id
    and the status (their words are the ledger's own)."""
    return df.assign(**{c: df[c].map(symbol_text) for c in df.columns
                        if c not in ("id", "status") and df[c].map(type).eq(str).any()})
