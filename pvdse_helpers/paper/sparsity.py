"""Claim rules of chapter 05 (the sparsity sweep): the ``gamma.*`` claims.

The sweep itself is computed by :func:`pvdse_helpers.studies.sparsity_sweep`; the
rules here only read its table and record. Every verdict is judged on the chapter's own
stream (the paper's interpolated PMU stream by default) over the seeds, and the same
rule is applied to each alternative the chapter runs (the other streams of
``StudySweep.streams``, the other Algorithm 1 variant), which makes a record robust or
fragile.
"""
from __future__ import annotations

import numpy as np

from ..metrics import error_label
from ..streams import STREAM_WORDS
from ..studies import ERROR_USED, StudySweep, below_threshold, summarise
from ..validation import ParameterError

#: the gammas the paper calls best (Section V-B, Fig. 5)
PAPER_BEST = (8.0, 10.0)


def best_gamma(runs, error=ERROR_USED):
    """The gamma with the lowest mean ``error`` over seeds (diverged runs left out), its
    mean, and the per-seed best gammas (the samples the mean's minimum summarises)."""
    summ = summarise(runs, "gamma", error)
    finite = summ[summ["count"] > 0]
    if finite.empty:
        return float("nan"), float("nan"), []
    best = float(finite["mean"].idxmin())
    per_seed = runs.pivot_table(index="seed", columns="gamma", values=error)
    per_seed_best = [float(r.idxmin()) for _, r in per_seed.iterrows() if r.notna().any()]
    return best, float(finite.loc[best, "mean"]), per_seed_best


def other_best_words(best_other, best_paper, error_at_paper_best) -> str:
    """Another stream's best gamma (``best_other``: ``(gamma, mean error)`` of
    :func:`best_gamma`) beside the paper stream's best gamma ``best_paper``, in words: the
    same gamma said once, another one with the error at the paper stream's best beside it."""
    g, err = best_other
    if g == best_paper:
        return f"it is {g:g} too (mean error {err:.3g})"
    return f"it is {g:g} (mean error {err:.3g}, and {error_at_paper_best:.3g} at γ = {best_paper:g})"


def support_grows(runs) -> bool:
    """The rule of ``gamma.support_grows``: the mean number of nonzero terms of Xi never
    decreases over the swept gammas and grows over the set."""
    terms = runs.groupby("gamma")["n_terms"].mean().sort_index()
    return bool(np.all(np.diff(terms.values) >= 0) and terms.values[-1] > terms.values[0])


def five_against_best(runs, error=ERROR_USED) -> dict:
    """The rule of ``gamma.five_removes_terms``, on one table of runs (one system, one
    stream, one Algorithm 1 variant).

    The claim holds when the gamma = 5 models miss physical terms on average and, on every
    seed, gamma = 5's error is above that of the measured best gamma (the lowest mean error
    over the seeds, gamma = 5 excluded), paired on the same records. Returns ``ok``, the
    per-seed ``ratios`` (gamma 5 over the best, NaN where a filter diverged: counted as
    worse), their geometric mean ``gmean``, ``best``, ``missing`` (gamma 5's mean
    missing terms) and ``missing_best``; ``ok`` is None when gamma = 5 was not swept.
    """
    if not (runs.gamma == 5.0).any():
        return dict(ok=None)
    others = runs[runs.gamma != 5.0]
    best, mean_best, _ = best_gamma(others, error)
    per_seed = runs.pivot_table(index="seed", columns="gamma", values=error, dropna=False)
    e5 = per_seed[5.0] if 5.0 in per_seed else None
    eb = per_seed[best] if best in per_seed else None
    if e5 is None or eb is None:
        return dict(ok=None)
    ratios = (e5 / eb).to_numpy(dtype=float)
    worse = np.where(np.isnan(e5.to_numpy(dtype=float)), True, ratios > 1.0)
    miss5 = float(runs[runs.gamma == 5.0]["n_missing"].mean())
    finite = ratios[np.isfinite(ratios) & (ratios > 0)]
    return dict(ok=bool(miss5 > 0 and worse.all()), ratios=[float(r) for r in ratios],
                gmean=float(np.exp(np.mean(np.log(finite)))) if len(finite) else float("nan"),
                best=best, mean_best=mean_best, mean5=float(e5.mean()), missing=miss5,
                missing_best=float(runs[runs.gamma == best]["n_missing"].mean()),
                n_seeds=int(len(ratios)))


