"""Every number a chapter's prose (or the intro) states about a result is glued from the
run, never typed.

The rule, applied to every markdown cell of every chapter notebook and to
``book/intro.md``. A number (digits, optionally signed, with a decimal part or an
exponent, standing alone: ``x1``, ``PV3``, ``2n`` or ``I_{7}`` are names, not numbers)
is allowed when it is

1. glued: inside a ``{glue:...}`` role or directive, or a MyST substitution
   ``{{ name }}`` (the counts of claims the build computes from the records);
2. not prose: inside math (``$...$``, ``$$...$$``: the equations and their constants;
   but a number after ``\\approx`` in math is a computed value and follows the rules
   below), inline code or a code block (commands, names, settings), a link's target,
   an HTML tag or comment, a citation or cross-reference role;
3. a reference: after ``Table``, ``Fig.``, ``Figure``, ``Section``, ``eq.``/``eqs.``,
   ``Algorithm``, ``Theorem``, ``Assumption``, ``chapter``, ``Case study`` (with
   ranges and lists, ``eqs. 23-28``, ``Tables 1 and 2``, ``Section III-3``);
4. a year (1900 to 2100, integer);
5. a small count: an integer from -10 to 10;
6. a fixed fact of the set-up or of the paper: a value of the chapter's configuration
   schema (a knob's default or paper value, ``pvdse_helpers/config/chapters.py``),
   a ``paper_value`` or compare tolerance of ``data/paper_claims.yaml`` (any chapter's),
   a parameter of the paper's plant (``PVParams``) or of the operating point the
   controllers hold (``OperatingPoint.default``: the 1500 V DC link, the 800 V grid),
   as written to its shown precision and in any SI prefix (``0.1 ms`` is the knob
   ``dt = 1e-4`` s; ``2 %`` is the tolerance 0.02).

Everything else fails, naming the chapter, the cell and the number. Typed numbers a
chapter still states are listed in :data:`KNOWN` until they are glued; an entry
that no longer occurs fails too, so that the list only shrinks.

The rule is practical, not a proof: a result that happens to equal a fixed fact (or a
small count) passes, so a chapter glues its small results too (ranks, counts of units).
"""
import functools
import json
import math
import re
from dataclasses import fields

import pytest
import yaml

from conftest import ROOT

#: typed numbers still in the prose of a chapter (each to be glued); the
#: test fails when one of them no longer occurs, so remove it from here then
KNOWN: dict = {}     # e.g. {"02_identification": ["62"]}: none left

#: the number token: optionally signed digits, a decimal part, an exponent; not part of
#: a name or of a longer token
NUMBER = re.compile(r"(?<![\w.^_{/\\-])[-−]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w.]?\w)")

_REMOVE = [
    re.compile(r"```.*?```|~~~.*?~~~", re.S),                  # code blocks
    re.compile(r"<!--.*?-->", re.S),                          # HTML comments
    re.compile(r"\$\$.*?\$\$", re.S),                          # display math
    re.compile(r"(?<!\\)\$(?:\\.|[^$\\])+\$"),                 # inline math
    re.compile(r"\{glue(?::\w+)?\}`[^`]*`"),                  # glue roles
    re.compile(r"^:::?\{glue(?::\w+)?\}.*$", re.M),            # glue directives
    re.compile(r"\{\{[^}]*\}\}"),                             # substitutions
    re.compile(r"\{\w+(?::\w+)?\}`[^`]*`"),                   # other roles (cite, ref, ...)
    re.compile(r"`[^`]*`"),                                   # inline code
    re.compile(r"\]\([^)]*\)"),                               # link targets
    re.compile(r"<[^>]+>"),                                   # HTML tags
    re.compile(r"^\([\w.-]+\)=\s*$", re.M),                   # MyST targets
]
_REF_WORDS = (r"Tables?|Figs?\.|Figures?|Sections?|[Ee]qs?\.|[Ee]quations?|Algorithms?|"
              r"Theorems?|Assumptions?|[Cc]hapters?|Case stud(?:y|ies)")
