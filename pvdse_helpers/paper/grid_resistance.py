"""Claim rules of chapter 07 (the grid-resistance change): the ``rg.*`` claims, and
the readings that set this book's errors beside the paper's undefined 20.47 and 0.15.
"""
from __future__ import annotations

import numpy as np

from .. import metrics
from ..metrics import relative_error_series
from ..studies import ERROR_USED, FILTERS, RgCase
from ..timeseries import window_mask
from ..systems import PVParams
from ..validation import check
from .ledger import ledger_index


#: Readings of an error on other scales than the named normalised definitions, to set
#: beside the paper's undefined 20.47 and 0.15: ``{name: (description, unit)}``.
#: The sums and integrals grow with the length of the window.
PAPER_SCALE_READINGS = {
    "mean_relative_norm, percent": ("100 mean_k ||e_k|| / ||x_k||", "%"),
    "peak relative norm, percent": ("100 max_k ||e_k|| / ||x_k||", "%"),
    "sum of per-state rmse / mean|x|, percent": ("100 sum_i RMSE_i / mean_k |x_ik|", "%"),
    "sum over steps of ||e|| / ||x||": ("sum_k ||e_k|| / ||x_k|| (not averaged)", "1"),
    "rms of ||e||": ("sqrt(mean_k ||e_k||^2), amperes and volts together", "A, V"),
    "integral of ||e||": ("sum_k ||e_k|| dt, amperes and volts together", "A s, V s"),
    "sum over steps and states of |e|": ("sum_k sum_i |e_ik|", "A, V"),
}


#: The readings of :data:`PAPER_SCALE_READINGS` in words, for the page and the notes.
READING_WORDS = {
    "mean_relative_norm, percent": "mean \u2016e\u2016/\u2016x\u2016",
    "peak relative norm, percent": "peak \u2016e\u2016/\u2016x\u2016",
    "sum of per-state rmse / mean|x|, percent": "sum over the states of RMSE/mean|x|",
    "sum over steps of ||e|| / ||x||": "sum over the steps of \u2016e\u2016/\u2016x\u2016",
    "rms of ||e||": "rms of \u2016e\u2016",
    "integral of ||e||": "integral of \u2016e\u2016 over time",
    "sum over steps and states of |e|": "sum over the steps and states of |e|",
}

#: Every row label of :func:`paper_scale_table` as a reader reads it: the named
#: definitions by :data:`pvdse_helpers.metrics.ERROR_LABELS` (dimensionless), each
#: reading in words with its unit in brackets (none for a dimensionless one).
READING_LABELS = {**{nm: metrics.ERROR_LABELS[nm] for nm in metrics.NORMALISED_ERRORS},
                  **{k: READING_WORDS[k] + (f" [{u}]" if u != "1" else "")
                     for k, (_, u) in PAPER_SCALE_READINGS.items()}}


def near_paper(stale_over_paper, dd_over_paper, factor=None) -> str:
    """Which of the two filters' values lie within ``factor`` (default
    :data:`PAPER_SCALE_FACTOR`) of the paper's, in words: ``"both"``, ``"stale only"``,
    ``"data-driven only"`` or ``"neither"``."""
    factor = PAPER_SCALE_FACTOR if factor is None else factor
    near = [1 / factor <= v <= factor for v in (stale_over_paper, dd_over_paper)]
    return {(True, True): "both", (True, False): "stale only", (False, True): "data-driven only",
            (False, False): "neither"}[tuple(near)]


#: How close a reading must come to count as "on the paper's scale" in
#: :func:`paper_scale_table`: within this factor of the paper's value (2, chosen here).
PAPER_SCALE_FACTOR = 2.0


def error_readings(x, x_hat, dt) -> dict:
    """Every reading of :data:`PAPER_SCALE_READINGS` for one estimate.

    Parameters
    ----------
    x, x_hat : ndarray, shape (N, n)
        Truth and estimate over the window [A, V].
    dt : float
        Sample time [s] (for the integral).
    """
    x = np.asarray(x, dtype=float)
    e = x - np.asarray(x_hat, dtype=float)
    dt = check("dt", dt, low=0, low_open=True)
    en = np.linalg.norm(e, axis=1)
    rel = relative_error_series(x, x_hat)
    per_state = np.sqrt(np.mean(e ** 2, axis=0)) / np.mean(np.abs(x), axis=0)
    values = (100 * rel.mean(), 100 * rel.max(), 100 * per_state.sum(), rel.sum(),
              np.sqrt(np.mean(en ** 2)), en.sum() * dt, np.abs(e).sum())
    return {k: float(v) for k, v in zip(PAPER_SCALE_READINGS, values)}


