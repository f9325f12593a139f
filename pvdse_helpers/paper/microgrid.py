"""Claim rules of chapter 08 (the microgrid): the ``mg.*`` tracking claims.

The ledger's criteria made operational (the factor two is chosen here as the meaning of
"comparable"): a unit "keeps tracking" when its filter does not diverge and its
normalised error once the plant has settled after the event is at most ``factor`` times
its error before it; for the failure, all states of the remaining units; for the sag,
the current states of the units the paper shows. Each verdict is judged on the
chapter's stream (the paper's interpolated PMU samples by default) and every other
stream the chapter runs is an alternative judged by the same rule. The rules read the
error tables (:func:`pvdse_helpers.microgrid.error_table`); they compute no science.
"""
from __future__ import annotations

import numpy as np

from ..numtext import listed
from ..streams import STREAM_WORDS
from ..validation import ParameterError, check

#: How much larger the settled error after an event may be than before it and still
#: count as tracking (2, chosen here: "comparable").
TRACKING_FACTOR = 2.0


def error_ratios(err, units, states):
    """Each unit's error after the event over its error before it (``states``: ``"all
    states"`` or ``"currents"``), from an :func:`pvdse_helpers.microgrid.error_table`."""
    check("states", states, choices=("all states", "currents"))
    missing = [u for u in units if u not in err.index]
    if missing:
        raise ParameterError(f"parameter 'units': {missing} not in the error table")
    return err.loc[list(units), ("after", states)] / err.loc[list(units), ("before", states)]


def tracks(ratios, factor=TRACKING_FACTOR) -> bool:
    """The rule: every ratio finite and at most ``factor``."""
    r = np.asarray(ratios, dtype=float)
    return bool(r.size and np.all(np.isfinite(r)) and np.all(r <= factor))


def consistency_words(levels) -> str:
    """Mean NEES over ``n`` of several filters, in words: overconfident when every one is
    above 1, conservative when every one is below, else neither."""
    lv = np.asarray(levels, dtype=float)
    if lv.min() > 1:
        return "overconfident (their NEES above n)"
    if lv.max() < 1:
        return "conservative (their NEES below n)"
    return "neither: some NEES above n, some below"


#: the factor of n within which a mean NEES counts as "within a small factor of n" (3,
#: chosen here for the page's wording; the tables give every value)
NEES_SMALL_FACTOR = 3.0


def stream_ratios(tables, units, states):
    """``{stream: each unit's error after / before}`` (:func:`error_ratios`) of
    ``{stream: error table}``."""
    return {st: error_ratios(t, units, states) for st, t in tables.items()}


def tracking_words(ratios, head, event, what="error", factor=TRACKING_FACTOR) -> str:
    """What the tracking rule (:func:`tracks`) says of ``{stream: ratios}`` on every stream,
    as a clause of the pages: ``"keeps its error through <event> on every measurement
    stream"``, or on which streams it does and on which it does not, with the largest
    ratio of the streams where it does not (the unit and the stream). ``head``: the
    chapter's stream, named first."""
    if head not in ratios:
        raise ParameterError(f"parameter 'head': no ratios of the stream {head!r}")
    order = [head] + [st for st in ratios if st != head]
    ok = {st: tracks(ratios[st], factor) for st in order}
    if all(ok.values()):
        return f"keeps its {what} through {event} on every measurement stream"
    bad = [st for st in order if not ok[st]]
    r = {st: ratios[st].astype(float).replace(np.nan, np.inf) for st in bad}
    worst = max(bad, key=lambda st: r[st].max())
    unit = r[worst].idxmax()
    grows = (f"{unit}'s {what} after it is {r[worst].max():.3g} times its {what} before on "
             f"{STREAM_WORDS[worst]}" if np.isfinite(r[worst].max()) else f"{unit}'s filter diverges on "
             f"{STREAM_WORDS[worst]}")
    good = [STREAM_WORDS[st] for st in order if ok[st]]
    if ok[head]:
        return (f"keeps its {what} through {event} on {listed(good)}, but not on "
                f"{listed(STREAM_WORDS[st] for st in bad)} ({grows})")
    return (f"does not keep its {what} through {event} on {listed(STREAM_WORDS[st] for st in bad)} "
            f"({grows})" + (f"; it does on {listed(good)}" if good else ""))


def nees_level_words(levels, above=None, factor=NEES_SMALL_FACTOR) -> str:
    """Each unit's mean NEES over ``n`` (``levels``, a Series by unit) in words: ``"stays
    within a small factor of n (at most ...)"`` when every one is at most ``factor``, else
    which units do not, with the largest and (``above``, the same units' share of steps
    above the bound, a fraction) its share of steps above the bound."""
    lv = levels.astype(float)
    out = [u for u, v in lv.items() if not v <= factor]
    if not out:
        return f"stays within a small factor of n (mean NEES / n at most {lv.max():.3g})"
    top = lv[out].idxmax()
    share = f", {100 * above[top]:.0f} % of its steps above the bound" if above is not None else ""
    rest = len(lv) - len(out)
    return (f"stays within a factor {factor:g} of n on {rest} of the {len(lv)} units but not on "
            f"{listed(out)} (mean NEES / n {lv[top]:.3g} for {top}{share})")


