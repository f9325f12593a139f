"""The evidence a verdict carries: its criterion as an expression, its spread over seeds,
its margin to the threshold and whether it survives the alternatives a chapter runs.

:meth:`pvdse_helpers.paper.Recorder.record` calls :func:`evidence` for every record; the
fields it returns are written into the record (plain JSON, no NaN).

Definitions
-----------
criterion
    The compare rule written as an expression of ``value`` (:func:`criterion_text`):
    ``value ≤ 0.004``, ``|value − (−133.58)| ≤ 0.02·133.58``, ``value = 0``; a
    qualitative rule is its criterion text, followed by the measured quantity when one
    is given (``; measured: mean NEES = 7.1 (≤ 10)``).
spread
    The **sample standard deviation** (``ddof = 1``) of the per-seed (or per-draw)
    values the headline value summarises. The record keeps ``n``, ``min``, ``max``,
    ``mean``, ``std`` and, for ``n ≥ 3``, the 95 % Student-t interval of the mean
    (``ci95``, :func:`scipy.stats.t.interval`). Given directly (``spread=``) it is that
    standard deviation, in the claim's unit. A list-valued claim has one spread per
    element.
margin
    The signed distance, in the claim's unit, from the value to the threshold that
    would flip the verdict: positive on the side the rule accepts, negative on the
    other. ``at_most``: ``P − value``; ``at_least``: ``value − P``; ``absolute``:
    ``tol − |value − P|``; ``relative``: ``tol·|P| − |value − P|``. A list-valued claim's
    margin is its worst element's (the smallest margin in spreads when spreads exist,
    else the smallest margin). ``equal`` rules and qualitative ones have no margin,
    unless a qualitative claim names a ``quantity`` with a threshold (``at_most`` or
    ``at_least``): then the margin is the quantity's. ``margin_spreads`` is the margin
    divided by the spread (of the same element).
robustness
    ``"robust"`` when there is evidence and it all agrees with the headline verdict;
    ``"fragile: <why>"`` when an alternative's verdict differs (``flips under <labels>``),
    some samples' own verdicts differ (``1 of 3 seeds flips``) or the margin is within
    one spread of the threshold (``margin within one spread (0.4 spreads)``); ``"not
    assessed"`` when the record carries no samples, spread nor alternatives (a margin
    alone does not say how far the value moves).
"""
from __future__ import annotations

import math
from numbers import Real

import numpy as np

from .ledger import _fmt_measured, compare, to_plain

ROBUST = "robust"
FRAGILE = "fragile"
NOT_ASSESSED = "not assessed"

#: the verdicts a computed status stands for ("corrected" is a verified reproduction)
_VERDICT = {"reproduced": "reproduced", "corrected": "reproduced", "differs": "differs",
            "not-reproduced-yet": "not-reproduced-yet"}

_MINUS = "\u2212"


