"""Tests of pvdse_helpers.plots: the package's shape and each chapter's figures on small
made-up inputs (what is drawn, not how it looks)."""
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from pvdse_helpers import plots  # noqa: E402
from pvdse_helpers.systems import get_system  # noqa: E402


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_importing_the_plots_loads_neither_pyplot_nor_a_plant():
    code = ("import sys, pvdse_helpers.plots as p; "
            "print('matplotlib.pyplot' in sys.modules, 'pvdse_helpers.systems' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_chapter_modules_load_on_first_use_and_unknown_names_raise():
    for name in plots.CHAPTERS:
        assert getattr(plots, name).__name__ == f"pvdse_helpers.plots.{name}"
    with pytest.raises(AttributeError, match="ch99"):
        plots.ch99_nothing


def test_style_helpers():
    assert plots.axis_label("Vdc", {"Vdc": "V"}) == "Vdc [V]"
    assert plots.axis_label("d", {"d": "1"}) == "d"
    assert plots.color("truth") == plots.COLORS["truth"]
    with pytest.raises(ValueError, match="role"):
        plots.color("no_such_role")
    assert "axes.prop_cycle: cycler" in plots.matplotlibrc_text()


def _lines(ax):
    return [ln.get_label() for ln in ax.get_lines()]


def test_ch04_figures_draw_both_filters():
    S = get_system("single_stage")
    t = np.linspace(0, 0.1, 11)
    x = np.ones((11, S.n)) + t[:, None]

    class Truth:
        pass

    tr = Truth()
    tr.t, tr.x = t, x
    fig = plots.ch04_ukf.states(S, tr, x * 1.01, x * 0.99, events=[0.05])
    assert len(fig.axes) >= S.n
    assert [a.get_ylabel() for a in fig.axes[:S.n]] == [plots.axis_label(s, S.units) for s in S.states]
    assert "single_stage" in fig._suptitle.get_text()

    class Run:
        def __init__(self, x):
            self.x = x

    runs = {("single_stage", "data-driven"): Run(x * 1.01), ("single_stage", "physics"): Run(x * 1.02),
            ("two_stage", "data-driven"): Run(x * 1.01), ("two_stage", "physics"): Run(x * 1.02)}
    fig = plots.ch04_ukf.error_series({"single_stage": tr, "two_stage": tr}, runs, burn_in=0.02)
    ax = fig.axes[0]
    assert _lines(ax)[:2] == ["data-driven", "physics"]
    assert np.allclose(ax.get_lines()[0].get_ydata(), 0.01)     # ||0.01 x|| / ||x||
    assert np.allclose(ax.get_lines()[1].get_ydata(), 0.02)
    cons = {(n, f): {"nees": [np.full(11, 7.0)], "nis": [np.full(10, 3.0)]}
            for n in ("single_stage", "two_stage") for f in ("data-driven", "physics")}
    fig = plots.ch04_ukf.consistency(cons, {"single_stage": 7, "two_stage": 8}, t)
    assert len(fig.axes) == 4
    assert "NEES" in fig.axes[0].get_title() and "(7 dof)" in fig.axes[0].get_title()


def test_ch05_and_ch06_figures():
    idx = pd.MultiIndex.from_product([["single_stage"], [5.0, 8.0, 15.0]], names=["system", "gamma"])
    table = pd.DataFrame({"terms": [10, 14, 16], "error_mean": [0.1, 0.01, 0.02],
                          "error_std": [0.01, np.nan, 0.0]}, index=idx)
    fig = plots.ch05_sparsity.support_and_error(table, ["single_stage"], n_seeds=3)
    assert list(fig.axes[0].get_lines()[0].get_ydata()) == [10, 14, 16]
    assert "3 seeds" in fig.axes[1].get_title()

    class Sweep:
        examples = {("single_stage", 8.0): (np.arange(3.0), np.ones((3, 7)), 2 * np.ones((3, 7)))}

    names = get_system("single_stage").states
    fig = plots.ch05_sparsity.example_estimates(Sweep(), "single_stage", names, (8.0, 15.0))
    assert _lines(fig.axes[0]) == ["truth", "data-driven UKF"]
    assert "not swept" in fig.axes[1].get_title()

    runs = pd.DataFrame({"sigma": [0.1, 0.1, 1.0], "err": [1.0, 2.0, 3.0]})
    summary = runs.groupby("sigma")["err"].agg(["mean", "std"])
    fig = plots.ch06_noise.error_against_sigma(runs, summary, "err", n_seeds=2)
    grey = [ln for ln in fig.axes[0].get_lines() if ln.get_color() == "grey"]
    assert sorted(np.concatenate([ln.get_ydata() for ln in grey])) == [1.0, 2.0, 3.0]
    fig = plots.ch06_noise.example_estimate(np.arange(3.0), np.ones((3, 7)), np.ones((3, 7)), names, 1.0)
    assert [a.get_ylabel() for a in fig.axes] == ["I1d [A]", "Vdc [V]"]


def test_ch07_figures():
    names = get_system("single_stage").states
    t = np.linspace(19.0, 21.0, 21)
    x = np.ones((21, 7))

    class Case:
        system = "single_stage"
        estimates = {"a": x * 1.1, "b": x * 1.2, "c": x * 1.3}

    c = Case()
    c.t, c.x = t, x
    fig = plots.ch07_parameter_change.states_around_step(c, names, 20.0, 0.5, 3.5, 2.9)
    assert _lines(fig.axes[0]) == ["truth", "a", "b", "c"]
    assert fig.axes[0].get_lines()[0].get_xdata()[0] == pytest.approx(19.5)   # from t_step - 0.5
    fig = plots.ch07_parameter_change.error_series({"single_stage": c}, 20.0, 0.5, every=1)
    assert np.allclose(fig.axes[0].get_lines()[0].get_ydata(), 0.1)
    study = pd.DataFrame({"source": ["truth", "truth"], "level": [0.1, 1.0], "Rg": [np.nan, 2.9],
                          "Rg_rel_error": [np.nan, 0.01], "filter_error": [0.1, 0.01],
                          "stale_filter_error": [0.5, 0.5]})
    fig = plots.ch07_parameter_change.reidentification(study, "two_stage")
    lost = [ln for ln in fig.axes[0].get_lines() if ln.get_marker() == "x"]
    assert list(lost[0].get_xdata()) == [0.1]          # the level without an Rg term


def test_ch02_figures():
    levels = [0.0, 0.01, 0.1]
    counts = pd.DataFrame({"ident_noise_std": levels * 2, "table": ["table1"] * 3 + ["table2"] * 3,
                           "gamma": [8.0] * 3 + [15.0] * 3, "agree": [29, 20, 10, 29, 29, 5],
                           "entries": [29] * 6})
    fig = plots.ch02_identification.agreement_against_noise(counts, 0.1, levels)
    assert np.allclose(fig.axes[0].get_lines()[0].get_ydata(), [1.0, 20 / 29, 10 / 29])
    sweep = pd.DataFrame({"data": ["a", "a"], "gamma": [8.0, 15.0], "support": [20, 22],
                          "max_rel_error_kept": [0.0, 0.1]})
    fig = plots.ch02_identification.gamma_sweep(sweep, plant_support=22)
    assert fig.axes[1].get_lines()[0].get_ydata()[0] == pytest.approx(1e-6)   # clipped for the log axis


def test_ch01_and_ch03_figures():
    eig = {"single_stage": {"open_loop": np.array([-1 + 2j, 0.5 + 0j]),
                            "closed_loop": np.array([-3 + 0j])},
           "two_stage": {"open_loop": np.array([-2 + 0j]), "closed_loop": np.array([-4 + 1j])}}
    fig = plots.ch01_models.eigenvalues(eig)
    assert [a.get_title() for a in fig.axes] == ["single-stage", "two-stage"]
    assert fig.axes[0].texts[0].get_text() == "+0.50 1/s"       # the rightmost open-loop one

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
    fig = plots.ch03_observability.local_observability(res, ["single_stage", "two_stage"], 1e-9)
    assert fig.axes[0].get_lines()[0].get_label() == "identified, [Vod]"
    assert fig.axes[1].get_lines()[0].get_linestyle() == "--"
