"""Claim rules of chapter 10 (unknown noise statistics, bad measurements): the ``ext.*``
claims of ``data/extension_claims.yaml``. They read the study's tables and record; they
compute no science."""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import metrics
from ..streams import STREAM_WORDS
from ..studies import noise_statistics as ns

#: the adaptive methods in words, for the notes
ADAPT_WORDS = {"sage_husa": "Sage-Husa", "matching": "covariance matching"}


#: ``ext.adaptive.nees_closer``: the typical factor off consistency a filter may have and
#: still be called consistent, ``10 ** mean |log10(NEES / n)|``
NEES_FACTOR = 2.0

#: ``ext.adaptive.beats_fixed``: the adaptive filter beats the fixed one when its
#: geometric-mean error ratio is below the fixed one's by more than this share (within
#: it, a tie: the tie rule of :func:`..studies.noise_statistics.choose_method`)
TIE = 0.01


def beats(runs, method):
    """``(verdict, quotient)`` of ``ext.adaptive.beats_fixed`` on ``runs``: the quotient
    of the geometric-mean error ratios, adaptive over fixed, and whether it is below
    ``1 - TIE``."""
    q = ns.geometric_ratio(runs, method) / ns.geometric_ratio(runs, "fixed")
    return bool(q < 1 - TIE), float(q)


def method_words(method):
    """An adaptive method (or ``"fixed"``) in words."""
    return ADAPT_WORDS.get(method, "Q, R fixed" if method == "fixed" else method)


def _memory_label(T, mem):
    return f"memory {mem:g} updates, {T:g} s records"


def nees_consistent_and_closer(runs, method):
    """``(verdict, adaptive factor, fixed factor)`` of ``ext.adaptive.nees_closer``: the
    typical factor off consistency ``10 ** mean |log10(NEES / n)|`` of each filter over
    the mis-specified pairs; the verdict holds when the adaptive one's is at most
    :data:`NEES_FACTOR` and below the fixed one's."""
    a, f = 10 ** ns.nees_distance(runs, method), 10 ** ns.nees_distance(runs, "fixed")
    return bool(a <= NEES_FACTOR and a < f), float(a), float(f)


