"""Tests of pvdse_helpers.plots: the package's shape and each chapter's figures on small
made-up inputs: what is drawn, and that it reads (every axis labelled with a unit,
legends outside the data, tick labels apart, the paper's reference values drawn)."""
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from pvdse_helpers import figure_audit as fa, plots  # noqa: E402
from pvdse_helpers.paper import ledger_index  # noqa: E402
from pvdse_helpers.systems import get_system  # noqa: E402
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES


@pytest.fixture(autouse=True)
def _close():
    with plots.style():                   # the book's rc, which its figures are drawn in
        yield
    plt.close("all")


def test_importing_the_plots_loads_neither_pyplot_nor_a_plant():
    code = ("import sys, pvdse_helpers.plots as p; "
            "print('matplotlib.pyplot' in sys.modules, 'pvdse_helpers.systems' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_chapter_modules_load_on_first_use_and_unknown_names_raise():
    for name in plots.CHAPTER_MODULES:
        assert getattr(plots, name).__name__ == f"pvdse_helpers.plots.{name}"
    with pytest.raises(AttributeError, match="ch99"):
        plots.ch99_nothing


def test_style_helpers():
    assert plots.axis_label("Vdc", {"Vdc": "V"}) == "Vdc [V]"
    assert plots.axis_label("d", {"d": "1"}) == "d [1]"       # dimensionless, still bracketed
    assert plots.color("truth") == plots.COLORS["truth"]
    with pytest.raises(ValueError, match="role"):
        plots.color("no_such_role")
    assert "axes.prop_cycle: cycler" in plots.matplotlibrc_text()


def _lines(ax):
    return [ln.get_label() for ln in ax.get_lines()]


def _readable(fig, legends_outside=True):
    """Every Axes passes the book's figure audit; no text runs into another, no tick
    labels into each other, no legend hides data; every legend lies outside the data."""
    problems = [(ax.get_title(), p) for ax in fig.axes for p in fa.axes_problems(ax)]
    assert problems == []
    renderer = fa._renderer(fig)           # one drawing serves both checks
    assert fa.layout_problems(fig, renderer) == []
    if legends_outside:
        assert fa.legends_over_axes(fig, renderer) == []


def _paper_label(claim, what):
    """The label of the paper's reference line, from the ledger's value."""
    v = ledger_index()[claim]["paper_value"]
    return f"paper: {what} " + " or ".join(f"{x:g}" for x in (v if isinstance(v, list) else [v]))


def _labelled(fig, label):
    return [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_label() == label]


def test_paper_line_reads_the_ledger_and_labels_once():
    fig, ax = plt.subplots()
    lines = plots.paper_line(ax, "gamma.best", "best gamma", axis="x")
    best = ledger_index()["gamma.best"]["paper_value"]
    assert [ln.get_xdata()[0] for ln in lines] == best
    assert [ln.get_label() for ln in lines][0] == _paper_label("gamma.best", "best gamma")
    assert all(ln.get_label().startswith("_") for ln in lines[1:])     # one legend entry


def test_log_axis_shows_every_value_with_plain_ticks():
    fig, ax = plt.subplots()
    values = np.array([1e-3, 1e-2, 1e-1, 1.0])
    ax.errorbar(values, values, yerr=values / 2, fmt="o")
    plots.log_axis(ax, "x", values)
    lo, hi = ax.get_xlim()
    assert lo < values.min() and hi > values.max()          # the last marker whole
    fig.canvas.draw()
    texts = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert "0.01" in texts and "1" in texts
    assert fa.overlapping_tick_labels(ax, "x") == []


def test_ch04_figures_draw_both_filters():
    S = get_system("single_stage")
    t = np.linspace(0, 0.1, 11)
    x = np.ones((11, S.n)) + t[:, None]

    class Truth:
        pass

    tr = Truth()
    tr.t, tr.x = t, x
    fig = plots.ch04_ukf.states(S, tr, x * 1.01, x * 0.99, events=[0.05])
    # one row per state: the whole run, and the zoom of the event beside it
    assert len(fig.axes) == 2 * S.n
    assert [a.get_ylabel() for a in fig.axes[::2]] == [plots.axis_label(s, S.units) for s in S.states]
    assert fig.axes[0].get_title() == "whole run"
    assert fig.axes[1].get_title() == "around the event (0.04 to 0.10 s)"
    assert fig.axes[1].get_xlim() == pytest.approx((0.04, 0.1))
    assert fig._suptitle.get_text().startswith("Single-stage system: true and estimated")
    _readable(fig)
    # a zoom alone: the window in the title, rounded
    fig = plots.ch04_ukf.states(S, tr, x * 1.01, x * 0.99, t_range=(0.0, 0.0512345))
    assert "(0.00 to 0.05 s)" in fig._suptitle.get_text()
    _readable(fig)

    class Run:
        def __init__(self, x):
            self.x = x

    runs = {("single_stage", "data-driven"): Run(x * 1.01), ("single_stage", "physics"): Run(x * 1.02),
            ("two_stage", "data-driven"): Run(x * 1.01), ("two_stage", "physics"): Run(x * 1.02)}
    fig = plots.ch04_ukf.error_series({"single_stage": tr, "two_stage": tr}, runs, burn_in=0.02)
    ax = fig.axes[0]
    assert _lines(ax)[:2] == ["data-driven UKF", "physics UKF"]
    dd, ph = ax.get_lines()[:2]            # the data-driven line thin, on top of the physics band
    assert dd.get_zorder() > ph.get_zorder() and dd.get_linewidth() < ph.get_linewidth()
    assert "median 0.500" in ax.get_title()          # 0.01 / 0.02, from the data
    assert np.allclose(ax.get_lines()[0].get_ydata(), 0.01)     # ||0.01 x|| / ||x||
    assert np.allclose(ax.get_lines()[1].get_ydata(), 0.02)
    _readable(fig)
    cons = {(n, f): {"nees": [np.full(11, 7.0)], "nis": [np.full(10, 3.0)]}
            for n in SYSTEM_NAMES for f in ("data-driven", "physics")}
    cons[("single_stage", "physics")]["nees"] = [np.full(11, 9.0)]
    fig = plots.ch04_ukf.consistency(cons, {"single_stage": 7, "two_stage": 8}, t)
    # one panel per filter (columns) and per system and quantity (rows): coinciding curves told apart
    assert len(fig.axes) == 8
    assert "NEES" in fig.axes[0].get_title() and "(7 dof)" in fig.axes[0].get_title()
    assert "data-driven" in fig.axes[0].get_title() and "physics" in fig.axes[1].get_title()
    assert np.allclose(fig.axes[0].get_lines()[0].get_ydata(), 7.0)
    assert np.allclose(fig.axes[1].get_lines()[0].get_ydata(), 9.0)
    assert fig.get_size_inches()[0] <= 7.2
    _readable(fig)
    fig = plots.ch04_ukf.state_errors(S, tr, {"data-driven": x * 1.01, "physics": x * 0.98}, k0=0)
    assert len(fig.axes) == 2 * S.n and fig.get_size_inches()[0] <= 7.2
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), 0.01 * x[:, 0])
    np.testing.assert_allclose(fig.axes[1].get_lines()[0].get_ydata(), -0.02 * x[:, 0])
    assert fig.axes[0].get_title().startswith("data-driven: RMSE") and "physics" in fig.axes[1].get_title()
    _readable(fig)


