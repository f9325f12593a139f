"""The benchmark beyond the paper (pvdse_helpers/studies/benchmark.py): scoring, systems,
methods and the sweep, on tiny sizes."""
from dataclasses import replace

import numpy as np
import pandas as pd
import pysindy as ps
import pytest

from pvdse_helpers.studies import benchmark as B
from pvdse_helpers.validation import ParameterError


# ------------------------------------------------------------------------------- scoring
def test_score_of_hand_made_cases():
    truth = np.array([[2.0, 0.0, -1.0], [0.0, 4.0, 0.0]])
    same = B.score(truth, truth)
    assert same == dict(exact=True, success=True, missing=0, spurious=0, max_rel_error=0.0)
    off = B.score([[2.0, 0.0, -1.1], [0.0, 4.0, 0.0]], truth)
    assert off["exact"] and not off["success"] and off["max_rel_error"] == pytest.approx(0.1)
    assert B.score([[2.0, 0.0, -1.04], [0.0, 4.0, 0.0]], truth)["success"]
    lost = B.score([[2.0, 0.0, 0.0], [1e-9, 4.0, 0.0]], truth)
    assert (lost["missing"], lost["spurious"], lost["exact"]) == (1, 1, False)
    assert lost["max_rel_error"] == 1.0


def test_score_refuses_bad_input():
    with pytest.raises(ParameterError, match="same shape"):
        B.score(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ParameterError, match="'coef'"):
        B.score([[np.nan, 1.0]], [[1.0, 1.0]])
    with pytest.raises(ParameterError, match="'tol'"):
        B.score([[1.0]], [[1.0]], tol=2.0)


# ------------------------------------------------------------------------------- systems
@pytest.mark.parametrize("name", list(B.ODE_SYSTEMS))
def test_each_systems_exact_model_fits_its_clean_record(name):
    """Least squares on the exact support of a clean record gives the exact coefficients:
    the terms tables match pysindy's library order and the systems' equations."""
    rec = B.ode_record(name, noise=0.0, length=0.3)
    support = rec.truth != 0
    for j in range(len(rec.states)):
        s = np.flatnonzero(support[j])
        c = np.linalg.lstsq(rec.theta[:, s], rec.xdot[:, j], rcond=None)[0]
        np.testing.assert_allclose(c, rec.truth[j, s], rtol=1e-2)


def test_stlsq_finds_the_exact_support_of_clean_lorenz():
    """pysindy's own example: STLSQ at its default threshold on the clean Lorenz record."""
    rec = B.ode_record("lorenz", noise=0.0, length=0.3)
    out = B.score(B.fit_method("stlsq_0.1", rec), rec.truth)
    assert out["exact"] and out["max_rel_error"] < 0.01


def test_lorenz_is_pysindys_example():
    s = B.ODE_SYSTEMS["lorenz"]
    assert (s.dt, s.t_end, s.x0, s.degree) == (0.002, 10.0, (-8.0, 8.0, 27.0), 2)


def test_noise_is_a_fraction_of_each_states_std_and_interval_subsamples():
    clean = B.ode_record("van_der_pol", noise=0.0, length=0.4)
    coarse = B.ode_record("van_der_pol", noise=0.0, interval=5, length=0.4)
    assert coarse.dt == pytest.approx(5 * clean.dt)
    n_raw = len(clean.xdot) + 10                       # both trim 5 samples at each end
    assert len(coarse.xdot) == len(range(0, n_raw, 5)) - 10
    noisy = B.ode_record("van_der_pol", noise=1.0, length=0.4)
    # with noise of one std the smoothed derivative is far from the clean one
    assert np.std(noisy.xdot - clean.xdot) > 0.1 * np.std(clean.xdot)


