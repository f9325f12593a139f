"""The health verdict: its false-alarm rate on consistent NIS (white and correlated), the
book's Monte Carlo runs (right models pass, wrong models are flagged), warnings."""
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import signal, stats

from pvdse_helpers.estimate import FilterHealthWarning, UKFSettings, nis_health, run_ukf_batch
from pvdse_helpers.estimate import health as H
from pvdse_helpers.features import FeatureModel
from pvdse_helpers.validation import ParameterError

DT = 1e-4


def _correlated_nis(rng, K, m, rho):
    """NIS of unit-variance AR(1) innovations (correlation rho per step): chi-square with
    m dof at every step, correlated over about (1 + rho) / (1 - rho) steps."""
    e = rng.standard_normal((K, m))
    a = np.sqrt(1 - rho ** 2)
    # nu[0] = e[0], nu[k] = rho nu[k-1] + a e[k]: scipy's recursive filter (its state
    # carries rho nu[k-1]), the same sums as a loop over k, to the bit; the loop took 9 s
    # of this test's 13 s
    rest, _ = signal.lfilter([a], [1.0, -rho], e[1:], axis=0, zi=rho * e[:1])
    nu = np.concatenate([e[:1], rest])
    return np.sum(nu ** 2, axis=1)


@pytest.mark.parametrize("rho", [0.0, 0.8])
def test_false_alarm_rate_on_consistent_nis(rho):
    # 200 consistent records of 1 s (20 windows of 0.05 s): at most 1 % are to be flagged;
    # the binomial 3-sigma margin over 200 records is 0.021
    rng = np.random.default_rng(1)
    records = [_correlated_nis(rng, 10_000, 3, rho) for _ in range(200)]
    # the chi-square band alone (ratio = 1); the default rule flags a subset of its windows
    band = [not nis_health(r, 3, DT, warn=False, ratio=1.0).ok for r in records]
    rate = np.mean(band)
    assert rate <= 0.01 + 0.021, rate
    default = [not nis_health(r, 3, DT, warn=False).ok for r in records]
    assert all(b or not d for b, d in zip(band, default))
    if rho > 0:
        # the test can fail: ignoring the correlation (tau = 1) flags far more often
        naive = np.mean([not nis_health(r, 3, DT, warn=False, tau=1.0, ratio=1.0).ok
                         for r in records[:50]])
        assert naive > 0.2, naive


def test_flagged_span_is_named_in_the_warning():
    rng = np.random.default_rng(2)
    nis = rng.chisquare(3, 20_000)
    nis[8_000:12_000] *= 5                 # 0.8-1.2 s: a filter whose innovations grew fivefold
    with pytest.warns(FilterHealthWarning, match=r"0\.8-1\.2 s"):
        h = nis_health(nis, 3, DT, label="test")
    assert not h.ok and h.flagged == ((0.8, 1.2),)
    with pytest.raises(ParameterError, match="'false_alarm'"):
        nis_health(nis, 3, DT, false_alarm=0.9)


@pytest.mark.parametrize("system", ["single_stage", pytest.param("two_stage", marks=pytest.mark.slow)])
def test_book_monte_carlo_right_models_pass_wrong_models_are_flagged(system):
    """The consistency runs of chapter 04 (seeds 1000-1004, 1 s, Q = 1e-4 in the truth
    and the filter, x0 drawn from P0): the identified and the physics model pass on
    every seed; Xi x 50, -Xi and Xi = 0 are flagged on every seed."""
    from pvdse_helpers import identify as idf
    from pvdse_helpers.simulate import Excitation, Scenario, measure, simulate
    from pvdse_helpers.systems import PVParams, get_system

    P, q = PVParams(), 1e-4
    sysm = get_system(system)
    fit, _ = idf.identify_system(system, idf.estimation_settings(system), seed=0, params=P, dt=DT)
    m = fit.model
    models = {"identified": m, "physics": sysm.true_model(P),
              "Xi x 50": FeatureModel(m.features, 50 * m.xi),
              "-Xi": FeatureModel(m.features, -m.xi), "Xi = 0": FeatureModel(m.features, 0 * m.xi)}
    settings = UKFSettings(dt=DT, R=1e-2, Q=q)
    labels, mlist, ys, x0s, P0s, xts, us = [], [], [], [], [], [], []
    for s in range(5):
        ss = 1000 + s
        tr = simulate(system, t_end=1.0, dt=DT, params=P, excitation=Excitation(seed=ss + 10),
                      scenario=Scenario(()), process_noise=q, seed=ss, progress=False)
        y = measure(tr, names=settings.measured, R=1e-2, seed=ss + 100)
        P0 = np.diag((0.05 * np.abs(tr.x[0])) ** 2 + 1.0)
        x0 = tr.x[0] + np.random.default_rng(2000 + s).multivariate_normal(np.zeros(sysm.n), P0)
        for label, model in models.items():
            labels.append((s, label))
            mlist.append(model)
            ys.append(y), x0s.append(x0), P0s.append(P0), xts.append(tr.x), us.append(tr.u)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FilterHealthWarning)
        res = run_ukf_batch(mlist, tr.t, np.stack(us), np.stack(ys), np.stack(x0s), np.stack(P0s),
                            settings, progress=False)
    verdict = {lab: r.health.ok for lab, r in zip(labels, res)}
    for (s, label), ok in verdict.items():
        assert ok == (label in ("identified", "physics")), (s, label, res[labels.index((s, label))].health.message)
    assert len(caught) == 15 and all("mean NIS left its chi-square band" in str(w.message) for w in caught)