def test_ch05_and_ch06_figures():
    idx = pd.MultiIndex.from_product([["single_stage"], [5.0, 8.0, 15.0]], names=["system", "gamma"])
    table = pd.DataFrame({"terms": [10, 14, 16], "error_mean": [0.1, 0.01, 0.02],
                          "error_std": [0.01, np.nan, 0.0]}, index=idx)
    fig = plots.ch05_sparsity.support_and_error(table, ["single_stage"], n_seeds=3)
    assert list(fig.axes[0].get_lines()[0].get_ydata()) == [10, 14, 16]
    assert "3 seeds" in fig.axes[1].get_title() and "geometric std" in fig.axes[1].get_title()
    _readable(fig)
    # the spread is multiplicative: every bar end positive, even where the std exceeds the mean
    wide = table.assign(error_std=[0.3, np.nan, 0.0])
    fig = plots.ch05_sparsity.support_and_error(wide, ["single_stage"], n_seeds=3)
    ends = np.concatenate([seg[:, 1] for seg in fig.axes[1].collections[0].get_segments()])
    assert (ends > 0).all()
    centre, factor = plots.ch05_sparsity.log_spread(0.1, 0.3)
    assert centre * np.sqrt(1 + 9.0) == pytest.approx(0.1) and factor > 1
    assert plots.ch05_sparsity.log_spread(0.01, np.nan)[1] == 1.0
    # from the seeds themselves: geometric mean and geometric std
    runs = pd.DataFrame({"system": "single_stage", "gamma": np.repeat([5.0, 8.0, 15.0], 2),
                         "err": [0.01, 1.0, 0.1, 0.1, 0.02, 0.02]})
    fig = plots.ch05_sparsity.support_and_error(table, ["single_stage"], n_seeds=2, runs=runs,
                                                error="err")
    assert np.allclose(fig.axes[1].get_lines()[0].get_ydata(), [0.1, 0.1, 0.02])
    assert "log-normal" not in fig.axes[1].get_title()
    _readable(fig)
    best = _labelled(fig, _paper_label("gamma.best", "best gamma"))
    assert len(best) == 2                                  # on both panels
    assert all(list(ln.get_xdata()) == ledger_index()["gamma.best"]["paper_value"] for ln in best)

    class Sweep:
        examples = {("single_stage", 8.0): (np.arange(3.0), np.ones((3, 7)), 2 * np.ones((3, 7)))}

    names = get_system("single_stage").states
    fig = plots.ch05_sparsity.example_estimates(Sweep(), "single_stage", names, (8.0, 15.0))
    assert _lines(fig.axes[0]) == ["truth", "data-driven UKF"]
    assert "not swept" in fig.axes[1].get_title()
    _readable(fig)

    runs = pd.DataFrame({"sigma": [0.1, 0.1, 1.0], "err": [1.0, 2.0, 3.0]})
    summary = runs.groupby("sigma")["err"].agg(["mean", "std"])
    fig = plots.ch06_noise.error_against_sigma(runs, summary, "err", n_seeds=2)
    grey = [ln for ln in fig.axes[0].get_lines() if ln.get_color() == "grey"]
    assert sorted(np.concatenate([ln.get_ydata() for ln in grey])) == [1.0, 2.0, 3.0]
    _readable(fig)
    paper = _labelled(fig, _paper_label("noise.max_error", "error at most"))
    assert len(paper) == 1 and paper[0].get_ydata()[0] == ledger_index()["noise.max_error"]["paper_value"]
    ax = fig.axes[0]
    assert ax.get_xlim()[1] > 1.0 and ax.get_ylim()[1] > 3.0   # the last point and its bar shown
    fig = plots.ch06_noise.example_estimate(np.arange(3.0), np.ones((3, 7)), np.ones((3, 7)), names, 1.0)
    assert [a.get_ylabel() for a in fig.axes] == ["I1d [A]", "Vdc [V]"]
    _readable(fig)


