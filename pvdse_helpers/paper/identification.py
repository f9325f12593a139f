"""Claim rules of chapter 02 (identification: Algorithm 1, Tables 1 and 2): the
``ident.*`` claims and every printed entry of the tables (``table1.*``, ``table2.*``).

The rules read the chapter's results (the identifications, their comparison with the
tables by :func:`.tables.compare_with_paper`, the noise sweep of
:func:`.tables.paper_noise_sweep`) and record; each note says how a value came about and,
where it differs, why.
"""
from __future__ import annotations

import numpy as np

from ..identify import threshold_relative
from .tables import label_feature, paper_entries


def threshold_removals(model, gamma) -> list:
    """The exact model's terms that Algorithm 1's threshold at ``gamma`` removes, as
    ``"<feature> in d<state>/dt"`` (sorted)."""
    xi = threshold_relative(model.xi.T, gamma).T
    return sorted(f"{model.features.names[i]} in d{model.state_names[j]}/dt"
                  for i, j in zip(*np.nonzero(model.xi)) if xi[i, j] == 0)


def record_threshold_rule(rec, model, ledger, input_names):
    """``ident.threshold_rule``: on the exact Xi, the threshold at gamma = 8 removes the
    physical terms the paper greys in Table 1, and at gamma = 15 none."""
    states = model.state_names
    grey8 = {(label_feature(r, states, input_names), states[int(c[2:]) - 1])
             for _, r, c, cl in paper_entries(ledger, "table1") if not cl["kept"]}
    phys_grey8 = {(f, s) for f, s in grey8 if model.coefficient(f, s) != 0}
    xi8 = threshold_relative(model.xi.T, 8).T
    ours8 = {(model.features.names[i], states[j])
             for i, j in zip(*np.nonzero(model.xi)) if xi8[i, j] == 0}
    rule_ok = (ours8 == phys_grey8) and not threshold_removals(model, 15)
    return rec.record("ident.threshold_rule", bool(rule_ok),
                      note="largest absolute coefficient per equation, strict <; exact Xi of the book's plant")


def _agrees_at(noise_agree, levels, cid):
    ok = [v for v in levels if noise_agree.loc[cid, v]]
    return (f"on the same data it agrees at noise std {', '.join(f'{v:g}' for v in ok)} of the sweep" if ok
            else f"it agrees at none of the swept noise levels ({levels[0]:g} to {levels[-1]:g})")


#: The set-up factors of :func:`pvdse_helpers.studies.identification_choices.decomposition_study`.
FACTORS = ("excitation", "method", "ident_noise_std", "savgol_window")
_FACTOR_NAMES = {"excitation": "the excitation", "method": "single pass or re-fit",
                 "ident_noise_std": "the noise level", "savgol_window": "the Savitzky-Golay window"}


def _factor_value(factor, v):
    if factor == "excitation":
        return f"the {v} excitation"
    if factor == "method":
        return {"single": "the single pass", "stls": "the re-fit"}.get(v, str(v))
    if factor == "ident_noise_std":
        return f"noise std {v:g}"
    return f"window {v}"


