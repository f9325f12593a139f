"""Chapter 05, the sparsity sweep (the paper's Section V-B): identify each system at every
sparsity parameter gamma, count the nonzero terms of Xi, run the data-driven UKF with
each model on one estimation record per seed, and report the normalised errors.

Examples
--------
>>> from pvdse_helpers.studies import CaseSettings
>>> cfg = CaseSettings(t_estimate=0.05)
>>> df = sparsity_sweep("single_stage", [15], n_seeds=1, settings=cfg,
...                     progress=False).runs                         # doctest: +SKIP
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from .. import identify as idf
from ..knobs import catalogue as C
from ..streams import STREAM_WORDS, STREAMS
from ..systems import PVParams, get_system
from ..validation import check
from .common import (ERROR_USED, CaseSettings, StudySweep, _filter_errors_many, _seed_list,
                     check_systems, estimation_record, identify_record, training_data)


def below_threshold(system, gamma, params=None):
    """The physical terms that Algorithm 1's threshold removes from the exact Xi.

    In every equation of ``system.true_model(params)``, the coefficients with
    ``|xi| < max|xi| / gamma``: what the first threshold pass removes from an exact
    least-squares solution.

    Returns
    -------
    pandas.DataFrame
        feature, state, coefficient, threshold (``max|xi| / gamma`` of the equation).
    """
    gamma = C.GAMMA.require(gamma)
    m = get_system(system).true_model(PVParams() if params is None else params)
    mu = np.abs(m.xi).max(axis=0)
    rows = []
    for i, j in zip(*np.nonzero((m.xi != 0) & (np.abs(m.xi) < mu / gamma))):
        rows.append(dict(feature=m.features.names[i], state=m.state_names[j],
                         coefficient=float(m.xi[i, j]), threshold=float(mu[j] / gamma)))
    return pd.DataFrame(rows, columns=["feature", "state", "coefficient", "threshold"])


def sparsity_sweep(systems, gammas, n_seeds=3, settings: CaseSettings = CaseSettings(),
                   first_seed=0, contribution=True, streams=(), progress=True) -> StudySweep:
    """The sparsity sweep: Xi's support and the normalised error at every gamma, over seeds.

    For each system and seed, one identification record and one estimation record are
    simulated; every gamma is identified on the same data and filtered on the same
    measurements, so that differences between gammas are the models' alone. With
    ``contribution``, the contribution rule (no gamma,
    :class:`pvdse_helpers.identify.selection.ContributionSelection`) is identified and
    filtered on the same records beside them, as the reference of the sweep.

    Parameters
    ----------
    systems : str or list of str
        ``"single_stage"`` and/or ``"two_stage"``.
    gammas : list of float
        Sparsity parameters, each >= 1 (Algorithm 1 keeps everything below 1).
    n_seeds : int
        Seeds (excitation, sensor noise, measurement noise), >= 1.
    settings : CaseSettings
    first_seed : int
    contribution : bool
        Also run the contribution rule on every record (``StudySweep.reference``).
    streams : sequence of str
        Other measurement streams (:data:`pvdse_helpers.streams.STREAMS`) under which the
        same models filter the same truth records (the same measurement noise), in the
        same batched call as ``settings.stream`` (``StudySweep.streams``).
    progress : bool
        A tqdm bar over the runs.

    Returns
    -------
    StudySweep
        ``runs`` columns: system, gamma, seed, n_terms, n_missing, n_spurious,
        diverged, healthy (the filter's NIS health
        verdict, :mod:`pvdse_helpers.estimate.health`), and one column per named error.
        ``reference``: the contribution rule's rows (the same columns, ``gamma`` NaN,
        ``rule`` "contribution"), or None; its models are keyed ``(system,
        "contribution", seed)``. ``streams``: the gamma rows under each of ``streams``
        (the columns of ``runs`` and ``stream``), or None.
    """
    systems = check_systems("systems", systems)
    gammas = C.GAMMAS.check(gammas)
    seeds = _seed_list(n_seeds, first_seed)
    streams = [check("streams", s, choices=STREAMS) for s in streams]
    streams = [s for s in dict.fromkeys(streams) if s != settings.stream]
    rows, ref_rows, alt_rows, models, examples = [], [], [], {}, {}
    rules = list(gammas) + (["contribution"] if contribution else [])
    bar = tqdm(total=len(systems) * len(seeds) * len(rules), desc="sparsity sweep",
               unit="run", disable=not progress)
    for system in systems:
        truth = get_system(system).true_model()
        for seed in seeds:
            train, x_meas = training_data(system, seed, settings)
            run, y = estimation_record(system, seed, settings)
            # the same truth and measurement noise, delivered by the other streams
            y_alt = [estimation_record(system, seed, replace(settings, stream=s))[1] for s in streams]
            seed_rows = []
            for g in rules:
                if g == "contribution":
                    fit = identify_record(train, x_meas, settings=settings,
                                          ident=settings.ident(system).contribution())
                else:
                    fit = identify_record(train, x_meas, g, settings)
                models[(system, g, seed)] = fit.model
                status = idf.compare_models(fit.model, truth).status
                seed_rows.append(dict(system=system, gamma=np.nan if g == "contribution" else g,
                                      seed=seed, n_terms=int(fit.support.sum()),
                                      n_missing=int((status == "missing").sum()),
                                      n_spurious=int((status == "spurious").sum())))
            # every rule's filter on the same record, under every stream, in one batched call
            alt_g = [g for g in rules if g != "contribution"]
            errs = _filter_errors_many([models[(system, g, seed)] for g in rules]
                                       + [models[(system, g, seed)] for _ in streams for g in alt_g],
                                       [run] * (len(rules) + len(streams) * len(alt_g)),
                                       [y] * len(rules) + [ya for ya in y_alt for _ in alt_g], settings)
            errs, errs_alt = errs[:len(rules)], errs[len(rules):]
            for k, err in enumerate(errs_alt):
                s, g = streams[k // len(alt_g)], alt_g[k % len(alt_g)]
                row = dict(next(r for r, gg in zip(seed_rows, rules) if gg == g), stream=s)
                row.update({key: v for key, v in err.items() if key != "_x_hat"})
                alt_rows.append(row)
            for g, row, err in zip(rules, seed_rows, errs):
                row.update(err)
                if seed == seeds[0] and row["diverged"] is False:
                    examples[(system, g)] = (run.t, run.x, row.pop("_x_hat"))
                row.pop("_x_hat", None)
                (ref_rows if g == "contribution" else rows).append(
                    dict(row, rule="contribution") if g == "contribution" else row)
                bar.update(1)
    bar.close()
    ref = pd.DataFrame(ref_rows) if contribution else None
    alt = pd.DataFrame(alt_rows) if streams else None
    return StudySweep(pd.DataFrame(rows), models, examples, settings, reference=ref, streams=alt)


def stream_table(result: StudySweep, error=None):
    """The mean error over seeds per (system, gamma) under the sweep's own stream and each
    of ``result.streams``: one column per stream, named in words
    (:data:`pvdse_helpers.streams.STREAM_WORDS`), the chapter's stream first."""
    error = ERROR_USED if error is None else error
    cols = {STREAM_WORDS[result.settings.stream]: result.runs.groupby(["system", "gamma"])[error].mean()}
    if result.streams is not None:
        for s, part in result.streams.groupby("stream", sort=False):
            cols[STREAM_WORDS[s]] = part.groupby(["system", "gamma"])[error].mean()
    return pd.DataFrame(cols)


def seed_spread_words(runs, error=None) -> str:
    """How far the errors of one (system, gamma) of a sweep's ``runs`` (one row per seed)
    spread over the seeds, in words: the largest ratio of a group's largest to its
    smallest error, said as "over orders of magnitude" only from a factor 10 on."""
    error = ERROR_USED if error is None else error
    groups = runs.groupby(["system", "gamma"])[error]
    if int(groups.size().max()) < 2:
        return "come from one seed each, so they show no spread from seed to seed"
    factor = float((groups.max() / groups.min()).max())
    if factor >= 10:
        return (f"spread over orders of magnitude from seed to seed (the largest over the smallest "
                f"error of one γ, up to a factor {factor:.3g})")
    return (f"vary from seed to seed by at most a factor {factor:.2g} (the largest over the "
            "smallest error of one γ)")