def _rg_case(t, x, estimates):
    """A stand-in for a single-stage ``RgCase``: time, truth and the filters' estimates."""
    from types import SimpleNamespace

    return SimpleNamespace(system="single_stage", t=t, x=x, estimates=estimates)


def test_ch07_figures():
    names = get_system("single_stage").states
    t = np.linspace(19.0, 21.0, 21)
    x = np.ones((21, 7))
    c = _rg_case(t, x, {"a": x * 1.1, "b": x * 1.2, "c": x * 1.3})
    fig = plots.ch07_parameter_change.states_around_step(c, names, 20.0, 0.5, 3.5, 2.9)
    assert _lines(fig.axes[0]) == ["truth", "a", "b", "c"]
    assert fig.axes[0].get_lines()[0].get_xdata()[0] == pytest.approx(19.5)   # from t_step - 0.5
    assert fig.axes[1].get_xlim() == pytest.approx((19.95, 20.7))             # the zoom beside
    assert fig.axes[1].get_title() == "around the step (19.95 to 20.70 s)"
    _readable(fig)
    fig = plots.ch07_parameter_change.error_series({"single_stage": c}, 20.0, 0.5, every=1)
    assert np.allclose(fig.axes[0].get_lines()[0].get_ydata(), 0.1)
    _readable(fig)
    for claim, what in (("rg.physics_error", "stale physics filter's error"),
                        ("rg.datadriven_error", "re-identified filter's error")):
        line, = _labelled(fig, _paper_label(claim, what))
        assert line.get_ydata()[0] == ledger_index()[claim]["paper_value"]
        assert fig.axes[0].get_ylim()[0] < line.get_ydata()[0] < fig.axes[0].get_ylim()[1]
    study = pd.DataFrame({"source": ["truth", "truth"], "level": [0.1, 1.0], "Rg": [np.nan, 2.9],
                          "Rg_rel_error": [np.nan, 0.01], "filter_error": [0.1, 0.01],
                          "stale_filter_error": [0.5, 0.5]})
    fig = plots.ch07_parameter_change.reidentification(study, "two_stage")
    lost = [ln for ln in fig.axes[0].get_lines() if ln.get_marker() == "x"]
    assert list(lost[0].get_xdata()) == [0.1]          # the level without an Rg term
    _readable(fig)
    full = study.assign(Lg=[np.nan, 0.026], Lg_rel_error=[np.nan, 0.02], cond=[1e22, 3e3],
                        n_missing=[20, 0])
    table = plots.ch07_parameter_change.reidentification_table(full)
    assert list(table.columns) == list(plots.ch07_parameter_change.REID_COLUMNS.values())
    assert all("_" not in c for c in table.columns)
    assert table.index.names == ["excitation factor [1]", "regressed on"]
    row = table.loc[(1.0, "truth")]
    assert row["Lg [mH]"] == pytest.approx(26.0) and row["|Rg error| [%]"] == pytest.approx(1.0)
    assert np.isnan(table.loc[(0.1, "truth"), "Rg [Ω]"])     # no Rg term: missing (a dash)


def test_ch02_figures():
    levels = [0.0, 0.01, 0.1]
    counts = pd.DataFrame({"ident_noise_std": levels * 2, "table": ["table1"] * 3 + ["table2"] * 3,
                           "gamma": [8.0] * 3 + [15.0] * 3, "agree": [29, 20, 10, 29, 29, 5],
                           "entries": [29] * 6})
    fig = plots.ch02_identification.agreement_against_noise(counts, 0.1, levels)
    assert np.allclose(fig.axes[0].get_lines()[0].get_ydata(), [1.0, 20 / 29, 10 / 29])
    _readable(fig)
    ax = fig.axes[0]
    assert ax.get_xlim()[1] > 0.1                        # the last level's point not cut
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "0.01", "0.1"]
    assert fa.overlapping_tick_labels(ax, "x") == []
    sweep = pd.DataFrame({"data": ["a", "a"], "gamma": [8.0, 15.0], "support": [20, 22],
                          "max_rel_error_kept": [0.0, 0.1]})
    fig = plots.ch02_identification.gamma_sweep(sweep, plant_support=22)
    assert fig.axes[1].get_lines()[0].get_ydata()[0] == pytest.approx(1e-6)   # clipped for the log axis
    _readable(fig)


def _draw_counts():
    """Made-up agreement counts of two tables, two modes and four draws (also read by
    tests/test_tables.py)."""
    return pd.DataFrame([dict(table=t, method=m, excitation_seed=k // 2, noise_seed=1 + k % 2, agree=a,
                              entries=29)
                         for t in ("table1", "table2")
                         for m, per in (("single", [23, 25, 16, 17]), ("stls", [17, 17, 17, 17]))
                         for k, a in enumerate(per)])


