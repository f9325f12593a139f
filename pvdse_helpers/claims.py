"""The claims ledger (``data/paper_claims.yaml``) and the values each chapter records.

The paper's numbers live only in the ledger. A notebook recomputes a claim and records
its own value through a :class:`Recorder`; the status (``reproduced``, ``differs``,
``not-reproduced-yet``) follows from the ledger's compare rule unless it is given. Each
notebook's records are written to ``$PVDSE_CLAIMS_DIR/<notebook>.json`` (the build, ``run``
and ``sweep`` set it to their own folders; a plain papermill run writes to
``<repo>/build/runs/claims/``, which the book never reads), and :func:`report` merges the ledger with every record into
the table of the book's reproduction page.

Compare rules (``compare.kind``):

``relative``
    ``|value - paper| <= tol * |paper|`` (element-wise for lists).
``absolute``
    ``|value - paper| <= tol`` (element-wise for lists).
``equal``
    equal to ``compare.expected`` if given, else to ``paper_value`` (floats to 1e-9
    relative; strings ignoring case and surrounding blanks; lists element-wise).
    A removed Table 1/2 entry has ``expected: 0``: its claim is that the threshold
    sets it to zero.
``at_most`` / ``at_least``
    ``value <= paper`` / ``value >= paper`` (the paper states a bound).
``qualitative``
    judged by the chapter against ``compare.criterion``: record a bool (True:
    reproduced, False: differs) or give ``status=`` explicitly.

Examples
--------
>>> rec = Recorder("02_identification")                     # doctest: +SKIP
>>> rec.record("table1.x1.dx1", -133.6)["status"]             # doctest: +SKIP
'reproduced'
"""
from __future__ import annotations

import json
import math
import os
import re
from numbers import Integral, Real
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[1]
LEDGER_PATH = REPO_ROOT / "data" / "paper_claims.yaml"
STATUSES = ("reproduced", "differs", "not-reproduced-yet")
COMPARE_KINDS = ("relative", "absolute", "equal", "at_most", "at_least", "qualitative")
NOTEBOOKS = ("01_models", "02_identification", "03_observability", "04_ukf",
             "05_sparsity_sweep", "06_noise_sweep", "07_parameter_change", "08_microgrid")
REQUIRED_KEYS = ("id", "where", "statement", "paper_value", "compare", "notebook")
OPTIONAL_KEYS = ("unit", "kept", "gamma")
NOT_YET_NOTE = "no chapter reproduces this yet"
_ID_RE = re.compile(r"^[a-z][a-z0-9_]*(\.[A-Za-z0-9_/]+)+$")


class LedgerError(ValueError):
    """The ledger file breaks its schema (the message names the claim and the key)."""


class UnknownClaimError(KeyError):
    """A record names a claim id the ledger does not have."""

    def __str__(self):
        return str(self.args[0]) if self.args else "unknown claim"


# --------------------------------------------------------------------------- ledger
def _is_value(v) -> bool:
    if isinstance(v, (bool, str)) or (isinstance(v, Real) and not isinstance(v, bool)):
        return True
    if isinstance(v, list):
        return all(_is_value(e) for e in v)
    return False


