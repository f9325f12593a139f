"""Chapter 02's identifiability study: how often the two-stage plant's terms are
recovered over excitations, libraries, gammas and seeds.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from .. import identify as idf
from .. import simulate as sim
from ..knobs import catalogue as C
from ..systems import get_system
from ..validation import ParameterError, check, check_list
from .common import CaseSettings, check_systems


def identifiability_study(system, excitations, seeds=(0, 1, 2), gammas=None, libraries=None,
                          ident_noise_std=None, settings: CaseSettings = CaseSettings(),
                          progress=True):
    """Support recovery and coefficient errors of the identification, over seeds.

    For every excitation and seed one identification record is simulated and its
    states get white sensor noise; every (library, gamma) is identified on the same
    noisy record, so that the rows of one seed differ by the setting alone.

    Parameters
    ----------
    system : {"single_stage", "two_stage"}
    excitations : dict
        ``{label: overrides}``, the overrides a tuple of ``(field, value)`` of
        :class:`pvdse_helpers.simulate.Excitation` (``()``: its defaults).
    seeds : sequence of int
        Seeds of the excitation tones and of the sensor noise, each >= 0.
    gammas, libraries : sequence, optional
        Default: the system's estimation settings (:meth:`CaseSettings.ident`).
    ident_noise_std : float, optional
        Sensor-noise std [A or V], in the range of the knob ``ident_noise_std``; default
        the system's (0.1).
    settings : CaseSettings
        Method, Savitzky-Golay filter, window.
    progress : bool
        A tqdm bar over the records.

    Returns
    -------
    pandas.DataFrame
        One row per (excitation, library, gamma, seed): ``d_std`` (RMS motion of the
        duty cycle, two-stage) and ``Vod_std`` [V] of the record, the counts of entries
        that ``match`` (within 2 %), are ``off``, ``missing`` or ``spurious`` against the
        plant's exact Xi, ``max_rel_error`` of the kept physical entries, ``recovered``
        (every entry within 2 %, none missing or spurious) and ``bad_rows`` (the
        equations with any entry that is not a match).
    """
    (system,) = check_systems("system", system)
    ident = settings.ident(system)
    if ident_noise_std is not None:
        ident = ident.with_(ident_noise_std=C.IDENT_NOISE_STD.require(ident_noise_std))
    if not isinstance(excitations, dict) or not excitations:
        raise ParameterError("parameter 'excitations' must be a non-empty dict "
                             "{label: ((field, value), ...)}")
    exc = {str(k): ident.with_(excitation=tuple(v)) for k, v in excitations.items()}  # validates
    seeds = [check(f"seeds[{i}]", s_, low=0, integer=True) for i, s_ in enumerate(seeds)]
    gammas = [ident.gamma] if gammas is None else C.GAMMAS.check(gammas)
    libraries = ([ident.library] if libraries is None else
                 check_list("libraries", libraries, choices=tuple(idf.LIBRARIES)))
    S = get_system(system)
    truth = S.true_model()
    rows = []
    bar = tqdm(total=len(exc) * len(seeds), desc=f"identifiability ({system})", unit="record",
               disable=not progress)
    for label, st in exc.items():
        for seed in seeds:
            run = sim.identification_run(system, window=st.ident_window, settle=st.settle, seed=seed,
                                         dt=settings.dt, excitation=st.excitation_for(seed))
            x = st.add_noise(run.x, seed)
            rec = dict(excitation=label, seed=seed,
                       d_std=float(run.u[:, S.inputs.index("d")].std()) if "d" in S.inputs else np.nan,
                       Vod_std=float(run.x[:, S.states.index("Vod")].std()))
            for lib in libraries:
                for g in gammas:
                    fit = st.with_(library=lib, gamma=g).identify(x, run.u, run.dt, S.states,
                                                                  S.inputs, compute_cond=False)
                    cmp = idf.compare_models(fit.model, truth)
                    kept = cmp[cmp.status.isin(["match", "off"])]
                    counts = cmp.status.value_counts()
                    bad = [s_ for s_ in S.states if (cmp[cmp.state == s_].status != "match").any()]
                    rows.append(dict(rec, library=lib, gamma=g,
                                     **{k: int(counts.get(k, 0)) for k in ("match", "off", "missing", "spurious")},
                                     max_rel_error=float(kept.rel_error.max()) if len(kept) else np.nan,
                                     recovered=not bad, bad_rows=", ".join(bad)))
            bar.update(1)
    bar.close()
    cols = ["excitation", "library", "gamma", "seed", "d_std", "Vod_std", "match", "off",
            "missing", "spurious", "max_rel_error", "recovered", "bad_rows"]
    return pd.DataFrame(rows)[cols]
