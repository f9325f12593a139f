"""An identified Xi compared entry by entry with a reference Xi (the exact plant)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..features import FeatureModel


def compare_models(identified: FeatureModel, reference: FeatureModel, rtol=0.02):
    """Entry-by-entry comparison of an identified Xi with a reference Xi.

    Parameters
    ----------
    identified, reference : FeatureModel
        Matched by feature name and state name.
    rtol : float
        Relative tolerance for a "match".

    Returns
    -------
    pandas.DataFrame
        One row per nonzero entry of either model: feature, state, identified,
        reference, rel_error, status ("match", "off" (kept but outside rtol),
        "missing" (in the reference only), "spurious" (in the identified model only)).
    """
    rows = []
    names = list(dict.fromkeys(list(reference.features.names) + list(identified.features.names)))
    for f in names:
        for s in reference.state_names:
            ref = reference.coefficient(f, s)
            idv = identified.coefficient(f, s) if s in identified.state_names else 0.0
            if ref == 0 and idv == 0:
                continue
            if ref == 0:
                status, rel = "spurious", np.inf
            elif idv == 0:
                status, rel = "missing", 1.0
            else:
                rel = abs(idv - ref) / abs(ref)
                status = "match" if rel <= rtol else "off"
            rows.append(dict(feature=f, state=s, identified=idv, reference=ref,
                             rel_error=rel, status=status))
    return pd.DataFrame(rows, columns=["feature", "state", "identified", "reference",
                                       "rel_error", "status"])


def compare_summary(identified: FeatureModel, reference: FeatureModel, rtol=0.02):
    """Counts of :func:`compare_models`: how close an identified Xi is to a reference.

    Returns
    -------
    dict
        ``match``, ``off``, ``missing``, ``spurious`` (entry counts by status) and
        ``max_rel_error`` (largest relative error of an entry kept in both; NaN if none).
    """
    c = compare_models(identified, reference, rtol=rtol)
    kept = c[c.status.isin(["match", "off"])]
    out = {k: int((c.status == k).sum()) for k in ("match", "off", "missing", "spurious")}
    out["max_rel_error"] = float(kept.rel_error.max()) if len(kept) else np.nan
    return out