def page_words(failure_tables, sag_tables, sag_summary, stream, failed_unit, shown_units) -> dict:
    """The chapter's verdicts in words, by glue name (the intro reads the first two):
    ``failure_words`` and ``sag_words`` (:func:`tracking_words` of the remaining units' errors
    and of the shown units' current errors on every stream) and ``causal_nees_words``
    (:func:`nees_level_words` of the sag record's mean NEES after it on the causal stream;
    ``sag_summary``: :func:`pvdse_helpers.microgrid.stream_summary`), and
    ``sag_nees_verdict_before`` and ``_after`` (:func:`consistency_words` of the chapter's
    stream before the sag and once the plant has settled) and ``every_verdict_before`` and
    ``_after`` (the same with a measurement at every step)."""
    remaining = [u for u in failure_tables[stream].index if u != failed_unit]
    causal = sag_summary.xs("pmu_causal", level="stream")
    head, every = (sag_summary.xs(st, level="stream") for st in (stream, "every_step"))
    return {"sag_nees_verdict_before": consistency_words(head["NEES/n before"]),
            "sag_nees_verdict_after": consistency_words(head["NEES/n after"]),
            "every_verdict_before": consistency_words(every["NEES/n before"]),
            "every_verdict_after": consistency_words(every["NEES/n after"]),
            "failure_words": tracking_words(stream_ratios(failure_tables, remaining, "all states"), stream,
                                            "the unit failure"),
            "sag_words": tracking_words(stream_ratios(sag_tables, list(shown_units), "currents"), stream,
                                        "the grid under-voltage", "current error"),
            "causal_nees_words": nees_level_words(causal["NEES/n after"], causal["above bound after"])}


def _claim(rec, cid, tables, head, units, states, what, factor, extra=""):
    """One tracking claim from ``{stream: error table}``, judged on ``head``."""
    if head not in tables:
        raise ParameterError(f"parameter 'stream': no error table of the stream {head!r}")
    ratios = stream_ratios(tables, units, states)
    verdict = {st: tracks(r, factor) for st, r in ratios.items()}
    r = ratios[head]
    others = [st for st in tables if st != head]
    flips = [st for st in others if verdict[st] != verdict[head]]
    worst = r.idxmax() if np.isfinite(r.to_numpy(dtype=float)).any() else units[0]
    note = (f"{what} ({states}, mean \u2016e\u2016/\u2016x\u2016, from the settling time on), on "
            f"{STREAM_WORDS[head]}: " + ", ".join(f"{u} {v:.2f}" for u, v in r.items())
            + f" (criterion: every one at most {factor:g}); worst on each other stream: "
            + (", ".join(f"{STREAM_WORDS[st]} {ratios[st].max():.2f} ({ratios[st].idxmax()})"
                         for st in others) or "none run")
            + (f"; the verdict flips under {', '.join(STREAM_WORDS[st] for st in flips)}" if flips
               else "; no stream flips the verdict") + extra)
    # a unit whose filter diverged (ratio NaN) is an infinite sample, which the recorder
    # counts apart from the spread (it refuses NaN)
    v = r.to_numpy(dtype=float)
    return rec.record(cid, verdict[head], note=note, samples=np.where(np.isnan(v), np.inf, v),
                      alternatives={STREAM_WORDS[st]: verdict[st] for st in others},
                      quantity=f"largest {what} on {STREAM_WORDS[head]}: {r.max():.2f} ({worst}); "
                               f"criterion at most {factor:g}")


def record_microgrid_claims(rec, failure_tables, sag_tables, stream, failed_unit, shown_units,
                            t_settle, factor=TRACKING_FACTOR):
    """Record ``mg.failure_tracking`` and ``mg.sag_tracking``; returns the two records.

    Parameters
    ----------
    rec : Recorder
    failure_tables, sag_tables : dict
        ``{stream: error table}`` (:func:`pvdse_helpers.microgrid.error_table`, with
        ``skip=t_settle``) of each case on each stream the chapter runs.
    stream : str
        The chapter's stream, on which the verdicts are judged.
    failed_unit : str
    shown_units : sequence of str
    t_settle : float
        The settling time [s] the after-windows start at (for the notes).
    factor : float
        :data:`TRACKING_FACTOR`.
    """
    factor = check("factor", factor, low=1)
    for name, tables in (("failure_tables", failure_tables), ("sag_tables", sag_tables)):
        if stream not in tables:
            raise ParameterError(f"parameter {name!r}: no error table of the chapter's stream {stream!r}")
    others = [u for u in failure_tables[stream].index if u != failed_unit]
    err_f, err_s = failure_tables[stream], sag_tables[stream]
    out = [_claim(rec, "mg.failure_tracking", failure_tables, stream, others, "all states",
                  f"error after/before the failure of {failed_unit}", factor,
                  f"; largest error after {err_f.loc[others, ('after', 'all states')].max():.1e} "
                  f"(from {t_settle:.2f} s after it)")]
    peak = err_s.loc[list(shown_units), ("transient", "currents, peak")]
    out.append(_claim(rec, "mg.sag_tracking", sag_tables, stream, list(shown_units), "currents",
                      "current error after/before the sag", factor,
                      "; peak per-step error in the transient "
                      + ", ".join(f"{u} {v:.1e}" for u, v in peak.items())))
    return out
