"""The microgrid's figures: every axis names its quantity and unit, voltages read plainly."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

import microgrid_cases as cases  # noqa: E402
from pvdse_helpers import figure_audit as fa, microgrid as mg, plots  # noqa: E402
from pvdse_helpers.plots import ch08_microgrid as figs  # noqa: E402


@pytest.fixture(scope="module")
def run():
    return cases.both_events()


@pytest.fixture(scope="module")
def estimates(run):
    return mg.estimate_units(run, cases.local(), units=["PV1", "PV6"], progress=False)


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_window_title_is_rounded():
    assert figs.window_title("Around the sag", (7.95, 8.2734567)) == "Around the sag (7.95 to 8.27 s)"
    assert figs.window_title("Whole run") == "Whole run"


def test_estimate_axes_carry_units_and_no_offset(run, estimates):
    states = ["Iod", "Vod", "Vdc"]
    # between the events: Vdc moves by less than 1 V around 1500 V, where matplotlib's
    # default would write an offset (next test)
    zoom = (cases.T_FAIL + 0.05, cases.T_FAIL + 0.2456789)
    axes = figs.plot_estimates(run, estimates, ["PV1", "PV6"], states, t_event=cases.T_FAIL,
                             t_range=zoom, title="After the failure")
    fig = axes[0][0].figure
    fig.canvas.draw()
    for unit, row in zip(["PV1", "PV6"], axes):
        assert [ax.get_ylabel() for ax in row] == [f"{unit} Iod [A]", f"{unit} Vod [V]", f"{unit} Vdc [V]"]
        for ax in row:
            # no "+1.5e3" or "1e3" above the axis: the tick labels carry the values
            assert ax.yaxis.get_offset_text().get_text() == ""
    assert all(ax.get_xlabel() == "t [s]" for ax in axes[-1])
    assert fig._suptitle.get_text() == "After the failure (0.35 to 0.55 s)"


def test_default_formatting_would_have_shown_an_offset(run, estimates):
    """The check above can fail: the same Vdc zoom drawn with matplotlib's defaults
    puts an offset above the axis."""
    rec = run.unit("PV6")
    w = (run.t > cases.T_FAIL + 0.05) & (run.t < cases.T_FAIL + 0.2456789)
    _, ax = plt.subplots()
    ax.plot(run.t[w], rec.state("Vdc")[w])
    ax.figure.canvas.draw()
    assert ax.yaxis.get_offset_text().get_text() != ""


def test_bus_voltage_and_nees_axes_are_labelled(run, estimates):
    ax = figs.plot_bus_voltages(run, title="Bus voltages")
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("t [s]", "|V| [V]")
    assert len(ax.get_lines()) == len(run.feeder.buses) + 1          # every bus and the source
    ax = figs.plot_nees(run, estimates, t_event=cases.T_SAG)
    assert ax.get_xlabel() == "t [s]" and ax.get_ylabel() == "NEES, 10 ms mean [1]"
    ax = figs.plot_feeder(run.feeder)
    assert not ax.axison                                  # a diagram: no axes to label
    # the units' names apart, the legend on no bus
    ax.set_title("The microgrid of this chapter (chosen here: the paper's figure is missing)")
    assert fa.layout_problems(ax.figure) == []


def _audited(fig):
    return [(ax.get_title(), p) for ax in fig.axes for p in fa.axes_problems(ax)]


def test_estimate_panels_are_named_in_words_and_legend_is_outside(run, estimates):
    axes = figs.plot_estimates(run, estimates, ["PV1", "PV6"], ["Iod", "Vdc"], t_event=cases.T_FAIL,
                               title="Whole run")
    fig = axes[0][0].figure
    # the quantity in words over each column, the unit's name in each row's y label
    assert axes[0][0].get_title() == "output current,\nd axis"
    assert axes[0][1].get_title() == "DC-link voltage" and axes[1][1].get_title() == ""
    assert axes[1][1].get_ylabel() == "PV6 Vdc [V]"
    assert _audited(fig) == []
    assert len(fig.legends) == 1 and fa.legends_over_axes(fig) == []
    axes = figs.plot_estimates(run, estimates, ["PV1", "PV6"], ["Iod", "Ioq", "Vod", "Vdc"],
                               t_event=cases.T_FAIL, title="Equipment failure: truth and local estimates")
    assert fa.layout_problems(axes[0][0].figure) == []          # four columns: titles apart


def test_nees_bounds_are_named_apart_and_outside_the_data(run, estimates):
    """The 7- and 8-state bounds lie close together: their names are legend entries
    outside the axes (not annotations printed over each other)."""
    ax = figs.plot_nees(run, estimates, t_event=cases.T_SAG, title="NEES of every unit")
    assert len(ax.texts) == 0
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    n_states = sorted({e.x.shape[1] for e in estimates.values()})
    assert [t for t in texts if t.startswith("upper")] == [f"upper 95% bound, {n} states"
                                                          for n in n_states]
    assert _audited(ax.figure) == [] and fa.legends_over_axes(ax.figure) == []
    ax = figs.plot_bus_voltages(run, title="Bus voltages")
    assert _audited(ax.figure) == [] and fa.legends_over_axes(ax.figure) == []


def test_nees_units_one_panel_per_unit_in_the_column(run, estimates):
    fig = figs.plot_nees_units(run, estimates, t_event=cases.T_SAG, title="NEES")
    shown = [a for a in fig.axes if a.get_visible()]
    assert [a.get_title() for a in shown] == [f"{n} (n = {e.x.shape[1]})" for n, e in estimates.items()]
    assert all(a.get_yscale() == "log" for a in shown)
    assert fig.get_size_inches()[0] == pytest.approx(plots.FIGURE_WIDTH)
    assert shown[0].get_ylabel() == "NEES, 10 ms [1]" and shown[-1].get_xlabel() == "t [s]"
    assert _audited(fig) == []
    assert fa.layout_problems(fig) == []                    # the decades' labels apart
    s = mg.nees_summary(run, estimates, cases.T_SAG, t_settle=0.1)
    html = figs.nees_styled(s, "caption").to_html()
    assert "mean NEES before [1]" in html and "above bound" not in html and "True" not in html


def test_stream_and_variant_tables_in_words(run, estimates):
    import pandas as pd

    from pvdse_helpers.streams import STREAM_WORDS, STREAMS

    s = mg.stream_summary(run, {st: estimates for st in STREAMS}, cases.T_SAG, 0.1)
    html = figs.stream_styled(s, "caption").to_html()
    for st in STREAMS:
        assert STREAM_WORDS[st] in html
    assert "pmu_" not in html and "every_step" not in html and "NEES/n" not in html
    v = pd.DataFrame({"NEES/n after, median": [1.0]},
                     index=pd.MultiIndex.from_tuples([("pmu_causal", "identified", "identified \u00d7 1")],
                                                     names=["stream", "model", "Q"]))
    html = figs.variants_styled(v, "caption").to_html()
    assert STREAM_WORDS["pmu_causal"] in html and "pmu_causal" not in html
    assert "mean NEES / n after, median [1]" in html and "NEES/n" not in html
