"""The claims ledgers (``data/paper_claims.yaml``, the paper's; ``data/extension_claims.yaml``,
the book's own results, ids ``ext.*``): loading, schema checks and compare rules.

The paper's numbers live only in the ledger. A notebook recomputes a claim and records
its own value through a :class:`Recorder`; the status (``reproduced``, ``differs``,
``not-reproduced-yet``) follows from the ledger's compare rule unless it is given. Each
notebook's records are written to ``$PVDSE_CLAIMS_DIR/<notebook>.json`` (default
``<repo>/build/claims/``), and :func:`report` merges the ledger with every record into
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

import copy
import math
import re
from numbers import Integral, Real
from pathlib import Path

import numpy as np
import yaml

from ..knobs.catalogue import SYSTEM_NAMES
from ..numtext import table_number

REPO_ROOT = Path(__file__).resolve().parents[2]


LEDGER_PATH = REPO_ROOT / "data" / "paper_claims.yaml"


#: the book's own results beyond the paper (ids ``ext.*``), in the same schema
EXTENSION_PATH = REPO_ROOT / "data" / "extension_claims.yaml"


#: the ledgers, by the name each claim carries in its ``ledger`` field
LEDGERS = {"paper": LEDGER_PATH, "extension": EXTENSION_PATH}


EXTENSION_PREFIX = "ext."


#: ``corrected``: the paper's printed statement is wrong (a typo in an equation); the book
#: uses the corrected form and verifies it against the paper's own tables. Distinct from
#: ``reproduced``, which would read as if the printed equation had been confirmed.
STATUSES = ("reproduced", "corrected", "differs", "not-reproduced-yet")


COMPARE_KINDS = ("relative", "absolute", "equal", "at_most", "at_least", "qualitative")


NOTEBOOKS = ("01_models", "02_identification", "03_observability", "04_ukf",
             "05_sparsity_sweep", "06_noise_sweep", "07_parameter_change", "08_microgrid",
             "09_methods", "10_noise_statistics", "11_own_record")


REQUIRED_KEYS = ("id", "where", "statement", "paper_value", "compare", "notebook")


OPTIONAL_KEYS = ("unit", "kept", "gamma", "ledger")


NOT_YET_NOTE = "no chapter reproduces this yet"


_ID_RE = re.compile(r"^[a-z][a-z0-9_]*(\.[A-Za-z0-9_/]+)+$")


class LedgerError(ValueError):
    """The ledger file breaks its schema (the message names the claim and the key)."""


class UnknownClaimError(KeyError):
    """A record names a claim id the ledger does not have."""

    def __str__(self):
        return str(self.args[0]) if self.args else "unknown claim"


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
        if "ledger" in c and c["ledger"] not in LEDGERS:
            raise LedgerError(f"claim {cid!r}: 'ledger' must be one of {list(LEDGERS)}, got {c['ledger']!r}")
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


_PARSED = {}


def _read_claims(path):
    """The ``claims`` of one ledger file, as a fresh copy (callers may change it).

    A chapter reads the ledgers several times (its claim rules, the figures' reference
    lines), so the parsed file is kept per process, keyed by the file's path, size and
    modification time (an edited ledger is read again). libyaml's safe loader parses it
    when PyYAML has it (the same document as ``yaml.safe_load``, about ten times faster).
    """
    path = Path(path)
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _PARSED:
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        with open(path, encoding="utf-8") as fh:
            doc = yaml.load(fh, Loader=loader)
        if not isinstance(doc, dict) or "claims" not in doc:
            raise LedgerError(f"{path}: the ledger must be a mapping with a 'claims' list")
        _PARSED[key] = doc["claims"]
    return copy.deepcopy(_PARSED[key])


def load_ledger(path=None) -> list:
    """Read and validate the ledgers; returns the list of claim dicts (ledger order).

    Parameters
    ----------
    path : str or Path, optional
        One YAML file. Default: both of the repository, ``data/paper_claims.yaml`` (the
        paper's claims) then ``data/extension_claims.yaml`` (the book's own, ids
        ``ext.*``); each claim then carries ``ledger``: ``"paper"`` or ``"extension"``,
        and an ``ext.`` id outside the extension ledger (or another id in it) is refused.
    """
    if path is not None:
        return validate_ledger(_read_claims(Path(path)))
    claims = []
    for name, p in LEDGERS.items():
        part = _read_claims(p)
        for c in part if isinstance(part, list) else []:
            # an entry without a text id is left to validate_ledger, which names what it lacks
            cid = c.get("id") if isinstance(c, dict) else None
            if isinstance(cid, str) and cid.startswith(EXTENSION_PREFIX) != (name == "extension"):
                raise LedgerError(f"claim {cid!r} in {p.name}: ids prefixed {EXTENSION_PREFIX!r} "
                                  f"belong to {EXTENSION_PATH.name}, and only they")
        claims.extend(part if isinstance(part, list) else [part])
    claims = validate_ledger(claims)
    for c in claims:
        c["ledger"] = "extension" if c["id"].startswith(EXTENSION_PREFIX) else "paper"
    return claims


def ledger_index(ledger=None) -> dict:
    """The ledger as ``{id: claim}``."""
    ledger = load_ledger() if ledger is None else ledger
    return {c["id"]: c for c in ledger}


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
    # an extension claim's bound is this book's target, not a figure of the paper
    whose = "the target" if claim.get("ledger") == "extension" else "the paper's bound"
    if kind == "at_most":
        ok = all(v <= p for v, p in nums)
        return ("reproduced", "") if ok else ("differs", f"exceeds {whose} {target!r}")
    if kind == "at_least":
        ok = all(v >= p for v, p in nums)
        return ("reproduced", "") if ok else ("differs", f"below {whose} {target!r}")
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


def _fmt_measured(v) -> str:
    """A value this book measured, as the claims tables show it: a float to four
    significant digits like every table of the book
    (:func:`pvdse_helpers.numtext.table_number`), anything else as :func:`_fmt`. A
    paper value keeps the digits the paper prints (:func:`_fmt`)."""
    if isinstance(v, float):
        return table_number(v)
    if isinstance(v, list):
        return "[" + ", ".join(_fmt_measured(e) for e in v) + "]"
    return _fmt(v)


def _fmt(v) -> str:
    if isinstance(v, str) and v in SYSTEM_NAMES:        # a plant's code name, as the book writes it
        return v.replace("_", "-")
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(e) for e in v) + "]"
    return "" if v is None else str(v)
