"""Claim rules of chapter 02 (identification: Algorithm 1, Tables 1 and 2): the
``ident.*`` claims and every printed entry of the tables (``table1.*``, ``table2.*``).

The rules read the chapter's results (the identifications of its excitation and noise
draws compared with the tables by :func:`.tables.draw_comparison`, the comparison with the
plant per draw, the full-library fits) and record; a claim about the tables is judged over
the draws (the median of an entry's value, more than half of the draws for a qualitative
criterion), with each draw's value in ``samples`` and ``alternatives`` and the other mode
of Algorithm 1 an alternative; each note says how the value came about on those draws.
"""
from __future__ import annotations

import numpy as np

from ..identify import threshold_relative
from ..claimdata.tables import label_feature, paper_entries
from ..tables.identification import table_label


def threshold_removals(model, gamma, absolute=True) -> list:
    """The exact model's terms that Algorithm 1's threshold at ``gamma`` removes, as
    ``"<feature> in d<state>/dt"`` (sorted); ``absolute=False`` takes the printed
    ``max(Xi(:, j))`` as the dominant element."""
    xi = threshold_relative(model.xi.T, gamma, absolute=absolute).T
    return sorted(f"{model.features.names[i]} in d{model.state_names[j]}/dt"
                  for i, j in zip(*np.nonzero(model.xi)) if xi[i, j] == 0)


#: The two readings of Algorithm 1's dominant element compared by :func:`rule_on_printed_tables`.
DOMINANT = {"largest absolute value": True, "max(Xi(:, j)) as printed": False}


def rule_on_printed_tables(ledger, tables=(("table1", 8), ("table2", 15)), absolute=True):
    """Algorithm 1's threshold applied to the paper's own printed columns.

    Every equation (column ``dx<j>``) of each table holds the printed values, kept and
    grey; the threshold at the table's gamma, with the dominant element read as the
    largest absolute value (``absolute=True``) or the largest signed value (the printed
    ``max(Xi(:, j))``), keeps some of them. Returns one row per printed entry whose kept
    or grey mark the rule contradicts: ``(id, printed value, paper kept, dominant
    element used)``; an empty list when the rule gives the tables' pattern.
    """
    out = []
    for table, g in tables:
        cols = {}
        for cid, _, col, c in paper_entries(ledger, table):
            cols.setdefault(col, []).append((cid, float(c["paper_value"]), bool(c["kept"])))
        for col, ents in cols.items():
            v = np.array([[e[1] for e in ents]])
            kept = threshold_relative(v, g, absolute=absolute)[0] != 0
            mu = float(np.max(np.abs(v) if absolute else v))
            out += [(cid, val, pk, mu) for (cid, val, pk), k in zip(ents, kept) if bool(k) != pk]
    return out


def threshold_readings(model, ledger, tables=(("table1", 8), ("table2", 15)), gammas=(8, 15)) -> dict:
    """Algorithm 1's threshold read both ways (:data:`DOMINANT`) on the exact model and on
    the paper's printed columns.

    Returns
    -------
    dict
        ``removed`` and ``removed_printed``: ``{gamma: terms}`` of :func:`threshold_removals`
        with the largest absolute value and with the printed ``max(Xi(:, j))``;
        ``printed_wrong``: the printed entries whose kept/grey mark the printed reading
        contradicts (:func:`rule_on_printed_tables`); and ``facts``, what the prose states,
        by glue name: the exact terms the absolute reading removes at gamma 8 and the
        printed one keeps (``printed_kept_exact``), the marks each reading contradicts
        (``printed_wrong_n``, ``abs_wrong_n``), the printed entries (``printed_cells``)
        and the equations whose marks the printed reading contradicts (``printed_wrong_eqs``).
    """
    states = model.state_names
    removed = {g: threshold_removals(model, g) for g in gammas}
    removed_printed = {g: threshold_removals(model, g, absolute=False) for g in gammas}
    printed_wrong = rule_on_printed_tables(ledger, tables, absolute=False)
    facts = {
        "printed_kept_exact": ", ".join(sorted(set(removed[8]) - set(removed_printed[8]))) or "nothing more",
        "printed_wrong_n": len(printed_wrong),
        "abs_wrong_n": len(rule_on_printed_tables(ledger, tables)),
        "printed_cells": sum(len(paper_entries(ledger, t)) for t, _ in tables),
        "printed_wrong_eqs": ", ".join(dict.fromkeys(
            f"d{states[int(c.split('.')[2][2:]) - 1]}/dt of {table_label(c.split('.')[0])}"
            for c, *_ in printed_wrong)),
    }
    return dict(removed=removed, removed_printed=removed_printed, printed_wrong=printed_wrong, facts=facts)