def decomposition_cause(entries, cid):
    """What decides one printed entry, as measured by the decomposition study.

    ``entries`` is ``decomposition_study(...).entries``; the rows of Algorithm 1 (single
    pass and re-fit) are read. A factor decides the entry when, at each of its values,
    the entry agrees in every set-up or in none; otherwise the agreeing set-ups are
    summarised: up to two agreeing (or disagreeing) set-ups are named, more are counted by
    the factor whose values split the agreement most. Returns the text, or "" when the
    entry was not measured.
    """
    e = entries[(entries.id == cid) & entries.method.isin(("single", "stls"))]
    if e.empty:
        return ""
    n_ok, n = int(e.agree.sum()), len(e)
    varied = [f for f in FACTORS if e[f].nunique() > 1]
    scope = f"{n} set-ups (" + " x ".join(_FACTOR_NAMES[f] for f in varied) + ", on its own record)"
    if n_ok == 0:
        return f"it agrees in none of the decomposition's {scope}"
    if n_ok == n:
        return f"it agrees in all of the decomposition's {scope}, so this chapter's own record decides it"
    for f in varied:
        rate = e.groupby(f, sort=False).agree.mean()
        if rate.isin([0.0, 1.0]).all():
            good = [_factor_value(f, v) for v, r in rate.items() if r == 1.0]
            bad = [_factor_value(f, v) for v, r in rate.items() if r == 0.0]
            return (f"{_FACTOR_NAMES[f]} decides it in the decomposition's {scope}: it agrees with "
                    f"{' and '.join(good)} in every set-up, with {' and '.join(bad)} in none")
    def setups(rows):
        return "; ".join(", ".join(_factor_value(f, getattr(r, f)) for f in varied) for r in rows.itertuples())

    if n_ok <= 2:
        return f"it agrees in {n_ok} of the decomposition's {scope}: {setups(e[e.agree])}"
    if n - n_ok <= 2:
        return f"it agrees in {n_ok} of the decomposition's {scope}, all but {setups(e[~e.agree])}"
    # more than two either way: count them by the factor that splits the agreement most
    counts = {f: e.groupby(f, sort=False).agree.agg(["sum", "count"]) for f in varied}
    spread = {f: (c["sum"] / c["count"]).max() - (c["sum"] / c["count"]).min() for f, c in counts.items()}
    top = max(varied, key=lambda f: spread[f])
    if spread[top] == 0:
        return f"it agrees in {n_ok} of the decomposition's {scope}; no single factor decides it"
    by = ", ".join(f"in {int(c['sum'])} of {int(c['count'])} with {_factor_value(top, v)}"
                   for v, c in counts[top].iterrows())
    return (f"it agrees in {n_ok} of the decomposition's {scope}; {_FACTOR_NAMES[top]} "
            f"matters most: it agrees {by}")


def record_table_entries(rec, cmp, tables, reference, levels, noise_agree, library, method,
                         ident_noise_std, decomposition_entries=None):
    """Every printed entry of Tables 1 and 2, with why it differs where it does.

    Parameters
    ----------
    cmp : dict
        ``{table: compare_with_paper(...)}``.
    tables : sequence of (table, gamma)
    reference : FeatureModel
        The exact plant.
    levels, noise_agree
        The noise sweep's levels and its agreement table (:func:`.tables.paper_noise_sweep`).
    library, method : str
    ident_noise_std : float
        The chapter's identification noise [A or V].
    decomposition_entries : pandas.DataFrame, optional
        ``decomposition_study(...).entries``: each differing entry's note then says which
        set-up factor decides it (:func:`decomposition_cause`).
    """
    out = []
    for table, g in tables:
        for r in cmp[table].itertuples():
            phys = reference.coefficient(r.feature, r.state)
            if r.paper_kept:
                why = ("" if r.agree else
                       f"removed at gamma = {g} on these data (least squares {r.lstsq:.4g})" if not r.kept else
                       f"kept, {100 * abs(r.value - r.paper) / abs(r.paper):.3g} % from the paper; "
                       f"physics {phys:.5g}")
            else:
                why = ("" if r.agree else
                       f"kept here at gamma = {g}: least squares {r.lstsq:.4g} is above max/gamma of its equation")
            if why:
                why += f"; {_agrees_at(noise_agree, levels, r.id)}"
                if decomposition_entries is not None:
                    cause = decomposition_cause(decomposition_entries, r.id)
                    why += f"; {cause}" if cause else ""
            out.append(rec.record(r.id, r.value, note=f"library {library}, {method}, noise std {ident_noise_std:g}"
                                  + (f"; {why}" if why else "")))
    return out