def validate_ledger(claims) -> list:
    """Check the ledger's schema and return its claims (a list of dicts).

    Checks: required keys (:data:`REQUIRED_KEYS`) and no unknown key, unique ids
    following the id scheme, ``paper_value`` a number, bool, string or list of those,
    a known compare kind with its arguments (``tol >= 0`` for relative/absolute, a
    ``criterion`` text for qualitative), a known notebook name, ``kept`` a bool
    where present (and required for Table 1/2 entries).

    Raises
    ------
    LedgerError
        Naming the claim and the broken rule.
    """
    if not isinstance(claims, list) or not claims:
        raise LedgerError("the ledger must hold a non-empty list under 'claims'")
    seen = set()
    for i, c in enumerate(claims):
        if not isinstance(c, dict):
            raise LedgerError(f"claim #{i} must be a mapping, got {c!r}")
        cid = c.get("id", f"#{i}")
        missing = [k for k in REQUIRED_KEYS if k not in c]
        if missing:
            raise LedgerError(f"claim {cid!r} lacks required key(s) {missing}")
        extra = sorted(set(c) - set(REQUIRED_KEYS) - set(OPTIONAL_KEYS))
        if extra:
            raise LedgerError(f"claim {cid!r} has unknown key(s) {extra}; allowed: "
                              f"{list(REQUIRED_KEYS + OPTIONAL_KEYS)}")
        if not isinstance(cid, str) or not _ID_RE.match(cid):
            raise LedgerError(f"claim id {cid!r} does not follow the id scheme "
                              "'<group>.<part>[.<part>]' (lower-case group)")
        if cid in seen:
            raise LedgerError(f"claim id {cid!r} appears more than once")
        seen.add(cid)
        for key in ("where", "statement"):
            if not isinstance(c[key], str) or not c[key].strip():
                raise LedgerError(f"claim {cid!r}: {key!r} must be a non-empty text")
        if not _is_value(c["paper_value"]):
            raise LedgerError(f"claim {cid!r}: paper_value must be a number, bool, string "
                              f"or list of those, got {c['paper_value']!r}")
        if c["notebook"] not in NOTEBOOKS:
            raise LedgerError(f"claim {cid!r}: notebook must be one of {list(NOTEBOOKS)}, "
                              f"got {c['notebook']!r}")
        _validate_compare(cid, c["compare"], c["paper_value"])
        if "kept" in c and not isinstance(c["kept"], bool):
            raise LedgerError(f"claim {cid!r}: 'kept' must be true or false")
        if cid.startswith(("table1.", "table2.")) and "kept" not in c:
            raise LedgerError(f"claim {cid!r}: Table entries need 'kept: true|false'")
        if "unit" in c and not isinstance(c["unit"], str):
            raise LedgerError(f"claim {cid!r}: 'unit' must be a text")
    return claims


def _validate_compare(cid, cmp, paper_value):
    if not isinstance(cmp, dict) or "kind" not in cmp:
        raise LedgerError(f"claim {cid!r}: compare must be a mapping with a 'kind'")
    kind = cmp["kind"]
    if kind not in COMPARE_KINDS:
        raise LedgerError(f"claim {cid!r}: compare kind must be one of {list(COMPARE_KINDS)}, "
                          f"got {kind!r}")
    allowed = {"relative": {"tol"}, "absolute": {"tol"}, "equal": {"expected"},
               "at_most": set(), "at_least": set(), "qualitative": {"criterion"}}[kind]
    extra = sorted(set(cmp) - {"kind"} - allowed)
    if extra:
        raise LedgerError(f"claim {cid!r}: compare kind {kind!r} takes only {sorted(allowed)}, "
                          f"got extra {extra}")
    if kind in ("relative", "absolute"):
        tol = cmp.get("tol")
        if isinstance(tol, bool) or not isinstance(tol, Real) or not tol >= 0:
            raise LedgerError(f"claim {cid!r}: compare {kind!r} needs tol >= 0, got {tol!r}")
        if not _numeric(paper_value):
            raise LedgerError(f"claim {cid!r}: compare {kind!r} needs a numeric paper_value")
    if kind in ("at_most", "at_least") and not _numeric(paper_value):
        raise LedgerError(f"claim {cid!r}: compare {kind!r} needs a numeric paper_value")
    if kind == "qualitative":
        crit = cmp.get("criterion")
        if not isinstance(crit, str) or not crit.strip():
            raise LedgerError(f"claim {cid!r}: a qualitative compare needs a 'criterion' text")
    if kind == "equal" and "expected" in cmp and not _is_value(cmp["expected"]):
        raise LedgerError(f"claim {cid!r}: compare 'expected' must be a plain value")


def _numeric(v) -> bool:
    if isinstance(v, list):
        return bool(v) and all(_numeric(e) for e in v)
    return isinstance(v, Real) and not isinstance(v, bool)


def load_ledger(path=None) -> list:
    """Read and validate the ledger; returns the list of claim dicts (ledger order).

    Parameters
    ----------
    path : str or Path, optional
        The YAML file; default ``data/paper_claims.yaml`` of the repository.
    """
    import yaml

    path = Path(path) if path is not None else LEDGER_PATH
    with open(path, encoding="utf-8") as fh:
        doc = yaml.safe_load(fh)
    if not isinstance(doc, dict) or "claims" not in doc:
        raise LedgerError(f"{path}: the ledger must be a mapping with a 'claims' list")
    return validate_ledger(doc["claims"])


