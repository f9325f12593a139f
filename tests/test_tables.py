"""Tests of pvdse_helpers.tables: a table for a reader (labels in words, numbers in one
format, dashes) and chapter 02's tables, on small made-up inputs."""
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers import metrics, plots
from pvdse_helpers.numtext import MISSING
from pvdse_helpers.paper import draw_spread, identification as ident_rules, load_ledger
from pvdse_helpers.systems import get_system
from pvdse_helpers.tables import identification as ch02, round_off, styled, words
from test_plots import _draw_counts  # the draws' made-up counts the figure's test reads too


def test_importing_the_tables_loads_neither_pandas_nor_a_plant_nor_a_chapter():
    code = ("import sys, pvdse_helpers.tables; "
            "print('pandas' in sys.modules, 'pvdse_helpers.systems' in sys.modules, "
            "'pvdse_helpers.tables.identification' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False", "False"]


def test_the_figures_package_offers_the_same_reader():
    assert plots.words is words and plots.styled is styled


def test_words_replaces_code_names_in_labels_not_in_values():
    idx = pd.MultiIndex.from_tuples([("single_stage", 0.1)], names=["system", "ident_noise_std"])
    df = pd.DataFrame({"mean_relative_norm": [0.5], "n_missing": ["mean_relative_norm"]}, index=idx)
    out = words(df, {"n_missing": "missing terms", "ident_noise_std": "noise std [A or V]"})
    assert list(out.columns) == [metrics.ERROR_LABELS["mean_relative_norm"], "missing terms"]
    assert list(out.index.names) == ["system", "noise std [A or V]"]
    assert out.iloc[0, 1] == "mean_relative_norm"                   # values untouched
    s = words(pd.Series([1.0, 2.0], index=["frobenius_ratio", "other"]))
    assert list(s.index) == [metrics.ERROR_LABELS["frobenius_ratio"], "other"]
    assert list(df.columns) == ["mean_relative_norm", "n_missing"]   # the input is not changed


def test_styled_tables_show_words_plain_index_numbers_and_dashes():
    df = pd.DataFrame({"mean_relative_norm": [0.0012345, np.nan]},
                      index=pd.MultiIndex.from_tuples([("single_stage", 8.0), ("two_stage", np.nan)],
                                                      names=["system", "gamma"]))
    cells = re.findall(r">([^<>]+)</t[hd]>", styled(df, names={"gamma": "γ"}).to_html())
    assert "mean ‖e‖/‖x‖" in cells and "γ" in cells and "single-stage" in cells
    assert "8" in cells and "8.000000" not in cells                  # a float label as a number
    assert "0.00123" in cells and cells.count(MISSING) == 2          # NaN value and NaN label


def test_styled_formats_numbers_says_yes_or_no_and_leaves_text_alone():
    df = pd.DataFrame({"feature": ["Vod", "Iod"], "coefficient": [38.1679, -4000.0], "kept": [True, False]})
    cells = re.findall(r">([^<>]+)</td>", styled(df, fmt="{:.4g}").to_html())
    assert cells == ["Vod", "38.17", "yes", "Iod", "-4000", "no"]


def test_rounding_noise_of_a_column_shows_as_zero_only_when_asked():
    """round_off: a value at 1e-12 of its column's largest magnitude or below is rounding
    noise and shows as 0 (the 1.3e-29 A of a current that is zero at the operating point);
    tiny values that are the result (singular values) stay when it is not asked for."""
    df = pd.DataFrame({"single-stage": [1500.0, 1.314e-29, -1.893e-29, 22.74],
                       "sv": [1.0, 0.08, 4.041e-17, 3.9e-19], "n": [1, 2, 3, 4]})
    cells = re.findall(r">([^<>]+)</td>", styled(df, fmt="{:.4g}", rounding_noise=True).to_html())
    assert cells[:6] == ["1500", "1", "1", "0", "0.08", "2"]    # row by row
    col = round_off(df)
    assert col["single-stage"].tolist() == [1500.0, 0.0, 0.0, 22.74]
    assert col["sv"].tolist() == [1.0, 0.08, 0.0, 0.0]          # below 1e-12 of 1: noise here too
    assert col["n"].tolist() == [1, 2, 3, 4]                    # integers left alone
    assert "1.314e-29" not in styled(df, fmt="{:.4g}", rounding_noise=True).to_html()
    assert "1.314e-29" in styled(df, fmt="{:.4g}").to_html()
    assert round_off(pd.DataFrame({"z": [0.0, 0.0]}))["z"].tolist() == [0.0, 0.0]
    assert df["single-stage"][1] == 1.314e-29                   # the frame itself unchanged


def test_ch02_printed_rule_table_in_words():
    S = get_system("single_stage")
    rows = ident_rules.rule_on_printed_tables(load_ledger(), absolute=False)
    tab = ch02.printed_rule_table(rows, (("table1", 8), ("table2", 15)), S.states, S.inputs).data
    r = tab.loc[("Table 2 (γ = 15)", "Vdc", "dVdc/dt")]
    assert r["μ as printed, max(Ξ(:, j))"] == pytest.approx(166.66) and r["μ, largest absolute value"] == 250
    assert r["printed rule"] == "keeps it" and r["the paper's mark"] == "grey"