def test_pv_record_holds_the_plant_and_subsamples():
    rec = B.pv_record("paper_single_stage", seed=9, noise=0.0, interval=2, length=0.5)
    assert rec.dt == pytest.approx(2e-4)
    assert rec.theta.shape[1] == len(rec.features) and rec.truth.shape == (7, len(rec.features))
    # the plant's own model explains the record's derivatives (noise-free: the residual is
    # the smoothed derivative's error alone) ...
    resid = rec.xdot - rec.theta @ rec.truth.T
    assert np.all(resid.std(axis=0) < 1e-2 * rec.xdot.std(axis=0))
    # ... and least squares on the plant's support gives back its coefficients
    fit = np.zeros_like(rec.truth)
    for j, row in enumerate(rec.truth):
        keep = row != 0
        fit[j, keep] = np.linalg.lstsq(rec.theta[:, keep], rec.xdot[:, j], rcond=None)[0]
    assert B.score(fit, rec.truth)["exact"] and B.score(fit, rec.truth)["max_rel_error"] < 0.01
    # a plant 10 % off in one coefficient does not explain it
    wrong = rec.truth.copy()
    j, i = np.argwhere(wrong != 0)[0]
    wrong[j, i] *= 1.1
    assert (rec.xdot - rec.theta @ wrong.T)[:, j].std() > 1e-2 * rec.xdot[:, j].std()
    # the raw record: its time grid, and its library, which on clean data gives theta's
    # columns (smoothed there) to the smoothing's error, outside the trimmed edges
    np.testing.assert_allclose(np.diff(rec.t), rec.dt)
    assert rec.x_raw.shape == (len(rec.t), 7) and len(rec.u_raw) == len(rec.t)
    trim = (len(rec.t) - len(rec.theta)) // 2
    raw = rec.library(rec.x_raw, rec.u_raw)[trim:len(rec.t) - trim]
    assert np.all(np.abs(raw - rec.theta).max(axis=0) <= 1e-3 * np.abs(rec.theta).max(axis=0))
    out = B.score(B.fit_method("integral_contribution", rec), rec.truth)
    assert out["exact"] and out["max_rel_error"] < 1e-2, out


@pytest.mark.parametrize("name", ["forced_oscillator", "duffing"])
def test_the_integral_method_recovers_a_clean_ode_record(name):
    """The raw states, inputs and library of an ODE record: on clean data the library of
    the raw states is theta's (outside the trimmed edges), and the integral regression
    gives the exact model."""
    rec = B.ode_record(name, noise=0.0, length=0.3)
    raw = rec.library(rec.x_raw, rec.u_raw)[5:-5]
    np.testing.assert_allclose(raw, rec.theta, atol=1e-4 * np.abs(rec.theta).max())
    out = B.score(B.fit_method("integral_contribution", rec), rec.truth)
    assert out["exact"] and out["max_rel_error"] < 1e-3, out


@pytest.mark.parametrize("method", ["integral_contribution", "ensemble_integral", "cv_contribution",
                                    "cv_integral", "cv_either", "multi_contribution", "multi_integral"])
def test_the_raw_record_methods_need_the_raw_record(method):
    with pytest.raises(ParameterError, match="'rec'"):
        B.fit_method(method, _synthetic())


_NEW_CANDIDATES = ["ensemble_integral", "cv_contribution", "cv_integral", "cv_either", "multi_contribution",
                   "multi_integral", "tls_contribution"]


@pytest.mark.parametrize("method", _NEW_CANDIDATES)
def test_each_candidate_recovers_a_clean_linear_system(method):
    """The forced damped oscillator is linear in its states and input: on its clean record
    every candidate keeps exactly its four terms of the degree-2 library."""
    rec = B.record("forced_oscillator", noise=0.0, length=0.3)
    out = B.score(B.fit_method(method, rec, seed=9), rec.truth)
    assert out["exact"] and out["max_rel_error"] < 1e-2, out


def test_other_trajectories_are_other_records_of_the_same_model():
    rec = B.record("forced_oscillator", noise=0.1, length=0.3)
    other = rec.trajectory(1)
    assert other.x_raw.shape == rec.x_raw.shape and not np.allclose(other.x_raw[0], rec.x_raw[0])
    np.testing.assert_array_equal(other.truth, rec.truth)
    np.testing.assert_array_equal(other.x_raw, rec.trajectory(1).x_raw)       # by seed and index
    assert not np.allclose(rec.trajectory(2).x_raw, other.x_raw)
    with pytest.raises(ParameterError, match="'trajectory'"):
        B.ode_record("lorenz", trajectory=-1)
    with pytest.raises(ParameterError, match="'rec'"):
        B.fit_method("multi_contribution", replace(rec, trajectory=None))