def ledger_index(ledger=None) -> dict:
    """The ledger as ``{id: claim}``."""
    ledger = load_ledger() if ledger is None else ledger
    return {c["id"]: c for c in ledger}


# --------------------------------------------------------------------------- values
def to_plain(value):
    """A JSON-ready copy of ``value``: numpy scalars and arrays become Python numbers and
    lists, tuples become lists; non-finite floats become the strings 'nan', 'inf', '-inf'.

    Raises
    ------
    TypeError
        For anything that is not a number, bool, string, None or a sequence of those.
    """
    if isinstance(value, np.ndarray):
        return [to_plain(v) for v in value.tolist()] if value.ndim else to_plain(value.item())
    if isinstance(value, np.generic):
        return to_plain(value.item())
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, Integral):
        return int(value)
    if isinstance(value, Real):
        v = float(value)
        return v if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    raise TypeError(f"a claim value must be a number, bool, string or list, got {type(value).__name__}")


def _as_float(v):
    if isinstance(v, bool) or not isinstance(v, (Real, str)):
        return None
    try:
        return float(v)
    except ValueError:
        return None


def _pairs(value, paper):
    """Element pairs of two values of the same shape, or None when shapes differ."""
    if isinstance(paper, list):
        if not isinstance(value, list) or len(value) != len(paper):
            return None
        out = []
        for v, p in zip(value, paper):
            sub = _pairs(v, p)
            if sub is None:
                return None
            out.extend(sub)
        return out
    if isinstance(value, list):
        return None
    return [(value, paper)]


def _equal(v, p) -> bool:
    if isinstance(p, str) or isinstance(v, str):
        return isinstance(v, str) and isinstance(p, str) and v.strip().lower() == p.strip().lower()
    if isinstance(p, bool) or isinstance(v, bool):
        return v == p
    fv, fp = _as_float(v), _as_float(p)
    if fv is None or fp is None:
        return False
    return math.isclose(fv, fp, rel_tol=1e-9, abs_tol=1e-12)


def compare(claim: dict, value):
    """Status of ``value`` against ``claim`` by its compare rule, with a short reason.

    Returns
    -------
    status : str
        ``reproduced`` or ``differs``.
    reason : str
        What the comparison found (e.g. ``"deviation 3.1 % > tol 2 %"``); empty when
        nothing needs saying.

    Raises
    ------
    ValueError
        For a qualitative claim recorded without a bool (give ``status=`` instead).
    """
    cmp = claim["compare"]
    kind = cmp["kind"]
    value = to_plain(value)
    if kind == "qualitative":
        if not isinstance(value, bool):
            raise ValueError(f"claim {claim['id']!r} is qualitative ({cmp['criterion']}): "
                             "record True/False or give status= explicitly")
        return ("reproduced", "") if value else ("differs", "criterion not met: " + cmp["criterion"])
    target = cmp.get("expected", claim["paper_value"]) if kind == "equal" else claim["paper_value"]
    pairs = _pairs(value, target)
    if pairs is None:
        return "differs", f"shape differs from the paper's {target!r}"
    if kind == "equal":
        ok = all(_equal(v, p) for v, p in pairs)
        return ("reproduced", "") if ok else ("differs", f"expected {target!r}")
    nums = [(_as_float(v), float(p)) for v, p in pairs]
    if any(v is None or math.isnan(v) for v, _ in nums):
        return "differs", "value is not a finite number"
    if kind == "at_most":
        ok = all(v <= p for v, p in nums)
        return ("reproduced", "") if ok else ("differs", f"exceeds the paper's bound {target!r}")
    if kind == "at_least":
        ok = all(v >= p for v, p in nums)
        return ("reproduced", "") if ok else ("differs", f"below the paper's bound {target!r}")
    tol = float(cmp["tol"])
    if kind == "absolute":
        dev = max(abs(v - p) for v, p in nums)
        ok = dev <= tol
        return ("reproduced", "") if ok else ("differs", f"deviation {dev:.3g} > tol {tol:g}")
    devs = [abs(v - p) / abs(p) if p != 0 else (0.0 if v == 0 else math.inf) for v, p in nums]
    dev = max(devs)
    ok = dev <= tol
    return ("reproduced", "") if ok else ("differs", f"relative deviation {100 * dev:.3g} % "
                                                     f"> tol {100 * tol:g} %")