def test_ch02_tables_name_their_labels_in_words():
    def cells(styler):
        return re.findall(r">([^<>]+)</t[hd]>", styler.to_html())

    counts = pd.DataFrame({"kept_match": [8], "kept_off": [6], "missing": [0], "grey_removed": [15],
                           "grey_kept": [0], "spurious": [0], "agree": [23], "entries": [29]},
                          index=["table1"])
    shown = cells(ch02.paper_counts_table(counts, [("table1", 8)]))
    assert "Table 1 (γ = 8)" in shown and "kept, within tolerance" in shown
    assert not any("_" in c for c in shown)
    # booleans as yes/no, whole numbers as integers (not 1.38e+03), index values in words
    full = pd.DataFrame({"data": ["exact derivatives"], "conditioned": [True], "method": ["stls"],
                         "table": ["table2"], "gamma": [15], "agree": ["5/29"], "support": [1375],
                         "missing": [24], "kept_off": [0], "spurious": [1375], "recovers": [False]})
    shown = cells(ch02.library_variants_table(full))
    assert {"yes", "no", "re-fit (STLS)", "Table 2 (γ = 15)", "1375", "recovers the table"} <= set(shown)
    assert "True" not in shown and "False" not in shown
    # the selection study: a plant in words, one cell per rule, what failed in brackets
    sel = pd.DataFrame({"variant": ["single_50hz"] * 2, "rule": ["contribution", "single_gamma8"],
                        "exact": [True, False], "missing": [0, 2], "spurious": [0, 0],
                        "max_rel_error": [0.0027, 1.0]})
    shown = cells(ch02.selection_table(sel, rules=["single_gamma8", "contribution"]))
    assert "single-stage, 50 Hz grid" in shown and "no; 1 (2 missing)" in shown and "yes; 0.0027" in shown
    assert shown.index("single pass, γ = 8") < shown.index("contribution rule")
    # the exact terms the threshold removes: one row per equation, not one long line
    tab = ch02.removals_table({8: ["Vcd in dI1d/dt", "Vod in dI1d/dt", "Voq in dVod/dt"], 15: []}).data
    assert list(tab.index) == ["dI1d/dt", "dVod/dt"] and tab.index.name == "equation"
    assert list(tab.iloc[0]) == ["Vcd, Vod", "none"]


def test_ch02_entries_table_keeps_the_ids_off_the_page():
    c = pd.DataFrame({"id": ["table1.x1.dx1", "table1.x1.dx3"], "feature": ["I1d", "I1d"], "state": ["I1d", "Iod"],
                      "paper": [-133.58, 2.31], "paper_kept": [True, False], "lstsq": [-130.0, 1.0],
                      "value": [-130.0, 0.0], "kept": [True, False], "agree": [False, True]})
    styler = ch02.entries_table({"table1": c}, [("table1", 8)])
    html = styler.to_html()
    assert "table1.x1" not in html
    shown = re.findall(r">([^<>]+)</t[hd]>", html)
    assert {"Table 1 (γ = 8)", "term", "equation", "dIod/dt", "paper keeps it"} <= set(shown)


def test_ch02_draw_spread_table_in_words_with_the_chapters_draw():
    counts = _draw_counts()
    styler = ch02.draw_spread_table(draw_spread(counts), counts, (0, 1), (("table1", 8), ("table2", 15)))
    shown = re.findall(r">([^<>]+)</t[hd]>", styler.to_html())
    assert {"fewest agreeing", "most agreeing", "this chapter's draw", "re-fit (STLS)", "Table 2 (γ = 15)"} <= set(shown)
    assert not any("_" in c for c in shown)
    # the chapter's own draw (excitation seed 0, noise seed 1) in Table 1, single pass: 23 agree
    assert styler.data.loc[("Table 1 (γ = 8)", "single pass"), "this chapter's draw"] == 23


def test_ch02_model_entries_in_the_order_of_the_states():
    entries = pd.DataFrame({"feature": ["Vdc", "I1d", "Ipv"], "state": ["Vdc", "I1d", "Vdc"],
                            "identified": [-1.0, -133.581, 250.0], "reference": [-1.0, -133.58, 250.0],
                            "rel_error": [0.0, 1e-5, 0.0]})
    styler = ch02.model_entries_table(entries, ["I1d", "Vdc"])
    assert list(styler.data.index) == [("dI1d/dt", "I1d"), ("dVdc/dt", "Vdc"), ("dVdc/dt", "Ipv")]
    shown = re.findall(r">([^<>]+)</t[hd]>", styler.to_html())
    assert {"identified", "exact", "relative error [1]", "-133.58"} <= set(shown)


def test_ch02_full_library_heading_says_why_a_row_is_missing():
    plain = ch02.full_library_heading(["I1d", "w0"], 0.1)
    assert plain == "Paper library, conditioned, STLS, γ = 15, noise std 0.1 [the paper's Table 2]:"
    lines = ch02.full_library_heading(["1", "I1d"], 0.1).splitlines()
    assert lines[0] == plain and lines[1].startswith("(no row u5 w0: ω0 never varies")
