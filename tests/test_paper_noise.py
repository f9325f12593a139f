"""Chapter 06's claim rules (:mod:`pvdse_helpers.paper.noise`) on hand-made sweeps: the
headline variant's rows, the growth rule at its edges, the other streams and the other
error definitions as alternatives, the bound's nearest stream, and the records' notes
and quantities in full. The bound is the ledger's (``noise.max_error``); the errors are
set as multiples of it."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers import metrics
from pvdse_helpers.metrics import error_label
from pvdse_helpers.paper import Recorder, load_ledger
from pvdse_helpers.paper import noise as rules
from pvdse_helpers.studies import ERROR_USED, StudySweep
from pvdse_helpers.studies.noise import variant_words

B = {c["id"]: c for c in load_ledger()}["noise.max_error"]["paper_value"]
NAMES = list(metrics.NORMALISED_ERRORS)
OTHERS = [nm for nm in NAMES if nm != ERROR_USED]
#: each other definition's errors: twice the used one's, but falling with sigma for the
#: last definition (its own verdict of growth differs)
FACTOR = {nm: 1.0 if nm == ERROR_USED else 2.0 for nm in NAMES}


def _rows(by_sigma, stream=None, r_model=None, falls=OTHERS[-1]):
    """``{sigma: [error per seed]}`` of the used definition, in multiples of the bound."""
    rows = []
    sigmas = sorted(by_sigma)
    for s, vals in by_sigma.items():
        for seed, v in enumerate(vals):
            row = dict(system="single_stage", sigma=s, seed=seed,
                       **{nm: v * B * FACTOR[nm] for nm in NAMES})
            row[falls] = (len(sigmas) - sigmas.index(s)) * B
            if stream is not None:
                row.update(stream=stream, R_model=r_model, variant=variant_words(stream, r_model))
            rows.append(row)
    return rows


def _records(runs, sigmas=(0.1, 1.0), **kw):
    out = rules.record_noise_claims(Recorder("06_noise_sweep"), StudySweep(pd.DataFrame(runs)), list(sigmas), **kw)
    return {r["id"]: r for r in out}


def _g(x):
    return f"{x:.3g}"


# ------------------------------------------------------------------ helpers
def test_headline_runs_of_a_one_stream_sweep_are_the_sweep():
    runs = pd.DataFrame(_rows({0.1: [0.5]}))
    assert rules.headline_runs(runs) is runs


def test_headline_runs_need_both_the_stream_and_the_R_model():
    runs = pd.DataFrame(_rows({0.1: [0.5]}, "pmu_interpolated", "sensor")
                        + _rows({0.1: [0.6]}, "pmu_interpolated", "sensor+stream")
                        + _rows({0.1: [0.7]}, "every_step", "sensor"))
    assert rules.headline_runs(runs)[ERROR_USED].tolist() == [0.5 * B]
    assert rules.headline_runs(runs, ("every_step", "sensor"))[ERROR_USED].tolist() == [pytest.approx(0.7 * B)]
    with pytest.raises(ValueError, match=r"^the sweep has no runs of the stream 'pmu_hold' with R model "
                                         r"'sensor'$"):
        rules.headline_runs(runs, ("pmu_hold", "sensor"))
    with pytest.raises(ValueError, match="R model 'sensor\\+stream'"):
        rules.headline_runs(runs, ("every_step", "sensor+stream"))


@pytest.mark.parametrize("means,grows", [
    ([1, 2, 3], True), ([1, 2, 2], False), ([2, 1, 3], False), ([5], True),
])
def test_grows_strictly_from_each_sigma_to_the_next(means, grows):
    assert rules._grows(means) is grows
    assert rules._grows(pd.Series(means, dtype=int)) is grows
    # counts of an unsigned type compare by value (their differences do not wrap around)
    assert rules._grows(np.array(means, dtype=np.uint8)) is grows


def test_by_variant_in_the_sweeps_order():
    runs = pd.DataFrame(_rows({0.1: [0.5, 0.7], 1.0: [1.0, 2.0]}, "pmu_hold", "sensor")
                        + _rows({0.1: [0.1], 1.0: [0.2]}, "every_step", "sensor"))
    by = rules._by_variant(runs, ERROR_USED)
    assert list(by) == ["PMU, last sample held; R of the sensor", "every step; R of the sensor"]
    assert by["PMU, last sample held; R of the sensor"].tolist() == pytest.approx([0.6 * B, 1.5 * B])
    assert rules._by_variant(runs.drop(columns="variant"), ERROR_USED) == {}


# ------------------------------------------------------------ the records
def _other_text(values):
    """The other definitions' means per sigma, as the note writes them."""
    return "; ".join(f"{error_label(nm)}: " + ", ".join(_g(v) for v in values[nm]) for nm in OTHERS)