def unprinted_spurious(fit, cmp, reference) -> list:
    """The terms the identification ``fit`` keeps that its table does not print (``cmp``,
    :func:`.tables.compare_with_paper`) and the plant ``reference`` does not have, as
    ``"<feature> in d<state>/dt = <value>"``."""
    printed = {(r.feature, r.state) for r in cmp.itertuples()}
    model = fit.model
    kept = ((fit.features.names[i], model.state_names[j], model.xi[i, j]) for i, j in zip(*np.nonzero(model.xi)))
    return [f"{f} in d{s}/dt = {v:.4g}" for f, s, v in kept
            if (f, s) not in printed and reference.coefficient(f, s) == 0]


def record_threshold_rule(rec, model, ledger, input_names):
    """``ident.threshold_rule``: the threshold, with the dominant element the largest
    absolute coefficient, removes on the exact Xi at gamma = 8 the physical terms the
    paper greys in Table 1 and at gamma = 15 none, and gives the kept/grey pattern of the
    paper's own printed columns. The printed ``max(Xi(:, j))`` is checked the same way:
    when it contradicts the tables and the absolute value does not, the printed rule is
    a typo and the status is ``corrected``."""
    states = model.state_names
    grey8 = {(label_feature(r, states, input_names), states[int(c[2:]) - 1])
             for _, r, c, cl in paper_entries(ledger, "table1") if not cl["kept"]}
    phys_grey8 = {(f, s) for f, s in grey8 if model.coefficient(f, s) != 0}
    n_cells = sum(len(paper_entries(ledger, t)) for t in ("table1", "table2"))

    def judge(absolute):
        xi8 = threshold_relative(model.xi.T, 8, absolute=absolute).T
        ours8 = {(model.features.names[i], states[j])
                 for i, j in zip(*np.nonzero(model.xi)) if xi8[i, j] == 0}
        exact_ok = ours8 == phys_grey8 and not threshold_removals(model, 15, absolute)
        wrong = rule_on_printed_tables(ledger, absolute=absolute)
        return exact_ok and not wrong, ours8, wrong

    ok_abs, _, wrong_abs = judge(True)
    ok_pr, ours_pr, wrong_pr = judge(False)
    kept_pr = sorted(f"{f} in d{s}/dt" for f, s in phys_grey8 - ours_pr)
    status = "corrected" if ok_abs and not ok_pr else None
    note = ("dominant element the largest absolute coefficient of each equation, strict <: on the exact Xi "
            "of the book's plant gamma 8 removes exactly Table 1's grey physical terms and gamma 15 none; on "
            f"the paper's own printed columns it contradicts {len(wrong_abs)} of {n_cells} kept/grey marks. "
            f"The printed max(Xi(:, j)) contradicts {len(wrong_pr)} of them ("
            + ", ".join(f"{cid} {v:g} kept with max {mu:.5g}" for cid, v, _, mu in wrong_pr)
            + ") and on the exact Xi at gamma 8 keeps " + (", ".join(kept_pr) or "nothing the paper greys"))
    return rec.record("ident.threshold_rule", bool(ok_abs), status=status, note=note,
                      alternatives={"max(Xi(:, j)) as printed": bool(ok_pr)},
                      quantity=f"kept/grey marks of the paper's printed tables the rule contradicts: "
                               f"{len(wrong_abs)} of {n_cells} (largest absolute value), {len(wrong_pr)} "
                               f"(signed max as printed)")


METHOD_WORDS = {"single": "single pass", "stls": "re-fit (STLS)"}


def _draw_label(e, n) -> str:
    return f"excitation seed {e}, noise seed {n}"


def _draws_text(long) -> str:
    d = long[["excitation_seed", "noise_seed"]].drop_duplicates()
    return (f"{len(d)} draws ({d.excitation_seed.nunique()} excitation seeds x "
            f"{d.noise_seed.nunique()} noise seeds)")


def _majority(flags) -> bool:
    """A qualitative criterion over draws holds when it holds in more than half of them."""
    flags = [bool(f) for f in flags]
    return 2 * sum(flags) > len(flags)


def entry_draws(long, cid, method):
    """One printed entry over the draws of :func:`.tables.draw_comparison` with ``method``:
    the rows in draw order (excitation seed, then noise seed)."""
    return long[(long.id == cid) & (long.method == method)].sort_values(["excitation_seed", "noise_seed"])


