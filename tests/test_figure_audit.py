"""The figure audit finds missing labels, units and identifier titles, as figures render."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pvdse_helpers import figure_audit as fa  # noqa: E402


def test_axes_problems():
    fig, (a, b, c) = plt.subplots(1, 3)
    a.set(xlabel="time [s]", ylabel="Vdc [V]", title="DC-link voltage")
    b.set(xlabel="time", title="single_stage")
    c.axis("off")
    assert fa.axes_problems(a) == []
    probs = fa.axes_problems(b)
    assert "y label" in probs and any("x unit" in p for p in probs) and any("title" in p for p in probs)
    assert fa.axes_problems(c) == []
    plt.close(fig)


def test_install_records_every_rendered_figure(tmp_path):
    assert fa.install(tmp_path, notebook="nb")
    assert fa.install(tmp_path, notebook="nb")          # twice wraps once
    fig, ax = plt.subplots()
    ax.plot([0, 1])
    ax.set(xlabel="time [s]")
    fig.savefig(tmp_path / "f.png")
    plt.close(fig)
    recs = fa.read(tmp_path)
    assert len(recs) == 1 and recs[0]["notebook"] == "nb" and recs[0]["problems"] == ["y label"]
    assert recs[0]["width_in"] == recs[0]["figure_width_in"]        # savefig: figsize
    # the inline display's call (bbox_inches="tight"): the image's width, and the layout
    from IPython.core.pylabtools import print_figure

    fig, (a, b) = plt.subplots(1, 2, figsize=(4, 2))
    for ax in (a, b):
        ax.set(xlabel="t [s]", ylabel="x [1]", title="a rather long panel title")
    fig.suptitle("a suptitle much wider than the figure itself, as the inline display writes")
    print_figure(fig, "png")
    plt.close(fig)
    rec = fa.read(tmp_path)[1]
    assert rec["width_in"] > rec["figure_width_in"] == 4.0
    assert any("title" in p and "overlaps" in p for p in rec["problems"])


def test_the_audit_of_a_written_figure_keeps_its_layout_and_finds_what_a_fresh_one_does(tmp_path):
    """The audit of a written image (install's, after the image is written) keeps the
    places the layout engine gave (not laying the figure out again): its records are those of an audit that lays
    the figure out itself, the engine is the figure's again afterwards, and a later
    drawing still lays the figure out (a suptitle added then moves the panels down)."""
    fig, axes = plt.subplots(2, 2, figsize=(5, 4), layout="constrained")
    for k, ax in enumerate(axes.flat):
        ax.plot(np.arange(10.0), np.arange(10.0) ** k)
        ax.set(xlabel="t [s]", ylabel="x [1]" if k else "", title=f"panel {k} with a long title")
    fig.legend(["a", "b"], loc="outside lower center", ncol=2)
    engine = fig.get_layout_engine()
    fresh = fa.audit_figure(fig, "tight")
    fig.savefig(tmp_path / "f.png", bbox_inches="tight")
    written = fa.audit_figure(fig, "tight", laid_out=True)      # as install's wrapper does
    assert [r["problems"] for r in written] == [r["problems"] for r in fresh]
    assert written[0]["problems"] and "y label" in written[0]["problems"]
    assert written[0]["width_in"] == pytest.approx(fresh[0]["width_in"], rel=1e-3)
    assert fig.get_layout_engine() is engine
    top = axes[0, 0].get_position().y1
    fig.suptitle("a suptitle added after the first image")
    fig.savefig(tmp_path / "g.png")
    assert axes[0, 0].get_position().y1 < top
    plt.close(fig)


def test_describe_and_alt_text_metadata():
    from matplotlib_inline import backend_inline

    fig, (a, b) = plt.subplots(1, 2)
    fig.suptitle("Bus voltages")
    a.set(xlabel="time [s]", ylabel="Vod [V]", title="PV1")
    b.axis("off")
    assert fa.describe(fig) == "Bus voltages. panel 'PV1': Vod [V] against time [s]"
    assert fa.install_alt_text() and fa.install_alt_text()
    meta = backend_inline._fetch_figure_metadata(fig)
    assert meta["image/png"]["alt"] == fa.describe(fig)
    plt.close(fig)


def test_page_notebook_turns_alt_text_and_injected_cells_into_page_metadata():
    from pvdse_helpers.build import page_notebook

    img = {"output_type": "display_data", "data": {"image/png": "iVBOR", "text/plain": "<Figure>"},
           "metadata": {"image/png": {"alt": "DC-link voltage. panel: Vdc [V] against time [s]"}}}
    nb = {"cells": [{"cell_type": "code", "metadata": {"tags": ["injected-parameters"]},
                     "source": "fast = True", "outputs": []},
                    {"cell_type": "code", "metadata": {}, "source": "plot()", "outputs": [img]}],
          "metadata": {}}
    page, _ = page_notebook(nb, fast_note=False)
    assert "remove-cell" in page["cells"][0]["metadata"]["tags"]
    assert page["cells"][1]["metadata"]["mystnb"]["image"]["alt"].startswith("DC-link voltage")
    assert "mystnb" not in nb["cells"][1]["metadata"]          # the executed copy is untouched


def test_a_shared_axis_is_read_from_its_labelled_sibling_only_without_tick_labels():
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True)
    for ax in (top, bottom):
        ax.set_ylabel("Vdc [V]")
    bottom.set_xlabel("time [s]")
    assert fa.axes_problems(top) == []              # its ticks hidden, read below
    top.xaxis.set_tick_params(labelbottom=True)      # its own tick labels: needs a label
    assert fa.axes_problems(top) == ["x label"]
    bottom.set_xlabel("time")                        # the sibling has no unit either
    top.xaxis.set_tick_params(labelbottom=False)
    assert fa.axes_problems(top) == ["x label"]
    plt.close(fig)


def test_legends_over_axes_finds_a_legend_on_the_data():
    fig, ax = plt.subplots(layout="constrained")
    ax.plot([0, 1], [0, 1], label="truth")
    ax.legend(loc="center")
    assert fa.legends_over_axes(fig) == [("truth", "")]
    ax.get_legend().remove()
    fig.legend(loc="outside right upper")
    assert fa.legends_over_axes(fig) == []
    plt.close(fig)


def test_overlapping_tick_labels_are_found():
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.set_xticks(np.linspace(0, 1, 30), [f"{v:.3f}" for v in np.linspace(0, 1, 30)])
    assert fa.overlapping_tick_labels(ax, "x")
    ax.set_xticks([0, 0.5, 1], ["0", "0.5", "1"])
    assert fa.overlapping_tick_labels(ax, "x") == []
    plt.close(fig)


def test_a_colorbar_needs_only_its_long_axis_labelled():
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots()
    im = ax.imshow(np.eye(3))
    ax.set(xlabel="R factor [1]", ylabel="Q factor [1]")
    bar = fig.colorbar(im, ax=ax)
    assert fa.axes_problems(bar.ax) == ["y label"]
    bar.set_label("log10 of the ratio")
    assert fa.axes_problems(bar.ax) == ["y unit in [brackets] ('log10 of the ratio')"]
    bar.set_label("log10 of the ratio [1]")
    assert fa.axes_problems(bar.ax) == []
    horizontal = fig.colorbar(im, ax=ax, orientation="horizontal", label="level [1]")
    assert fa.axes_problems(horizontal.ax) == []
    plt.close(fig)


def test_text_height_in_the_column_from_width_and_font():
    """A figure wider than the 688 px column is shrunk: its 9 pt text (12.5 px at the inline
    backend's 100 dpi) is 7.2 px high on a 12 in figure, 12.3 px on a 7 in one."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pvdse_helpers.figure_audit import audit_figure, displayed_text_px, smallest_font_pt

    assert displayed_text_px(12.0, 9.0) == pytest.approx(9 * 100 / 72 * 688 / 1200)
    assert displayed_text_px(7.0, 9.0) == pytest.approx(9 * 100 / 72 * 688 / 700)
    assert displayed_text_px(5.0, 9.0) == pytest.approx(12.5)       # narrower: drawn size
    fig, ax = plt.subplots(figsize=(6.0, 3.0))
    ax.set_xlabel("t [s]", fontsize=11)
    ax.set_title("a title", fontsize=12)
    ax.tick_params(labelsize=7.5)
    ax.plot([0, 1], [0, 1])
    assert smallest_font_pt(fig) == 7.5
    rec = audit_figure(fig)[0]
    assert rec["width_in"] == 6.0 and rec["min_font_pt"] == 7.5
    ax.tick_params(labelsize=0.0, labelbottom=False, labelleft=False)
    assert smallest_font_pt(fig) == 11.0                              # hidden labels do not count
    plt.close(fig)


def test_overlapping_texts_finds_titles_over_each_other_and_over_a_legend():
    """Two long panel titles run into each other and into a figure legend at the right;
    short titles and the legend below the panels read."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(5, 3), layout="constrained")
    for ax in (a, b):
        ax.plot([0, 1], [0, 1], label="data-driven UKF")
        ax.set(xlabel="t [s]", ylabel="e [1]")
    a.set_title("single-stage system: the data-driven over the physics error")
    b.set_title("two-stage system: the data-driven over the physics error")
    pairs = fa.overlapping_texts(fig)
    assert any("title" in x and "title" in y for x, y in pairs)
    assert any("title" in p and "overlaps" in p for p in fa.layout_problems(fig))
    a.set_title("single-stage")
    b.set_title("two-stage")
    fig.legend(loc="outside lower center")
    assert fa.overlapping_texts(fig) == [] and fa.layout_problems(fig) == []
    plt.close(fig)


def test_overlapping_texts_finds_a_suptitle_on_a_legend_and_tick_labels_on_a_label():
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1], label="truth")
    ax.set(xlabel="t [s]", ylabel="Vdc [V]")
    fig.suptitle("a title", y=0.5)                    # across the data and the ticks
    ax.legend(loc="center")
    assert any("suptitle" in x and "legend" in y or "legend" in x and "suptitle" in y
               for x, y in fa.overlapping_texts(fig))
    fig.suptitle("a title", y=0.99)
    ax.get_legend().remove()
    ax.text(0.5, -0.03, "a note", transform=ax.get_xaxis_transform(), ha="center", va="top")
    assert any("tick label" in x + y and "a note" in x + y for x, y in fa.overlapping_texts(fig))
    ax.texts[0].remove()
    assert fa.overlapping_texts(fig) == []
    plt.close(fig)


def test_crowded_tick_labels_need_a_quarter_em_between_them():
    """Eight decades' 9 pt labels on a panel about 140 px high do not overlap but run
    together; three of them read."""
    fig, ax = plt.subplots(figsize=(4, 1.9), dpi=100, layout="constrained")
    ax.semilogy([0, 1], [1, 1e7])
    ax.set(xlabel="t [s]", ylabel="NEES [1]")
    ax.set_yticks([10.0 ** k for k in range(8)])
    assert len(fa.crowded_tick_labels(ax, "y")) >= 3
    assert fa.overlapping_tick_labels(ax, "y") == []   # apart, but too close to read
    assert any("y tick labels closer" in p for p in fa.layout_problems(fig))
    ax.set_yticks([1.0, 1e3, 1e6])
    assert fa.crowded_tick_labels(ax, "y") == [] and fa.layout_problems(fig) == []
    plt.close(fig)


def test_legends_on_data_where_another_place_is_free_or_on_a_marker():
    t = np.linspace(0, 1, 50)
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot(t, t, label="truth")
    ax.set(xlabel="t [s]", ylabel="x [1]")
    ax.legend(loc="center")                                # on the diagonal
    found = fa.legends_on_data(fig)
    assert len(found) == 1 and found[0][0] == "truth" and found[0][2] > found[0][3]
    assert found[0][4] == 0                                # a line, no marker under it
    assert any("covers" in p for p in fa.layout_problems(fig))
    ax.legend(loc="lower right")                           # below the line: nothing covered
    assert fa.legends_on_data(fig) == [] and fa.layout_problems(fig) == []
    ax.legend(loc="best")
    assert fa.legends_on_data(fig) == []
    # a pole under the legend: hidden, though "best" would have chosen the same place
    fig2, ax2 = plt.subplots(figsize=(4, 3))
    ax2.plot([-400, -250, -20, -20], [300, 760, 40, -40], "o", label="closed loop")
    ax2.plot([-70, -70, -140], [920, -920, 370], "x", label="open loop")
    ax2.set(xlabel="Re [1/s]", ylabel="Im [rad/s]")
    ax2.legend(loc="upper left")
    hidden = [h for *_, h in fa.legends_on_data(fig2)]
    assert hidden and hidden[0] >= 1
    assert any("hides" in p for p in fa.layout_problems(fig2))
    ax2.get_legend().remove()
    fig2.legend(loc="lower center", ncol=2)
    assert fa.legends_on_data(fig2) == []
    plt.close(fig)
    plt.close(fig2)


def test_shown_width_is_the_tight_image_and_shrinks_its_text():
    """A 7 in figure whose suptitle sticks out is written, with the inline display's
    ``bbox_inches="tight"``, about 10 in wide; the 688 px column shows it at about 0.70
    of that, its 8.5 pt tick labels 8.3 px high (digits about 6 px), which fails the
    audit's height check, while the figure's own width (11.6 px) would have passed it."""
    fig, ax = plt.subplots(figsize=(7.0, 3.0), layout="constrained")
    ax.plot([0, 1], [0, 1])
    ax.set(xlabel="t [s]", ylabel="x [1]")
    ax.tick_params(labelsize=8.5)
    fig.suptitle("a very long figure title " * 5)
    plain = fa.image_width_in(fig)
    tight = fa.image_width_in(fig, "tight")
    assert plain == 7.0 and 0.65 < fa.COLUMN_PX / (100 * tight) < 0.75
    rec = fa.audit_figure(fig, "tight")[0]
    assert rec["width_in"] == pytest.approx(tight) and rec["figure_width_in"] == 7.0
    shown = fa.displayed_text_px(rec["width_in"], rec["min_font_pt"])
    assert shown < 8.5 and fa.displayed_text_px(rec["figure_width_in"], 8.5) > fa.MIN_TEXT_PX
    assert shown < fa.MIN_TEXT_PX
    fig.suptitle("a short title")
    assert fa.image_width_in(fig, "tight") < 7.3
    plt.close(fig)


def test_texts_side_by_side_without_a_gap_run_together():
    """Two unit names drawn edge to edge read as one word ("PV1PV2")."""
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.set_axis_off()
    a = ax.text(0.3, 0.5, "PV1", ha="right")
    ax.text(0.3, 0.5, "PV2", ha="left")
    assert fa.overlapping_texts(fig) != []
    a.set_x(0.2)
    assert fa.overlapping_texts(fig) == []
    plt.close(fig)