def paper_scale_table(case: "RgCase", window="after the step", factor=None):
    """The stale physics and the re-identified data-driven filters' errors under every
    named definition and every reading of :data:`PAPER_SCALE_READINGS`, beside the
    paper's 20.47 and 0.15 (from the ledger).

    Returns
    -------
    pandas.DataFrame
        One row per definition or reading: ``stale`` and ``data-driven`` values, their
        ``ratio``, the paper's values and ratio, how far each value is from the paper's
        (``stale / paper``, ``data-driven / paper``) and ``near_both`` (both within
        ``factor`` of the paper's, default :data:`PAPER_SCALE_FACTOR`).
    """
    import pandas as pd

    factor = PAPER_SCALE_FACTOR if factor is None else check("factor", factor, low=1)
    check("window", window, choices=tuple(case.windows))
    led = ledger_index()
    paper = (led["rg.physics_error"]["paper_value"], led["rg.datadriven_error"]["paper_value"])
    t0, t1 = case.windows[window]
    sel = window_mask(case.t, t0, t1)
    dt = float(case.t[1] - case.t[0])
    vals = {}
    for f in (FILTERS[0], FILTERS[2]):
        v = dict(case.errors.loc[(f, window)])
        v.update(error_readings(case.x[sel], case.estimates[f][sel], dt))
        vals[f] = v
    units = {nm: "1" for nm in metrics.NORMALISED_ERRORS}
    units.update({k: u for k, (_, u) in PAPER_SCALE_READINGS.items()})
    rows = []
    for nm in vals[FILTERS[0]]:
        st, dd = vals[FILTERS[0]][nm], vals[FILTERS[2]][nm]
        rs, rd = st / paper[0], dd / paper[1]
        rows.append({"definition": nm, "unit": units[nm], "stale": st, "data-driven": dd,
                     "ratio": st / dd, "paper stale": paper[0], "paper data-driven": paper[1],
                     "paper ratio": paper[0] / paper[1], "stale / paper": rs,
                     "data-driven / paper": rd,
                     "near_both": bool(1 / factor <= rs <= factor and 1 / factor <= rd <= factor)})
    return pd.DataFrame(rows).set_index("definition")