@pytest.mark.parametrize("name", ["duffing", "van_der_pol"])
def test_cross_validated_window_smooths_a_noisy_record(name):
    """Noise of a tenth of each state's std: the held-out raw increments choose a
    smoothing window over the raw samples (window 0), whose finite differences are mostly
    noise, for both the derivative's and the integral's rule; the window is one offered."""
    noisy = B.record(name, noise=0.1, length=0.5)
    scores = {}
    for integral in (False, True):
        coef, window, scores[integral] = B.smoothing_cv(noisy, integral=integral)
        assert window in B.CV_WINDOWS and window > 0 and coef.shape == noisy.truth.shape
        assert B.smoothing_cv(noisy, integral=integral, windows=(0,))[2] < scores[integral] <= 1
    assert B.smoothing_cv(noisy, windows=(0,))[1] == 0
    # the better of the two is the combined candidate's, its window signed by the rule
    cache = {}
    coef = B.fit_method("cv_either", noisy, cache=cache)
    win = cache["cv_either window"]
    np.testing.assert_array_equal(coef, B.smoothing_cv(noisy, integral=win >= 0)[0])
    assert (win >= 0) == (scores[True] > scores[False])       # a tie keeps the derivative's


@pytest.mark.parametrize("kw, name", [(dict(windows=(11, 12)), "windows"), (dict(windows=(3,)), "windows"),
                                      (dict(windows=(5001,)), "windows"), (dict(n_splits=1), "n_splits")])
def test_cross_validated_window_refuses_bad_input(kw, name):
    rec = B.record("forced_oscillator", noise=0.0, length=0.3)
    with pytest.raises(ParameterError, match=f"'{name}'"):
        B.smoothing_cv(rec, **kw)


def test_total_least_squares_is_exact_on_exact_data_and_keeps_the_support():
    rec = _synthetic(3)
    exact = rec.theta @ rec.truth.T
    np.testing.assert_allclose(B._tls_refit(rec.theta, exact, rec.truth), rec.truth, rtol=1e-8)
    noisy = B.fit_method("tls_contribution", rec)
    assert ((noisy != 0) == (B.fit_method("contribution", rec) != 0)).all()


@pytest.mark.parametrize("call, name", [
    (lambda: B.ode_record("lorenz", noise=-0.1), "noise"),
    (lambda: B.ode_record("lorenz", interval=0), "interval"),
    (lambda: B.ode_record("rossler"), "name"),
    (lambda: B.pv_record("paper_single_stage", length=20), "length"),
    (lambda: B.run_benchmark(systems=["nope"], progress=False), "system"),
    (lambda: B.run_benchmark(systems=["lorenz"], methods=["lasso"], progress=False), "methods"),
    (lambda: B.summarise(None, axis="time"), "axis"),
])
def test_bad_input_names_the_parameter(call, name):
    with pytest.raises(ParameterError, match=f"'{name}"):
        call()


# ------------------------------------------------------------------------------- methods
def _synthetic(seed=0, n=1500):
    rng = np.random.default_rng(seed)
    theta = rng.standard_normal((n, 8)) * np.array([1, 10, 0.1, 1, 1, 5, 1, 1])
    truth = np.zeros((2, 8))
    truth[0, [0, 2]] = [3.0, 40.0]
    truth[1, [1, 5]] = [-0.5, 2.0]
    xdot = theta @ truth.T + 1e-3 * rng.standard_normal((n, 2))
    return B.RegressionRecord(theta, xdot, truth, tuple(f"f{i}" for i in range(8)), ("a", "b"), 0.01)


def test_cross_validated_threshold_separates_the_support():
    rec = _synthetic()
    thr = B.stlsq_cv_threshold(rec.theta, rec.xdot)
    opt = ps.STLSQ(threshold=thr).fit(rec.theta, rec.xdot)
    assert B.score(opt.coef_, rec.truth)["exact"]


@pytest.mark.parametrize("method", ["ensemble", "ensemble_contribution", "contribution", "frols", "tls_contribution"])
def test_methods_recover_a_synthetic_support(method):
    rec = _synthetic(1)
    out = B.score(B.fit_method(method, rec, seed=3), rec.truth)
    assert out["success"], out


