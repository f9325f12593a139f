"""Numbers and units as the book prints them: one rule for the claims tables (:mod:`.claimdata.ledger`)
and the figures' and chapters' tables (:mod:`.plots.style`), so both read alike; and a list
as the pages' sentences write it (:func:`listed`)."""
from __future__ import annotations

import math
import re

#: what a table shows for a missing value (NaN), styled or not
MISSING = "\u2014"


def table_number(v) -> str:
    """A float as a table shows it: four significant digits, all the integer digits up
    to 1e6 (12301, not 1.23e+04), exponent notation outside [1e-3, 1e6), a dash for NaN.

    >>> [table_number(v) for v in (0.2, 5.0, -38.167939, 12300.517444, 2.259296e22, 1e-5, -0.0, float("nan"))]
    ['0.2', '5', '-38.17', '12301', '2.259e+22', '1e-05', '0', '—']
    """
    v = float(v)
    if math.isnan(v):
        return MISSING
    a = abs(v)
    if a == 0:
        return "0"                   # -0.0 too: a sign on zero says nothing to a reader
    if math.isinf(v):
        return f"{v:g}"
    if 1e-3 <= a < 1e6:
        return f"{v:.{max(4, int(math.floor(math.log10(a))) + 1)}g}"
    return f"{v:.4g}"


#: units as a reader reads them: the code writes them in ASCII (``ohm``, ``V^2``)
_UNIT_SYMBOLS = ((re.compile(r"\bohms?\b"), "Ω"), (re.compile(r"\^2\b"), "²"),
                 (re.compile(r"\^3\b"), "³"))


def unit_symbols(text):
    """``text`` with its ASCII units in the book's one spelling: ``ohm`` as Ω, ``V^2`` as
    V² (anything not a text is returned as it is).

    >>> unit_symbols("R [ohm]; Q [A^2 or V^2]")
    'R [Ω]; Q [A² or V²]'
    """
    if not isinstance(text, str):
        return text
    for pat, sym in _UNIT_SYMBOLS:
        text = pat.sub(sym, text)
    return text


def symbol_text(text):
    """A sentence of a claims table (a statement, a note) in the book's one spelling: its
    units by :func:`unit_symbols` and the grid frequency ``w0`` as ω0.

    >>> symbol_text("physics -w0; Rg = 2.9 ohm")
    'physics -ω0; Rg = 2.9 Ω'
    """
    if not isinstance(text, str):
        return text
    return re.sub(r"\bw0\b", "ω0", unit_symbols(text))


def listed(items) -> str:
    """``"a, b and c"`` (for the pages' sentences); ``""`` for no items.

    >>> listed(["a", "b", "c"]), listed([1]), listed([])
    ('a, b and c', '1', '')
    """
    items = [str(i) for i in items]
    if not items:
        return ""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def counted(n, singular, plural=None) -> str:
    """A count and its noun, singular for one: ``"1 system"``, ``"3 systems"``.

    >>> counted(1, "system"), counted(3, "record"), counted(2, "child", "children")
    ('1 system', '3 records', '2 children')
    """
    n = int(n)
    return f"{n} {singular if n == 1 else (plural or singular + 's')}"


def best_of(n, noun="run") -> str:
    """What a timing kept, in words: ``"the best of 3 runs"``, ``"its one timed run"`` for one.

    >>> best_of(3), best_of(1)
    ('the best of 3 runs', 'its one timed run')
    """
    n = int(n)
    return f"its one timed {noun}" if n == 1 else f"the best of {counted(n, noun)}"


def span(low, high, fmt="{:g}") -> str:
    """A range as a sentence writes it: ``"17 to 20"``, one value when both ends print
    alike (``"29"``, not ``"29 to 29"``).

    >>> span(17, 20), span(29, 29), span(0.1234, 0.1236, "{:.2f}")
    ('17 to 20', '29', '0.12')
    """
    lo, hi = fmt.format(low), fmt.format(high)
    return lo if lo == hi else f"{lo} to {hi}"


def yes_no(value) -> str:
    """A boolean as a sentence writes it: ``"yes"`` or ``"no"``.

    >>> yes_no(True), yes_no(False)
    ('yes', 'no')
    """
    if not isinstance(value, bool) and type(value).__name__ not in ("bool_", "bool"):   # numpy's
        raise TypeError(f"yes_no takes a boolean, got {type(value).__name__}")
    return "yes" if value else "no"


#: below this, relative to its scale, a number is rounding noise (the tables' rule too,
#: :func:`pvdse_helpers.tables.reader.round_off`)
ROUND_OFF = 1e-12


def share_words(ratio, of, rel=ROUND_OFF) -> str:
    """A ratio as a sentence writes it: ``"is 0.18 times the d-axis power"``, or ``"is zero
    to rounding"`` when it is rounding noise (at most ``rel``), never its noise as a number.

    >>> share_words(0.1818, "the d-axis power"), share_words(1.5e-31, "the d-axis power")
    ('is 0.18 times the d-axis power', 'is zero to rounding, against the d-axis power')
    """
    r = abs(float(ratio))
    if r <= rel:
        return f"is zero to rounding, against {of}"
    return f"is {r:.2g} times {of}"