def spurious_cells(cmp, reference):
    """Table 1's grey cells where the plant has no term (the paper's spurious entries),
    with this book's least-squares and final values at gamma 8 and the final value at 15."""
    c1 = cmp["table1"]
    is_spurious = np.array([reference.coefficient(f, s) == 0 for f, s in zip(c1.feature, c1.state)])
    spur = c1[(~c1.paper_kept).to_numpy() & is_spurious]
    spur15 = cmp["table2"].set_index("id")
    tab = spur[["id", "feature", "state", "paper", "lstsq", "value"]].rename(
        columns={"lstsq": "lstsq (gamma 8 fit)", "value": "final gamma 8"})
    tab["final gamma 15"] = [spur15.loc[i.replace("table1", "table2"), "value"] for i in tab.id]
    return tab


def record_spurious_removed(rec, tab, levels, noise_agree, ident_noise_std):
    """``ident.spurious_removed``: the threshold removes every cell of :func:`spurious_cells`
    at gamma 8 and 15."""
    ok = bool((tab["final gamma 8"] == 0).all() and (tab["final gamma 15"] == 0).all())
    clean = [v for v in levels
             if noise_agree.loc[[i.replace("table1", "table2") for i in tab.id], v].all()]
    return rec.record(
        "ident.spurious_removed", ok,
        note=f"at those five cells the book's least squares gives "
             f"{', '.join(f'{v:.3g}' for v in tab['lstsq (gamma 8 fit)'])}; "
             + ("all removed at gamma 8 and 15" if ok else "not all removed")
             + (f"; noise std {ident_noise_std:g} on every state is chosen here; at gamma 15 all five are removed at "
                "noise std " + (", ".join(f"{v:g}" for v in clean) or "none of the swept levels"))
             + " (the chapter's noise sweep)")


def record_identification_setup(rec, s15, noise_counts, t, dt, library, method, ident_noise_std,
                                savgol_window, savgol_order):
    """``ident.matches_physics`` (the gamma 15 identification has every entry of the plant
    within 2 % and nothing else; ``s15`` its comparison counts), ``ident.window`` (the
    record's length, from its times ``t``) and ``ident.smoothing``."""
    ok = s15["missing"] == 0 and s15["spurious"] == 0 and s15["off"] == 0
    clean = [r.ident_noise_std for r in noise_counts.itertuples()
             if r.table == "table2" and r.agree == r.entries and r.spurious == 0]
    return [
        rec.record("ident.matches_physics", bool(ok),
                   note=(f"gamma 15, library {library}, {method}, noise std {ident_noise_std:g}: "
                         f"{s15['match']} entries within 2 %, {s15['off']} outside, {s15['missing']} missing, "
                         f"{s15['spurious']} spurious; largest error of a kept physical entry "
                         f"{100 * s15['max_rel_error']:.3g} %; the noise level is chosen here; "
                         "Table 2 agrees entry by entry with nothing spurious at noise std "
                         + (", ".join(f"{v:g}" for v in clean) or "none of the swept levels")
                         + " (the chapter's noise sweep)")),
        rec.record("ident.window", float(round(t[-1] - t[0], 12)),
                   note=f"{len(t)} samples (both ends included) at dt = {dt:g} s"),
        rec.record("ident.smoothing", "Savitzky-Golay", note=f"window {savgol_window}, order {savgol_order}"),
    ]


def record_library(rec, full_table, cond_table, ident_noise_std, library):
    """``ident.library``: some variant of the paper's full library (raw or conditioned,
    single or STLS) recovers Table 1 or 2 on some data set of ``full_table``."""
    by_data = full_table.groupby("data", sort=False)["recovers"].any()
    full_ok = bool(by_data.any())
    return rec.record(
        "ident.library", full_ok, status=None if full_ok else "differs",
        note=("identified with the paper's library (471 features with the rational terms), raw and conditioned, "
              "single and STLS, gamma 8 and 15, on exact derivatives of noise-free data, on smoothed noise-free "
              f"data and at noise std {ident_noise_std:g}: "
              + (("recovered on: " + ", ".join(d for d, ok in by_data.items() if ok)) if full_ok else
                 "no variant recovers Table 1 or 2 on any of them")
              + f"; cond(Theta) raw {cond_table.set_index('library').loc['paper', 'cond_raw']:.1e}. "
              f"The chapter's tables use library {library}"))