def test_ch02_agreement_over_draws():
    """One dot per draw and row (table and mode), the chapter's draw ringed, the paper's
    count (every printed entry, from the ledger) as a line (the table beside it:
    tests/test_tables.py)."""
    counts = _draw_counts()
    ch02 = plots.ch02_identification
    fig = ch02.agreement_over_draws(counts, (("table1", 8), ("table2", 15)), own=(0, 1))
    _readable(fig)
    ax = fig.axes[0]
    assert fig.get_size_inches()[0] <= 7.0                # the 688 px column at 100 dpi
    dots = [ln for ln in ax.get_lines() if ln.get_marker() == "o" and ln.get_markerfacecolor() != "none"]
    assert [list(ln.get_xdata()) for ln in dots][0] == [23, 25, 16, 17]
    rings = [ln for ln in ax.get_lines() if ln.get_markerfacecolor() == "none"]
    assert [list(ln.get_xdata()) for ln in rings] == [[23], [17], [23], [17]]
    paper = [ln for ln in ax.get_lines() if ln.get_label().startswith("paper:")]
    assert paper and paper[0].get_xdata()[0] == 29
    assert [t.get_text() for t in ax.get_yticklabels()][0] == "Table 1 (γ = 8), single pass"


def test_ch02_record_and_identifiability_figures():
    from pvdse_helpers.simulate import simulate

    res = simulate("single_stage", t_end=0.01, progress=False)
    S = get_system("single_stage")
    fig = plots.ch02_identification.identification_data(res, res.x + 0.1, S.units)
    _readable(fig)
    shown = [ax for ax in fig.axes if ax.axison]
    assert [ax.get_ylabel() for ax in shown] == [plots.axis_label(n, S.units)
                                                 for n in S.states + S.inputs]
    # every column's lowest panel carries the time axis, with its tick labels
    bottom = {round(ax.get_position().x0, 3): ax for ax in shown}
    assert all(ax.get_xlabel() == "record time [ms]" for ax in bottom.values())
    ok = pd.DataFrame({"gamma": [15, 15, 30, 30], "excitation": ["a", "b", "a", "b"],
                       "recovered": [True, False, True, True], "bad_rows": ["", "Vdc", "", ""]})
    fig = plots.ch02_identification.identifiability(ok, {"a": 1, "b": 2}, ("I1d", "Vdc"),
                                                    "linear+rational", 0.1)
    _readable(fig)
    assert fig.axes[1].get_ylim()[0] == 0
    assert [t.get_text() for t in fig.axes[1].get_legend().get_texts()] == ["Vdc"]
    # both gammas' lines show where they coincide: the first wide underneath
    first, second = fig.axes[0].get_lines()[:2]
    assert first.get_linewidth() > second.get_linewidth() and first.get_zorder() < second.get_zorder()
    # nothing wrong anywhere: a sentence from the data instead of empty bars and a legend
    fig = plots.ch02_identification.identifiability(ok.assign(bad_rows=""), {"a": 1, "b": 2},
                                                    ("I1d", "Vdc"), "linear+rational", 0.1)
    assert fig.axes[1].get_legend() is None
    assert [t.get_text() for t in fig.axes[1].texts] == [
        "none of the 2 records\nhas a wrong entry\nat γ = 15"]
    _readable(fig)


def test_ch01_and_ch03_figures():
    eig = {"single_stage": {"open_loop": np.array([-1 + 2j, 0.5 + 0j]),
                            "closed_loop": np.array([-3 + 0j])},
           "two_stage": {"open_loop": np.array([-2 + 0j]), "closed_loop": np.array([-4 + 1j])}}
    fig = plots.ch01_models.eigenvalues(eig)
    assert [a.get_title() for a in fig.axes] == ["Single-stage system", "Two-stage system"]
    # drawn for the 688 px column, so that its text is shown at the size the rc sets
    import importlib
    assert fig.get_size_inches()[0] == importlib.import_module("pvdse_helpers.plots.style").FIGURE_WIDTH
    assert fig.axes[0].texts[0].get_text() == "+0.50 1/s"       # the rightmost open-loop one
    _readable(fig, legends_outside=False)

    class Rank:
        def __init__(self, sv, rank):
            self.singular_values, self.n, self.rank = np.array(sv), len(sv), rank

    fig = plots.ch03_observability.singular_values({"a": Rank([1.0, 1e-3, 0.0], 2)}, rtol=1e-9)
    line = fig.axes[0].get_lines()[0]
    assert line.get_label() == "a: rank 2/3"
    assert line.get_ydata()[-1] == pytest.approx(1e-20)        # zero floored for the log axis

    class Traj:
        t, smallest = np.array([0.0, 0.1]), np.array([1e-3, 1e-4])

    res = {("single_stage", "identified", ("Vod",)): Traj(), ("two_stage", "exact", ("Vdc",)): Traj()}
    fig = plots.ch03_observability.local_observability(res, list(SYSTEM_NAMES), 1e-9)
    assert fig.axes[0].get_lines()[0].get_label() == "identified, [Vod]"
    assert fig.axes[1].get_lines()[0].get_linestyle() == "--"
    ident, exact = fig.axes[0].get_lines()[0], fig.axes[1].get_lines()[0]
    assert ident.get_zorder() < exact.get_zorder() and ident.get_linewidth() > exact.get_linewidth()
    assert "rank tolerance" in fig.axes[0].get_lines()[-1].get_label()


