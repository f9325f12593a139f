"""Claim rules of chapter 10 (unknown noise statistics, bad measurements): the ``ext.*``
claims of ``data/extension_claims.yaml``. They read the study's tables and record; they
compute no science."""
from __future__ import annotations

import numpy as np

from ..studies import noise_statistics as ns

#: the adaptive methods in words, for the notes
METHOD_WORDS = {"sage_husa": "Sage-Husa", "matching": "covariance matching"}


def record_adaptive_claims(rec, runs, summary, method, factors):
    """``ext.adaptive.*``: the chosen adaptive ``method`` against the fixed filter."""
    big, small = max(factors), min(factors)
    ratio = ns.ratio_at(runs, method, big, small)
    fixed = ns.ratio_at(runs, "fixed", big, small)
    a, f = summary.loc[method], summary.loc["fixed"]
    name = METHOD_WORDS.get(method, method)
    settle = (f"; {100 * a.get('R never converged', np.nan):.0f} % of the adapted R and "
              f"{100 * a.get('Q never converged', np.nan):.0f} % of the adapted Q never settled within a "
              f"factor {ns.CONVERGED_FACTOR:g} of the truth inside the record")
    out = [rec.record("ext.adaptive.corner_ratio", ratio,
                      note=f"{name}, started from Q {big:g} times and R {small:g} times the true ones; "
                           f"the fixed filter there: {fixed:.3g}" + settle)]
    key = "error ratio (geometric mean)"
    out.append(rec.record("ext.adaptive.beats_fixed", bool(a[key] < f[key]),
                          note=f"geometric mean of the error ratio: {name} {a[key]:.3g}, fixed {f[key]:.3g}"
                               + settle))
    key = "|log10 NEES/n|"
    out.append(rec.record("ext.adaptive.nees_closer", bool(a[key] < f[key]),
                          note=f"mean |log10 NEES/n|: {name} {a[key]:.3g}, fixed {f[key]:.3g}"))
    conv = a.get("R converged [s] (median)", np.nan)
    never = a.get("R never converged", np.nan)
    out.append(rec.record("ext.adaptive.R_converges", float(conv),
                          note=f"{name}; median over the filters that settled; {100 * never:.0f} % never "
                               f"settled within a factor {ns.CONVERGED_FACTOR:g} inside the record"))
    return out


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


def record_microgrid_claim(rec, table, method):
    """``ext.microgrid.adaptive_beats_fixed`` from :func:`..studies.noise_statistics.microgrid_case`."""
    mean = table.groupby("filter")["ratio"].mean()
    return rec.record("ext.microgrid.adaptive_beats_fixed", bool(mean[method] < mean["fixed"]),
                      note=f"mean error ratio to the true-R filters: R adapted "
                           f"({METHOD_WORDS.get(method, method)}) {mean[method]:.3f}, "
                           f"R fixed {mean['fixed']:.3f}")