def _and(items) -> str:
    """``"a, b and c"``."""
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def record_rg_claims(rec, case: RgCase, error=ERROR_USED, factor=2.0, rg_tol=0.05):
    """Record the ``rg.*`` claims from a grid-resistance case; returns the records.

    ``rg.step`` and ``rg.window`` are the scenario's values as run (the fast build keeps
    the paper's event times and only ends the record sooner, so they hold in both
    builds). ``rg.physics_error`` and ``rg.datadriven_error`` are the errors after the
    step (``[t_step, t_end]``) under ``error``; their notes give every named definition
    and the readings of :func:`paper_scale_table`. ``factor`` is how much larger the
    stale filter's error after re-identification must be to count as "fails to track"
    (2, chosen here), and ``rg_tol`` the relative accuracy of the re-identified Rg and
    Lg (5 %, chosen here: "a few percent"). The two errors and
    ``rg.physics_fails_to_track`` carry, as their alternatives, the same figure and
    verdict under every other named error definition (the paper defines none), so a
    verdict that rests on the choice of definition reads as fragile.
    """
    p = case.params
    e = case.errors
    out = [rec.record("rg.step", [p["Rg_before"], p["Rg_after"], p["t_step"]]),
           rec.record("rg.window", [p["t_step"], p["t_step"] + p["window"]])]
    label = metrics.ERROR_LABELS
    all_defs = lambda f: ", ".join(f"{label[nm]} {e.loc[(f, 'after the step'), nm]:.3g}"
                                   for nm in metrics.NORMALISED_ERRORS)
    scales = paper_scale_table(case)
    near = [READING_LABELS[nm] for nm in scales.index[scales.near_both.to_numpy(dtype=bool)]]
    lo, hi = 1 / PAPER_SCALE_FACTOR, PAPER_SCALE_FACTOR
    one = [f"{READING_LABELS[nm]} ({scales.loc[nm, 'stale']:.3g}, {scales.loc[nm, 'data-driven']:.3g})"
           for nm in scales.index if not scales.loc[nm, "near_both"]
           and (lo <= scales.loc[nm, "stale / paper"] <= hi
                or lo <= scales.loc[nm, "data-driven / paper"] <= hi)]
    paper_ratio = scales["paper ratio"].iloc[0]
    stale_all = e.loc[(FILTERS[0], "after the step"), error]
    dd_all = e.loc[(FILTERS[2], "after the step"), error]
    why = (f"the paper does not define its normalised error; of {len(scales)} readings over "
           f"[t_step, t_end] (the named definitions, percentages, un-normalised sums and "
           f"integrals) "
           + (f"only {_and(near)} land within a factor {PAPER_SCALE_FACTOR:g} of both "
              "of the paper's values; " if near else
              f"none lands within a factor {PAPER_SCALE_FACTOR:g} of both of the paper's "
              "values; ")
           + (f"only one of the two filters' values (stale, data-driven) lands near the "
              f"paper's under {_and(one)}; " if one else "")
           + f"the ratio stale / data-driven is {stale_all / dd_all:.3g} here under "
             f"{label.get(error, error)} (paper: {paper_ratio:.3g}); ")
    # the paper defines no error: the same figure under every other named definition,
    # judged by the same rule (the records' alternatives)
    def under_others(filt, window):
        return {label.get(nm, nm): float(e.loc[(filt, window), nm])
                for nm in metrics.NORMALISED_ERRORS if nm != error}

    out.append(rec.record("rg.physics_error", float(stale_all),
                          alternatives=under_others(FILTERS[0], "after the step"),
                          note=why + f"{label.get(error, error)} of the stale physics filter over "
                               f"[t_step, t_end] on the {case.system.replace('_', '-')} system; all "
                               f"definitions: {all_defs(FILTERS[0])}"))
    out.append(rec.record("rg.datadriven_error", float(dd_all),
                          alternatives=under_others(FILTERS[2], "after the step"),
                          note=why + f"{label.get(error, error)} of the re-identified data-driven "
                               f"filter over [t_step, t_end]; all definitions: {all_defs(FILTERS[2])}"))
    stale_after = e.loc[(FILTERS[0], "after re-identification"), error]
    dd_after = e.loc[(FILTERS[2], "after re-identification"), error]
    stale_others = under_others(FILTERS[0], "after re-identification")
    dd_others = under_others(FILTERS[2], "after re-identification")
    out.append(rec.record("rg.physics_fails_to_track", bool(stale_after > factor * dd_after),
                          alternatives={k: bool(stale_others[k] > factor * dd_others[k])
                                        for k in stale_others},
                          note=f"after re-identification: stale physics {stale_after:.3g}, "
                               f"data-driven {dd_after:.3g} ({label.get(error, error)}; criterion: "
                               f"stale more than {factor:g} times the data-driven)"))
    dd_before = e.loc[(FILTERS[2], "before the step"), error]
    Rg, Lg = case.rg_after
    p1 = PVParams().with_(Rg=p["Rg_after"])
    rg_err, lg_err = abs(Rg - p1.Rg) / p1.Rg, abs(Lg - p1.Lg) / p1.Lg
    ok = bool(dd_after <= factor * dd_before and rg_err <= rg_tol and lg_err <= rg_tol)
    out.append(rec.record("rg.datadriven_tracks", ok,
                          note=f"data-driven {label.get(error, error)}: {dd_before:.3g} before the "
                               f"step, {dd_after:.3g} after re-identification; re-identified "
                               f"Rg = {Rg:.3g} \u03a9 (off by {100 * rg_err:.3g} %), "
                               f"Lg = {1e3 * Lg:.3g} mH (off by {100 * lg_err:.3g} %)"))
    return out