def test_ch01_input_grid_reads():
    """The identification inputs, four panels a row (chapter 01): every panel's unit,
    plain voltages and tick labels that do not run into each other."""
    from pvdse_helpers.simulate import simulate

    res = simulate("two_stage", t_end=0.05, progress=False)
    fig = plots.plot_states({"truth": res}, names=res.input_names, ncols=4, height=1.7)
    _readable(fig)
    assert fig.get_size_inches()[0] <= plots.states.MAX_WIDTH
    for ax in fig.axes:
        if ax.get_visible():
            assert fa.overlapping_tick_labels(ax, "x") == []
            assert fa.overlapping_tick_labels(ax, "y") == []
            assert ax.yaxis.get_offset_text().get_text() == ""
    runs = {"a": res, "b": res}
    fig = plots.plot_states(runs, names=("Vdc", "d"))
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["a", "b"]
    _readable(fig)


def test_ch09_figures():
    from types import SimpleNamespace

    methods = ("sparse", "dmdc")
    rows = [dict(system=s, method=m, ident_noise_std=lv, one_step=0.1 * lv + 0.01,
                 free_run=np.inf if m == "dmdc" and lv == 1.0 else lv, ukf_currents=0.01 + lv)
            for s in SYSTEM_NAMES for m in methods for lv in (0.01, 0.1, 1.0)]
    settings = SimpleNamespace(systems=SYSTEM_NAMES, methods=methods,
                               t_event=0.1, ident_window=0.05)
    t = np.arange(0, 0.3, 1e-4)
    x = np.ones((len(t), 8))
    shown = {"sparse": x * 1.01, "dmdc": x * 1.02, "sparse (re-identified)": x * 1.001}
    comparison = SimpleNamespace(runs=pd.DataFrame(rows), examples={("two_stage", "Rg"): (t, x, shown)})
    label = {"sparse": "(a) sparse", "dmdc": "(b) dmdc"}
    fig = plots.ch09_methods.noise_degradation(comparison, settings, label)
    assert len(fig.axes) == 6
    assert fig.axes[0].get_title() == "Single-stage system: one-step error"
    _readable(fig)
    fig = plots.ch09_methods.event_errors(comparison, settings, label)
    assert _lines(fig.axes[1])[0] == "(a) sparse"
    assert np.allclose(fig.axes[1].get_lines()[0].get_ydata()[200:-200], 0.001)
    _readable(fig)


def test_numpy_scalars_show_as_plain_numbers_for_glue():
    """The glue role's format reads the plain text as a number: np.float64(62.2) must show
    as 62.2 (and ints and bools as themselves)."""
    import numpy as np
    from IPython.core.interactiveshell import InteractiveShell

    from pvdse_helpers.plots.style import plain_numpy_scalars

    shell = InteractiveShell.instance()
    fmt = shell.display_formatter
    assert fmt.format(np.float64(62.18698215629657))[0]["text/plain"] == "np.float64(62.18698215629657)"
    assert plain_numpy_scalars(shell)
    assert fmt.format(np.float64(62.18698215629657))[0]["text/plain"] == "62.18698215629657"
    assert float(fmt.format(np.float32(0.5))[0]["text/plain"]) == 0.5
    assert fmt.format(np.int64(7))[0]["text/plain"] == "7"
    assert fmt.format(np.bool_(True))[0]["text/plain"] == "True"
    InteractiveShell.clear_instance()


def test_tables_show_a_dash_for_missing_values_and_are_otherwise_pandas_own():
    import importlib

    import numpy as np
    from IPython.core.interactiveshell import InteractiveShell

    S = importlib.import_module("pvdse_helpers.plots.style")
    shell = InteractiveShell.instance()
    df = pd.DataFrame({"Vpv [V]": [np.nan, 750.0], "kind": [None, "two-stage"]},
                      index=list(SYSTEM_NAMES))
    own = df._repr_html_()
    assert own.count(">NaN<") == 2
    assert S.tables_with_dashes(shell)
    html = shell.display_formatter.format(df)[0]["text/html"]
    assert ">NaN<" not in html and html.count(f">{S.MISSING}<") == 2
    assert html.replace(f">{S.MISSING}<", ">NaN<") == own          # nothing else differs
    assert S.table_number(float("nan")) == S.MISSING                # as in styled tables
    # pandas' default row numbers are left out; any other index stays
    plain = pd.DataFrame({"a": [1.5, 2.5]})
    html = shell.display_formatter.format(plain)[0]["text/html"]
    assert "<th>0</th>" not in html and "<td>1.5</td>" in html
    named = plain.rename_axis("seed")
    assert "<th>0</th>" in shell.display_formatter.format(named)[0]["text/html"]
    kept = plain.iloc[[1]]                                            # a filtered row keeps its label
    assert "<th>1</th>" in shell.display_formatter.format(kept)[0]["text/html"]
    InteractiveShell.clear_instance()
    assert S.tables_with_dashes() is False                          # outside IPython


