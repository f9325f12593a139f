"""ContributionSelection: the support rule that needs no gamma."""
import warnings

import numpy as np
import pytest

from pvdse_helpers.identify import identify
from pvdse_helpers.identify.selection import (ContributionSelection, SupportWarning,
                                              UnsupportedModelWarning, contributions)
from pvdse_helpers.validation import ParameterError


def _synthetic(seed=0, n=2000):
    rng = np.random.default_rng(seed)
    theta = rng.standard_normal((n, 6))
    xi = np.array([[3.0, 0.0], [0.0, -2.0], [0.02, 0.0], [0.0, 0.0], [0.0, 5e-3], [0.0, 0.0]])
    y = theta @ xi + 1e-4 * rng.standard_normal((n, 2))
    return theta, xi, y


def test_recovers_a_support_whose_coefficients_span_150_times():
    theta, xi, y = _synthetic()
    opt = ContributionSelection().fit(theta, y)
    np.testing.assert_array_equal(opt.coef_.T != 0, xi != 0)
    np.testing.assert_allclose(opt.coef_.T[xi != 0], xi[xi != 0], rtol=1e-2)


def test_support_does_not_depend_on_units():
    """Rescale every feature and every equation by different powers of ten: the support
    is the same and the coefficients scale exactly back (the relative threshold of
    Algorithm 1 would not: it compares coefficients across units)."""
    theta, xi, y = _synthetic(1)
    a = 10.0 ** np.array([3, -2, 5, 0, -4, 1])
    b = 10.0 ** np.array([-3, 2])
    opt = ContributionSelection().fit(theta, y)
    opt2 = ContributionSelection().fit(theta * a, y * b)
    np.testing.assert_array_equal(opt.coef_ != 0, opt2.coef_ != 0)
    np.testing.assert_allclose(opt2.coef_ * a[None, :] / b[:, None], opt.coef_, rtol=1e-6, atol=1e-12)


def test_contributions_are_coefficient_times_spread_over_derivative_spread():
    theta, xi, y = _synthetic(2)
    c = contributions(theta, xi, y)
    j = 0
    assert c[0, j] == pytest.approx(3.0 * theta[:, 0].std() / y[:, j].std())
    assert c[1, j] == 0.0


def test_warning_names_the_equation_that_loses_the_explained_variance():
    """Twenty weak terms under noise: each removal raises the residual by little, so the
    path goes on, and the final support explains a small part of what the full fit does."""
    rng = np.random.default_rng(3)
    theta = rng.standard_normal((3000, 20))
    y = np.column_stack([theta @ np.full(20, 0.1) + rng.standard_normal(3000),
                         theta[:, 0] + 1e-3 * rng.standard_normal(3000)])
    with pytest.warns(SupportWarning, match=r"equation dVod/dt") as rec:
        opt = ContributionSelection(names=["Vod", "Voq"]).fit(theta, y)
    assert not any("dVoq/dt" in str(w.message) for w in rec)
    assert opt.explained_[0, 1] < 0.5 * opt.explained_[0, 0]


def test_no_warning_when_the_support_is_right():
    theta, _, y = _synthetic(4)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SupportWarning)
        ContributionSelection().fit(theta, y)


@pytest.mark.parametrize("kw, name", [(dict(ratio=1.0), "ratio"), (dict(chunks=(0.95,)), "chunks"),
                                      (dict(warn_fraction=2.0), "warn_fraction"),
                                      (dict(holdout=0.6), "holdout"), (dict(holdout=-0.1), "holdout"),
                                      (dict(heldout_margin=0.51), "heldout_margin"),
                                      (dict(heldout_margin=-1e-3), "heldout_margin")])
def test_bad_settings_are_named(kw, name):
    theta, _, y = _synthetic(5, n=50)
    with pytest.raises(ParameterError, match=name):
        ContributionSelection(**kw).fit(theta, y)


def test_identify_hook_and_bad_selection():
    from pvdse_helpers.systems import get_system
    from pvdse_helpers.systems.parameters import PVParams

    s = get_system("single_stage")
    rng = np.random.default_rng(0)
    x = 10 * rng.standard_normal((800, 7)) + np.array([0, 0, 0, 0, 325, 0, 1500])
    u = rng.standard_normal((800, 6)) * 10 + np.array([0, 0, 800, 0, 377, 20])
    u[:, 4] = 377.0
    xdot = s.rhs(x, u, PVParams())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        fit = identify(x, u, 1e-4, s.states, s.inputs, derivative="exact", xdot=xdot,
                       selection="contribution")
    assert fit.settings.selection == "contribution"
    true = s.true_model(PVParams())
    for f, st in zip(*np.nonzero(true.xi)):
        assert fit.model.coefficient(true.features.names[f], s.states[st]) == pytest.approx(
            true.xi[f, st], rel=1e-6)
    assert fit.support.sum() == (true.xi != 0).sum()
    with pytest.raises(ParameterError, match="selection"):
        identify(x, u, 1e-4, s.states, s.inputs, derivative="exact", xdot=xdot, selection="aic")


