"""Claim rules of chapter 06 (the noise sweep): the ``noise.*`` claims."""
from __future__ import annotations

import numpy as np

from .. import metrics
from ..metrics import error_label
from ..studies import ERROR_USED, StudySweep, summarise


def record_noise_claims(rec, result: StudySweep, sigmas, error=ERROR_USED):
    """Record the ``noise.*`` claims from a noise sweep; returns the records."""
    out = [rec.record("noise.sigma_set", [float(s) for s in sigmas])]
    means = {nm: summarise(result.runs, "sigma", nm)["mean"] for nm in metrics.NORMALISED_ERRORS}
    m = means[error]
    others = "; ".join(f"{error_label(nm)}: " + ", ".join(f"{v:.3g}" for v in s.values)
                       for nm, s in means.items() if nm != error)
    grows = bool(np.all(np.diff(m.values) > 0))
    out.append(rec.record("noise.error_grows", grows,
                          note=f"{error_label(error)} averaged over the seeds, per σ: " + ", ".join(
                              f"{s:g}: {v:.3g}" for s, v in m.items())
                               + f" (other definitions: {others})"))
    summ = summarise(result.runs, "sigma", error)
    worst = m.idxmax()
    out.append(rec.record("noise.max_error", float(m.max()),
                          note=f"largest Monte-Carlo mean of {error_label(error)} over σ (σ = {worst:g}, "
                               f"{int(summ.loc[worst, 'count'])} seeds, standard error of the mean "
                               f"{summ.loc[worst, 'sem']:.2g}); "
                               f"other definitions: " + ", ".join(
                                   f"{error_label(nm)} {s.max():.3g}" for nm, s in means.items() if nm != error)))
    return out