def record_table_entries(rec, long, tables, library, method, ident_noise_std):
    """Every printed entry of Tables 1 and 2, judged over the chapter's draws.

    The value of an entry is the median over the draws of its final value (0 where
    Algorithm 1 removes it) with ``method``, and it is reproduced when the entry's rule
    holds in more than half of the draws (a median within the tolerance with most draws
    outside it is not enough); ``samples`` are the draws' values,
    ``alternatives`` each draw's value and the other method's median, each judged by
    the entry's rule, so that an entry on which the draws disagree is fragile. The note
    counts the draws in which the entry agrees, with each method, on the same draws.

    Parameters
    ----------
    long : pandas.DataFrame
        :func:`.tables.draw_comparison` of the chapter's draws (both methods).
    tables : sequence of (table, gamma)
    library, method : str
        The tables' library and Algorithm 1's headline mode ("single" or "stls").
    ident_noise_std : float
        The chapter's identification noise [A or V].
    """
    out = []
    other = [m for m in METHOD_WORDS if m != method and m in set(long.method)]
    scope = _draws_text(long)
    for table, g in tables:
        ids = list(dict.fromkeys(long[long.table == table].id))
        for cid in ids:
            d = entry_draws(long, cid, method)
            values = [float(v) for v in d.value]
            n_ok = int(d.agree.sum())
            alts = {_draw_label(e, n): v for e, n, v in zip(d.excitation_seed, d.noise_seed, values)}
            parts = [f"median over {scope}, library {library}, {METHOD_WORDS[method]}, gamma {g:g}, "
                     f"noise std {ident_noise_std:g}: agrees in {n_ok} of {len(d)} draws"]
            paper_kept = bool(d.paper_kept.iloc[0])
            n_removed = int((~d.kept).sum())
            if paper_kept and n_removed:
                parts.append(f"removed in {n_removed} of them")
            if paper_kept and n_removed < len(d):
                dev = 100 * (d.value[d.kept] - d.paper[d.kept]).abs() / d.paper[d.kept].abs()
                parts.append(f"kept ones {dev.min():.3g}-{dev.max():.3g} % from the paper")
            if not paper_kept and n_removed < len(d):
                parts.append(f"kept in {len(d) - n_removed} (least squares above max/gamma of its equation)")
            whole = [METHOD_WORDS[method]] if _majority(d.agree) else []
            for m in other:
                o = entry_draws(long, cid, m)
                alts[f"{METHOD_WORDS[m]}, median over the draws"] = float(np.median(o.value))
                parts.append(f"with the {METHOD_WORDS[m]}: agrees in {int(o.agree.sum())} of {len(o)}")
                whole += [METHOD_WORDS[m]] if _majority(o.agree) else []
            parts.append("the paper's entry is consistent with " + (" and ".join(f"the {w}" for w in whole)
                                                                  if whole else "neither mode on these draws"))
            # the verdict: the entry's rule holds in more than half of the draws (then the
            # median is within the rule too; the median alone can pass where most draws fail)
            status = "reproduced" if _majority(d.agree) else "differs"
            out.append(rec.record(cid, float(np.median(values)), status=status, note="; ".join(parts),
                                  samples=values,
                                  alternatives=alts,
                                  quantity=f"draws in agreement: {n_ok} of {len(d)}"))
    return out


def record_agreement_counts(rec, counts, method):
    """``ident.table1_agreement`` and ``ident.table2_agreement``: the printed entries of
    each table that agree, over the draws (:func:`.tables.draw_counts`), the median with
    ``method`` the value, the draws' counts its samples, the other method's median an
    alternative."""
    out = []
    for table in ("table1", "table2"):
        c = counts[counts.table == table].sort_values(["excitation_seed", "noise_seed"])
        mine = c[c.method == method]
        alts = {_draw_label(e, n): int(a) for e, n, a in zip(mine.excitation_seed, mine.noise_seed, mine.agree)}
        for m in sorted(set(c.method) - {method}):
            alts[f"{METHOD_WORDS[m]}, median over the draws"] = float(c[c.method == m].agree.median())
        entries = int(mine.entries.iloc[0])
        whole = [METHOD_WORDS[m] for m in [method] + sorted(set(c.method) - {method})
                 if c[c.method == m].agree.median() >= entries]
        note = "; ".join(
            [f"{METHOD_WORDS[method]}: {int(mine.agree.min())} to {int(mine.agree.max())} of {entries} "
             f"printed entries agree over {len(mine)} draws"]
            + [f"{METHOD_WORDS[m]}: {int(c[c.method == m].agree.min())} to {int(c[c.method == m].agree.max())}"
               for m in sorted(set(c.method) - {method})]
            + ["the printed table is consistent with "
               + (" and ".join(f"the {w}" for w in whole) if whole else "neither mode at this noise level")])
        out.append(rec.record(f"ident.{table}_agreement", float(mine.agree.median()), note=note,
                              samples=[int(a) for a in mine.agree], alternatives=alts,
                              quantity=f"printed entries in agreement, median over {len(mine)} draws"))
    return out