# ---- the rule case by case, on NIS records built by hand (benchmarks/mutation_score.py)


def _direct_tau(v):
    """1 + 2 sum_k rho_k to the first lag with rho_k <= 0, rho_k = sum_i v_i v_(i+k) / sum v_i^2
    of the centred sequence, at least 1: the definition, summed directly."""
    v = np.asarray(v, float)
    v = v[np.isfinite(v)] - np.mean(v[np.isfinite(v)])
    total = 0.0
    for k in range(1, len(v)):
        rho = np.dot(v[:-k], v[k:]) / np.dot(v, v)
        if rho <= 0:
            break
        total += rho
    return max(1.0, 1.0 + 2.0 * total)


def test_integrated_autocorrelation_time_is_its_definition():
    rng = np.random.default_rng(5)
    ar = np.empty(3000)
    ar[0] = 0.0
    for k in range(1, len(ar)):
        ar[k] = 0.9 * ar[k - 1] + rng.standard_normal()
    tau = H.integrated_autocorrelation_time(ar)
    assert tau == pytest.approx(_direct_tau(ar), rel=1e-9)
    assert 10 < tau < 30                                   # (1 + 0.9) / (1 - 0.9) = 19 for AR(1)
    with_gaps = ar.copy()
    with_gaps[::7] = np.nan                                # NaN samples are left out
    assert H.integrated_autocorrelation_time(with_gaps) == pytest.approx(
        _direct_tau(with_gaps), rel=1e-9)
    # a short or a constant record carries no correlation to estimate; an alternating one
    # is anti-correlated: at least one step
    assert H.integrated_autocorrelation_time([1.0, np.nan, 2.0, 5.0]) == 1.0        # 3 finite
    assert H.integrated_autocorrelation_time([1.0, 2.0, 4.0, 3.0]) == pytest.approx(
        _direct_tau([1.0, 2.0, 4.0, 3.0]), rel=1e-9)
    assert H.integrated_autocorrelation_time(np.full(100, 3.0)) == 1.0
    assert H.integrated_autocorrelation_time(np.tile([1.0, -1.0], 50)) == 1.0
    slow = np.repeat(rng.standard_normal(40), 25)          # held for 25 steps
    assert H.integrated_autocorrelation_time(slow) == pytest.approx(_direct_tau(slow), rel=1e-9)


def test_spans_are_the_runs_of_true_from_first_start_to_last_end():
    t0, t1 = np.arange(6) * 1.0, np.arange(6) * 1.0 + 0.5
    assert H._spans(np.array([False, True, True, False, True, True]), t0, t1) == ((1.0, 2.5), (4.0, 5.5))
    assert H._spans(np.array([True, False, False, False, False, True]), t0, t1) == ((0.0, 0.5), (5.0, 5.5))
    assert H._spans(np.zeros(6, bool), t0, t1) == ()
    assert H._spans(np.ones(6, bool), t0, t1) == ((0.0, 5.5),)


def test_span_text_rounds_to_the_millisecond_and_counts_the_rest():
    spans = ((0.12345, 0.23456), (1.0, 1.5), (2.0, 2.25), (3.0, 3.5), (4.0, 4.125), (5.0, 6.0))
    assert H._span_text(spans[:2]) == "0.123-0.235 s, 1-1.5 s"
    assert H._span_text(spans) == ("0.123-0.235 s, 1-1.5 s, 2-2.25 s, 3-3.5 s and 2 more spans "
                                   "(1.125 s)")
    assert H._span_text(spans, most=5) == ("0.123-0.235 s, 1-1.5 s, 2-2.25 s, 3-3.5 s, 4-4.125 s "
                                           "and 1 more spans (1 s)")
    assert H._span_text(spans[:4]) == "0.123-0.235 s, 1-1.5 s, 2-2.25 s, 3-3.5 s"