def test_records_of_a_one_stream_sweep_in_full():
    # means per sigma 0.6 B, 0.8 B and 1.1 B (seed 1 stays from 0.1 to 0.3)
    out = _records(_rows({0.1: [0.5, 0.7], 0.3: [0.9, 0.7], 1.0: [1.0, 1.2]}), sigmas=(0.1, 0.3, 1.0))
    assert out["noise.sigma_set"]["value"] == [0.1, 0.3, 1.0] and out["noise.sigma_set"]["status"] == "differs"
    g = out["noise.error_grows"]
    assert g["value"] is True and g["status"] == "reproduced" and g["samples"] == [True, False]
    values = {nm: [2 * 0.6 * B, 2 * 0.8 * B, 2 * 1.1 * B] for nm in OTHERS[:-1]}
    values[OTHERS[-1]] = [3 * B, 2 * B, B]
    assert g["note"] == (f"mean ‖e‖/‖x‖ averaged over 2 seeds, per σ: 0.1: {_g(0.6 * B)}, 0.3: {_g(0.8 * B)}, "
                         f"1: {_g(1.1 * B)}; it grows on 1 of 2 seeds (other definitions: {_other_text(values)})")
    assert g["alternatives"] == {**{error_label(nm): {"value": True, "status": "reproduced"} for nm in OTHERS[:-1]},
                                 error_label(OTHERS[-1]): {"value": False, "status": "differs"}}
    assert g["quantity"] == (f"Monte-Carlo mean of mean ‖e‖/‖x‖ per σ: 0.1: {_g(0.6 * B)}, 0.3: {_g(0.8 * B)}, "
                             f"1: {_g(1.1 * B)}")
    mx = out["noise.max_error"]
    assert mx["value"] == pytest.approx(1.1 * B) and mx["status"] == "differs"
    assert mx["samples"] == pytest.approx([1.0 * B, 1.2 * B])
    std = np.std([1.0 * B, 1.2 * B], ddof=1)
    assert mx["note"].startswith(
        f"largest Monte-Carlo mean of mean ‖e‖/‖x‖ over σ (σ = 1, 2 seeds, standard deviation over the seeds "
        f"{std:.2g}, standard error of the mean {std / np.sqrt(2):.2g}); other definitions: "
        + ", ".join(f"{error_label(nm)} {_g(2.2 * B)}" for nm in OTHERS[:-1])
        + f", {error_label(OTHERS[-1])} {_g(3 * B)}")
    assert mx["alternatives"] == {**{error_label(nm): {"value": pytest.approx(2.2 * B), "status": "differs"}
                                     for nm in OTHERS[:-1]},
                                  error_label(OTHERS[-1]): {"value": pytest.approx(3 * B), "status": "differs"}}
    assert mx["quantity"] == f"largest Monte-Carlo mean of mean ‖e‖/‖x‖ over σ: {_g(1.1 * B)} at σ = 1"


