"""Chapter 03, observability: the identified model's local observability along a
trajectory on further identification records (seeds), for the claims that read the
identified model (:mod:`pvdse_helpers.paper.observability`)."""
from __future__ import annotations

import numpy as np

from .. import identify as idf
from .. import observability as obs
from ..knobs.catalogue import SEED


def identified_seeds(system, settings, seeds, traj, measured, sample_every, n_windows, rtol,
                     params=None):
    """The identified model of ``system`` on each seed's identification record, tested along
    the trajectory ``traj`` with ``measured`` and with ``[Vod, Voq]``.

    Returns
    -------
    dict
        ``{seed: {"full": bool, "ac_only": bool, "sv_ac_only": float}}``: whether every
        window has full rank with ``measured`` and with ``[Vod, Voq]``, and the median
        smallest relative singular value with ``[Vod, Voq]``.
    """
    out = {}
    for seed in seeds:
        seed = SEED.check(seed)
        fit, _ = idf.identify_system(system, settings, seed=seed, params=params)
        res = {ms: obs.trajectory_observability(fit.model, traj.t, traj.x, traj.u, ms,
                                                sample_every=sample_every, n_windows=n_windows, rtol=rtol)
               for ms in (tuple(measured), ("Vod", "Voq"))}
        full, ac = res[tuple(measured)], res[("Vod", "Voq")]
        out[int(seed)] = dict(full=bool(full.fraction_full_rank == 1.0), ac_only=bool(ac.fraction_full_rank == 1.0),
                              sv_ac_only=float(np.median(ac.smallest)))
    return out
