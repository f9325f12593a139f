"""Claim rules of chapter 05 (the sparsity sweep): the ``gamma.*`` claims.

The sweep itself is computed by :func:`pvdse_helpers.studies.sparsity_sweep`; the
rules here only read its table and record.
"""
from __future__ import annotations

import numpy as np

from ..metrics import error_label
from ..studies import ERROR_USED, StudySweep, below_threshold, summarise
from ..validation import ParameterError


def record_sparsity_claims(rec, result: StudySweep, gammas, system="two_stage",
                           error=ERROR_USED, plateau_tol=0.1):
    """Record the ``gamma.*`` claims from a sparsity sweep; returns the records.

    ``gamma.best`` is the gamma with the lowest mean error over seeds; its note lists
    the gammas whose mean error is within ``plateau_tol`` (10 %, chosen here) of it, and
    what the threshold removes at gamma = 8 and 10. ``gamma.five_removes_terms`` holds
    when the gamma = 5 models miss physical terms and their mean error exceeds that of the
    paper's best (the better of gamma 8 and 10) by more than the two seed standard
    deviations together; otherwise it differs, with the reason.
    """
    runs = result.runs[result.runs.system == system]
    if runs.empty:
        raise ParameterError(f"the sweep has no runs of system {system!r}")
    out = [rec.record("gamma.set", [float(g) for g in gammas],
                      note="swept here: the paper's set plus the 5 and 10 its text cites"),
           rec.record("gamma.system", system)]
    terms = runs.groupby("gamma")["n_terms"].mean().sort_index()
    grows = bool(np.all(np.diff(terms.values) >= 0) and terms.values[-1] > terms.values[0])
    out.append(rec.record("gamma.support_grows", grows,
                          note="mean nonzero terms of Xi per gamma: "
                               + ", ".join(f"{g:g}: {v:.1f}" for g, v in terms.items())))
    summ = summarise(runs, "gamma", error)
    finite = summ[summ["count"] > 0]
    best = float(finite["mean"].idxmin())
    mb = finite.loc[best, "mean"]
    plateau = [float(g) for g, r in finite.iterrows() if r["mean"] <= (1 + plateau_tol) * mb]
    note = (f"lowest {error_label(error)} averaged over the seeds at γ = {best:g} ({mb:.3g}); within "
            f"{100 * plateau_tol:g} % of it: γ = {', '.join(f'{g:g}' for g in plateau)}. ")
    for g in (8.0, 10.0):
        if g in summ.index:
            below = below_threshold(system, g)
            note += (f"γ = {g:g} (mean {summ.loc[g, 'mean']:.3g}): the threshold removes "
                     + ", ".join(f"{r.feature} in d{r.state}/dt ({abs(r.coefficient):.4g} < "
                                 f"{r.threshold:.4g})" for r in below.itertuples())
                     + " from the exact model, and the identified models lack "
                     f"{runs[runs.gamma == g]['n_missing'].mean():.1f} physical terms on average. ")
    ref = result.reference
    if ref is not None and (ref.system == system).any():
        r = ref[ref.system == system]
        note += (f"Beside the sweep, the contribution rule (no γ) on the same records: "
                 f"{error_label(error)} {r[error].mean():.3g} on average, {r.n_terms.mean():.1f} terms, "
                 f"{r.n_missing.mean():.1f} missing, {r.n_spurious.mean():.1f} spurious on average. ")
    status = "reproduced" if best in (8.0, 10.0) else "differs"
    out.append(rec.record("gamma.best", best, status=status, note=note))
    if 5.0 in summ.index:
        # The paper contrasts gamma = 5 with its own best, 8 or 10 (Fig. 5): the claim holds
        # when gamma = 5 misses physical terms and its mean error exceeds the better of
        # gamma 8 and 10 by more than the two seed standard deviations together.
        miss5 = runs[runs.gamma == 5.0]["n_missing"].mean()
        m5, s5 = summ.loc[5.0, "mean"], np.nan_to_num(summ.loc[5.0, "std"])
        refs = [g for g in (8.0, 10.0) if g in finite.index]
        ref = min(refs, key=lambda g: finite.loc[g, "mean"]) if refs else best
        mr, sr = finite.loc[ref, "mean"], np.nan_to_num(finite.loc[ref, "std"])
        spread = s5 + sr
        worse = bool(np.isnan(m5) or m5 > mr + spread)
        ok = bool(miss5 > 0 and worse)
        miss_ref = runs[runs.gamma == ref]["n_missing"].mean()
        note = (f"γ = 5: {miss5:.1f} physical terms missing on average, {error_label(error)} {m5:.3g} on average; "
                f"γ = {ref:g} (the paper's best): {miss_ref:.1f} missing, mean {mr:.3g} "
                f"(seed spread {spread:.2g}); the best gamma here is {best:g} ({mb:.3g}). ")
        if not ok:
            note += ("γ = 5 is not worse than the paper's best beyond the seed spread"
                     if miss5 > 0 else "γ = 5 keeps every physical term")
            if miss5 > 0 and miss_ref > 0:
                note += (f": γ = {ref:g} already lacks terms (the threshold removes the "
                         "1/L input terms below max/gamma at both), so the two models differ little")
        out.append(rec.record("gamma.five_removes_terms", ok,
                              status="reproduced" if ok else "differs", note=note))
    return out