def test_the_largest_error_need_not_be_at_the_largest_sigma():
    mx = _records(_rows({0.1: [0.5], 0.3: [0.9], 1.0: [0.7]}), sigmas=(0.1, 0.3, 1.0))["noise.max_error"]
    assert mx["value"] == pytest.approx(0.9 * B) and mx["status"] == "reproduced"
    assert mx["samples"] == [pytest.approx(0.9 * B)]
    assert mx["quantity"].endswith(f": {_g(0.9 * B)} at σ = 0.3")
    assert mx["note"].startswith("largest Monte-Carlo mean of mean ‖e‖/‖x‖ over σ (σ = 0.3, 1 seeds, ")


PAPER = ("pmu_interpolated", "sensor")
HEAD = _rows({0.1: [0.5, 0.7], 1.0: [0.9, 1.3]}, *PAPER)


def test_every_stream_an_alternative_of_the_papers_set_up():
    """The verdicts on the paper's set-up; each other (stream, R model) judged alike and
    named: the bound met by one, the nearest by the ratio's logarithm (half the bound is
    nearer than three times it)."""
    every = _rows({0.1: [0.2, 0.2], 1.0: [0.5, 0.5]}, "every_step", "sensor")
    hold = _rows({0.1: [3.0, 3.0], 1.0: [2.5, 2.5]}, "pmu_hold", "sensor")
    causal = _rows({0.1: [0.9, 0.9], 1.0: [3.0, 3.0]}, "pmu_causal", "sensor")
    out = _records(every + HEAD + hold + causal)
    g = out["noise.error_grows"]
    assert g["value"] is True and g["samples"] == [True, True]
    assert {k: v["value"] for k, v in g["alternatives"].items()} == {
        "every step; R of the sensor": True, "PMU, last sample held; R of the sensor": False,
        "PMU, update at PMU instants; R of the sensor": True,
        **{error_label(nm): True for nm in OTHERS[:-1]}, error_label(OTHERS[-1]): False}
    where = " on the paper's set-up (PMU, interpolated (non-causal); R of the sensor)"
    assert g["note"].startswith(f"mean ‖e‖/‖x‖ averaged over 2 seeds{where}, per σ: 0.1: {_g(0.6 * B)}, "
                                f"1: {_g(1.1 * B)}; it grows on 2 of 2 seeds; the other streams: "
                                f"every step; R of the sensor: grows ({_g(0.2 * B)}, {_g(0.5 * B)}); "
                                f"PMU, last sample held; R of the sensor: does not grow ({_g(3 * B)}, {_g(2.5 * B)}); "
                                f"PMU, update at PMU instants; R of the sensor: grows ({_g(0.9 * B)}, {_g(3 * B)}) "
                                "(other definitions: ")
    assert g["quantity"].startswith(f"Monte-Carlo mean of mean ‖e‖/‖x‖ per σ{where}: 0.1: ")
    mx = out["noise.max_error"]
    assert {k: v["value"] for k, v in mx["alternatives"].items() if ";" in k} == {
        "every step; R of the sensor": pytest.approx(0.5 * B), "PMU, last sample held; R of the sensor":
        pytest.approx(3 * B), "PMU, update at PMU instants; R of the sensor": pytest.approx(3 * B)}
    assert "; flips under every step; R of the sensor" in mx["robustness"]
    assert (f"standard error of the mean {np.std([0.9, 1.3], ddof=1) * B / np.sqrt(2):.2g}); the paper's bound "
            f"is met by every step; R of the sensor ({_g(0.5 * B)}); the stream nearest to it is every step; R of "
            f"the sensor ({_g(0.5 * B)}, 0.50 times the bound, against 1.10 times on the paper's set-up); the "
            f"others: PMU, last sample held; R of the sensor {_g(3 * B)}, PMU, update at PMU instants; R of the "
            f"sensor {_g(3 * B)}; other definitions: ") in mx["note"]
    assert mx["note"].startswith(f"largest Monte-Carlo mean of mean ‖e‖/‖x‖ over σ{where} (σ = 1, 2 seeds, ")
    assert mx["quantity"] == f"largest Monte-Carlo mean of mean ‖e‖/‖x‖ over σ{where}: {_g(1.1 * B)} at σ = 1"