def record_adaptive_claims(rec, runs, method, factors, streams=None, memory=None, statistic=None):
    """``ext.adaptive.*``: the chosen adaptive ``method`` against the fixed filter.

    ``runs``: :func:`..studies.noise_statistics.misspecification_study`'s rows on the
    chapter's stated set-up (every step, the headline memory and record), judged;
    ``streams``: :func:`..studies.noise_statistics.stream_study`'s rows, and ``memory``:
    :func:`..studies.noise_statistics.memory_study`'s, and ``statistic``:
    :func:`..studies.noise_statistics.statistic_study`'s (R from the innovation), each
    alternative judged by the claim's own rule (``alternatives=``)."""
    big, small = max(factors), min(factors)
    name = method_words(method)
    head = runs[runs["stream"] == "every_step"]
    by_stream = {} if streams is None else {
        STREAM_WORDS[s]: g for s, g in streams.groupby("stream", sort=False) if s != "every_step"}
    by_memory = {} if memory is None else {
        _memory_label(T, mem): pd.concat([g[g["filter"] == "fixed"], h])
        for T, g in memory.groupby("record [s]")
        for mem, h in g[g["filter"] == method].groupby("memory")}
    by_variant = {} if statistic is None else {f"{name}, R from the innovation": statistic}
    r_never = ns.settling(head, method, "R")[1]
    q_never = ns.settling(head, method, "Q")[1]
    settle = (f"; {100 * r_never:.0f} % of the filters started from a wrong R and {100 * q_never:.0f} % "
              f"of those started from a wrong Q never settled within a factor {ns.CONVERGED_FACTOR:g} "
              f"of the truth inside the record")

    out = [rec.record(
        "ext.adaptive.corner_ratio", ns.ratio_at(head, method, big, small),
        note=f"{name}, started from Q {big:g} times and R {small:g} times the true ones, measurements at "
             f"every step; the fixed filter there: {ns.ratio_at(head, 'fixed', big, small):.3g}" + settle
             + "".join(f"; {k}: {ns.ratio_at(g, method, big, small):.3g}" for k, g in by_variant.items())
             + ("; on the PMU streams the filter given the sensor's R is no bound (the stream's own error "
                "is not that R), so they are no alternative of this ratio" if by_stream else ""),
        samples=_corner_by_seed(head, method, big, small),
        alternatives={k: ns.ratio_at(g, method, big, small) for k, g in by_variant.items()} or None,
        quantity=f"geometric-mean error ratio to the true-Q/R filter at Q x {big:g}, R x {small:g}")]

    ok, q = beats(head, method)
    alt = {k: beats(g, method)[0] for k, g in {**by_stream, **by_memory, **by_variant}.items()}
    flips = [k for k, v in alt.items() if v != ok]
    per_seed = ns.geometric_ratio(head, method, by="seed") / ns.geometric_ratio(head, "fixed", by="seed")
    out.append(rec.record(
        "ext.adaptive.beats_fixed", ok,
        note=f"geometric mean of the error ratio: {name} {ns.geometric_ratio(head, method):.3g}, fixed "
             f"{ns.geometric_ratio(head, 'fixed'):.3g} (quotient {q:.4g}; below {1 - TIE:g} counts as beating, "
             f"within {100 * TIE:g} % a tie)"
             + ("; on the other streams the quotient is "
                + ", ".join(f"{k} {beats(g, method)[1]:.4g}" for k, g in by_stream.items()) if by_stream else "")
             + "".join(f"; {k}: {beats(g, method)[1]:.4g}" for k, g in by_variant.items())
             + ("; the memory-by-record study (Q and R off by the extreme factors only) "
                + ", ".join(f"{k}: {beats(g, method)[1]:.4g}" for k, g in by_memory.items()) if by_memory else "")
             + (f"; it flips under {', '.join(flips)}" if flips else "; no alternative flips it") + settle,
        samples=per_seed.to_numpy().tolist(), alternatives=alt or None,
        quantity=f"geometric-mean error ratio, {name} over fixed: {q:.4g} (below {1 - TIE:g}: adapting paid)"))

    ok, a, f = nees_consistent_and_closer(head, method)
    alt = {k: nees_consistent_and_closer(g, method)[0] for k, g in by_stream.items()}
    out.append(rec.record(
        "ext.adaptive.nees_closer", ok,
        note=f"typical factor off consistency, 10 ** mean |log10(NEES / n)|: {name} {a:.3g}, fixed {f:.3g} "
             f"(consistent: at most {NEES_FACTOR:g})"
             + "".join(f"; {k}: {nees_consistent_and_closer(g, method)[1]:.3g} and "
                       f"{nees_consistent_and_closer(g, method)[2]:.3g}" for k, g in by_stream.items()),
        samples=(10 ** ns.nees_distance(head, method, by="seed")).to_numpy().tolist(),
        alternatives=alt or None,
        quantity=f"NEES / n typically a factor {a:.3g} off 1 ({name}), {f:.3g} (fixed)"))

    conv, never = ns.settling(head, method, "R")
    alt = {k: ns.settling(g, method, "R")[0] for k, g in {**by_variant, **by_memory}.items()}
    n_wrong = len(ns.mis_specified(head[head["filter"] == method], "R"))
    out.append(rec.record(
        "ext.adaptive.R_converges", float(conv),
        note=f"{name}, measurements at every step; median over the {n_wrong} filters started from a wrong R, "
             f"{100 * never:.0f} % of which never settled within a factor {ns.CONVERGED_FACTOR:g} inside the "
             f"record (counted as never)"
             + ("; alternatives: " + ", ".join(f"{k}: {v:.3g} s" for k, v in alt.items()) if alt else ""),
        samples=_settle_by_seed(head, method), alternatives=alt or None,
        quantity=f"median settling time of R: {conv:.3g} s, {100 * never:.0f} % never settled"))
    return out


def _corner_by_seed(runs, method, big, small):
    d = runs[(runs["filter"] == method) & (runs["Q factor"] == big) & (runs["R factor"] == small)]
    return np.exp(np.log(d["ratio"]).groupby(d["seed"]).mean()).to_numpy().tolist()


def _settle_by_seed(runs, method):
    return [ns.settling(g, method, "R")[0] for _, g in runs.groupby("seed")]


def record_robust_claims(rec, robust_runs, gap_health):
    """``ext.robust.*`` and ``ext.health.long_gap_flagged``."""
    out = []
    for update in ("huber", "gate"):
        g = ns.robust_gain(robust_runs, "outliers", update)
        out.append(rec.record(f"ext.robust.{update}_beats_plain", g,
                              note="mean over systems and seeds of the error over the plain update's"))
    out.append(rec.record("ext.health.long_gap_flagged", bool(not gap_health.ok),
                          note=f"longest gap {gap_health.longest_gap_s:.3g} s"))
    return out


