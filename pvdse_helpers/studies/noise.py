"""Chapter 06, the noise sweep (the paper's Section V-C): process noise ``Q = sigma I`` in
the truth and in the filter, Monte Carlo over seeds, the error per sigma.
"""
from __future__ import annotations

import numpy as np

from ..systems import get_system
from ..validation import ParameterError, check, check_list
from .common import (CaseSettings, StudySweep, _filter_errors_many, _seed_list, check_systems,
                     estimation_record, identify_record, training_data)


def noise_sweep(sigmas, n_seeds=10, system="single_stage", settings: CaseSettings = CaseSettings(),
                first_seed=0, gamma=None, progress=True) -> StudySweep:
    """The process-noise sweep: ``Q = sigma I`` in the truth and the filter, over seeds.

    For each seed, the model is identified once (from a record without process noise,
    so that every sigma is filtered with the same model), and one truth record per
    sigma is simulated with process noise ``w_k ~ N(0, sigma I)`` added to the plant
    states after every step (the paper's discrete model; per-step covariance in the
    states' units squared). The filter's Q is the same ``sigma I``.

    Parameters
    ----------
    sigmas : list of float
        Process-noise variances per step, each in [0, 10] [A^2, V^2].
    n_seeds : int
        Monte-Carlo seeds, >= 1.
    system : str
    settings : CaseSettings
    gamma : float, optional
        Sparsity parameter of the model (default: the system's, :meth:`CaseSettings.ident`).
    progress : bool

    Returns
    -------
    StudySweep
        ``runs`` columns: system, sigma, seed, diverged, healthy (the filter's NIS health
        verdict) and one column per named error.
    """
    import pandas as pd
    from tqdm.auto import tqdm

    system = check_systems("system", system)
    if len(system) != 1:
        raise ParameterError("parameter 'system' must name one system")
    system = system[0]
    sigmas = check_list("sigmas", sigmas, low=0, high=10)
    seeds = _seed_list(n_seeds, first_seed)
    gamma = settings.ident(system).gamma if gamma is None else check("gamma", gamma, low=1, high=1e6)
    n = get_system(system).n
    rows, models, examples = [], {}, {}
    bar = tqdm(total=len(seeds) * len(sigmas), desc="noise sweep", unit="run",
               disable=not progress)
    for seed in seeds:
        train, x_meas = training_data(system, seed, settings)
        model = identify_record(train, x_meas, gamma, settings).model
        models[(system, seed)] = model
        recs = [estimation_record(system, seed, settings,
                                  process_noise=s * np.eye(n) if s > 0 else None) for s in sigmas]
        # every sigma's filter (same grid, own record and Q) in one batched call
        errs = _filter_errors_many([model] * len(sigmas), [r for r, _ in recs], [y for _, y in recs],
                                   settings, Qs=[s if s > 0 else settings.Q_filter for s in sigmas])
        for s, (run, y), err in zip(sigmas, recs, errs):
            row = dict(system=system, sigma=s, seed=seed)
            row.update(err)
            x_hat = row.pop("_x_hat")
            if seed == seeds[0] and x_hat is not None:
                examples[(system, s)] = (run.t, run.x, x_hat)
            rows.append(row)
            bar.update(1)
    bar.close()
    return StudySweep(pd.DataFrame(rows), models, examples, settings)