def draw_facts(cfg, spread, counts) -> dict:
    """The tables over the draws as the prose states them, by glue name: the draws
    (``n_draws``; of ``cfg.n_excitation_draws`` excitation and ``cfg.n_noise_draws``
    noise seeds), each table's (``t1``, ``t2``) fewest and most agreeing entries with each
    mode (``t1_single_low``, ``t1_single_high``, ...; :func:`.tables.draw_spread`'s
    ``spread``), its printed entries (``t1_entries``) and the entries that agree in the
    chapter's own draw (``t1_own``; ``counts``: :func:`.tables.paper_summary` per table)."""
    out = {"n_draws": int(spread["draws"].iloc[0]), "n_exc_draws": cfg.n_excitation_draws,
           "n_noise_draws": cfg.n_noise_draws}
    tag = {"table1": "t1", "table2": "t2"}
    for (table, method), r in spread.set_index(["table", "method"]).iterrows():
        out[f"{tag[table]}_{method}_low"] = int(r["low"])
        out[f"{tag[table]}_{method}_high"] = int(r["high"])
    for table, r in spread.groupby("table").first().iterrows():   # once per table
        out[f"{tag[table]}_entries"] = int(r["entries"])
        out[f"{tag[table]}_own"] = int(counts.loc[table, "agree"])
    return out


def noise_sweep_words(noise_agree, levels, ident_noise_std) -> str:
    """Two lines on :func:`.tables.paper_noise_sweep`'s agreement ``noise_agree`` (one
    column per noise std of ``levels``): the levels at which every printed entry of both
    tables agrees, and the entries that agree at the chapter's noise std."""
    all_ok = noise_agree.all(axis=0)
    clean = ", ".join(f"{v:g}" for v in levels if all_ok[v])
    return (f"every printed entry of both tables agrees at noise std: {clean or 'none of the levels'}\n"
            f"at this chapter's noise std {ident_noise_std:g}: {int(noise_agree[ident_noise_std].sum())} "
            f"of {len(noise_agree)} agree")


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


def record_spurious_removed(rec, tab, long, method):
    """``ident.spurious_removed``: the threshold removes every cell of :func:`spurious_cells`
    at gamma 8 and 15, judged over the draws of :func:`.tables.draw_comparison` (``long``)
    with ``method``: it holds when all of them are removed in more than half of the draws;
    the samples are each draw's number of the cells (at both gammas) removed, the other
    method an alternative."""
    ids = list(tab.id) + [i.replace("table1", "table2") for i in tab.id]

    def per_draw(m):
        d = long[long.id.isin(ids) & (long.method == m)]
        return d.groupby(["excitation_seed", "noise_seed"]).agree.agg(["sum", "count"])

    mine = per_draw(method)
    flags = list(mine["sum"] == mine["count"])
    # in the order of tab's cells, which the note pairs with the paper's values
    cells = long[long.id.isin(list(tab.id)) & (long.method == method)]
    lsq = cells.groupby("id").lstsq.median().reindex(list(tab.id))
    others = {m: list(per_draw(m)["sum"] == per_draw(m)["count"]) for m in sorted(set(long.method) - {method})}
    alts = {METHOD_WORDS[m]: _majority(f) for m, f in others.items()}
    return rec.record(
        "ident.spurious_removed", _majority(flags),
        note=(f"{METHOD_WORDS[method]}: all {len(tab)} cells removed at gamma 8 and 15 in {sum(flags)} of "
              f"{len(flags)} draws ({_draws_text(long)})"
              + "".join(f", the {METHOD_WORDS[m]} in {sum(f)}" for m, f in others.items())
              + "; the median least squares at gamma 8 there is "
              + ", ".join(f"{v:.3g}" for v in lsq) + " (the paper prints "
              + ", ".join(f"{v:g}" for v in tab.paper) + ")"),
        samples=[bool(f) for f in flags], alternatives=alts,
        quantity=f"draws with all {len(tab)} cells removed at both gammas: {sum(flags)} of {len(flags)} "
                 "(cells removed per draw: " + ", ".join(str(int(v)) for v in mine["sum"]) + ")")