def record_microgrid_claim(rec, table, method, alternatives=None):
    """``ext.microgrid.adaptive_beats_fixed`` from :func:`..studies.noise_statistics.microgrid_case`;
    ``alternatives``: ``{label: table}`` of the same case under another measurement
    stream or adaptation memory, each judged by the same rule."""
    def verdict(t):
        mean = t.groupby("filter")["ratio"].mean()
        return bool(mean[method] < mean["fixed"]), float(mean[method]), float(mean["fixed"])

    ok, a, f = verdict(table)
    alternatives = alternatives or {}
    per_unit = table.pivot_table(index="unit", columns="filter", values="ratio")
    return rec.record("ext.microgrid.adaptive_beats_fixed", ok,
                      note=f"mean error ratio to the true-R filters: R adapted ({method_words(method)}) {a:.3f}, "
                           f"R fixed {f:.3f}, measurements at every step"
                           + "".join(f"; {k}: {verdict(t)[1]:.3f} and {verdict(t)[2]:.3f}"
                                     for k, t in alternatives.items()),
                      samples=(per_unit[method] / per_unit["fixed"]).to_numpy().tolist(),
                      alternatives={k: verdict(t)[0] for k, t in alternatives.items()} or None,
                      quantity=f"mean error ratio to the true-R filters, adapted over fixed: {a / f:.3g}")


# --------------------------------------------------------------------- the facts the page states
def misspecification_facts(runs, summary, method, methods, factors) -> dict:
    """The mis-specification study as the prose states it, by glue name: the chosen
    adaptive ``method`` in words and its error ratio, whether it beats Q and R fixed by
    the rule of ``ext.adaptive.beats_fixed`` (:func:`beats`, words and quotient) and the
    tie [%], the filters run; per filter (fixed and each of ``methods``) the error ratio,
    the typical factor off consistency and the ratio at the corner (the largest Q factor
    and the smallest R factor of ``factors``); per adaptive method its final Q and R over
    the true ones (median), where it goes from the true start, how much its final Q
    depends on the start, and the share of filters whose R never settled [%]; the NEES
    factor, the corner's factors and the chi-square bands' probability [%]."""
    big, small = max(factors), min(factors)
    beat, quotient = beats(runs, method)
    ratio = "error ratio (geometric mean)"
    out = {"best_method_name": method_words(method), "ratio_best": float(summary.loc[method, ratio]),
           # whether adapting paid, by the claim's own rule (within 1 % a tie): the intro says so in words
           "best_vs_fixed": "a smaller error than" if beat else ("about the same error as" if quotient < 1 + TIE
                                                                else "a larger error than"),
           "quotient_best": quotient, "tie": 100 * TIE, "n_filters": len(runs)}
    for filt in ("fixed",) + tuple(methods):
        out[f"ratio_{filt}"] = float(summary.loc[filt, ratio])
        out[f"neesx_{filt}"] = float(10 ** summary.loc[filt, "|log10 NEES/n|"])
        out[f"corner_{filt}"] = ns.ratio_at(runs, filt, big, small)
    for filt in methods:
        out[f"qend_{filt}"] = float(summary.loc[filt, "Q end / true (median)"])
        out[f"rend_{filt}"] = float(summary.loc[filt, "R end / true (median)"])
        out[f"q_true_start_{filt}"], out[f"r_true_start_{filt}"] = ns.at_true_start(runs, filt)
        out[f"start_spread_{filt}"] = ns.start_spread(runs, filt)
        out[f"r_never_{filt}"] = 100 * ns.settling(runs, filt, "R")[1]
    out.update(nees_factor=NEES_FACTOR, big=big, small=small, chi2_level=100 * metrics.CHI2_LEVEL)
    return out


def memory_facts(grid) -> dict:
    """The memory-by-record grid (:func:`..studies.noise_statistics.memory_grid`) by glue
    name: the best and worst cell's adaptive over fixed error with its memory and record
    length, and the cells where adapting beats fixing by more than the tie (:data:`TIE`)."""
    out = {}
    for tag, cell in (("best", grid.loc[grid["adaptive / fixed"].idxmin()]),
                      ("worst", grid.loc[grid["adaptive / fixed"].idxmax()])):
        out[f"mem_{tag}"] = float(cell["adaptive / fixed"])
        out[f"mem_{tag}_memory"] = int(cell["memory"])
        out[f"mem_{tag}_record"] = float(cell["record [s]"])
    out["mem_n_beat"] = int((grid["adaptive / fixed"] < 1 - TIE).sum())
    out["mem_n_cells"] = len(grid)
    return out


def microgrid_facts(table, alternatives, method) -> dict:
    """The microgrid case (:func:`..studies.noise_statistics.microgrid_case`'s ``table``)
    by glue name: the mean error ratio to the true-R filters with R fixed and adapted
    (``method``), and the same on each alternative (:func:`..studies.noise_statistics.
    microgrid_alternatives`), in words."""
    mean = table.groupby("filter")["ratio"].mean()
    alt = {k: v.groupby("filter")["ratio"].mean() for k, v in alternatives.items()}
    return {"mg_fixed": mean["fixed"], "mg_adapted": mean[method],
            "mg_alt_words": "; ".join(f"{k}: {m[method]:.3f} adapted, {m['fixed']:.3f} fixed"
                                      for k, m in alt.items())}