def _num(v) -> str:
    """A number as an expression shows it: ``-133.58`` with a true minus sign."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, Real):
        text = f"{v:.6g}"
        return text.replace("-", _MINUS) if text.startswith("-") else text
    if isinstance(v, list):
        return "[" + ", ".join(_num(e) for e in v) + "]"
    return repr(v) if isinstance(v, str) else str(v)


def _quantity_text(q) -> str:
    unit = f" {q['unit']}" if q.get("unit") else ""
    if q.get("value") is None:             # a measurement given in words
        return str(q["name"])
    text = f"{q['name']} = {_num(q['value'])}{unit}"
    if "at_most" in q:
        text += f" (≤ {_num(q['at_most'])}{unit})"
    elif "at_least" in q:
        text += f" (≥ {_num(q['at_least'])}{unit})"
    return text


def criterion_text(claim: dict, quantity=None) -> str:
    """The claim's compare rule as an expression of ``value`` (see the module docstring).

    Examples
    --------
    >>> criterion_text({"paper_value": 0.004, "compare": {"kind": "at_most"}})
    'value ≤ 0.004'
    >>> criterion_text({"paper_value": -133.58, "compare": {"kind": "relative", "tol": 0.02}})
    '|value − (−133.58)| ≤ 0.02·133.58'
    """
    cmp = claim["compare"]
    kind, p = cmp["kind"], claim.get("paper_value")
    each = "each element: " if isinstance(p, list) and kind != "equal" else ""
    if kind == "qualitative":
        text = cmp["criterion"]
        return text + (f"; measured: {_quantity_text(quantity)}" if quantity else "")
    if kind == "equal":
        return f"value = {_num(cmp.get('expected', p))}"
    if kind == "at_most":
        return f"{each}value ≤ {_num(p)}"
    if kind == "at_least":
        return f"{each}value ≥ {_num(p)}"
    tol = _num(cmp["tol"])
    ref = f"({_num(p)})" if isinstance(p, Real) and p < 0 else _num(p)
    if kind == "absolute":
        return f"{each}|value − {ref}| ≤ {tol}"
    scale = _num([abs(e) for e in p]) if isinstance(p, list) else _num(abs(p))
    return f"{each}|value − {ref}| ≤ {tol}·{scale}"


def _flat(v):
    """The numbers of a value (a number or a nested list), or None when one is not a
    finite number."""
    if isinstance(v, list):
        out = []
        for e in v:
            sub = _flat(e)
            if sub is None:
                return None
            out += sub
        return out
    if isinstance(v, bool) or not isinstance(v, Real) or not math.isfinite(float(v)):
        return None
    return [float(v)]


def margins(claim: dict, value, quantity=None):
    """The element-wise margins of ``value`` (a list, in the claim's unit), or None
    when the rule has no threshold (``equal``, qualitative without a quantity threshold)
    or the value is not a finite number of the claim's shape."""
    cmp = claim["compare"]
    kind = cmp["kind"]
    if kind == "qualitative":
        if not quantity or not ({"at_most", "at_least"} & set(quantity)):
            return None
        v = _flat(to_plain(quantity["value"]))
        if v is None or len(v) != 1:
            return None
        if "at_most" in quantity:
            return [float(quantity["at_most"]) - v[0]]
        return [v[0] - float(quantity["at_least"])]
    if kind == "equal":
        return None
    p, v = _flat(claim["paper_value"]), _flat(to_plain(value))
    if p is None or v is None or len(p) != len(v) or \
            isinstance(claim["paper_value"], list) != isinstance(to_plain(value), list):
        return None
    if kind == "at_most":
        return [pe - ve for ve, pe in zip(v, p)]
    if kind == "at_least":
        return [ve - pe for ve, pe in zip(v, p)]
    tol = float(cmp["tol"])
    if kind == "absolute":
        return [tol - abs(ve - pe) for ve, pe in zip(v, p)]
    return [tol * abs(pe) - abs(ve - pe) for ve, pe in zip(v, p)]


def spread_of(samples) -> dict:
    """The spread of per-seed values (see the module docstring): ``n``, ``min``,
    ``max``, ``mean``, ``std`` (ddof 1; None for ``n < 2``), ``ci95`` ([low, high] of the
    mean's 95 % t-interval, None for ``n < 3``). A list-valued claim's samples (each a
    list) give each statistic element-wise, as lists.

    Raises
    ------
    ValueError
        For fewer than one sample, samples of unequal shape or NaN values (an infinite
        sample is kept: counted in ``non_finite``, left out of the statistics).
    """
    # scipy.stats takes 2.2 s (python -X importtime), which importing the plots needs not
    from scipy import stats

    try:
        a = np.asarray(to_plain(list(samples)), dtype=float)
    except (TypeError, ValueError):
        raise ValueError("samples must be numbers (or lists of numbers of one length), "
                         f"got {samples!r}") from None
    if a.ndim not in (1, 2) or a.shape[0] < 1 or np.any(np.isnan(a)):
        raise ValueError(f"samples must be at least one finite number per seed, got {samples!r}")
    # an infinite sample is an outcome (a filter that diverged, an estimate that never
    # settled): it is judged by the rule like any other, and left out of the statistics
    rows = np.all(np.isfinite(a.reshape(len(a), -1)), axis=1)
    n_inf = int((~rows).sum())
    a = a[rows]
    if not len(a):
        return {"n": 0, "min": None, "max": None, "mean": None, "std": None, "ci95": None,
                "non_finite": n_inf}
    n = int(a.shape[0])
    std = a.std(axis=0, ddof=1) if n >= 2 else None
    ci = None
    if n >= 3:
        sem = std / math.sqrt(n)
        mean = a.mean(axis=0)
        low, high = stats.t.interval(0.95, n - 1, loc=mean, scale=np.where(sem > 0, sem, 1.0))
        low, high = np.where(sem > 0, low, mean), np.where(sem > 0, high, mean)
        ci = [to_plain(low), to_plain(high)]

    def plain(x):
        return None if x is None else to_plain(x)

    return {"n": n, "min": plain(a.min(axis=0)), "max": plain(a.max(axis=0)),
            "mean": plain(a.mean(axis=0)), "std": plain(std), "ci95": ci, "non_finite": n_inf}


def _given_spread(spread, value) -> dict:
    """``spread=`` given directly: the standard deviation (a number, or one per element
    of a list-valued claim)."""
    s = to_plain(spread)
    flat = _flat(s)
    if flat is None or any(e < 0 for e in flat):
        raise ValueError(f"spread must be a standard deviation >= 0 (one per element of a "
                         f"list value), got {spread!r}")
    if isinstance(to_plain(value), list) and isinstance(s, list) and len(flat) != len(_flat(to_plain(value)) or []):
        raise ValueError(f"spread must have one element per element of the value, got {spread!r}")
    return {"n": None, "min": None, "max": None, "mean": None, "std": s, "ci95": None}


def _verdict(claim, value, quantity=None):
    """The computed verdict of ``value`` (a quantity threshold decides a qualitative
    claim recorded with one and a number)."""
    if claim["compare"]["kind"] == "qualitative" and not isinstance(to_plain(value), bool):
        m = margins(claim, None, dict(quantity or {}, value=value)) if quantity else None
        if m is None:
            raise ValueError(f"claim {claim['id']!r} is qualitative: its samples and "
                             "alternatives must be True/False, or numbers of a quantity= with "
                             "an at_most/at_least threshold")
        return "reproduced" if m[0] >= 0 else "differs"
    return compare(claim, value)[0]


def _check_quantity(quantity):
    if quantity is None:
        return None
    if isinstance(quantity, str):          # what was measured, in words (no threshold)
        if not quantity.strip():
            raise ValueError("quantity given in words must not be empty")
        return {"name": quantity.strip(), "value": None}
    if not isinstance(quantity, dict) or not {"name", "value"} <= set(quantity):
        raise ValueError("quantity must be a mapping with 'name' and 'value' (and optionally "
                         f"'unit', 'at_most' or 'at_least'), got {quantity!r}")
    extra = set(quantity) - {"name", "value", "unit", "at_most", "at_least"}
    if extra or {"at_most", "at_least"} <= set(quantity):
        raise ValueError(f"quantity takes name, value, unit and one of at_most/at_least, got {quantity!r}")
    return {k: to_plain(v) for k, v in quantity.items()}


def evidence(claim: dict, value, status: str, samples=None, spread=None, alternatives=None,
             quantity=None) -> dict:
    """The evidence fields of a record (see the module docstring for each definition).

    Parameters
    ----------
    claim : dict
        The ledger entry.
    value : plain value
        The headline value (:func:`.ledger.to_plain`).
    status : str
        The headline status (computed or given).
    samples : sequence, optional
        The per-seed values ``value`` summarises (of the value's shape; for a
        qualitative claim, bools or numbers of ``quantity``).
    spread : number or list, optional
        The standard deviation over seeds, when the samples are not at hand.
    alternatives : mapping, optional
        ``{label: value}``: the same quantity under each alternative the chapter ran.
    quantity : mapping, optional
        What a qualitative claim measured: ``name``, ``value``, optional ``unit`` and
        a threshold ``at_most`` or ``at_least``.

    Returns
    -------
    dict
        ``criterion``, ``quantity``, ``spread``, ``margin``, ``margin_spreads``,
        ``alternatives`` (``{label: {"value", "status"}}``), ``samples_flip`` (how many
        samples' own verdicts differ from the headline's), ``robustness``.
    """
    given = quantity
    quantity = _check_quantity(quantity)
    if samples is not None and spread is not None:
        raise ValueError(f"claim {claim['id']!r}: give samples= or spread=, not both")
    numeric_samples = samples is not None and not all(
        isinstance(s, (bool, np.bool_)) for s in samples)
    sp = None
    if samples is not None and numeric_samples:
        sp = spread_of(samples)
    elif spread is not None:
        sp = _given_spread(spread, value)
    head = _VERDICT.get(status, status)
    reasons = []
    # margins: of the quantity for a qualitative claim, else of the value
    m = margins(claim, value, quantity)
    margin = margin_spreads = None
    if m is not None:
        std = _flat(sp["std"]) if sp and sp["std"] is not None else None
        if std is not None and len(std) == 1 and len(m) > 1:
            std = std * len(m)
        if std is not None and len(std) == len(m):
            ratios = [mi / si if si > 0 else (math.inf if mi >= 0 else -math.inf)
                      for mi, si in zip(m, std)]
            k = int(np.argmin(ratios))
            margin = m[k]
            margin_spreads = ratios[k] if math.isfinite(ratios[k]) else None
            if abs(ratios[k]) < 1:
                reasons.append(f"margin within one spread ({ratios[k]:.2g} spreads)")
        else:
            margin = min(m)
    flips = None
    # numbers behind a yes/no verdict (a qualitative claim without a quantity threshold,
    # or an `equal` rule on a bool) give a spread, not per-seed verdicts: each seed's own
    # verdict is then the chapter's to give, as bools
    judged = not (numeric_samples
                  and (isinstance(to_plain(value), bool) or claim["compare"]["kind"] == "qualitative")
                  and not (quantity and {"at_most", "at_least"} & set(quantity)))
    if samples is not None and judged:
        verdicts = [_verdict(claim, to_plain(s), quantity) for s in samples]
        flips = sum(v != head for v in verdicts)
        if flips:
            reasons.append(f"{flips} of {len(verdicts)} seeds flip" if flips > 1 else
                           f"1 of {len(verdicts)} seeds flips")
    alts = None
    if alternatives:
        alts = {}
        for label, alt in dict(alternatives).items():
            plain = to_plain(alt)
            alts[str(label)] = {"value": plain, "status": _verdict(claim, plain, quantity)}
        flipped = [lab for lab, a in alts.items() if a["status"] != head]
        if flipped:
            reasons.append("flips under " + ", ".join(flipped))
    # a margin alone says nothing of how far the value moves: it takes seeds, a spread
    # or alternatives to call a verdict robust
    assessed = bool(alts) or samples is not None or sp is not None
    if reasons:
        robustness = f"{FRAGILE}: " + "; ".join(reasons)
    else:
        robustness = ROBUST if assessed else NOT_ASSESSED
    # a quantity given in words stays words in the record
    return {"criterion": criterion_text(claim, quantity),
            "quantity": given.strip() if isinstance(given, str) else quantity, "spread": sp,
            "margin": _finite(margin), "margin_spreads": _finite(margin_spreads),
            "alternatives": alts, "samples_flip": flips, "robustness": robustness}


def _finite(x):
    return None if x is None or not math.isfinite(x) else float(x)


def is_fragile(robustness) -> bool:
    """Whether a record's ``robustness`` text marks it fragile."""
    return str(robustness or "").startswith(FRAGILE)


__all__ = ["evidence", "criterion_text", "margins", "spread_of", "is_fragile", "ROBUST", "FRAGILE",
           "NOT_ASSESSED"]


# ---------------------------------------------------------------------- text for the report
def _n(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, list):
        return "[" + ", ".join(_n(e) for e in v) + "]"
    text = _fmt_measured(v)
    return _MINUS + text[1:] if text.startswith("-") else text


def spread_text(spread) -> str:
    """A record's spread for a table cell: ``σ 0.0002 over 5 seeds; mean in [a, b]
    (95 %)``; empty without one."""
    if not spread or spread.get("std") is None:
        return "" if not spread or not spread.get("n") else f"one seed ({_n(spread['mean'])})"
    text = f"σ {_n(spread['std'])}"
    if spread.get("n"):
        text += f" over {spread['n']} seeds"
    if spread.get("ci95"):
        low, high = spread["ci95"]
        text += f"; mean in [{_n(low)}, {_n(high)}] (95 %)"
    return text


def margin_text(margin, margin_spreads) -> str:
    """A record's margin for a table cell: ``0.0009 (2.3 σ)``; empty without one."""
    if margin is None:
        return ""
    text = _n(margin)
    if margin_spreads is not None:
        text += f" ({float(margin_spreads):.2g} σ)".replace("(-", "(" + _MINUS)
    return text


def robustness_kind(robustness) -> str:
    """``robust``, ``fragile`` or ``not assessed`` of a record's robustness text."""
    text = str(robustness or NOT_ASSESSED)
    return FRAGILE if text.startswith(FRAGILE) else (ROBUST if text == ROBUST else NOT_ASSESSED)


__all__ += ["spread_text", "margin_text", "robustness_kind"]