# --------------------------------------------------------------------------- records
def claims_dir(directory=None) -> Path:
    """Where records go: ``directory``, else ``$PVDSE_CLAIMS_DIR``, else ``build/runs/claims``
    (outside what the build publishes: only the build's own records reach the book)."""
    if directory is not None:
        return Path(directory)
    env = os.environ.get("PVDSE_CLAIMS_DIR")
    return Path(env) if env else REPO_ROOT / "build" / "runs" / "claims"


def anchor_id(claim_id: str) -> str:
    """The HTML id of the place in a chapter page that records ``claim_id``."""
    return "claim-" + re.sub(r"[^A-Za-z0-9_.-]", "-", claim_id)


def _show_anchor(claim_id: str):
    """In a Jupyter kernel, an invisible HTML anchor in the recording cell's output, so
    that the reproduction report can link to the cell that computed the value."""
    try:
        from IPython import get_ipython
    except ImportError:
        return
    shell = get_ipython()
    if shell is None or not hasattr(shell, "kernel"):
        return
    from IPython.display import display

    display({"text/html": f'<span id="{anchor_id(claim_id)}" class="pvdse-claim"></span>'},
            raw=True, metadata={"pvdse": {"claim": claim_id}})


class ClaimRecord(dict):
    """One record (a plain dict, as written to JSON) that shows as a single line.

    A notebook cell ending in ``rec.record(...)`` then shows
    ``table1.x1.dx1: reproduced (this book -133.6, paper -133.58)`` instead of the
    whole dictionary.
    """

    def __repr__(self) -> str:
        unit = f" {self['unit']}" if self.get("unit") else ""
        return (f"{self['id']}: {self['status']} (this book {self['value']!r}{unit}, "
                f"paper {self['paper_value']!r}{unit})")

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

    def record(self, id: str, value, status: str | None = None, note: str = "") -> "ClaimRecord":
        """Record this book's ``value`` for claim ``id``; returns the record.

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

        Raises
        ------
        UnknownClaimError
            When the ledger has no claim ``id``.
        ValueError
            For an unknown status, a ``differs`` without a note, or a value that
            cannot be serialised.
        """
        claim = self._ledger.get(id)
        if claim is None:
            raise UnknownClaimError(f"unknown claim id {id!r}: not in data/paper_claims.yaml")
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
        rec = ClaimRecord(id=id, value=plain, status=status, note=note,
                          paper_value=claim["paper_value"], unit=claim.get("unit", ""),
                          where=claim["where"], notebook=self.notebook)
        if id not in self._records:
            _show_anchor(id)
        self._records[id] = rec
        return rec

    @property
    def records(self) -> list:
        """The records so far, in recording order."""
        return list(self._records.values())

    def table(self):
        """The records as a pandas DataFrame: id, paper value, this book's value, status, note."""
        import pandas as pd

        cols = ["id", "where", "paper value", "this book's value", "unit", "status", "note"]
        rows = [[r["id"], r["where"], _fmt(r["paper_value"]), _fmt(r["value"]), r["unit"],
                 r["status"], r["note"]] for r in self._records.values()]
        return pd.DataFrame(rows, columns=cols)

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
    """Every record of every ``*.json`` file in the claims directory (sorted by file name)."""
    d = claims_dir(directory)
    out = []
    for path in sorted(d.glob("*.json")) if d.is_dir() else []:
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, list):
            raise ValueError(f"{path}: a claims file must hold a JSON list")
        for rec in data:
            if not isinstance(rec, dict) or not {"id", "value", "status", "note"} <= set(rec):
                raise ValueError(f"{path}: every record needs id, value, status and note")
            out.append({**rec, "_file": path.name})
    return out


# --------------------------------------------------------------------------- report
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


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(e) for e in v) + "]"
    return "" if v is None else str(v)


# symbols found in the common text fonts (DejaVu), so they render without emoji fonts
SYMBOLS = {"reproduced": "✓", "differs": "⚠", "not-reproduced-yet": "○"}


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


__all__ = ["Recorder", "load_ledger", "validate_ledger", "ledger_index", "compare",
           "load_records", "report", "render_markdown", "status_counts", "claims_dir",
           "to_plain", "anchor_id", "LedgerError", "UnknownClaimError", "STATUSES", "COMPARE_KINDS",
           "NOTEBOOKS", "NOT_YET_NOTE"]
