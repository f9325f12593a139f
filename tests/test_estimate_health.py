"""The health verdict: its false-alarm rate on consistent NIS (white and correlated), the
book's Monte Carlo runs (right models pass, wrong models are flagged), warnings."""
import warnings

import numpy as np
import pytest

from pvdse_helpers.estimate import FilterHealthWarning, UKFSettings, nis_health, run_ukf_batch
from pvdse_helpers.features import FeatureModel
from pvdse_helpers.validation import ParameterError

DT = 1e-4


def _correlated_nis(rng, K, m, rho):
    """NIS of unit-variance AR(1) innovations (correlation rho per step): chi-square with
    m dof at every step, correlated over about (1 + rho) / (1 - rho) steps."""
    e = rng.standard_normal((K, m))
    nu = np.empty((K, m))
    nu[0] = e[0]
    a = np.sqrt(1 - rho ** 2)
    for k in range(1, K):
        nu[k] = rho * nu[k - 1] + a * e[k]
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