def test_the_bound_met_by_no_other_stream_and_exactly_by_one():
    above = _rows({0.1: [1.0], 1.0: [1.5]}, "pmu_hold", "sensor")
    far = _rows({0.1: [1.0], 1.0: [4.0]}, "pmu_causal", "sensor")
    mx = _records(HEAD + far + above)["noise.max_error"]
    assert ("; the paper's bound is met by no other stream; the stream nearest to it is PMU, last sample "
            f"held; R of the sensor ({_g(1.5 * B)}, 1.50 times the bound, against 1.10 times on the paper's "
            f"set-up); the others: PMU, update at PMU instants; R of the sensor {_g(4 * B)}; ") in mx["note"]
    at = _rows({0.1: [0.5], 1.0: [1.0]}, "every_step", "sensor")
    below = _rows({0.1: [0.1], 1.0: [0.2]}, "pmu_hold", "sensor")
    mx = _records(HEAD + at + far + below)["noise.max_error"]
    assert (f"; the paper's bound is met by every step; R of the sensor ({_g(B)}), PMU, last sample held; R of "
            f"the sensor ({_g(0.2 * B)}); the stream nearest to it is every step; R of the sensor") in mx["note"]


def test_another_error_and_another_headline_variant():
    """The rules read the error they are given and judge the variant they are given; the
    paper's then is one of the alternatives."""
    hold = _rows({0.1: [3.0, 2.0], 1.0: [2.0, 2.0]}, "pmu_hold", "sensor")
    other = OTHERS[0]
    out = _records(HEAD + hold, error=other, variant=("pmu_hold", "sensor"))
    g = out["noise.error_grows"]
    assert g["value"] is False and g["samples"] == [False, False]
    assert {k: v["value"] for k, v in g["alternatives"].items()} == {
        "PMU, interpolated (non-causal); R of the sensor": True,
        **{error_label(nm): False for nm in NAMES if nm != other}}
    assert g["note"].startswith(f"{error_label(other)} averaged over 2 seeds on the paper's set-up (PMU, last "
                                f"sample held; R of the sensor), per σ: 0.1: {_g(5 * B)}, 1: {_g(4 * B)}; it grows "
                                f"on 0 of 2 seeds; the other streams: PMU, interpolated (non-causal); R of the "
                                f"sensor: grows ({_g(1.2 * B)}, {_g(2.2 * B)}) (other definitions: "
                                f"{error_label(ERROR_USED)}: {_g(2.5 * B)}, {_g(2 * B)}; ")
    mx = out["noise.max_error"]
    assert mx["value"] == pytest.approx(5 * B) and mx["samples"] == pytest.approx([6 * B, 4 * B])
    std = np.std([6 * B, 4 * B], ddof=1)
    assert (f"(σ = 0.1, 2 seeds, standard deviation over the seeds {std:.2g}, standard error of the mean "
            f"{std / np.sqrt(2):.2g})") in mx["note"]
    # (the ledger's finding follows in brackets: the value exceeds the bound)
    assert (f"; other definitions: {error_label(ERROR_USED)} {_g(2.5 * B)}, "
            + ", ".join(f"{error_label(nm)} {_g(5 * B)}" for nm in OTHERS[1:-1])
            + f", {error_label(OTHERS[-1])} {_g(2 * B)} (") in mx["note"]
    # the one other stream is the nearest: no others to list
    assert ("the stream nearest to it is PMU, interpolated (non-causal); R of the sensor "
            f"({_g(2.2 * B)}, 2.20 times the bound, against 5.00 times on the paper's set-up); other "
            "definitions: ") in mx["note"]