@pytest.mark.parametrize("kw,message", [
    (dict(window_s=0.0), r"parameter 'window_s' must be in \(0, 10000\]"),
    (dict(window_s=2e4), r"parameter 'window_s' must be in \(0, 10000\]"),
    (dict(false_alarm=0.0), r"parameter 'false_alarm' must be in \(0, 0\.5\]"),
    (dict(false_alarm=0.6), r"parameter 'false_alarm' must be in \(0, 0\.5\]"),
    (dict(max_gap_s=-1.0), r"parameter 'max_gap_s' must be in \[0, inf\)"),
    (dict(dof=0), r"parameter 'dof' must be in \[1, inf\)"),
    (dict(dof=2.5), r"parameter 'dof' must be a whole number"),
    (dict(tau=0.5), r"parameter 'tau' must be in \[1, inf\)"),
    (dict(ratio=0.9), r"parameter 'ratio' must be in \[1, inf\)"),
])
def test_each_setting_is_refused_naming_its_range(kw, message):
    args = {"dof": 3, **kw}
    with pytest.raises(ParameterError, match=message):
        nis_health(np.full(100, 3.0), args.pop("dof"), DT, warn=False, **args)


def test_the_edges_of_each_setting_are_allowed():
    nis = np.full(100, 3.0)
    for kw in (dict(window_s=1e4), dict(false_alarm=0.5), dict(max_gap_s=0.0), dict(tau=1.0),
               dict(ratio=1.0)):
        assert nis_health(nis, 3, DT, warn=False, **kw).ok
    assert nis_health(np.full(100, 1.0), 1, DT, warn=False).ok           # one measurement


def _band(dof, n, tau, a_w):
    n_eff = max(1.0, n / tau)
    return (stats.chi2.ppf(a_w / 2, dof * n_eff) / n_eff,
            stats.chi2.ppf(1 - a_w / 2, dof * n_eff) / n_eff)


def test_a_constant_nis_at_the_dof_passes_with_the_textbook_band():
    """NIS = 3 at every step of 1 s (ten windows of 0.1 s, 1000 steps each): no correlation
    (tau = 1), each window tested at 1 % / 10, its band chi2(3000)/1000 at those levels."""
    h = nis_health(np.full(10_000, 3.0), 3, DT, window_s=0.1, warn=False)
    lo, hi = _band(3, 1000, 1.0, 0.01 / 10)
    assert h.ok and h.flagged == () and h.gaps == () and h.longest_gap_s == 0.0
    assert (h.low, h.high) == pytest.approx((lo, hi), rel=1e-12)
    assert (h.window_s, h.tau, h.false_alarm) == (0.1, 1.0, 0.01)
    assert type(h.window_s) is float and type(h.false_alarm) is float and type(h.tau) is float
    np.testing.assert_array_equal(h.window_mean, np.full(10, 3.0))
    assert h.message == "consistent: every window's mean NIS inside its band"


def test_the_window_count_the_remainder_and_a_window_longer_than_the_record():
    nis = np.full(1050, 3.0)
    h = nis_health(nis, 3, DT, window_s=0.01, warn=False)               # 100 steps a window
    assert len(h.window_mean) == 10                                      # the last one 150
    lo_last = _band(3, 150, 1.0, 0.01 / 10)[0]                           # the widest band: the shortest
    lo_full = _band(3, 100, 1.0, 0.01 / 10)[0]                           # window sets the low end
    assert h.low == pytest.approx(min(lo_last, lo_full), rel=1e-12)
    one = nis_health(nis[:50], 3, DT, window_s=1.0, warn=False)          # one window of the 50
    assert len(one.window_mean) == 1
    assert one.low == pytest.approx(_band(3, 50, 1.0, 0.01)[0], rel=1e-12)
    tiny = nis_health(nis, 3, DT, window_s=1e-6, warn=False)             # at least a step
    assert len(tiny.window_mean) == 1050


def test_a_window_is_the_mean_of_its_finite_values_one_of_them_enough():
    """Dropouts (NaN) leave a window's mean the mean of the values it has; a window with one
    value has a band of one sample's chi-square (the evidence at least one sample)."""
    nis = np.full(400, 3.0)
    nis[:50] = np.nan                                     # half of the first window missing
    nis[101:200] = np.nan                                 # the second has one value left
    nis[100] = 6.0
    h = nis_health(nis, 3, DT, window_s=0.01, tau=1.0, max_gap_s=1.0, warn=False)
    np.testing.assert_array_equal(h.window_mean, [3.0, 6.0, 3.0, 3.0])
    lo_one, hi_one = _band(3, 1, 1.0, 0.01 / 4)
    assert h.low == pytest.approx(lo_one, rel=1e-12) and h.high == pytest.approx(hi_one, rel=1e-12)
    assert h.ok                                           # 6 is well inside one sample's band


