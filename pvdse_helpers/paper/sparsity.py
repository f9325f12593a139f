"""Claim rules of chapter 05 (the sparsity sweep): the ``gamma.*`` claims.

The sweep itself is computed by :func:`pvdse_helpers.studies.sparsity_sweep`; the
rules here only read its table and record.
"""
from __future__ import annotations

import numpy as np

from ..studies import ERROR_USED, StudySweep, below_threshold, summarise
from ..validation import ParameterError


def record_sparsity_claims(rec, result: StudySweep, gammas, system="two_stage",
                           error=ERROR_USED, plateau_tol=0.1):
    """Record the ``gamma.*`` claims from a sparsity sweep; returns the records.

    ``gamma.best`` is the gamma with the lowest mean error over seeds; its note lists
    the gammas whose mean error is within ``plateau_tol`` (10 %, chosen here) of it, and
    what the threshold removes at gamma = 8 and 10. ``gamma.five_removes_terms`` holds
    when the gamma = 5 models miss physical terms and their mean error exceeds the best
    one's by more than the two seed standard deviations together.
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
    mb, sb = finite.loc[best, "mean"], np.nan_to_num(finite.loc[best, "std"])
    plateau = [float(g) for g, r in finite.iterrows() if r["mean"] <= (1 + plateau_tol) * mb]
    note = (f"lowest mean {error} over seeds at gamma = {best:g} ({mb:.3g}); within "
            f"{100 * plateau_tol:g} % of it: gamma = {', '.join(f'{g:g}' for g in plateau)}. ")
    for g in (8.0, 10.0):
        if g in summ.index:
            below = below_threshold(system, g)
            note += (f"gamma = {g:g} (mean {summ.loc[g, 'mean']:.3g}): the threshold removes "
                     + ", ".join(f"{r.feature} in d{r.state}/dt ({abs(r.coefficient):.4g} < "
                                 f"{r.threshold:.4g})" for r in below.itertuples())
                     + " from the exact model, and the identified models lack "
                     f"{runs[runs.gamma == g]['n_missing'].mean():.1f} physical terms on average. ")
    status = "reproduced" if best in (8.0, 10.0) else "differs"
    out.append(rec.record("gamma.best", best, status=status, note=note))
    if 5.0 in summ.index:
        miss5 = runs[runs.gamma == 5.0]["n_missing"].mean()
        m5, s5 = summ.loc[5.0, "mean"], summ.loc[5.0, "std"]
        spread = np.nan_to_num(s5) + sb
        worse = bool(np.isnan(m5) or m5 > mb + spread) if best != 5.0 else False
        ok = bool(miss5 > 0 and worse)
        vs8 = ""
        if 8.0 in summ.index:
            miss8 = runs[runs.gamma == 8.0]["n_missing"].mean()
            vs8 = (f"; gamma = 8 (the paper's best): {miss8:.1f} missing, mean "
                   f"{summ.loc[8.0, 'mean']:.3g}, so the paper's contrast of 5 against 8 "
                   + ("does not appear here" if abs(summ.loc[8.0, "mean"] - m5) <= spread
                      else "appears here too"))
        out.append(rec.record("gamma.five_removes_terms", ok,
                              note=f"gamma = 5: {miss5:.1f} physical terms missing on average, "
                                   f"mean {error} {m5:.3g} vs {mb:.3g} at the best gamma "
                                   f"(seed spread {spread:.2g})" + vs8))
    return out