# ------------------------------------------------------------ the variant plants, noise 0.1
def _run(name, seed):
    from pvdse_helpers.studies.identification_choices import RULES, _score, variant_record

    x, run, truth, st = variant_record(name, seed, ident_noise_std=0.1)
    out = {}
    for rule in ("contribution", "stls_gamma15"):
        fit = RULES[rule].apply(st).identify(x, run.u, run.dt, truth.state_names,
                                             truth.input_names, compute_cond=False)
        out[rule] = _score(fit.model, truth)
    return out


def test_exchange_step_recovers_a_row_whose_path_dropped_a_true_term():
    """Seed 8 of the 50 Hz two-stage plant: the elimination alone stops at a dIod/dt
    support with I1d and Voq in place of Iod (I1d - Iod is the small capacitor current);
    the exchange step finds the plant's support, on the same library matrix."""
    from pvdse_helpers.studies.identification_choices import variant_record

    x, run, truth, st = variant_record("two_50hz", 8, ident_noise_std=0.1)
    fit = st.contribution().identify(x, run.u, run.dt, truth.state_names, truth.input_names,
                                     compute_cond=False)
    theta, xdot = fit.features.evaluate(fit.x, fit.u), fit.xdot
    j = truth.state_names.index("Iod")
    plant = np.array([truth.coefficient(f, "Iod") != 0 for f in fit.features.names])
    rows = {swaps: ContributionSelection(swaps=swaps).fit(theta, xdot).coef_[j] != 0
            for swaps in (False, True)}
    names = np.array(fit.features.names)
    assert set(names[rows[False] & ~plant]) == {"I1d", "Voq"}
    assert set(names[plant & ~rows[False]]) == {"Iod"}
    np.testing.assert_array_equal(rows[True], plant)
    assert fit.support[:, j].tolist() == plant.tolist()      # the default of identify()


def test_stiff_ac_plant_exact_where_gamma_15_deletes_terms():
    """1/Cf = 8333 next to w0 = 377 in the capacitor rows: Algorithm 1's re-fit at gamma 15
    deletes true terms on every draw; the contribution rule keeps the exact support
    within 5 % on most (seeds 0-2: seed 0 is one of the records it misses, below)."""
    out = [_run("single_stiff_ac", s) for s in range(3)]
    assert sum(o["contribution"]["exact"] and o["contribution"]["max_rel_error"] <= 0.05
               for o in out) >= 2
    assert all(o["stls_gamma15"]["missing"] > 0 for o in out)


# Seeds 0-2 chose the rule's two elimination paths and seeds 0-5 its exchange step, on an
# earlier draw of these records; seeds 6-8 were held out from both choices. The records
# still missed on the present draws, each with its measured reason (residual sums of
# squares of the row's least-squares fit on the plant's support and on the selected one;
# held-out error: fit on the first 70 % of the record, mean squared error on the rest), are
# strict xfails so that a fix shows:
_KNOWN_MISSES = {
    ("single_stiff_ac", 0): "dVoq/dt keeps Vcd, Vgd, I1d, Iod for w0 Vod: these six terms fit the "
                            "record better than the plant's three (RSS 2.28e8 against 3.21e8, and a "
                            "lower held-out error and BIC), so no rule on this record's fit finds them",
    ("single_high_power", 8): "dIod/dt keeps I1d, I1q, Vcd for Iod, Vgd: the plant's support has less "
                              "than half the residual (RSS 5.82e6 against 1.18e7), but three terms must "
                              "change at once and no single exchange lowers it",
}
_CASES = [(n, s) for n in ("single_stiff_ac", "single_50hz", "single_low_loss",
                           "single_high_power", "two_small_boost", "two_50hz",
                           "paper_single_stage", "paper_two_stage") for s in range(9)]


@pytest.mark.slow
@pytest.mark.parametrize("name, seed", [
    pytest.param(n, s, marks=pytest.mark.xfail(strict=True, reason=_KNOWN_MISSES[n, s]))
    if (n, s) in _KNOWN_MISSES else (n, s) for n, s in _CASES])
def test_every_plant_exact_support_within_5_percent(name, seed):
    r = _run(name, seed)["contribution"]
    assert r["exact"] and r["max_rel_error"] <= 0.05, r