_NUM = r"\(?[IVX]*-?\d+[a-z]?\)?"
REFERENCE = re.compile(rf"\b(?:{_REF_WORDS})\s+{_NUM}(?:(?:\s*(?:,|and|to|-|–)\s*){_NUM})*"
                       rf"|\b(?:{_REF_WORDS})\s+\({_NUM}(?:,\s*{_NUM})*\)")


def prose(text: str) -> str:
    """``text`` with everything that is not prose (rule 2) and every reference (rule 3)
    blanked out."""
    for pattern in _REMOVE:
        text = pattern.sub(" ", text)
    return REFERENCE.sub(" ", text)


def _numbers(value):
    """The finite numbers in a configuration or ledger value (lists flattened, numeric
    strings read)."""
    if isinstance(value, bool) or value is None:
        return
    if isinstance(value, (int, float)):
        if math.isfinite(value):
            yield float(value)
    elif isinstance(value, str):
        for m in NUMBER.finditer(value):
            yield float(m.group().replace("−", "-"))
    elif isinstance(value, dict):
        for v in value.values():
            yield from _numbers(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _numbers(v)


def fixed_facts(notebook=None) -> set:
    """Rule 6's values: the chapter's schema, the ledger's paper values and tolerances,
    the paper's plant parameters and the operating point's set values."""
    from pvdse_helpers.config import chapter
    from pvdse_helpers.systems import PVParams
    from pvdse_helpers.systems.control import OperatingPoint

    out = set()
    if notebook:
        try:
            schema = chapter(notebook)
        except (KeyError, ValueError):
            schema = None
        for knob in schema.knobs if schema else ():
            for attr in ("default", "paper"):
                out.update(_numbers(getattr(knob, attr, None)))
    ledger = yaml.safe_load((ROOT / "data" / "paper_claims.yaml").read_text())["claims"]
    for claim in ledger:
        out.update(_numbers(claim.get("paper_value")))
        out.update(_numbers((claim.get("compare") or {}).get("tol")))
    for p in (PVParams(), OperatingPoint.default("single_stage"), OperatingPoint.default("two_stage")):
        out.update(float(getattr(p, f.name)) for f in fields(p)
                   if isinstance(getattr(p, f.name), (int, float)))
    return out


def _matches(written: str, value: float, percent: bool) -> bool:
    """``written`` states ``value`` to its shown precision, in some SI prefix (and as a
    percentage when ``percent``)."""
    x = float(written.replace("−", "-"))
    decimals = len(written.split(".")[1]) if "." in written and "e" not in written.lower() else 0
    half = 0.5 * 10.0 ** -decimals
    scales = [10.0 ** (3 * k) for k in range(-4, 5)] + ([100.0] if percent else [])
    for s in scales:
        v = value * s
        if abs(x - v) <= half * (1 + 1e-9) and abs(x - v) <= 0.01 * abs(v) + 1e-12:
            return True
    return False


def allowed(written: str, facts, percent=False) -> bool:
    """Rules 4 to 6 for one number as written."""
    x = float(written.replace("−", "-"))
    if x == int(x) and "." not in written and "e" not in written.lower():
        if abs(x) <= 10 or 1900 <= x <= 2100:
            return True
    return any(_matches(written, v, percent) for v in facts if v != 0 or x == 0)


MATH = re.compile(r"\$\$.*?\$\$|(?<!\\)\$(?:\\.|[^$\\])+\$", re.S)
APPROX = re.compile(r"\\approx\s*(" + NUMBER.pattern + ")")


def typed_numbers(text: str, facts) -> list:
    """The numbers of ``text`` (one markdown cell) that break the rule, in order (those
    after ``\\approx`` in math first)."""
    code_free = _REMOVE[0].sub(" ", _REMOVE[1].sub(" ", text))
    out = [m.group(1) for math_ in MATH.findall(code_free) for m in APPROX.finditer(math_)
           if not allowed(m.group(1), facts)]
    clean = prose(text)
    for m in NUMBER.finditer(clean):
        percent = clean[m.end():m.end() + 2].strip().startswith("%")
        if not allowed(m.group(), facts, percent):
            out.append(m.group())
    return out


# ------------------------------------------------------------------ the rule itself
@functools.lru_cache(maxsize=None)
def _facts(nb):
    return fixed_facts(nb)


@pytest.mark.parametrize("text, bad", [
    ("The error is 0.0042 at the largest sigma.", ["0.0042"]),
    ("The filter runs 37.5 times faster than real time.", ["37.5"]),
    ("The rank is 4 of 6, see Table 1 and eqs. 23-28 and Section III-3.", []),
    ("An error of {glue:text}`err:.3g` V and $x = 0.123$ and `gamma = 23.5`.", []),
    ("In 2024 the paper; chapters (03, 04, 05, 07, 08) need one model.", []),
    ("PV1 to PV7, x1..x7, u6 and 2n+1 points are names.", []),
    ("Counts from the records: {{ claims_differs }} differ.", []),
    ("A typed -15 1/s pole and a 62 Hz resonance.", ["-15", "62"]),
    ("They resonate at $1/(2\\pi\\sqrt{L C}) \\approx 62$ Hz.", ["62"]),
])
def test_the_rule_finds_typed_numbers(text, bad):
    assert typed_numbers(text, _facts("04_ukf")) == bad


def test_fixed_facts_of_the_set_up_are_allowed():
    facts = _facts("04_ukf")
    # the knob dt = 1e-4 s in ms, the ledger's 2 % tolerance, the plant's L = 26.2 mH
    assert typed_numbers("a step of 0.1 ms, within 2 %, L = 26.2 mH, R = 3.5 ohm", facts) == []
    # the same digits that are not such a value (2.5 %, 26.3 mH) fail
    assert typed_numbers("within 2.7 %, L = 26.3 mH", facts) == ["2.7", "26.3"]
    # a fact matches to the precision the number shows: 26 mH is 26.2 mH rounded, 27 is not
    assert allowed("26", facts) and allowed("26.2", facts)
    assert not allowed("27", facts) and not allowed("26.25", facts)


# ------------------------------------------------------------------ applied to the book
def _pages():
    pages = sorted((ROOT / "notebooks").glob("*.ipynb")) + [ROOT / "book" / "intro.md"]
    return pages


def _cells(path):
    if path.suffix == ".md":
        return [(0, path.read_text(encoding="utf-8"))]
    nb = json.loads(path.read_text(encoding="utf-8"))
    return [(i, "".join(c.get("source", ""))) for i, c in enumerate(nb["cells"])
            if c.get("cell_type") == "markdown"]


@pytest.mark.parametrize("path", _pages(), ids=[p.stem for p in _pages()])
def test_prose_states_no_typed_number(path):
    facts = _facts(path.stem if path.suffix == ".ipynb" else None)
    found = [(i, n) for i, text in _cells(path) for n in typed_numbers(text, facts)]
    known = list(KNOWN.get(path.stem, []))
    bad = []
    for i, n in found:
        if n in known:
            known.remove(n)
        else:
            bad.append(f"{path.name}: markdown cell {i} states {n!r}, neither glued nor a "
                       "fixed fact of the set-up (glue it: tests/test_prose_numbers.py)")
    assert not bad, "\n".join(bad)
    assert not known, (f"{path.name}: KNOWN lists typed numbers that no longer occur "
                       f"({known}): remove them from KNOWN in tests/test_prose_numbers.py")


#: a text glue from another document: ``{glue:text}`path::key:format` ``; MyST-NB splits
#: off the format at the last colon, so ``path::key`` alone reads as the key ``path:``
#: with the format ``key`` (a build warning, and the value never reaches the page)
_CROSS_GLUE = re.compile(r"\{glue:text\}`([^`]*::[^`]*)`")


@pytest.mark.parametrize("path", _pages(), ids=[p.stem for p in _pages()])
def test_a_glue_from_another_document_names_its_format(path):
    bad = [(i, role) for i, text in _cells(path) for role in _CROSS_GLUE.findall(text)
           if ":" not in role.split("::", 1)[1]]
    assert not bad, (f"{path.name}: {bad}: a {{glue:text}} from another document needs a format "
                     "after its key (':s' for text, ':d', ':.3g', ...)")
