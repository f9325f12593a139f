"""The figure audit finds missing labels, units and identifier titles, as figures render."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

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
