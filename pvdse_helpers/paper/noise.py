"""Claim rules of chapter 06 (the noise sweep): the ``noise.*`` claims."""
from __future__ import annotations

import numpy as np

from .. import metrics
from ..metrics import error_label
from ..studies import ERROR_USED, StudySweep, summarise


def _grows(values) -> bool:
    return bool(np.all(np.diff(np.asarray(values, dtype=float)) > 0))


def record_noise_claims(rec, result: StudySweep, sigmas, error=ERROR_USED):
    """Record the ``noise.*`` claims from a noise sweep; returns the records.

    The evidence of each verdict: ``noise.error_grows`` is judged on every seed too
    (``samples``: does that seed's error grow from each σ to the next) and under each
    other named error definition (``alternatives``: the paper does not define its
    error); ``noise.max_error`` carries the per-seed errors at the worst σ (``samples``,
    hence its spread and margin in spreads) and the same maximum under the other
    definitions (``alternatives``).
    """
    out = [rec.record("noise.sigma_set", [float(s) for s in sigmas])]
    runs = result.runs
    means = {nm: summarise(runs, "sigma", nm)["mean"] for nm in metrics.NORMALISED_ERRORS}
    m = means[error]
    others = "; ".join(f"{error_label(nm)}: " + ", ".join(f"{v:.3g}" for v in s.values)
                       for nm, s in means.items() if nm != error)
    per_seed = ([_grows(g.sort_values("sigma")[error]) for _, g in runs.groupby("seed")]
                if "seed" in runs and runs["sigma"].nunique() > 1 else None)
    out.append(rec.record("noise.error_grows", _grows(m.values),
                          note=f"{error_label(error)} averaged over the seeds, per σ: " + ", ".join(
                              f"{s:g}: {v:.3g}" for s, v in m.items())
                               + f" (other definitions: {others})",
                          samples=per_seed,
                          alternatives={error_label(nm): _grows(s.values)
                                        for nm, s in means.items() if nm != error}))
    summ = summarise(runs, "sigma", error)
    worst = m.idxmax()
    at_worst = runs.loc[runs["sigma"] == worst, error].dropna().to_numpy()
    out.append(rec.record("noise.max_error", float(m.max()),
                          samples=at_worst if len(at_worst) else None,
                          alternatives={error_label(nm): float(s.max())
                                        for nm, s in means.items() if nm != error},
                          note=f"largest Monte-Carlo mean of {error_label(error)} over σ (σ = {worst:g}, "
                               f"{int(summ.loc[worst, 'count'])} seeds, standard error of the mean "
                               f"{summ.loc[worst, 'sem']:.2g}); "
                               f"other definitions: " + ", ".join(
                                   f"{error_label(nm)} {s.max():.3g}" for nm, s in means.items() if nm != error)))
    return out