@pytest.mark.parametrize("edge", ["low", "high"])
def test_a_window_mean_on_its_bands_edge_is_inside(edge):
    """Windows of one step (tau = 1): each mean is its value, the band one sample's
    chi-square at 1 % / 8; a record sitting on the band's edge is not flagged."""
    a_w = 0.01 / 8
    lo, hi = (float(v) for v in stats.chi2.ppf([0.5 * a_w, 1 - 0.5 * a_w], 3 * np.ones(2)))
    nis = np.full(8, lo if edge == "low" else hi)
    h = nis_health(nis, 3, DT, window_s=DT, ratio=1.0, warn=False)
    assert (h.low, h.high) == (lo, hi) and h.ok
    past = np.full(8, np.nextafter(lo, 0) if edge == "low" else np.nextafter(hi, np.inf))
    assert not nis_health(past, 3, DT, window_s=DT, ratio=1.0, warn=False).ok


def test_tau_lowers_the_evidence_and_is_held_to_a_quarter_window():
    nis = np.full(2000, 3.0)
    h = nis_health(nis, 3, DT, window_s=0.1, tau=10.0, warn=False)       # 1000 steps: 100 samples
    assert h.tau == 10.0
    assert (h.low, h.high) == pytest.approx(_band(3, 1000, 10.0, 0.01 / 2), rel=1e-12)
    capped = nis_health(nis, 3, DT, window_s=0.1, tau=1e6, warn=False)
    assert capped.tau == 250.0                                            # W / 4
    short = nis_health(np.full(6, 3.0), 3, DT, window_s=3e-4, tau=50.0, warn=False)
    assert short.tau == 1.0                                               # W = 3: at least one
    rng = np.random.default_rng(3)
    white = rng.chisquare(3, 4000)
    est = nis_health(white, 3, DT, window_s=0.1, warn=False)
    assert est.tau == pytest.approx(min(H.integrated_autocorrelation_time(white), 250.0))


@pytest.mark.parametrize("level,flagged", [(4.5, False), (4.51, True), (2.0, False), (1.99, True)])
def test_a_window_is_flagged_outside_its_band_and_past_the_ratio(level, flagged):
    """Band of 10 000 independent steps (tau = 1): far narrower than 3 +- 50 %; the ratio
    1.5 decides: 4.5 and 2 are on its edges (not flagged), just past them flagged."""
    nis = np.full(20_000, 3.0)
    nis[10_000:] = level
    h = nis_health(nis, 3, DT, window_s=1.0, tau=1.0, warn=False)
    assert h.ok is not flagged
    np.testing.assert_allclose(np.reshape(h.flagged, (-1, 2)), [[1.0, 2.0]] if flagged else
                               np.zeros((0, 2)))
    # with the band alone (ratio 1), every level off 3 is flagged
    band = nis_health(nis, 3, DT, window_s=1.0, tau=1.0, ratio=1.0, warn=False)
    np.testing.assert_allclose(band.flagged, [[1.0, 2.0]])


def test_flagged_windows_merge_into_spans_on_the_records_clock():
    nis = np.full(10_000, 3.0)
    nis[2_000:4_000] = 30.0                                              # windows 2 and 3 of 0.1 s
    nis[9_000:] = 0.1                                                    # the last one, too low
    h = nis_health(nis, 3, DT, t0=5.0, window_s=0.1, warn=False)
    np.testing.assert_allclose(h.flagged, [[5.2, 5.4], [5.9, 6.0]])
    assert h.message.startswith("the 0.1 s mean NIS left its chi-square band [")
    assert "] and [2, 4.5] (3 dof, tau = " in h.message
    assert "record false-alarm rate 0.01) in 5.2-5.4 s, 5.9-6 s" in h.message
    assert f"[{h.low:.3g}, {h.high:.3g}]" in h.message and f"tau = {h.tau:.3g} steps" in h.message


