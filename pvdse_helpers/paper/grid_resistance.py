"""Claim rules of chapter 07 (the grid-resistance change): the ``rg.*`` claims, and
the readings that set this book's errors beside the paper's undefined 20.47 and 0.15.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import metrics
from ..claimdata.ledger import ledger_index
from ..metrics import relative_error_series
from ..streams import STREAM_WORDS
from ..studies import ERROR_USED, FILTERS, RgCase
from ..studies.grid_resistance import contrast_table
from ..systems import PVParams
from ..timeseries import window_mask
from ..validation import ParameterError, check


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


def paper_scale_table(case: "RgCase", window="after the step", factor=None, stream=None):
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

    ``stream``: the filters on another measurement stream the case ran
    (:attr:`RgCase.stream_estimates`); default the case's own.
    """
    factor = PAPER_SCALE_FACTOR if factor is None else check("factor", factor, low=1)
    check("window", window, choices=tuple(case.windows))
    estimates, errors = case.estimates, case.errors
    if stream is not None and stream != case.stream:
        if not case.stream_estimates or stream not in case.stream_estimates:
            raise ParameterError(f"parameter 'stream': the case ran no filters on {stream!r}")
        estimates, errors = case.stream_estimates[stream], case.stream_errors.xs(stream, level="stream")
    led = ledger_index()
    paper = (led["rg.physics_error"]["paper_value"], led["rg.datadriven_error"]["paper_value"])
    t0, t1 = case.windows[window]
    sel = window_mask(case.t, t0, t1)
    dt = float(case.t[1] - case.t[0])
    vals = {}
    for f in (FILTERS[0], FILTERS[2]):
        v = dict(errors.loc[(f, window)])
        v.update(error_readings(case.x[sel], estimates[f][sel], dt))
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


def _seed_errors(case: RgCase, seed_errors, error):
    """The errors the claims are judged on: ``seed_errors`` (:func:`pvdse_helpers.studies.
    grid_resistance.stream_seed_errors`), or the case's own stream and seed alone."""
    if seed_errors is not None:
        return seed_errors
    e = case.errors[error].unstack("window")
    return e.assign(seed=case.params["seed"], stream=case.stream).set_index(
        ["seed", "stream"], append=True).reorder_levels(["seed", "stream", "filter"])


def _words(stream):
    return STREAM_WORDS.get(stream, stream)


def rg_stream_summary(case: RgCase, seed_errors=None, error=ERROR_USED, factor=2.0):
    """Per stream: the mean over the seeds of each filter's error after the step and after
    re-identification, the contrasts (:data:`pvdse_helpers.studies.grid_resistance.
    CONTRASTS`) with their spread over the seeds, and the verdict of
    ``rg.physics_fails_to_track`` (the stale filter's error after re-identification more
    than ``factor`` times the data-driven one's, on the seeds' mean).

    Returns
    -------
    pandas.DataFrame
        One row per stream, in the order of ``seed_errors``.
    """
    se = _seed_errors(case, seed_errors, error)
    con = contrast_table(se)
    streams = list(dict.fromkeys(se.index.get_level_values("stream")))
    rows = []
    for st in streams:
        e = se.xs(st, level="stream")
        c = con.xs(st, level="stream")
        row = {"stream": st, "seeds": int(len(c))}
        for f in FILTERS:
            for w in ("after the step", "after re-identification"):
                row[f"{f} | {w}"] = float(e.xs(f, level="filter")[w].mean())
        for name in con.columns:
            row[name] = float(c[name].mean())
            row[name + " (std)"] = float(c[name].std(ddof=1)) if len(c) > 1 else float("nan")
        stale = e.xs(FILTERS[0], level="filter")["after re-identification"].mean()
        dd = e.xs(FILTERS[2], level="filter")["after re-identification"].mean()
        row["contrast"] = float(stale / dd)
        row["loses track"] = bool(stale > factor * dd)
        rows.append(row)
    return pd.DataFrame(rows).set_index("stream")


def _nearest_stream(ratios: dict, paper_ratio):
    """The stream whose ratio is nearest the paper's (in log), and whether it lies within
    :data:`PAPER_SCALE_FACTOR` of it."""
    best = min(ratios, key=lambda st: abs(np.log(ratios[st] / paper_ratio)))
    return best, bool(1 / PAPER_SCALE_FACTOR <= ratios[best] / paper_ratio <= PAPER_SCALE_FACTOR)


