"""Chapter 02's tables (identification: Algorithm 1, Tables 1 and 2), as a reader reads them.

The tables' labels in words are :data:`COLUMN_NAMES` (columns and index levels) and
:data:`VALUE_NAMES` (index values such as ``"stls"``); the ``*_table`` functions return a
reader's copy (a pandas Styler) of a table the chapter computes, with the columns the code
reads left unchanged in the original. The chapter's figures are
:mod:`pvdse_helpers.plots.ch02_identification`.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..claimdata.ledger import load_ledger
from ..claimdata.tables import label_feature, paper_entries
from ..identify import settings_table
from ..identify.settings import FIELD_WORDS
from ..systems.variants import VARIANTS
from .reader import styled, words


def _table_name(table: str) -> str:
    """``"table1"`` -> ``"Table 1"``."""
    return table.replace("table", "Table ").strip()


def table_label(table: str, gamma=None) -> str:
    """``("table1", 8)`` -> ``"Table 1 (γ = 8)"``; without ``gamma``, ``"Table 1"``."""
    name = _table_name(table)
    return name if gamma is None or gamma != gamma else f"{name} (γ = {float(gamma):g})"


#: Column and index-level names of the chapter's tables in words (``{code name: words}``,
#: for :func:`pvdse_helpers.tables.words`). Counts against the paper's printed entries
#: (:func:`pvdse_helpers.paper.paper_summary`) are in :data:`PAPER_COUNTS`, counts against
#: the plant's exact Xi (:func:`pvdse_helpers.identify.compare_summary`) in :data:`PLANT_COUNTS`.
COLUMN_NAMES = {
    # index levels
    "table": "table", "claim": "claim", "ident_noise_std": "noise std [A or V]",
    "method": "Algorithm 1", "gamma": "γ", "data": "data", "case": "derivative and inputs",
    "conditioned": "conditioned", "library": "library", "excitation": "excitation",
    "savgol_window": "Savitzky-Golay window [samples]", "rule": "selection rule",
    "variant": "plant", "equation": "equation",
    # the coefficients of an identified model (identify.compare_models)
    "feature": "term", "state": "equation",
    # the conditioning of the libraries (identify.conditioning_table)
    "features": "features", "cond_raw": "cond(Θ), raw",
    "cond_unit_columns": "cond(Θ), unit-norm columns",
    "cond_centred": "cond(Θ), centred and scaled",
    "recovers": "recovers the table",
    # the two-stage identifiability study
    "recovered": "records recovered", "records": "records", "d_std": "RMS motion of d [1]",
    "Vod_std": "RMS motion of Vod [V]", "spurious_mean": "spurious terms [mean per record]",
    "missing_mean": "missing terms [mean per record]",
    "median_max_rel_error": "largest relative error [1, median over records]",
    # the coefficients the threshold decides (studies.identification.threshold_break_study)
    "w0_in_dVod": "Voq in dVod/dt (ω0) [1/s]", "w0_in_dVoq": "Vod in dVoq/dt (−ω0) [1/s]",
    "inv_Cf": "I1d in dVod/dt (1/Cf) [1/F]", "inv_L": "Vcd in dI1d/dt (1/L) [1/H]",
    # the selection study (studies.identification_choices.selection_study)
    "exact": "exact support",
}

#: The entries of the paper's tables (:func:`pvdse_helpers.paper.compare_with_paper`,
#: :func:`pvdse_helpers.paper.identification.spurious_cells`), in words; apart from
#: :data:`COLUMN_NAMES`, since ``paper`` or ``value`` could be a label of another table.
ENTRY_NAMES = {
    "paper": "paper's value", "paper_kept": "paper keeps it",
    "lstsq": "least squares (before the threshold)", "value": "this book's value",
    "kept": "kept here", "agree_entry": "agrees",
    "lstsq (gamma 8 fit)": "least squares (before the threshold)",
    "final gamma 8": "this book, γ = 8", "final gamma 15": "this book, γ = 15",
}

#: Counts of an identification against the paper's printed entries
#: (:func:`pvdse_helpers.paper.paper_summary`), in words.
PAPER_COUNTS = {
    "kept_match": "kept, within tolerance", "kept_off": "kept, outside tolerance",
    "missing": "kept by the paper, removed here", "grey_removed": "grey, removed here too",
    "grey_kept": "grey, kept here", "spurious": "spurious terms", "agree": "agreeing entries",
    "entries": "printed entries", "support": "terms kept",
}

#: Counts of an identification against the plant's exact Xi
#: (:func:`pvdse_helpers.identify.compare_summary`), in words.
PLANT_COUNTS = {
    "support": "terms kept", "match": "within 2 %", "off": "outside 2 %",
    "missing": "plant terms missing", "spurious": "spurious terms",
    "max_rel_error": "largest relative error [1]",
    "max_rel_error_kept": "largest relative error [1]",
}

#: Index values in words: Algorithm 1's modes, the selection rules, the tables.
VALUE_NAMES = {
    "single": "single pass", "stls": "re-fit (STLS)", "contribution": "contribution rule",
    "table1": "Table 1", "table2": "Table 2",
    "single_gamma8": "single pass, γ = 8", "single_gamma15": "single pass, γ = 15",
    "stls_gamma15": "re-fit (STLS), γ = 15", "stls_gamma30": "re-fit (STLS), γ = 30",
}


def yes_no(v) -> str:
    """A boolean as a table shows it: ``"yes"`` or ``"no"``."""
    return "yes" if bool(v) else "no"


def _cell(float_fmt="{:.3g}"):
    """A cell formatter: booleans as yes/no, whole numbers as integers, other floats by
    ``float_fmt``, anything else as it prints (a missing value is the Styler's dash)."""
    def fmt(v):
        if isinstance(v, (bool, np.bool_)):
            return yes_no(v)
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        if isinstance(v, (float, np.floating)):
            return float_fmt.format(v)
        return str(v)
    return fmt


def reader_table(df, names=None, formats=None, float_fmt="{:.3g}"):
    """``df`` for a reader: labels in words (:data:`COLUMN_NAMES`, :data:`VALUE_NAMES`,
    then ``names``), booleans as yes/no, whole numbers as integers, floats by
    ``float_fmt`` or by ``formats`` (``{code column: format string}``), a dash for NaN.

    Returns a pandas Styler (:func:`pvdse_helpers.tables.styled`); ``df`` is not changed."""
    mapping = {**COLUMN_NAMES, **VALUE_NAMES, **(names or {})}
    formats = formats or {}
    shown = list(words(df.head(0), mapping).columns)
    per_column = {new: _cell(formats.get(old, float_fmt)) for old, new in zip(df.columns, shown)}
    return styled(df, fmt=per_column, names=mapping)


def _equation(state: str) -> str:
    return f"d{state}/dt"


def paper_counts_table(counts, tables):
    """The counts of :func:`pvdse_helpers.paper.paper_summary` of each table, one row per
    table (``counts``: indexed by the table's name, ``tables``: its (table, gamma))."""
    gammas = dict(tables)
    out = counts.rename(index=lambda t: table_label(t, gammas.get(t)))
    out.index.name = "table"
    return reader_table(out, PAPER_COUNTS)


def entries_table(cmp, tables):
    """Every printed entry of Tables 1 and 2 (``cmp``: ``{table: compare_with_paper(...)}``),
    indexed by table, term and equation (the claims' ids stay off the page): the paper's
    value and whether it keeps it, this book's least-squares and final values, kept here,
    agrees."""
    frames = []
    for table, g in tables:
        c = cmp[table]
        frames.append(pd.DataFrame(
            {"paper": c.paper.to_numpy(), "paper_kept": c.paper_kept.to_numpy(),
             "lstsq": c.lstsq.to_numpy(), "value": c.value.to_numpy(), "kept": c.kept.to_numpy(),
             "agree_entry": c.agree.to_numpy()},
            index=pd.MultiIndex.from_arrays([[table_label(table, g)] * len(c), c.feature.to_numpy(),
                                             [_equation(s) for s in c.state]],
                                            names=["table", "feature", "state"])))
    return reader_table(pd.concat(frames), ENTRY_NAMES,
                        formats={"paper": "{:g}", "lstsq": "{:.5g}", "value": "{:.5g}"})


#: The spread of the agreeing entries over the draws (:func:`pvdse_helpers.paper.draw_spread`).
SPREAD_NAMES = {"draws": "draws", "low": "fewest agreeing", "median": "median agreeing",
                "high": "most agreeing", "entries": "printed entries", "own": "this chapter's draw"}


def draw_spread_table(spread, counts, own, tables):
    """The printed entries of each table that agree over the draws, one row per table and
    Algorithm 1's mode: draws, fewest, median and most agreeing, printed entries, and the
    count of the chapter's own draw ``own`` (``(excitation seed, noise seed)``)."""
    gammas = dict(tables)
    c = counts.set_index(["table", "method", "excitation_seed", "noise_seed"]).agree
    out = spread.assign(own=[int(c.loc[(t, m, *own)]) for t, m in zip(spread.table, spread.method)],
                        table=[table_label(t, gammas.get(t)) for t in spread.table])
    return reader_table(out.set_index(["table", "method"]), SPREAD_NAMES, float_fmt="{:g}")


def physics_draws_table(table):
    """:func:`pvdse_helpers.paper.identification.physics_over_draws`, one row per mode of
    Algorithm 1, in words."""
    return reader_table(table, {"draws": "draws", "meets": "draws with the plant's support, all within 2 %",
                                "match_low": "fewest entries within 2 %", "match_high": "most entries within 2 %",
                                "err_low": "largest relative error, smallest [1]",
                                "err_high": "largest relative error, largest [1]",
                                "spurious_high": "most spurious terms"})


def noise_counts_table(noise_counts):
    """:func:`pvdse_helpers.paper.paper_noise_sweep`'s counts, one row per noise std and
    table."""
    out = noise_counts.assign(table=[table_label(t, g) for t, g in zip(noise_counts.table, noise_counts.gamma)])
    out = out.drop(columns="gamma").set_index(["ident_noise_std", "table"])
    return reader_table(out, PAPER_COUNTS)


def grey_cells_table(tab):
    """The paper's spurious grey cells (:func:`pvdse_helpers.paper.identification.spurious_cells`),
    indexed by claim."""
    out = tab.set_index("id").rename_axis("claim")
    out = out.assign(state=[_equation(s) for s in out.state])
    return reader_table(out, {**ENTRY_NAMES, "paper": "paper's value (grey)"},
                        formats={"paper": "{:g}", "lstsq (gamma 8 fit)": "{:.4g}"})


def plant_counts_table(df, index, float_fmt="{:.3g}"):
    """A table of :func:`pvdse_helpers.identify.compare_summary` counts (support, match,
    off, missing, spurious, largest relative error) indexed by the columns ``index``."""
    out = df.set_index(index) if index else df
    return reader_table(out, PLANT_COUNTS, float_fmt=float_fmt)


def conditioning_table(cond_table):
    """:func:`pvdse_helpers.identify.conditioning_table`, indexed by library."""
    out = cond_table.set_index("library")
    return reader_table(out, formats={c: "{:.2e}" for c in ("cond_raw", "cond_unit_columns", "cond_centred")})


def library_variants_table(full_table):
    """:func:`pvdse_helpers.paper.agreement_table` of the paper's full library, indexed by
    data, conditioned (yes/no), Algorithm 1's mode and the table."""
    out = full_table.assign(conditioned=full_table.conditioned.map(yes_no),
                            table=[table_label(t, g) for t, g in zip(full_table.table, full_table.gamma)])
    out = out.drop(columns="gamma").set_index(["data", "conditioned", "method", "table"])
    return reader_table(out, PAPER_COUNTS)


def threshold_break_tables(break_table):
    """The study of the plant where the relative threshold breaks, as two tables: the
    counts against the plant's exact Xi, and the four coefficients the threshold decides;
    both indexed by data and selection rule (``γ = 8``, ..., ``contribution rule``)."""
    rule = [f"γ = {g:g}" if r == "gamma" else VALUE_NAMES.get(r, r)
            for r, g in zip(break_table.rule, break_table.gamma)]
    out = break_table.assign(rule=rule).drop(columns="gamma").set_index(["data", "rule"])
    coefficients = ["w0_in_dVod", "w0_in_dVoq", "inv_Cf", "inv_L"]
    counts = out.drop(columns=coefficients)
    return (reader_table(counts, PLANT_COUNTS),
            reader_table(out[coefficients], float_fmt="{:.4g}"))


def model_entries_table(entries, states):
    """:func:`pvdse_helpers.identify.compare_models`'s ``entries`` (one row per term of an
    equation: identified, exact, relative error), indexed by equation (in the order
    ``states``) and term."""
    out = (entries.sort_values("state", key=lambda s: s.map(list(states).index), kind="stable")
           .assign(state=lambda d: [_equation(s) for s in d.state]).set_index(["state", "feature"]))
    return reader_table(out, {"identified": "identified", "reference": "exact", "rel_error": "relative error [1]"},
                        formats={"identified": "{:.5g}", "reference": "{:.5g}"})


def full_library_heading(feature_names, ident_noise_std) -> str:
    """The heading of the paper's full library's Table 2 (conditioned, STLS, gamma 15), and,
    when the conditioned library (its ``feature_names``) replaced ``w0`` by its constant
    feature, a line saying why the table has no row ``u5``."""
    text = (f"Paper library, conditioned, STLS, γ = 15, noise std {ident_noise_std:g} "
            "[the paper's Table 2]:")
    if "w0" not in feature_names and "1" in feature_names:
        text += ("\n(no row u5 w0: ω0 never varies, and the conditioned library replaces it by its "
                 "constant feature, row 1 (constant))")
    return text


def two_stage_table(summary):
    """The two-stage identifiability summary (one row per excitation, library and gamma:
    recovered, records, d_std, Vod_std, the mean spurious and missing counts per record,
    the median largest relative error)."""
    out = summary.rename(columns={"spurious": "spurious_mean", "missing": "missing_mean"})
    return reader_table(out, formats={"d_std": "{:.3g}", "Vod_std": "{:.3g}",
                                      "spurious_mean": "{:.3g}", "missing_mean": "{:.3g}"})


def decomposition_table(summary):
    """Printed entries agreeing with the paper in each set-up of
    :func:`pvdse_helpers.studies.identification_choices.decomposition_study`, one column
    per table (of its printed entries)."""
    index = ["excitation", "ident_noise_std", "savgol_window", "method"]
    view = summary.pivot_table(index=index, columns="table", values="agree", aggfunc="first")
    entries = summary.groupby("table").entries.max()
    view.columns = [f"{_table_name(t)}: entries agreeing (of {int(entries[t])})" for t in view.columns]
    view.columns.name = None
    if "flagged" in summary:       # the equations the selection flagged as unsupported, both fits
        view["equations flagged as unsupported"] = summary.groupby(index)["flagged"].sum().astype(int)
    return reader_table(view, {"method": "selection"})


def best_agreement_table(summary):
    """The most printed entries agreeing with the paper over the decomposition's noise
    levels and windows, per excitation and selection, Table 1 and Table 2 apart."""
    best = summary.groupby(["excitation", "method", "table"])["agree"].max().unstack("table")
    entries = summary.groupby("table").entries.max()
    best.columns = [f"{_table_name(t)}: most entries agreeing (of {int(entries[t])})" for t in best.columns]
    return reader_table(best, {"method": "selection"})


def variant_label(name: str) -> str:
    """A plant of the selection study in words: ``"single_50hz"`` -> ``"single-stage, 50 Hz
    grid"``; the numbers from :data:`pvdse_helpers.systems.variants.VARIANTS`."""
    if name in ("paper_single_stage", "paper_two_stage"):
        return f"{name.removeprefix('paper_').replace('_', '-')}, the paper's plant"
    v = VARIANTS.get(name)
    if v is None:
        return name.replace("_", " ")
    p, op = v.params, v.operating_point
    kind = v.system.replace("_", "-")
    what = {
        "single_stiff_ac": f"stiff ac filter (Cf {p.Cf * 1e6:g} µF, Lg {p.Lg * 1e3:g} mH)",
        "single_50hz": f"{p.w0 / (2 * np.pi):g} Hz grid",
        "single_low_loss": f"low loss (R {p.Rc:g} Ω)",
        "single_high_power": f"high power ({op.Ipv * op.Vdc_ref / 1e3:g} kW, {op.Vgd:g} V grid)",
        "two_small_boost": f"small boost inductor (Lb {p.Lb * 1e3:g} mH)",
        "two_50hz": f"{p.w0 / (2 * np.pi):g} Hz grid",
    }.get(name, name.split("_", 1)[-1].replace("_", " "))
    return f"{kind}, {what}"


#: What each cell of :func:`selection_table` holds, in words (printed above the table).
SELECTION_CELLS = ("each cell: exact support (yes or no); the largest relative error of a plant entry, where a "
                   "missing plant term counts as an error of 1 (100 %), with the terms missing and spurious in "
                   "brackets")


def selection_table(selection, rules=None):
    """The selection study (:func:`pvdse_helpers.studies.identification_choices.selection_study`,
    one seed): one row per plant, one column per rule (in the order ``rules``), each cell
    whether the support is exact (yes/no) and the largest relative error of a plant entry;
    a failing fit's cell counts what failed (``no; 1 (2 missing)``: two plant terms are
    missing, and a missing term counts as an error of 1, i.e. 100 %)."""
    def cell(r):
        text = f"{yes_no(r.exact)}; {r.max_rel_error:.3g}"
        what = [f"{int(n)} {k}" for n, k in ((r.missing, "missing"), (r.spurious, "spurious")) if n]
        return f"{text} ({', '.join(what)})" if what and not r.exact else text

    rows = selection.assign(cell=[cell(r) for r in selection.itertuples()])
    order = list(dict.fromkeys(rows.variant))
    rules = list(dict.fromkeys(rows.rule)) if rules is None else list(rules)
    view = rows.pivot_table(index="variant", columns="rule", values="cell", aggfunc="first")
    view = view.reindex(index=order, columns=rules)
    view.index = pd.Index([variant_label(v) for v in view.index], name="plant")
    view.columns = pd.Index([VALUE_NAMES.get(r, r) for r in view.columns],
                            name="exact support; largest relative error [1]")
    return reader_table(view)


def removals_table(removed, rule=None):
    """``{gamma: ["<feature> in d<state>/dt", ...]}`` (the exact model's terms the threshold
    removes at each gamma) as one row per equation and one column per gamma, the terms of
    each cell comma-separated (``none`` where the threshold removes nothing); ``rule``,
    the threshold's dominant element in words, is named in each column."""
    eqs = {}
    for g, terms in removed.items():
        for t in terms:
            feature, _, eq = t.partition(" in ")
            eqs.setdefault(eq, {}).setdefault(g, []).append(feature)
    cols = {g: f"removed at γ = {g:g}" + (f", μ the {rule}" if rule else "") + f" ({len(t)} terms)"
            for g, t in removed.items()}
    if not eqs:
        return reader_table(pd.DataFrame({c: ["none"] for c in cols.values()}, index=pd.Index(["every equation"], name="equation")))
    table = pd.DataFrame({cols[g]: [", ".join(eqs[e].get(g, [])) or "none" for e in sorted(eqs)]
                          for g in removed}, index=pd.Index(sorted(eqs), name="equation"))
    return reader_table(table)


def printed_rule_table(rows, tables, state_names, input_names):
    """The printed entries whose kept or grey mark Algorithm 1's printed ``max(Xi(:, j))``
    contradicts (:func:`pvdse_helpers.paper.identification.rule_on_printed_tables`'s rows),
    with the dominant element it uses and the largest absolute value of the same column."""
    gammas = dict(tables)
    ledger = load_ledger()
    out = []
    for cid, value, kept, mu in rows:
        table, row, col = cid.split(".")
        column = [float(c["paper_value"]) for i, _, cc, c in paper_entries(ledger, table) if cc == col]
        state = state_names[int(col[2:]) - 1]
        out.append({"table": table_label(table, gammas.get(table)),
                    "term": label_feature(row, state_names, input_names), "equation": _equation(state),
                    "printed value": value, "the paper's mark": "kept" if kept else "grey",
                    "μ as printed, max(Ξ(:, j))": mu, "μ, largest absolute value": max(map(abs, column)),
                    "printed rule": "removes it" if kept else "keeps it"})
    frame = pd.DataFrame(out)
    return reader_table(frame.set_index(["table", "term", "equation"]) if len(frame) else frame,
                        float_fmt="{:.5g}")


def estimation_settings_table():
    """The estimation chapters' identification settings of every system side by side,
    fields in words, the reason column wrapped (:func:`pvdse_helpers.identify.settings_table`)."""
    table = words(settings_table(), FIELD_WORDS)
    return table.style.set_properties(subset=["reason"], **{"white-space": "normal", "text-align": "left"})


def exact_support_lines(exact) -> str:
    """One line per rule of the selection study: the plants with the exact support of the
    plants studied (``exact``: :func:`pvdse_helpers.studies.identification.exact_support`)."""
    return "\n".join(f"{VALUE_NAMES.get(rule, rule)}: exact support on {int(r['sum'])} of {int(r['count'])} plants"
                     for rule, r in exact.iterrows())


def support_table(support):
    """Chapter 02's coefficient-support table
    (:func:`pvdse_helpers.studies.identification.coefficient_support`) for a reader."""
    return reader_table(support.set_index(["state", "feature"]),
                        {"value": "identified", "low": "5 %", "high": "95 %", "inclusion": "inclusion [1]",
                         "weak": "inclusion below the flag"},
                        formats={"value": "{:.5g}", "low": "{:.5g}", "high": "{:.5g}", "inclusion": "{:.2f}"})