def _alternatives(result, system, single_pass, method_words):
    """``{label: runs}`` of each alternative the chapter ran for ``system``."""
    alts = {}
    if result.streams is not None and len(result.streams):
        st = result.streams[result.streams.system == system]
        for s in dict.fromkeys(st["stream"]):
            alts[f"the stream '{STREAM_WORDS[s]}'"] = st[st.stream == s]
    if single_pass is not None and (single_pass.runs.system == system).any():
        alts[method_words] = single_pass.runs[single_pass.runs.system == system]
    return alts


def record_sparsity_claims(rec, result: StudySweep, gammas, system="two_stage",
                           error=ERROR_USED, plateau_tol=0.1, single_pass=None,
                           single_pass_words="the other Algorithm 1 variant"):
    """Record the ``gamma.*`` claims from a sparsity sweep; returns the records.

    ``gamma.best`` is the gamma with the lowest mean error over seeds (samples: each seed's
    best gamma); its note lists the gammas whose mean error is within ``plateau_tol``
    (10 %, chosen here) of it, and what the threshold removes at gamma = 8 and 10.
    ``gamma.five_removes_terms`` is :func:`five_against_best`. Each verdict is judged on
    ``result.runs`` (the chapter's stream) and, by the same rule, on each alternative: the
    streams of ``result.streams`` and ``single_pass`` (a sweep with the other Algorithm 1
    variant, named ``single_pass_words``).
    """
    runs = result.runs[result.runs.system == system]
    if runs.empty:
        raise ParameterError(f"the sweep has no runs of system {system!r}")
    stream_words = STREAM_WORDS[result.settings.stream]
    alts = _alternatives(result, system, single_pass, single_pass_words)
    n_seeds = int(runs.seed.nunique())
    out = [rec.record("gamma.set", [float(g) for g in gammas],
                      note="swept here: the paper's set plus the 5 and 10 its text cites"),
           rec.record("gamma.system", system)]
    terms = runs.groupby("gamma")["n_terms"].mean().sort_index()
    grows = support_grows(runs)
    out.append(rec.record(
        "gamma.support_grows", grows,
        note="mean nonzero terms of Xi per gamma: " + ", ".join(f"{g:g}: {v:.1f}" for g, v in terms.items())
             + ("; the other Algorithm 1 variant: " + ", ".join(
                 f"{g:g}: {v:.1f}" for g, v in single_pass.runs[single_pass.runs.system == system]
                 .groupby("gamma")["n_terms"].mean().sort_index().items())
                if single_pass is not None and (single_pass.runs.system == system).any() else ""),
        samples=[float(support_grows(r)) for _, r in runs.groupby("seed")],   # the rule on each seed
        # the streams filter the same models: only the other variant can change the support
        alternatives={single_pass_words: support_grows(alts[single_pass_words])}
        if single_pass_words in alts else None,
        quantity=f"mean number of nonzero terms of Xi over {n_seeds} seeds, per gamma: "
                 + ", ".join(f"{g:g}: {v:.1f}" for g, v in terms.items())))

    summ = summarise(runs, "gamma", error)
    best, mb, per_seed_best = best_gamma(runs, error)
    finite = summ[summ["count"] > 0]
    plateau = [float(g) for g, r in finite.iterrows() if r["mean"] <= (1 + plateau_tol) * mb]
    note = (f"judged on the stream '{stream_words}' over {n_seeds} seeds: lowest {error_label(error)} "
            f"averaged over the seeds at γ = {best:g} ({mb:.3g}); within "
            f"{100 * plateau_tol:g} % of it: γ = {', '.join(f'{g:g}' for g in plateau)}; each seed's best γ: "
            + ", ".join(f"{g:g}" for g in per_seed_best) + ". ")
    for g in PAPER_BEST:
        if g in summ.index:
            below = below_threshold(system, g)
            note += (f"γ = {g:g} (mean {summ.loc[g, 'mean']:.3g}): the threshold removes "
                     + ", ".join(f"{r.feature} in d{r.state}/dt ({abs(r.coefficient):.4g} < "
                                 f"{r.threshold:.4g})" for r in below.itertuples())
                     + " from the exact model, and the identified models lack "
                     f"{runs[runs.gamma == g]['n_missing'].mean():.1f} physical terms on average. ")
    alt_best = {k: best_gamma(r, error) for k, r in alts.items()}
    if alt_best:
        note += "Under the alternatives the chapter runs, the best γ is " + "; ".join(
            f"{b[0]:g} ({b[1]:.3g}) with {k}" for k, b in alt_best.items()) + ". "
    ref = result.reference
    if ref is not None and (ref.system == system).any():
        r = ref[ref.system == system]
        note += (f"Beside the sweep, the contribution rule (no γ) on the same records: "
                 f"{error_label(error)} {r[error].mean():.3g} on average, {r.n_terms.mean():.1f} terms, "
                 f"{r.n_missing.mean():.1f} missing, {r.n_spurious.mean():.1f} spurious on average. ")
    status = "reproduced" if best in PAPER_BEST else "differs"
    out.append(rec.record("gamma.best", best, status=status, note=note, samples=per_seed_best,
                          alternatives={k: bool(b[0] in PAPER_BEST) for k, b in alt_best.items()},
                          quantity=f"γ with the lowest {error_label(error)} averaged over {n_seeds} seeds "
                                   f"(stream '{stream_words}'): {best:g} ({mb:.3g})"))

    five = five_against_best(runs, error)
    if five["ok"] is not None:
        ok = five["ok"]
        alt_five = {k: five_against_best(r, error) for k, r in alts.items()}
        note = (f"judged on the stream '{stream_words}' over {five['n_seeds']} seeds, against the measured "
                f"best γ = {five['best']:g} (lowest mean error with γ = 5 left out): γ = 5 misses "
                f"{five['missing']:.1f} physical terms on average (γ = {five['best']:g}: "
                f"{five['missing_best']:.1f}); {error_label(error)} {five['mean5']:.3g} against "
                f"{five['mean_best']:.3g} on average, γ = 5 over γ = {five['best']:g} per seed: "
                + ", ".join(f"{r:.3g}" for r in five["ratios"])
                + f" (geometric mean {five['gmean']:.3g}). ")
        if 8.0 in summ.index:
            r8 = (runs[runs.gamma == 5.0].set_index("seed")[error]
                  / runs[runs.gamma == 8.0].set_index("seed")[error])
            note += (f"The paper contrasts γ = 5 with 8: γ = 8 misses "
                     f"{runs[runs.gamma == 8.0]['n_missing'].mean():.1f} terms, mean {summ.loc[8.0, 'mean']:.3g}, "
                     f"γ = 5 over γ = 8 per seed: " + ", ".join(f"{v:.3g}" for v in r8.values) + ". ")
        if not ok:
            note += ("γ = 5 keeps every physical term. " if five["missing"] <= 0 else
                     f"γ = 5 is not worse than γ = {five['best']:g} on every seed. ")
        if alt_five:
            note += "The same rule under the alternatives: " + "; ".join(
                f"{k}: {'holds' if a['ok'] else 'fails'} (best γ {a['best']:g}, geometric-mean "
                f"ratio {a['gmean']:.3g})" for k, a in alt_five.items() if a["ok"] is not None) + "."
        out.append(rec.record(
            "gamma.five_removes_terms", ok, status="reproduced" if ok else "differs", note=note,
            # the ratio of a seed whose filter diverged (NaN) is an infinite sample, which the
            # recorder counts apart from the spread (it refuses NaN)
            samples=[np.inf if np.isnan(r) else r for r in five["ratios"]],
            alternatives={k: bool(a["ok"]) for k, a in alt_five.items() if a["ok"] is not None},
            quantity=f"per-seed ratio of the {error_label(error)} at γ = 5 to that at the best "
                     f"γ = {five['best']:g} (geometric mean {five['gmean']:.3g}), and γ = 5's missing "
                     f"physical terms ({five['missing']:.1f})"))
    return out