def test_ch10_figures_fit_the_page_column():
    g = pd.DataFrame([[1.0, 2.0], [3.0, 6.5]], index=[0.1, 10.0], columns=[0.1, 10.0])
    grid = pd.DataFrame({"record [s]": [0.3, 0.3, 3.0, 3.0], "memory": [200, 1000, 200, 1000],
                         "adaptive / fixed": [1.2, 1.0, 1.1, 0.9]})
    figs = [plots.ch10_noise_statistics.ratio_grids({"fixed": g, "matching": g}),
            plots.ch10_noise_statistics.memory_grid(grid, "covariance matching")]
    for fig in figs:
        assert fig.get_figwidth() * fig.dpi <= 700                 # the 688 px column
        _readable(fig)
    ax = figs[1].axes[0]
    assert ax.get_xlabel() == "adaptation memory [updates]" and ax.get_ylabel() == "record length [s]"
    assert sorted(t.get_text() for t in ax.texts) == ["0.900", "1.000", "1.100", "1.200"]


def test_ch10_stream_table_names_streams_and_columns_in_words():
    from pvdse_helpers.streams import STREAM_WORDS, STREAMS

    summary = pd.DataFrame({"adaptive": 1.0, "fixed": 1.1, "adaptive / fixed": 0.91,
                            "NEES distance, adaptive": 1.0, "NEES distance, fixed": 1.2},
                           index=[STREAM_WORDS[s] for s in STREAMS])
    html = plots.ch10_noise_statistics.stream_table(summary, "c").to_html()
    assert not any(f">{s}<" in html for s in STREAMS) and "PMU, interpolated (non-causal)" in html
    assert "adaptive / fixed [1]" in html and ">0.91<" in html


def test_ch10_heat_maps_share_the_q_axis_and_the_adapted_noise_legend_is_off_the_data():
    g = pd.DataFrame([[1.0, 2.0], [3.0, 6.5]], index=[0.1, 10.0], columns=[0.1, 10.0])
    fig = plots.ch10_noise_statistics.ratio_grids({"fixed": g, "sage_husa": g * 1.5, "matching": g})
    maps = [ax for ax in fig.axes if getattr(ax, "_colorbar", None) is None]
    assert [ax.get_title() for ax in maps] == ["Q, R fixed", "Sage-Husa", "covariance matching"]
    assert maps[0].get_ylabel().endswith("[1]") and [ax.get_ylabel() for ax in maps[1:]] == ["", ""]
    _readable(fig)
    fig.canvas.draw()
    boxes = [ax.get_tightbbox() for ax in maps]          # labels and ticks included
    assert all(a.x1 <= b.x0 for a, b in zip(boxes, boxes[1:]))

    class Res:
        Q_diag = np.full((4, 7), 0.01)
        R_diag = np.full((4, 3), 1e-4)

    t = np.linspace(0.0, 0.3, 5)
    fig = plots.ch10_noise_statistics.adapted_noise(t, {"sage_husa": Res(), "matching": Res()},
                                                   np.full(7, 1e-4), 0.01, "single_stage")
    assert fig.axes[1].get_legend() is None and len(fig.legends) == 1
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["Sage-Husa", "covariance matching",
                                                                   "true value"]
    assert fig.axes[1].get_title() == "Adapted R, Single-stage system"
    _readable(fig)


def test_ch10_consistency_robust_and_microgrid_figures_keep_legends_off_the_data():
    """One NEES and one NIS panel per filter (no trace hidden under another), the bands'
    legend beside the panels; the robust and microgrid bars with one figure legend, and
    the microgrid's log axis in plain numbers."""
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 0.1, 51)

    class Res:
        def __init__(self, scale):
            self.nees = scale * rng.chisquare(7, len(t))
            self.nis = rng.chisquare(3, len(t) - 1)

    ex = {"fixed": Res(20.0), "matching": Res(1.0), "true Q, R": Res(1.0)}
    fig = plots.ch10_noise_statistics.consistency(t, ex, 7, 3)
    assert len(fig.axes) == 6
    assert [ax.get_title() for ax in fig.axes[:3]] == ["Q, R fixed", "covariance matching", "true Q and R"]
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    assert all(len(ax.get_lines()) == 1 for ax in fig.axes)            # one filter per panel
    lo, hi = fig.axes[0].get_ylim()
    assert lo <= min(r.nees.min() for r in ex.values()) and hi >= max(r.nees.max() for r in ex.values())
    _readable(fig)

    idx = pd.MultiIndex.from_product([["dropouts", "outliers"], ["none", "huber", "gate"]])
    table = pd.DataFrame({"error measured [V]": rng.uniform(0.05, 0.3, 6),
                          "error unmeasured [A]": rng.uniform(0.05, 0.1, 6)}, index=idx)
    fig = plots.ch10_noise_statistics.robust_errors(table)
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["plain", "Huber-type", "chi-square gate"]
    assert fig.axes[0].get_title() == "Measured states"
    _readable(fig)

    mg = pd.DataFrame({"unit": ["PV1", "PV2"] * 2, "filter": ["fixed"] * 2 + ["matching"] * 2,
                       "ratio": [2.1, 1.8, 1.0, 1.01]})
    fig = plots.ch10_noise_statistics.microgrid_ratios(mg)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and ax.get_legend() is None and len(fig.legends) == 1
    fig.canvas.draw()
    assert all("times" not in t.get_text() for t in ax.get_yticklabels())   # plain decimals
    _readable(fig)