def test_gaps_longer_than_allowed_fail_the_verdict_and_are_named():
    nis = np.full(30_000, 3.0)
    nis[10_000:20_000] = np.nan                                          # 1 s without measurements
    at = nis_health(nis, 3, DT, max_gap_s=1.0, warn=False)               # exactly the limit
    assert at.ok and at.gaps == () and at.longest_gap_s == pytest.approx(1.0)
    over = nis_health(nis, 3, DT, max_gap_s=0.5, warn=False)
    assert not over.ok
    np.testing.assert_allclose(over.gaps, [[1.0, 2.0]])
    assert over.message == "measurements missing for longer than 0.5 s in 1-2 s"
    # the windows inside the gap have no mean and no band, and are not flagged
    assert np.isnan(over.window_mean[20:40]).all() and over.flagged == ()
    # a missing mask given explicitly counts instead of the NaNs
    mask = np.zeros(30_000, bool)
    mask[:6_000] = True
    given = nis_health(np.full(30_000, 3.0), 3, DT, missing=mask, max_gap_s=0.5, warn=False)
    np.testing.assert_allclose(given.gaps, [[0.0, 0.6]])
    assert given.longest_gap_s == pytest.approx(0.6)
    blind = nis_health(np.full(30_000, np.nan), 3, DT, max_gap_s=10.0, warn=False)
    assert blind.ok and np.isnan(blind.low) and np.isnan(blind.high)      # no window: no band


def test_both_findings_are_said_and_warned_under_the_filters_label():
    nis = np.full(30_000, 3.0)
    nis[:10_000] = 30.0
    nis[20_000:] = np.nan
    with pytest.warns(FilterHealthWarning) as caught:
        h = nis_health(nis, 3, DT, window_s=0.5, max_gap_s=0.2, label="unit 3")
    assert len(caught) == 1
    text = str(caught[0].message)
    assert text == f"unit 3: {h.message}"
    assert h.message.startswith("the 0.5 s mean NIS left") and "; measurements missing for longer" \
        " than 0.2 s in 2-3 s" in h.message
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nis_health(nis, 3, DT, window_s=0.5, max_gap_s=0.2, warn=False)   # no warning
        nis_health(np.full(1000, 3.0), 3, DT)                              # healthy: none
    with pytest.warns(FilterHealthWarning, match=r"^filter: the 0\.5 s mean NIS"):
        nis_health(nis, 3, DT, window_s=0.5)                               # the default label


def test_health_of_passes_each_keyword_to_nis_health():
    """Every keyword of health_of reaches nis_health (each value below changes the verdict's
    record from the defaults'), and a misspelt one is refused by name."""
    rng = np.random.default_rng(3)
    nis = rng.chisquare(3, 6000)
    nis[3000:] *= 4.0
    nis[1000:1400] = np.nan                                 # a 0.04 s gap
    result = SimpleNamespace(t=1.0 + np.arange(6001) * DT, nis=nis, measured=("Vod", "Voq", "Vdc"),
                             engine="numba")

    def record(h):
        return (h.ok, h.flagged, h.window_s, h.tau, h.low, h.high, h.false_alarm, h.gaps, h.longest_gap_s,
                h.message, tuple(np.round(h.window_mean, 12)))

    default = record(H.health_of(result, warn=False))
    step = float(result.t[1] - result.t[0])                # the step health_of reads off the clock
    missing = np.zeros(6000, dtype=bool)
    missing[1000:1100] = True
    for name, value in dict(window_s=0.1, false_alarm=0.2, missing=missing, max_gap_s=0.01, tau=3.0,
                            ratio=10.0).items():
        got = record(H.health_of(result, warn=False, **{name: value}))
        assert got == record(nis_health(nis, 3, step, t0=1.0, warn=False, label="UKF (numba)", **{name: value}))
        assert got != default, name
    with pytest.raises(TypeError, match="'window'"):
        H.health_of(result, window=0.1)


def test_health_of_reads_the_results_clock_measurements_and_engine():
    nis = np.full(4000, 3.0)
    nis[2000:] = 30.0
    result = SimpleNamespace(t=2.0 + np.arange(4001) * DT, nis=nis, measured=("Vod", "Voq", "Vdc"),
                             engine="numba")
    with pytest.warns(FilterHealthWarning, match=r"^UKF \(numba\): the 0\.1 s mean NIS"):
        h = H.health_of(result, window_s=0.1)
    np.testing.assert_allclose(h.flagged, [[2.2, 2.4]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = H.health_of(result, warn=False, window_s=0.1)
    assert not quiet.ok and quiet.flagged == h.flagged
    assert H.health_of(result, warn=False, window_s=0.1, ratio=100.0).ok
    one = H.health_of(SimpleNamespace(t=result.t, nis=np.full(4000, 1.0), measured=("Vdc",),
                                      engine="filterpy"), window_s=0.1)
    assert one.ok                                        # one dof: a NIS of 1 is its mean