def meets_physics(physics):
    """Per row of :func:`pvdse_helpers.studies.identification.draw_physics`: the support is
    the plant's and every entry within 2 % (``ident.matches_physics``'s criterion)."""
    return (physics.missing == 0) & (physics.spurious == 0) & (physics.off == 0)


def physics_over_draws(physics):
    """:func:`pvdse_helpers.studies.identification.draw_physics` per mode: draws, draws that
    meet the criterion (:func:`meets_physics`), the fewest and most entries within 2 %,
    the smallest and largest of the largest relative error, the most spurious terms."""
    d = physics.assign(meets=meets_physics(physics))
    return d.groupby("method", sort=False).agg(
        draws=("meets", "count"), meets=("meets", "sum"), match_low=("match", "min"),
        match_high=("match", "max"), err_low=("max_rel_error", "min"), err_high=("max_rel_error", "max"),
        spurious_high=("spurious", "max"))


def record_matches_physics(rec, physics, library, ident_noise_std, method="stls"):
    """``ident.matches_physics``: at gamma 15 the identified support is the plant's and every
    kept coefficient is within 2 % of the exact one, judged over the draws of
    :func:`pvdse_helpers.studies.identification.draw_physics` (``physics``) with the
    paper's described method, the re-fit of its Section III-3 (eqs. 12-13) by default: it
    holds when it holds in more than half of the draws. The samples are each draw's
    entries within 2 %; the other method (the single pass as printed) is an alternative."""
    def ok(d):
        return list(meets_physics(d))

    mine = physics[physics.method == method]
    flags = ok(mine)
    alts = {METHOD_WORDS[m]: _majority(ok(physics[physics.method == m]))
            for m in sorted(set(physics.method) - {method})}
    rest = [f"{METHOD_WORDS[m]}: criterion met in {sum(ok(d))} of {len(d)}, "
            f"{int(d.match.min())}-{int(d.match.max())} entries within 2 %, largest error "
            f"{100 * d.max_rel_error.min():.3g}-{100 * d.max_rel_error.max():.3g} %, spurious "
            f"{int(d.spurious.min())}-{int(d.spurious.max())}"
            for m, d in physics.groupby("method") if m != method]
    n_true = int((mine.match + mine.off + mine.missing).iloc[0])
    head = (f"gamma 15, library {library}, {METHOD_WORDS[method]} (the paper's Section III-3), noise std "
            f"{ident_noise_std:g} (chosen here) over {len(mine)} draws: criterion met in {sum(flags)}")
    plant = (f"{int(mine.match.min())}-{int(mine.match.max())} of {n_true} plant entries within 2 %, largest "
             f"error of a kept plant entry {100 * mine.max_rel_error.min():.3g}-"
             f"{100 * mine.max_rel_error.max():.3g} %, spurious {int(mine.spurious.min())}-"
             f"{int(mine.spurious.max())}")
    return rec.record(
        "ident.matches_physics", _majority(flags),
        note="; ".join([head, plant] + rest),
        samples=[bool(f) for f in flags], alternatives=alts,
        quantity=f"draws in which the support is the plant's and every entry within 2 %: "
                 f"{sum(flags)} of {len(flags)} (entries within 2 % per draw: "
                 + ", ".join(str(int(v)) for v in mine.match) + ")")


def record_identification_setup(rec, t, dt, savgol_window, savgol_order):
    """``ident.window`` (the record's length, from its times ``t``) and ``ident.smoothing``."""
    return [
        rec.record("ident.window", float(round(t[-1] - t[0], 12)),
                   note=f"{len(t)} samples (both ends included) at dt = {dt:g} s"),
        rec.record("ident.smoothing", "Savitzky-Golay", note=f"window {savgol_window}, order {savgol_order}"),
    ]


def recovered_by_data(full_table):
    """Per data set of :func:`.tables.agreement_table`'s ``full_table`` (in its order):
    whether some variant of the paper's full library recovers Table 1 or 2."""
    return full_table.groupby("data", sort=False)["recovers"].any()


def library_words(full_table) -> str:
    """One line per data set of ``full_table``: whether a variant of the paper's full
    library recovers the table (:func:`recovered_by_data`)."""
    return "\n".join(f"paper library, {data}: " + ("a variant recovers the table" if ok else
                     "no variant (raw or conditioned, single or STLS) recovers Table 1 or Table 2")
                     for data, ok in recovered_by_data(full_table).items())


def record_library(rec, full_table, cond_table, ident_noise_std, library):
    """``ident.library``: some variant of the paper's full library (raw or conditioned,
    single or STLS) recovers Table 1 or 2 on some data set of ``full_table``."""
    by_data = recovered_by_data(full_table)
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