def test_ch09_tables_name_their_columns_in_words():
    runs = pd.DataFrame({"system": ["single_stage"] * 2 + ["two_stage"] * 2,
                         "method": ["sparse", "dmdc"] * 2, "ident_noise_std": [0.1] * 4,
                         "ukf_all": [1e-3, 2e-3, np.nan, 4e-3], "ukf_currents": [1e-2] * 4})
    pivot = pd.pivot_table(runs, index=["system", "method"], columns="ident_noise_std",
                           values=["ukf_all", "ukf_currents"], dropna=False)
    html = plots.ch09_methods.table(pivot, "{:.2e}").to_html()
    assert "UKF error, all states [1]" in html and "ukf_all" not in html
    assert ">0.1<" in html and "0.100000" not in html            # the noise std as a number
    assert "two-stage" in html and "two_stage" not in html
    assert f">{plots.ch09_methods.MISSING}<" in html and "nan" not in html  # the missing run
    flat = runs.set_index(["system", "method"])[["ukf_all"]]
    html = plots.ch09_methods.table(flat, {"ukf_all": "{:.1e}"}).to_html()
    assert "1.0e-03" in html and "UKF error, all states [1]" in html


def test_ch06_summary_table_in_words():
    from pvdse_helpers import studies

    runs = pd.DataFrame({"sigma": [0.01, 0.01, 0.1, 0.1], studies.ERROR_USED: [1.0, 3.0, 2.0, np.nan]})
    table = plots.ch06_noise.summary_table(studies.summarise(runs, "sigma"))
    assert list(table.columns) == list(plots.ch06_noise.SUMMARY_COLUMNS.values())
    assert table.index.name.startswith("σ") and table.index.name.endswith("per step]")
    assert table.loc[0.01, "mean error [1]"] == 2.0 and table.loc[0.1, "diverged"] == 1


def test_ch02_measured_trace_shows_and_identifiability_draws_one_panel_when_nothing_is_wrong():
    from matplotlib.colors import to_hex

    from pvdse_helpers.simulate import simulate

    res = simulate("single_stage", t_end=0.01, progress=False)
    S = get_system("single_stage")
    fig = plots.ch02_identification.identification_data(res, res.x + 0.1, S.units)
    measured, true = fig.axes[0].get_lines()[:2]
    # the measurement in its colour, wider and underneath; the truth thinner, on top
    assert to_hex(measured.get_color()) == plots.color("measurement")
    assert measured.get_zorder() < true.get_zorder()
    assert measured.get_linewidth() > true.get_linewidth()
    ok = pd.DataFrame({"gamma": [15, 15, 30, 30], "excitation": ["a", "b", "a", "b"],
                       "recovered": [True, True, True, True], "bad_rows": ["", "", "", ""]})
    fig = plots.ch02_identification.identifiability(ok, {"a": 1, "b": 2}, ("I1d", "Vdc"),
                                                    "linear+rational", 0.1, empty_panel=False)
    assert len(fig.axes) == 1
    assert "no wrong entry in any of the 2 records at γ = 15" in fig.axes[0].get_title()
    _readable(fig)


def test_ch07_readings_table_and_error_ratio_panels():
    from pvdse_helpers import metrics, paper, studies
    from pvdse_helpers.paper.grid_resistance import near_paper

    idx = list(metrics.NORMALISED_ERRORS) + list(paper.PAPER_SCALE_READINGS)
    n = len(idx)
    scales = pd.DataFrame({"stale": [1.0] * n, "data-driven": [0.1] * n, "ratio": [10.0] * n,
                           "stale / paper": [20 / 20.47] + [0.001] * (n - 1),
                           "data-driven / paper": [0.1 / 0.15] + [0.001] * (n - 1),
                           "near_both": [True] + [False] * (n - 1)},
                          index=pd.Index(idx, name="definition"))
    html = plots.ch07_parameter_change.readings_table(scales, 2.0).to_html()
    for code in ("mean_relative_norm", "near_both", "||e||", "True", "False"):
        assert code not in html
    assert "rms of ‖e‖ [A, V]" in html and "within a factor 2 of the paper's" in html
    assert ">both<" in html and ">neither<" in html
    assert near_paper(1.0, 5.0, 2.0) == "stale only"
    # the error over time: three styles apart, and below, the ratios to the reference filter
    t = np.linspace(19.0, 21.0, 201)
    x = np.ones((201, 7))
    c = _rg_case(t, x, {"stale": x * 1.2, "known": x * 1.1, "data-driven": x * 1.1})
    fig = plots.ch07_parameter_change.error_series({"single_stage": c}, 20.0, 0.5, every=1)
    top, bottom = fig.axes[0], fig.axes[1]
    assert len({(ln.get_linestyle(), ln.get_linewidth()) for ln in top.get_lines()[:3]}) == 3
    ratios = [ln.get_ydata() for ln in bottom.get_lines()[:2]]
    assert np.allclose(ratios[0], 2.0) and np.allclose(ratios[1], 1.0)   # 0.2 / 0.1, 0.1 / 0.1
    assert bottom.get_lines()[0].get_xdata()[0] == pytest.approx(19.0)   # from 2 windows before
    _readable(fig)
    assert studies.ERROR_USED in metrics.ERROR_LABELS


