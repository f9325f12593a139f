"""Claim rules of chapter 06 (the noise sweep): the ``noise.*`` claims.

The verdicts are judged on the paper's stated set-up (:data:`pvdse_helpers.streams.PAPER_STREAM`,
PMU samples interpolated to dt, with the sensor's R), over the seeds; every other
(stream, R model) pair the sweep ran is recorded as an alternative, judged by the same
rule, and named in the note.
"""
from __future__ import annotations

import numpy as np

from .. import metrics
from ..metrics import error_label
from ..streams import PAPER_STREAM
from ..studies import ERROR_USED, StudySweep, summarise
from ..studies.noise import variant_words

#: The paper's set-up: its stream and the sensor's R (Section V-A)
PAPER_VARIANT = (PAPER_STREAM, "sensor")


def headline_runs(runs, variant=PAPER_VARIANT):
    """The rows of ``variant`` (stream, R model) in a sweep over variants; a sweep without
    a ``stream`` column is returned whole (one stream)."""
    if "stream" not in runs.columns:
        return runs
    keep = (runs["stream"] == variant[0]) & (runs["R_model"] == variant[1])
    if not keep.any():
        raise ValueError(f"the sweep has no runs of the stream {variant[0]!r} with R model {variant[1]!r}")
    return runs[keep]


def _grows(means) -> bool:
    return bool(np.all(np.diff(np.asarray(means, dtype=float)) > 0))


def _by_variant(runs, error):
    """``{variant in words: Monte-Carlo mean of error per sigma}`` (empty for one stream)."""
    if "variant" not in runs.columns:
        return {}
    return {v: g.groupby("sigma")[error].mean() for v, g in runs.groupby("variant", sort=False)}


def record_noise_claims(rec, result: StudySweep, sigmas, error=ERROR_USED, variant=PAPER_VARIANT):
    """Record the ``noise.*`` claims from a noise sweep; returns the records.

    ``result`` is :func:`pvdse_helpers.studies.noise_sweep` (one stream) or
    :func:`pvdse_helpers.studies.noise.noise_stream_sweep` (every stream): the verdicts
    then read the rows of ``variant``, and every other variant is an alternative."""
    out = [rec.record("noise.sigma_set", [float(s) for s in sigmas])]
    runs = headline_runs(result.runs, variant)
    head = variant_words(*variant) if "variant" in result.runs.columns else None
    alts = {v: m for v, m in _by_variant(result.runs, error).items() if v != head}
    means = {nm: summarise(runs, "sigma", nm)["mean"] for nm in metrics.NORMALISED_ERRORS}
    m = means[error]
    others = "; ".join(f"{error_label(nm)}: " + ", ".join(f"{v:.3g}" for v in s.values)
                       for nm, s in means.items() if nm != error)
    per_seed = runs.pivot_table(index="seed", columns="sigma", values=error)
    grows = _grows(m.values)
    seeds_grow = [_grows(r.values) for _, r in per_seed.iterrows()]
    where = f" on the paper's set-up ({head})" if head else ""
    alt_text = ("; the other streams: " + "; ".join(
        f"{v}: {'grows' if _grows(s.values) else 'does not grow'} ({', '.join(f'{x:.3g}' for x in s.values)})"
        for v, s in alts.items())) if alts else ""
    out.append(rec.record(
        "noise.error_grows", grows,
        note=f"{error_label(error)} averaged over {per_seed.shape[0]} seeds{where}, per σ: " + ", ".join(
            f"{s:g}: {v:.3g}" for s, v in m.items())
             + f"; it grows on {sum(seeds_grow)} of {len(seeds_grow)} seeds" + alt_text
             + f" (other definitions: {others})",
        samples=seeds_grow,
        # the other streams, and the paper stream's error under every other named definition
        # (the paper defines none)
        alternatives={**{v: _grows(s.values) for v, s in alts.items()},
                      **{error_label(nm): _grows(s.values) for nm, s in means.items() if nm != error}},
        quantity=f"Monte-Carlo mean of {error_label(error)} per σ{where}: "
                 + ", ".join(f"{s:g}: {v:.3g}" for s, v in m.items())))
    summ = summarise(runs, "sigma", error)
    worst = m.idxmax()
    bound = rec.claim("noise.max_error")["paper_value"]
    alt_max = {v: float(s.max()) for v, s in alts.items()}
    consistent = ""
    if alts:
        within = [v for v, x in alt_max.items() if x <= bound]
        nearest = min(alt_max, key=lambda v: abs(np.log(alt_max[v] / bound)))
        rest = [f"{v} {x:.3g}" for v, x in alt_max.items() if v != nearest]
        consistent = ("; the paper's bound is met by " + (", ".join(f"{v} ({alt_max[v]:.3g})" for v in within)
                                                          or "no other stream")
                      + f"; the stream nearest to it is {nearest} ({alt_max[nearest]:.3g}, "
                        f"{alt_max[nearest] / bound:.2f} times the bound, against {float(m.max()) / bound:.2f} "
                        "times on the paper's set-up)" + ("; the others: " + ", ".join(rest) if rest else ""))
    out.append(rec.record(
        "noise.max_error", float(m.max()),
        note=f"largest Monte-Carlo mean of {error_label(error)} over σ{where} (σ = {worst:g}, "
             f"{int(summ.loc[worst, 'count'])} seeds, standard deviation over the seeds "
             f"{summ.loc[worst, 'std']:.2g}, standard error of the mean {summ.loc[worst, 'sem']:.2g})"
             + consistent + "; other definitions: " + ", ".join(
                 f"{error_label(nm)} {s.max():.3g}" for nm, s in means.items() if nm != error),
        samples=runs.loc[runs["sigma"] == worst, error].tolist(),
        alternatives={**alt_max, **{error_label(nm): float(s.max()) for nm, s in means.items() if nm != error}},
        quantity=f"largest Monte-Carlo mean of {error_label(error)} over σ{where}: {float(m.max()):.3g} "
                 f"at σ = {worst:g}"))
    return out