def test_ensemble_is_reproducible_by_seed():
    rec = _synthetic(2, n=400)
    a = B.fit_method("ensemble_contribution", rec, seed=5)
    b = B.fit_method("ensemble_contribution", rec, seed=5)
    np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------------------- the sweep
def test_sweep_rows_summary_and_frontier():
    df = B.run_benchmark(systems=["lorenz"], methods=["stlsq_0.1", "algorithm1"], seeds=[9],
                         noises=(0.0, 3.0), intervals=(1, 2), lengths=(0.3, 1.0), progress=False)
    # conditions: two noise levels, the base noise (0.01), interval 2, length 0.3
    assert len(df) == 5 * 2
    noise = B.summarise(df, "noise")
    clean = noise[(noise.noise == 0.0) & (noise.method == "stlsq_0.1")].iloc[0]
    assert clean.success_rate == 1.0 and clean.records == 1
    loud = noise[(noise.noise == 3.0) & (noise.method == "stlsq_0.1")].iloc[0]
    assert loud.success_rate == 0.0
    inter = B.summarise(df, "interval")
    assert sorted(inter.interval.unique()) == [1, 2]
    fr = B.frontier(df, "noise", family="ode")
    assert list(fr.index) == [0.0, 0.01, 3.0] and fr.loc[0.0, "stlsq_0.1"] == 1.0


def test_frontier_level_and_words():
    assert B.frontier_level([1.0, 1.0, 0.5, 1.0], [0, 0.1, 0.3, 1]) == 0.1
    assert B.frontier_level([1.0, 1.0], [0, 1]) == 1.0
    assert B.frontier_level([0.5, 1.0], [0, 1]) is None
    with pytest.raises(ParameterError, match="'levels'"):
        B.frontier_level([1.0, 1.0], [1, 0])
    h = dict(levels=[1, 5, 10], frontier={"a": None, "b": 10, "c": 5})
    assert B.frontier_words(h, "a", "interval", "pv") == "fails some record already at a sample interval of 0.1 ms"
    assert B.frontier_words(h, "b", "interval", "pv").endswith("1 ms, the sweep's end")
    assert "fails some at 10" in B.frontier_words(h, "c", "interval", "ode")
    clean = dict(levels=[0.0, 0.1, 1.0], frontier={"m": 0.0})
    assert B.frontier_words(clean, "m", "noise", "pv") == (
        "succeeds on every record only without noise and fails some at noise std 0.1 A or V")


def test_summary_table_keeps_the_levels_rising_per_system_in_words():
    rows = [dict(system=s, noise=n, method=m, success_rate=float(i))
            for i, (s, n, m) in enumerate([(s, n, m) for s, levels in (("paper_single_stage", (0.0, 1.0)),
                                                                        ("lorenz", (0.0, 0.01, 1.0)))
                                           for n in levels for m in ("contribution", "stlsq_cv")])]
    t = B.summary_table(pd.DataFrame(rows), "noise", "success_rate")
    assert list(t.index) == [("paper single stage", 0.0), ("paper single stage", 1.0), (B.ODE_SYSTEMS["lorenz"].title, 0.0),
                             (B.ODE_SYSTEMS["lorenz"].title, 0.01), (B.ODE_SYSTEMS["lorenz"].title, 1.0)]
    assert list(t.columns) == [B.BENCHMARK_METHOD_WORDS["contribution"], B.BENCHMARK_METHOD_WORDS["stlsq_cv"]]
    assert t.iloc[3, 1] == 7.0


def test_headline_picks_the_best_peer_and_its_frontier():
    df = B.run_benchmark(systems=["lorenz"], methods=["contribution", "stlsq_0.1", "sr3"], seeds=[9],
                         noises=(0.0, 3.0), intervals=(1,), lengths=(1.0,), progress=False)
    h = B.headline(df, "ode", "noise")
    assert h["levels"] == [0.0, 0.01, 3.0] and h["records"] == [1, 1, 1] and h["systems"] == 1
    rates = {m: [float(df[(df.method == m) & (df.noise == lv)].success.mean()) for lv in h["levels"]]
             for m in ("stlsq_0.1", "sr3")}
    best = max(("stlsq_0.1", "sr3"), key=lambda m: np.mean(rates[m]))
    assert h["best_peer"] == best and h["rates"]["sr3"] == rates["sr3"]
    assert h["frontier"]["stlsq_0.1"] == B.frontier_level(rates["stlsq_0.1"], h["levels"])