def test_ch07_errors_by_stream_one_panel_per_stream_and_the_stream_table():
    from types import SimpleNamespace

    from pvdse_helpers import studies
    from pvdse_helpers.streams import STREAM_WORDS, STREAMS

    t = np.linspace(19.0, 21.0, 201)
    x = np.ones((201, 7))
    per = {st: {"stale": x * (1 + 0.1 * (i + 1)), "known": x * 1.01, "data-driven": x * 1.02}
           for i, st in enumerate(STREAMS)}
    c = SimpleNamespace(system="single_stage", t=t, x=x, stream="pmu_interpolated", stream_estimates=per)
    fig = plots.ch07_parameter_change.errors_by_stream(c, 20.0, 0.5, every=1, smooth=1e-3)
    shown = [a for a in fig.axes if a.get_visible()]
    assert len(shown) == len(STREAMS)
    assert [a.get_title().split(" (the case")[0] for a in shown] == [STREAM_WORDS[s] for s in STREAMS]
    assert shown[0].get_yscale() == "log"
    assert np.allclose(shown[3].get_lines()[0].get_ydata(), 0.4)     # the hold panel's stale error
    assert fig.get_size_inches()[0] == pytest.approx(plots.FIGURE_WIDTH)   # the book's column
    _readable(fig)
    with pytest.raises(ValueError, match="streams"):
        plots.ch07_parameter_change.errors_by_stream(SimpleNamespace(stream_estimates=None), 20.0, 0.5)
    cols = list(plots.ch07_parameter_change.STREAM_COLUMNS)
    summary = pd.DataFrame([{k: 1.0 for k in cols} | {"loses track": s == "every_step"} for s in STREAMS],
                           index=pd.Index(list(STREAMS), name="stream"))
    html = plots.ch07_parameter_change.stream_table(summary).to_html()
    for st in STREAMS:
        assert STREAM_WORDS[st] in html
    assert "pmu_" not in html and "every_step" not in html and "True" not in html
    assert studies.FILTERS[0] in cols[0]


def test_ch08_nees_units_have_distinct_colours_and_feeder_writes_ohm():
    from matplotlib.colors import to_hex

    from pvdse_helpers.microgrid import load_feeder
    from pvdse_helpers.plots import ch08_microgrid as figs

    colours = [to_hex(c) for c in figs.UNIT_COLORS]
    assert len(set(colours)) == len(colours) == 7
    assert "#8c564b" not in colours                # the brown that read as a second red
    ax = figs.plot_feeder(load_feeder())
    texts = [t.get_text() for t in ax.texts]
    assert any("\u03a9" in t for t in texts) and not any("ohm" in t for t in texts)


def test_ch10_robust_table_in_words_and_settling_dash():
    idx = pd.MultiIndex.from_product([["dropouts", "outliers"], ["gate", "huber", "none"]],
                                     names=["scenario", "update"])
    table = pd.DataFrame({"error measured [V]": 0.1, "error unmeasured [A]": 0.05, "NEES / n": 1.0,
                          "down-weighted": 0.05, "longest gap [s]": 0.1}, index=idx)
    html = plots.ch10_noise_statistics.robust_table(table).to_html()
    assert ">none<" not in html and ">huber<" not in html and ">gate<" not in html
    assert html.index(">plain<") < html.index(">Huber-type<") < html.index(">chi-square gate<")
    assert ">5.00<" in html                                   # the share in percent
    summary = pd.DataFrame({"error ratio (geometric mean)": [1.5, 2.0], "|log10 NEES/n|": [1.0, 1.1],
                            "R converged [s] (median)": [np.nan, np.inf], "R never converged": [np.nan, 0.75]},
                           index=["fixed", "sage_husa"])
    cells = plots.ch10_noise_statistics.method_table(summary, 2.0).to_html()
    # most never settled: the median over every run started from a wrong R is never
    assert ">never<" in cells and "inf" not in cells.lower()
    summary.loc["sage_husa", ["R converged [s] (median)", "R never converged"]] = [0.0125, 0.25]
    cells = plots.ch10_noise_statistics.method_table(summary, 2.0).to_html()
    assert ">0.013<" in cells and ">never<" not in cells


@pytest.mark.parametrize("axis", ["noise", "interval"])
def test_benchmark_frontier_figure(axis):
    """Chapter 12's frontier: the column wide, one line per method in each family's panel,
    labels with units, the legend outside the data, each line at its rates (offset)."""
    ch12 = plots.ch12_identification_benchmark
    levels = [0.0, 0.1, 1.0] if axis == "noise" else [1, 5, 10]
    heads = {f: dict(levels=levels, systems=2, records=[2, 2, 2],
                     rates={"contribution": [1.0, 0.5, 0.0], "stlsq_cv": [1.0, 1.0, 0.5]})
             for f in ("pv", "ode")}
    fig = ch12.frontier(heads, axis, {"contribution": "contribution rule", "stlsq_cv": "STLSQ"})
    from pvdse_helpers.plots.style import FIGURE_WIDTH
    assert fig.get_size_inches()[0] == pytest.approx(FIGURE_WIDTH)
    assert all(not a["problems"] for a in fa.audit_figure(fig))
    assert fa.legends_over_axes(fig) == []
    left = fig.axes[0]
    assert [t.get_text() for t in left.get_xticklabels()] == (["0", "0.1", "1"] if axis == "noise"
                                                              else ["0.1", "0.5", "1"])
    lines = left.get_lines()
    assert len(lines) == 2
    np.testing.assert_allclose(lines[0].get_ydata(), np.array([1.0, 0.5, 0.0]) - ch12.OFFSET / 2)
    plt.close(fig)