def test_conditioned_library_gives_the_same_model_without_a_constant():
    """The centred library has a constant column (it never varies: contribution 0), which
    Algorithm 1 keeps as a spurious term; the contribution rule removes it."""
    from pvdse_helpers.studies.identification_choices import variant_record

    x, run, truth, st = variant_record("single_50hz", 0)
    fits = [st.contribution().identify(x, run.u, run.dt, truth.state_names, truth.input_names,
                                       conditioned=c, compute_cond=False)
            for c in (False, True)]
    from pvdse_helpers.identify import compare_models

    c = compare_models(fits[1].model, fits[0].model, rtol=1e-6)
    assert set(c.status) == {"match"}, c[c.status != "match"]
    assert "1" not in [f for f, keep in zip(fits[1].features.names, fits[1].support.any(1)) if keep]


# ---------------------------------------------------------------- the held-out check
def _heldout(B, A, y, **kw):
    """The held-out check alone, on the support of ``B`` (n_eq, L)."""
    opt = ContributionSelection(**kw)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        opt._check_heldout(A, y, B, ["a"])
    return opt, [w for w in rec if issubclass(w.category, UnsupportedModelWarning)]


def test_heldout_check_flags_a_support_that_lost_a_material_term():
    """y = 3 t0 + t1 + noise: t1 carries a tenth of the variance. The support {t0} loses
    it on the held-out rows (flagged); the right support {t0, t1} does not."""
    rng = np.random.default_rng(5)
    A = rng.standard_normal((2000, 6))
    y = (3 * A[:, 0] + A[:, 1] + 0.05 * rng.standard_normal(2000))[:, None]
    opt, flagged = _heldout(np.array([[1.0, 0, 0, 0, 0, 0]]), A, y)
    assert opt.unsupported_.tolist() == [True] and len(flagged) == 1
    assert "equation da/dt" in str(flagged[0].message)
    e_full, e_sel = opt.heldout_error_[0]
    assert e_sel == pytest.approx(0.1, abs=0.02) and e_full < 1e-2
    opt, flagged = _heldout(np.array([[1.0, 1, 0, 0, 0, 0]]), A, y)
    assert opt.unsupported_.tolist() == [False] and not flagged
    # the whole library's four extra terms only fit noise: the right support predicts
    # the held-out rows within a small fraction of the noise of the full fit
    e_full, e_sel = opt.heldout_error_[0]
    assert abs(e_sel - e_full) < 0.1 * e_full


def test_heldout_margin_is_the_share_of_variance_a_support_may_lose():
    """The same lost term flagged at a margin below its share and not above it: the
    margin is a share of the held-out variance, as documented."""
    rng = np.random.default_rng(6)
    A = rng.standard_normal((3000, 4))
    y = (A[:, 0] + 0.2 * A[:, 1] + 1e-3 * rng.standard_normal(3000))[:, None]
    share = 0.04 / 1.04                   # the lost term's share of the variance
    B = np.array([[1.0, 0, 0, 0]])
    assert _heldout(B, A, y, heldout_margin=0.8 * share)[0].unsupported_[0]
    assert not _heldout(B, A, y, heldout_margin=1.2 * share)[0].unsupported_[0]


def test_a_model_of_pure_noise_is_flagged_whatever_it_keeps():
    """Derivatives that no column predicts: neither the selected model nor the whole
    library explains the held-out rows, and the equation is flagged."""
    rng = np.random.default_rng(7)
    theta = rng.standard_normal((3000, 8))
    y = rng.standard_normal((3000, 1))
    with pytest.warns(UnsupportedModelWarning, match="does not support"):
        opt = ContributionSelection().fit(theta, y)
    assert opt.heldout_error_[0, 1] > 0.99


def test_no_heldout_check_when_holdout_is_zero():
    theta, _, y = _synthetic(8)
    opt = ContributionSelection(holdout=0.0).fit(theta, y)
    assert np.isnan(opt.heldout_error_).all() and not opt.unsupported_.any()


def test_a_right_support_passes_the_heldout_check():
    theta, xi, y = _synthetic(9)
    opt = ContributionSelection().fit(theta, y)
    np.testing.assert_array_equal(opt.coef_.T != 0, xi != 0)
    assert not opt.unsupported_.any()
    assert np.all(opt.heldout_error_[:, 1] <= opt.heldout_error_[:, 0] + 0.01)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lorenz_at_noise_of_one_signal_std_is_flagged(seed):
    """pysindy's Lorenz record with noise of one signal std on its states: the rule keeps
    a few terms that still explain some of the variance; the held-out check flags every
    equation whose model predicts less than a percent of the held-out derivative."""
    from pvdse_helpers.studies import benchmark as B
    rec = B.ode_record("lorenz", seed=seed, noise=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        opt = ContributionSelection().fit(rec.theta, rec.xdot)
    assert not B.score(opt.coef_, rec.truth)["exact"]
    e_full, e_sel = opt.heldout_error_.T
    assert np.all(opt.unsupported_ == ((e_sel > e_full + 0.01) | (e_sel > 0.99)))
    assert opt.unsupported_.any()