def record_rg_claims(rec, case: RgCase, seed_errors=None, error=ERROR_USED, factor=2.0, rg_tol=0.05):
    """Record the ``rg.*`` claims from a grid-resistance case; returns the records.

    ``rg.step`` and ``rg.window`` are the scenario's values as run (the fast build keeps
    the paper's event times and only ends the record sooner, so they hold in both
    builds). ``rg.physics_error`` and ``rg.datadriven_error`` are the errors after the
    step (``[t_step, t_end]``) under ``error``; their notes give every named definition
    and the readings of :func:`paper_scale_table`. ``factor`` is how much larger the
    stale filter's error after re-identification must be to count as "fails to track"
    (2, chosen here), and ``rg_tol`` the relative accuracy of the re-identified Rg and
    Lg (5 %, chosen here: "a few percent").

    ``seed_errors`` (:func:`pvdse_helpers.studies.grid_resistance.stream_seed_errors`):
    the filters' errors over seeds and streams. Each verdict is judged on the case's
    stream (``case.stream``, the paper's interpolated PMU samples by default) on the
    mean over the seeds (``samples``: each seed's value); every other stream is an
    alternative judged by the same rule (``alternatives``), and a stream that flips the
    verdict makes it fragile. Default: the case's own stream and seed alone.
    """
    p = case.params
    e = case.errors
    head = case.stream
    out = [rec.record("rg.step", [p["Rg_before"], p["Rg_after"], p["t_step"]]),
           rec.record("rg.window", [p["t_step"], p["t_step"] + p["ident_window"]])]
    label = metrics.ERROR_LABELS
    lab = label.get(error, error)
    se = _seed_errors(case, seed_errors, error)
    if head not in se.index.get_level_values("stream"):
        raise ParameterError(f"parameter 'seed_errors' holds no errors on the case's stream {head!r}")
    summary = rg_stream_summary(case, se, error, factor)
    streams = list(summary.index)
    others = [st for st in streams if st != head]
    n_seeds = int(summary.loc[head, "seeds"])
    over = f"mean over {n_seeds} seed{'s' if n_seeds > 1 else ''}"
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
    ratio_after_step = {st: summary.loc[st, "stale / data-driven, after the step"] for st in streams}
    per_stream = "; ".join(f"{_words(st)}: {ratio_after_step[st]:.3g}" for st in streams)

    def consistent_with(ratios, where):
        best, within = _nearest_stream(ratios, paper_ratio)
        return (f"the paper's ratio {paper_ratio:.3g} is consistent with the {_words(best)} stream "
                f"{where} (within a factor {PAPER_SCALE_FACTOR:g}: {ratios[best]:.3g})" if within else
                f"no stream gives the paper's ratio {paper_ratio:.3g} {where} within a factor "
                f"{PAPER_SCALE_FACTOR:g}; the nearest is {_words(best)} ({ratios[best]:.3g})")

    consistent = consistent_with(ratio_after_step, "after the step")
    consistent_reid = consistent_with({st: summary.loc[st, "contrast"] for st in streams},
                                      "after re-identification")
    why = (f"the paper does not define its normalised error; of {len(scales)} readings over "
           f"[t_step, t_end] (the named definitions, percentages, un-normalised sums and "
           f"integrals) on {_words(head)} "
           + (f"only {_and(near)} land within a factor {PAPER_SCALE_FACTOR:g} of both "
              "of the paper's values; " if near else
              f"none lands within a factor {PAPER_SCALE_FACTOR:g} of both of the paper's "
              "values; ")
           + (f"only one of the two filters' values (stale, data-driven) lands near the "
              f"paper's under {_and(one)}; " if one else "")
           + f"the ratio stale / data-driven after the step under {lab}, {over}, is "
             f"{per_stream}; {consistent}; {consistent_reid}; ")
    for cid, f, what in (("rg.physics_error", FILTERS[0], "the stale physics filter"),
                         ("rg.datadriven_error", FILTERS[2], "the re-identified data-driven filter")):
        samples = se.xs(head, level="stream").xs(f, level="filter")["after the step"]
        alts = {_words(st): summary.loc[st, (f"{f} | after the step")] for st in others}
        # the paper defines no error: the same figure under every other named definition
        # (the case's own seed and stream), judged by the same rule
        alts.update({label.get(nm, nm): float(e.loc[(f, "after the step"), nm])
                     for nm in metrics.NORMALISED_ERRORS if nm != error})
        out.append(rec.record(
            cid, float(summary.loc[head, (f"{f} | after the step")]),
            note=why + f"{lab} of {what} over [t_step, t_end] on the {case.system.replace('_', '-')} "
                       f"system, {over} on {_words(head)}; other streams: "
                       + (", ".join(f"{k} {v:.3g}" for k, v in alts.items()) or "none run")
                       + f"; all definitions (seed {p['seed']}): {all_defs(f)}",
            samples=samples.to_numpy(), alternatives=alts,
            quantity=f"{lab} of {what} after the step, {over}: "
                     f"{summary.loc[head, f + ' | after the step']:.3g}"))
    c_name = "stale / data-driven, after re-identification"
    # the ratio of the seeds' mean errors: what the verdict ("loses track") judges and the
    # stream table shows; each seed's own ratio is a sample of its spread
    con = summary["contrast"]
    stale_h = summary.loc[head, (f"{FILTERS[0]} | after re-identification")]
    dd_h = summary.loc[head, (f"{FILTERS[2]} | after re-identification")]
    known_h = summary.loc[head, (f"{FILTERS[1]} | after re-identification")]

    samples = contrast_table(se).xs(head, level="stream")[c_name]
    tracks = bool(summary.loc[head, "loses track"])
    flips = [st for st in others if bool(summary.loc[st, "loses track"]) != tracks]
    cause = ""
    if "every_step" in streams and head != "every_step":
        # what the stream adds: the filter told of the new Rg has no model error, so its
        # error on a stream is what the stream itself costs
        stale_every = summary.loc["every_step", (f"{FILTERS[0]} | after re-identification")]
        cause = (f"; the measured cause: on {_words(head)} the filter told of the new Rg, which has no "
                 f"model error, already errs {known_h:.3g}, "
                 f"{known_h / stale_every:.3g} times the stale filter's error with a measurement at "
                 f"every step ({stale_every:.3g}): the stream's own error hides the stale Rg")
    out.append(rec.record(
        "rg.physics_fails_to_track", tracks,
        note=f"after re-identification, {over}, on {_words(head)}: stale physics {stale_h:.3g}, "
             f"data-driven {dd_h:.3g}, Rg known {known_h:.3g} ({lab}; criterion: stale more than "
             f"{factor:g} times the data-driven); the ratio on every stream: "
             + ", ".join(f"{_words(st)} {con[st]:.3g}" for st in streams)
             + (f"; the verdict flips under {', '.join(_words(st) for st in flips)}" if flips else
                "; no stream flips the verdict")
             + cause + f"; {consistent_reid}",
        samples=samples.to_numpy(),
        alternatives={**{_words(st): bool(summary.loc[st, "loses track"]) for st in others},
                      **{label.get(nm, nm): bool(e.loc[(FILTERS[0], "after re-identification"), nm]
                                                 > factor * e.loc[(FILTERS[2], "after re-identification"), nm])
                         for nm in metrics.NORMALISED_ERRORS if nm != error}},
        quantity=f"stale / data-driven error after re-identification, {over}, on {_words(head)}: "
                 f"{con[head]:.3g} (criterion: more than {factor:g})"))
    dd_before = e.loc[(FILTERS[2], "before the step"), error]
    Rg, Lg = case.rg_after
    p1 = PVParams().with_(Rg=p["Rg_after"])
    rg_err, lg_err = abs(Rg - p1.Rg) / p1.Rg, abs(Lg - p1.Lg) / p1.Lg
    back = summary["data-driven after re-identification / before the step"]
    model_ok = rg_err <= rg_tol and lg_err <= rg_tol
    ok = {st: bool(back[st] <= factor and model_ok) for st in streams}
    out.append(rec.record(
        "rg.datadriven_tracks", ok[head],
        note=f"data-driven {lab} after re-identification over before the step, {over}: "
             + ", ".join(f"{_words(st)} {back[st]:.3g}" for st in streams)
             + f" (criterion: at most {factor:g}; on {_words(head)}, seed {p['seed']}: "
               f"{dd_before:.3g} before, {dd_h:.3g} after); re-identified from the measured states "
               f"(the same on every stream) Rg = {Rg:.3g} \u03a9 (off by {100 * rg_err:.3g} %), "
               f"Lg = {1e3 * Lg:.3g} mH (off by {100 * lg_err:.3g} %)",
        samples=contrast_table(se).xs(head, level="stream")[
            "data-driven after re-identification / before the step"].to_numpy(),
        alternatives={_words(st): ok[st] for st in others},
        quantity=f"data-driven error after re-identification over before the step, {over}, on "
                 f"{_words(head)}: {back[head]:.3g}; Rg off by {100 * rg_err:.3g} %, Lg by "
                 f"{100 * lg_err:.3g} %"))
    return out