def test_holds_everywhere_needs_every_level_of_every_axis():
    ok = dict(rates={"contribution": [1.0, 1.0], "sr3": [1.0, 1.0]})
    bad = dict(rates={"contribution": [1.0, 0.9], "sr3": [1.0, 1.0]})
    assert B.holds_everywhere({"noise": {"pv": ok}, "interval": {"ode": ok}}) == \
        f"{B.BENCHMARK_METHOD_WORDS['contribution']} and {B.BENCHMARK_METHOD_WORDS['sr3']}"
    assert B.holds_everywhere({"noise": {"pv": ok}, "interval": {"ode": bad}}) == B.BENCHMARK_METHOD_WORDS["sr3"]
    assert B.holds_everywhere({"noise": {"pv": bad, "ode": dict(rates={"contribution": [1.0], "sr3": [0.0]})}}) \
        == "none"


def test_flag_summary_sorts_records_by_the_heldout_check():
    import pandas as pd

    rows = [dict(family="pv", noise=0.1, method="contribution", success=True, flagged=0),
            dict(family="pv", noise=0.1, method="contribution", success=True, flagged=2),
            dict(family="pv", noise=0.1, method="contribution", success=False, flagged=1),
            dict(family="pv", noise=1.0, method="contribution", success=False, flagged=0),
            dict(family="pv", noise=1.0, method="sr3", success=False, flagged=-1)]
    flags = B.flag_summary(pd.DataFrame(rows))
    assert flags.loc[("pv", 0.1)].tolist() == [3, 2, 1, 1, 1]
    assert flags.loc[("pv", 1.0)].tolist() == [1, 0, 0, 1, 0]
    facts = B.flag_facts(flags)
    assert (facts["n_exact"], facts["n_exact_flagged"], facts["n_wrong"], facts["n_wrong_flagged"]) == (2, 1, 2, 1)
    assert facts["fit_share_pct"] == pytest.approx(70) and facts["heldout_margin_pct"] == pytest.approx(1)
    with pytest.raises(ParameterError, match="'df'"):
        B.flag_summary(pd.DataFrame(rows[-1:]))


@pytest.fixture(scope="module")
def lean_records():
    return {"lorenz": B.record("lorenz", noise=0.1, interval=2, length=0.5),
            "paper_two_stage": B.record("paper_two_stage", noise=1.0, interval=2, length=0.5)}


@pytest.mark.parametrize("system", ["lorenz", "paper_two_stage"])
@pytest.mark.parametrize("method", ["stlsq_cv", "ssr", "frols", "ensemble", "sr3", "algorithm1"])
def test_lean_checks_give_the_same_coefficients_to_the_bit(method, system, lean_records):
    """scikit-learn without its checks and pysindy's optimizers on the lean ridge
    regression (pvdse_helpers.identify.lean): every coefficient as before."""
    rec = lean_records[system]
    plain = B.fit_method(method, rec, seed=9, cache={})
    with B.lean_checks():
        lean = B.fit_method(method, rec, seed=9, cache={})
    assert np.array_equal(plain, lean)
    assert np.count_nonzero(plain) > 0


def test_a_record_with_nan_is_refused_before_its_fits(monkeypatch):
    good = B.record("lorenz", noise=0.0, interval=10, length=0.25)
    theta = good.theta.copy()
    theta[3, 1] = np.nan
    monkeypatch.setattr(B, "record", lambda *a, **k: replace(good, theta=theta))
    with pytest.raises(ParameterError, match="'lorenz'.*theta has NaN"):
        B.run_benchmark(systems=["lorenz"], methods=["stlsq_0.1"], seeds=[9], noises=[0.0],
                        intervals=[1], lengths=[1.0], progress=False)
