"""Tests of pvdse_helpers.identify: libraries, Algorithm 1, identify(), validation."""
import warnings

import numpy as np
import pysindy as ps
import pytest
from scipy.interpolate import CubicSpline

from pvdse_helpers.identify import (LIBRARIES, Algorithm1, build_library, compare_models,
                                    constant_columns, gamma_sweep, identify,
                                    threshold_relative)
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES
from pvdse_helpers.systems import PVParams, get_system
from pvdse_helpers.validation import ParameterError

DT = 1e-4


def smooth_random(n, dt, centre, amp, seed, knots=60):
    """Smooth random signals (cubic splines through Gaussian knots) around ``centre``."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    tk = np.linspace(0.0, t[-1], knots)
    out = np.empty((n, len(centre)))
    for j, (c, a) in enumerate(zip(centre, amp)):
        out[:, j] = c + a * CubicSpline(tk, rng.standard_normal(knots))(t)
    return out


def plant_data(system="single_stage", p=PVParams(), n=5000, seed=0):
    """States and inputs around an operating point with the plant's exact derivatives.

    The trajectories are not solutions of the plant (they are free smooth curves); with
    the exact derivatives f(x, u) they are what an exact-data regression needs.
    """
    s = get_system(system)
    xc = [20, 0, 20, 0, 325, 0, 1500] + ([30] if system == "two_stage" else [])
    xa = [5, 5, 5, 5, 20, 20, 30] + ([3] if system == "two_stage" else [])
    if system == "single_stage":
        uc, ua = [330, 10, 325, 0, p.w0, 20], [20, 20, 10, 10, 0, 3]
    else:
        uc, ua = [330, 10, 325, 0, p.w0, 700, 0.53], [20, 20, 10, 10, 0, 20, 0.02]
    x = smooth_random(n, DT, xc, xa, seed)
    u = smooth_random(n, DT, uc, ua, seed + 1)
    return x, u, s.rhs(x, u, p), s


@pytest.fixture(scope="module")
def single():
    return plant_data()


def quiet_identify(*args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return identify(*args, **kw)


# ------------------------------------------------------------ threshold semantics
def test_threshold_uses_largest_absolute_value():
    # the dominant element is negative: a signed max (0.5) would keep everything >= 0.5/2
    coef = np.array([[-10.0, 0.5, 4.0, -6.0]])
    out = threshold_relative(coef, gamma=2)
    assert out.tolist() == [[-10.0, 0.0, 0.0, -6.0]]


def test_threshold_is_strict_at_the_boundary():
    coef = np.array([[8.0, 1.0, -1.0, 0.999999]])
    out = threshold_relative(coef, gamma=8)        # mu/gamma = 1 exactly
    assert out.tolist() == [[8.0, 1.0, -1.0, 0.0]]


def test_threshold_ties_and_rows_independent():
    coef = np.array([[5.0, -5.0, 1.0], [0.1, 0.01, 0.05]])
    out = threshold_relative(coef, gamma=4)
    assert out[0].tolist() == [5.0, -5.0, 0.0]     # two dominant elements, both kept
    assert out[1].tolist() == [0.1, 0.0, 0.05]     # its own scale, not row 0's


def test_threshold_all_zero_row_and_gamma_one():
    coef = np.array([[0.0, 0.0], [3.0, 2.0]])
    out = threshold_relative(coef, gamma=1)
    assert out[0].tolist() == [0.0, 0.0]
    assert out[1].tolist() == [3.0, 0.0]           # gamma = 1 keeps only the dominant


def test_threshold_reproduces_table_pattern_on_exact_xi():
    """Exact Xi thresholded: gamma = 8 removes the 1/L and capacitor w0 terms, 15 keeps all."""
    true = get_system("single_stage").true_model(PVParams())
    xi8 = threshold_relative(true.xi.T, 8).T
    xi15 = threshold_relative(true.xi.T, 15).T
    names = true.features.names
    removed8 = {(names[i], true.state_names[j]) for i, j in zip(*np.nonzero(true.xi)) if xi8[i, j] == 0}
    assert removed8 == {("Vod", "I1d"), ("Vcd", "I1d"), ("Voq", "I1q"), ("Vcq", "I1q"),
                        ("Vod", "Iod"), ("Vgd", "Iod"), ("Voq", "Ioq"), ("Vgq", "Ioq"),
                        ("Voq", "Vod"), ("Vod", "Voq")}
    assert np.array_equal(xi15 != 0, true.xi != 0)


def _fit_identity(theta, y, **kw):
    opt = Algorithm1(**kw)
    model = ps.SINDy(optimizer=opt, feature_library=ps.IdentityLibrary())
    model.fit(theta, t=1.0, x_dot=y)
    return opt


def test_single_method_keeps_least_squares_values_stls_refits():
    rng = np.random.default_rng(3)
    theta = rng.standard_normal((400, 4))
    xi = np.array([10.0, 2.0, 0.5, 0.0])
    y = (theta @ xi + 0.3 * rng.standard_normal(400))[:, None]
    ls = np.linalg.lstsq(theta, y, rcond=None)[0][:, 0]
    single = _fit_identity(theta, y, gamma=8, method="single")
    keep = np.abs(ls) >= np.max(np.abs(ls)) / 8
    assert np.allclose(single.coef_[0], np.where(keep, ls, 0.0), rtol=1e-12, atol=0)
    assert np.allclose(single.coef_lstsq_physical_[0], ls, rtol=1e-12)
    stls = _fit_identity(theta, y, gamma=8, method="stls")
    s = np.flatnonzero(stls.coef_[0])
    refit = np.linalg.lstsq(theta[:, s], y[:, 0], rcond=None)[0]
    assert np.allclose(stls.coef_[0, s], refit, rtol=1e-10)
    assert not np.allclose(stls.coef_[0, s], ls[s], rtol=1e-6)   # the refit moved them


def test_stls_repeats_until_support_is_stable():
    # a, b, d orthonormal; c = d - b. y = 4a + 1.1b + 0.9c: pass 1 (threshold 4/4 = 1)
    # removes c; the re-fit on {a, b} gives b = 1.1 - 0.9 = 0.2, removed in pass 2.
    q = np.linalg.qr(np.random.default_rng(4).standard_normal((500, 3)))[0]
    a, b, d = q.T
    theta = np.column_stack([a, b, d - b])
    y = (4 * a + 1.1 * b + 0.9 * (d - b))[:, None]
    single = _fit_identity(theta, y, gamma=4, method="single")
    assert np.allclose(single.coef_[0], [4.0, 1.1, 0.0], atol=1e-12)
    opt = _fit_identity(theta, y, gamma=4, method="stls")
    assert opt.n_passes_ == 3
    assert np.allclose(opt.coef_[0], [4.0, 0.0, 0.0], atol=1e-12)
    assert opt.coef_[0, 1] == 0.0 and opt.coef_[0, 2] == 0.0


def test_least_squares_of_the_same_data_are_solved_once_and_reused_exactly():
    """Fits at other gammas and methods on the same library matrix and derivatives take the
    least squares from the first fit: no second solve, the same coefficients bit for bit;
    other data are solved anew."""
    from unittest import mock

    from pvdse_helpers.identify import algorithm1 as A

    rng = np.random.default_rng(5)
    theta = rng.standard_normal((300, 5))
    y = (theta @ np.array([[6.0, 0.3, 2.0, 0.0, 1.0], [0.0, 4.0, 0.2, 1.0, 0.0]]).T
         + 0.1 * rng.standard_normal((300, 2)))
    A._LSTSQ.clear()
    first = {(m, g): _fit_identity(theta, y, gamma=g, method=m).coef_ for m in ("single", "stls") for g in (4, 8)}
    solve = np.linalg.lstsq
    with mock.patch("pysindy.optimizers.base.np.linalg.lstsq", side_effect=solve) as spy:
        # single passes only: numpy's lstsq also solves the STLS re-fits on each support
        again = {("single", g): _fit_identity(theta, y, gamma=g, method="single").coef_ for g in (4, 8)}
        assert spy.call_count == 0                              # taken from the first fit
        other = _fit_identity(theta + 1e-9, y, gamma=4, method="single")
        assert spy.call_count == 1                              # other data: solved
    for k, v in again.items():
        assert np.array_equal(v, first[k])
    A._LSTSQ.clear()
    fresh = _fit_identity(theta, y, gamma=8, method="stls").coef_  # nothing remembered
    assert np.array_equal(fresh, first["stls", 8])
    assert other.initial_guess is None                          # the estimator's parameter unchanged
    assert len(A._LSTSQ) == 1


def test_optimizer_rejects_bad_gamma():
    with pytest.raises(ParameterError, match="gamma"):
        _fit_identity(np.eye(3), np.ones((3, 1)), gamma=0.0)


# ------------------------------------------------------------ libraries
@pytest.mark.parametrize("name", list(LIBRARIES))
@pytest.mark.parametrize("conditioned", [False, True])
def test_library_columns_equal_featureset(name, conditioned):
    system = "two_stage" if "d" in LIBRARIES[name].products_with else "single_stage"
    x, u, _, s = plant_data(system, n=300, seed=9)
    lib = build_library(name, s.states, s.inputs, constant_inputs=("w0",),
                        conditioned=conditioned, data=(x, u))
    za = np.concatenate([x, lib.augment(x, u)], axis=1)
    T = np.asarray(lib.pysindy.fit(za).transform(za))
    raw = lib.features.evaluate(x, u)
    expect = raw if lib.coef_map is None else raw @ lib.coef_map
    assert np.allclose(T, expect, rtol=1e-9, atol=1e-9 * np.abs(T).max())


def test_library_rational_terms_chosen(single):
    """LibrarySpec.rational_terms: Table 1's d-axis DC-link term alone, the columns still
    those of pysindy's library; the default keeps both axes."""
    import dataclasses

    x, u, _, s = single
    both = build_library("linear+rational", s.states, s.inputs, constant_inputs=("w0",))
    spec = dataclasses.replace(LIBRARIES["linear+rational"], rational_terms=(("Iod", "Vod", "Vdc"),))
    d_only = build_library(spec, s.states, s.inputs, constant_inputs=("w0",))
    assert {"Iod*Vod/Vdc", "Ioq*Voq/Vdc"} <= set(both.features.names)
    assert "Iod*Vod/Vdc" in d_only.features.names and "Ioq*Voq/Vdc" not in d_only.features.names
    assert len(d_only.features) == len(both.features) - 1
    za = np.concatenate([x, d_only.augment(x, u)], axis=1)
    T = np.asarray(d_only.pysindy.fit(za).transform(za))
    assert np.allclose(T, d_only.features.evaluate(x, u), rtol=1e-9, atol=1e-9 * np.abs(T).max())
    with pytest.raises(ParameterError, match="rational term"):
        build_library(dataclasses.replace(spec, rational_terms=(("Iod", "Vpv", "Vdc"),)), s.states,
                      s.inputs, constant_inputs=("w0",))


def test_paper_library_size_and_w0_linear_only(single):
    x, u, _, s = single
    lib = build_library("paper", s.states, s.inputs, constant_inputs=("w0",))
    # monomials of degree 1..3 over the 12 varying variables (C(12 + 3, 3) - 1 = 454),
    # w0 alone, sin and cos of the 7 states (14), the 2 rational terms
    from math import comb
    n_var = len(s.states) + len(s.inputs) - 1
    assert len(lib.features) == (comb(n_var + 3, 3) - 1) + 1 + 2 * len(s.states) + 2
    w0 = s.states.__len__() + s.inputs.index("w0")
    with_w0 = lib.features.powers[:, w0] != 0
    assert with_w0.sum() == 1
    row = lib.features.powers[with_w0][0]
    assert row[w0] == 1 and np.count_nonzero(row) == 1
    assert "Iod*Vod/Vdc" in lib.features.names and "Ioq*Voq/Vdc" in lib.features.names


def test_conditioned_map_is_exact_expansion(single):
    x, u, _, s = single
    lib = build_library("poly2+rational", s.states, s.inputs, constant_inputs=("w0",),
                        conditioned=True, data=(x, u))
    # a centred monomial by hand: ((I1d - c)/s) * ((Vdc - c')/s')
    names = lib.features.names
    i = names.index("I1d*Vdc")
    k1, k7 = lib.varying.index(0), lib.varying.index(6)
    by_hand = ((x[:, 0] - lib.centre[k1]) / lib.scale[k1]) * ((x[:, 6] - lib.centre[k7]) / lib.scale[k7])
    assert np.allclose(lib.features.evaluate(x, u) @ lib.coef_map[:, i], by_hand,
                       rtol=1e-6, atol=1e-8)


# ------------------------------------------------------------ identify: exact data
@pytest.mark.parametrize("method", ["single", "stls"])
@pytest.mark.parametrize("library", ["linear+rational", "poly2+rational"])
def test_exact_derivatives_recover_exact_model(single, method, library):
    x, u, xd, s = single
    true = s.true_model(PVParams())
    fit = quiet_identify(x, u, DT, s.states, s.inputs, library=library, selection="gamma", gamma=15,
                         method=method, derivative="exact", xdot=xd)
    cmp = compare_models(fit.model, true, rtol=1e-6)
    assert set(cmp.status) == {"match"}, cmp[cmp.status != "match"]


@pytest.mark.parametrize("conditioned", [False, True])
def test_exact_derivatives_gamma8_single_gives_table1_pattern(single, conditioned):
    x, u, xd, s = single
    true = s.true_model(PVParams())
    fit = quiet_identify(x, u, DT, s.states, s.inputs, selection="gamma", gamma=8, method="single",
                         derivative="exact", xdot=xd, conditioned=conditioned)
    expect = threshold_relative(true.xi.T, 8).T
    cmp = compare_models(fit.model, FeatureModel_like(true, expect), rtol=1e-6)
    assert set(cmp.status) == {"match"}


def FeatureModel_like(model, xi):
    from pvdse_helpers.features import FeatureModel
    return FeatureModel(model.features, xi)


def test_other_parameters_come_back_and_relative_rule_breaks():
    p = PVParams(Rc=2.0, Rg=2.0, Lc=15e-3, Lg=15e-3, Cf=150e-6, Cdc=4e-3)
    x, u, xd, s = plant_data(p=p, seed=7)
    true = s.true_model(p)
    fit = quiet_identify(x, u, DT, s.states, s.inputs, selection="gamma", gamma=30, method="stls",
                         derivative="exact", xdot=xd)
    cmp = compare_models(fit.model, true, rtol=1e-6)
    assert set(cmp.status) == {"match"}
    assert fit.model.coefficient("I1d", "Vod") == pytest.approx(1 / p.Cf, rel=1e-6)
    # 1/Cf = 6667 exceeds 15 * w0: at gamma = 15 the capacitor rows lose their w0 terms
    fit15 = quiet_identify(x, u, DT, s.states, s.inputs, selection="gamma", gamma=15, method="single",
                           derivative="exact", xdot=xd)
    assert fit15.model.coefficient("Voq", "Vod") == 0.0
    assert fit15.model.coefficient("Vod", "Voq") == 0.0
    assert fit15.model.coefficient("I1q", "I1d") == pytest.approx(p.w0, rel=1e-6)


def test_two_stage_exact_with_duty_products():
    x, u, xd, s = plant_data("two_stage", seed=11)
    true = s.true_model(PVParams())
    fit = quiet_identify(x, u, DT, s.states, s.inputs, library="linear+rational+d",
                         selection="gamma", gamma=30, method="stls", derivative="exact", xdot=xd)
    cmp = compare_models(fit.model, true, rtol=1e-6)
    assert set(cmp.status) == {"match"}, cmp[cmp.status != "match"]


# ------------------------------------------------------------ evaluator vs pysindy
@pytest.mark.parametrize("library,conditioned", [("linear+rational", False),
                                                 ("linear+rational", True),
                                                 ("poly2+rational", True),
                                                 ("paper", False)])
def test_evaluator_equals_pysindy_predict(single, library, conditioned):
    x, u, xd, s = single
    rng = np.random.default_rng(5)
    noisy = xd + rng.normal(0, 20.0, xd.shape)       # a dense, non-trivial Xi
    fit = quiet_identify(x, u, DT, s.states, s.inputs, library=library, selection="gamma", gamma=30,
                         method="stls", derivative="exact", xdot=noisy,
                         conditioned=conditioned)
    xs, us = x[::25], u[::25]
    a, b = fit.rhs(xs, us), fit.predict_pysindy(xs, us)
    assert np.linalg.norm(a - b) <= 1e-10 * np.linalg.norm(b)
    # many states at once (sigma points): leading axes are kept
    sig = np.broadcast_to(xs[:3], (15, 3, 7))
    assert fit.rhs(sig, us[:3]).shape == (15, 3, 7)


# ------------------------------------------------------------ validation
@pytest.fixture(scope="module")
def small():
    x, u, xd, s = plant_data(n=400, seed=2)
    return x, u, xd, s


@pytest.mark.parametrize("kw,match", [
    (dict(selection="gamma", gamma=0), "gamma"), (dict(selection="gamma", gamma=-3), "gamma"),
    (dict(selection="gamma"), "gamma.*required"), (dict(gamma=8.0), "gamma.*selection='gamma'"),
    (dict(method="stls"), "method.*selection='gamma'"), (dict(selection="aic"), "selection"),
    (dict(savgol_window=20), "savgol_window"), (dict(savgol_window=401), "savgol_window"),
    (dict(savgol_window=11, savgol_order=11), "savgol_order"),
    (dict(selection="gamma", gamma=8.0, method="ls"), "method"), (dict(derivative="spline"), "derivative"),
    (dict(library="cubic"), "library"), (dict(dt=0.0), "dt"),
    (dict(derivative="exact"), "xdot"),
])
def test_bad_parameters_are_named(small, kw, match):
    x, u, _, s = small
    args = dict(dt=DT)
    args.update(kw)
    dt = args.pop("dt")
    with pytest.raises(ParameterError, match=match):
        quiet_identify(x, u, dt, s.states, s.inputs, **args)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_samples_are_named(small, bad):
    x, u, xd, s = small
    x = x.copy()
    x[17, 3] = bad
    with pytest.raises(ParameterError, match=r"'x'.*sample 17, column 3"):
        quiet_identify(x, u, DT, s.states, s.inputs)
    u2 = u.copy()
    u2[5, 0] = bad
    with pytest.raises(ParameterError, match="'u'"):
        quiet_identify(small[0], u2, DT, s.states, s.inputs)


def test_mismatched_lengths_and_columns(small):
    x, u, xd, s = small
    with pytest.raises(ParameterError, match="same number of samples"):
        quiet_identify(x, u[:-1], DT, s.states, s.inputs)
    with pytest.raises(ParameterError, match="columns"):
        quiet_identify(x[:, :6], u, DT, s.states, s.inputs)
    with pytest.raises(ParameterError, match="xdot"):
        quiet_identify(x, u, DT, s.states, s.inputs, derivative="exact", xdot=xd[:-2])


def test_constant_input_warns_by_name_and_stays_linear(small):
    x, u, xd, s = small
    u = u.copy()
    u[:, s.inputs.index("Ipv")] = 20.0              # a second column that never varies
    assert constant_columns(u, s.inputs) == ("w0", "Ipv")
    with pytest.warns(UserWarning, match="'Ipv' never varies"):
        fit = identify(x, u, DT, s.states, s.inputs, library="poly2+rational",
                       derivative="exact", xdot=xd)
    nx = len(s.states)
    for name in ("w0", "Ipv"):
        col = fit.features.powers[:, nx + s.inputs.index(name)]
        rows = fit.features.powers[col != 0]
        assert len(rows) == 1 and np.count_nonzero(rows[0]) == 1


def test_gamma_sweep_counts(single):
    x, u, xd, s = single
    st = idf.IdentificationSettings(library="linear+rational").algorithm1(8.0)
    table, fits = gamma_sweep(x, u, DT, s.states, s.inputs, [5, 8, 15], st, progress=False,
                              reference=s.true_model(PVParams()), derivative="exact", xdot=xd)
    assert table.support.tolist() == [int(f.support.sum()) for f in fits.values()]
    row15 = table.set_index("gamma").loc[15.0]
    assert row15.missing == 0 and row15.spurious == 0
    # at gamma 8 the missing terms are exactly those Algorithm 1 removes from the exact Xi
    true = s.true_model(PVParams())
    removed8 = int(((true.xi != 0) & (threshold_relative(true.xi.T, 8).T == 0)).sum())
    assert removed8 > 0
    assert table.set_index("gamma").loc[8.0].missing == removed8


# ------------------------------------------------------------ closed-loop simulated data
@pytest.fixture(scope="module")
def closed_loop():
    sim = pytest.importorskip("pvdse_helpers.simulate")
    return sim


def _noisy(res, sd, seed=1):
    return res.x + sd * np.random.default_rng(seed).standard_normal(res.x.shape)


def test_noisy_closed_loop_small_library_recovers_table1(closed_loop):
    """0.5 s at 1e-4 s, noise std 0.01 on every state, Savitzky-Golay 51/3, STLS, gamma 15:
    every coefficient of the physical model (Table 1's, before the threshold) within 2 %.

    At larger noise the closed loop's near-collinearity of Ioq and Ioq*Voq/Vdc shows up
    (chapter 02's noise-level table), so this is the level the claim is tested at."""
    s = get_system("single_stage")
    res = closed_loop.identification_run("single_stage", seed=0)
    fit = quiet_identify(_noisy(res, 0.01), res.u, res.dt, s.states, s.inputs,
                         library="linear+rational", selection="gamma", gamma=15, method="stls",
                         savgol_window=51, savgol_order=3)
    cmp = compare_models(fit.model, s.true_model(PVParams()), rtol=0.02)
    assert set(cmp.status) == {"match"}, cmp[cmp.status != "match"]


def test_noisy_closed_loop_other_parameters(closed_loop):
    """Another plant (R 2 ohm, L 15 mH, Cf 150 uF, Cdc 4 mF): its own values come back at
    gamma 30; at gamma 15 the relative rule drops the capacitor rows' w0 terms."""
    s = get_system("single_stage")
    p = PVParams(Rc=2.0, Rg=2.0, Lc=15e-3, Lg=15e-3, Cf=150e-6, Cdc=4e-3)
    res = closed_loop.identification_run("single_stage", params=p, seed=0)
    x = _noisy(res, 0.01)
    fit = quiet_identify(x, res.u, res.dt, s.states, s.inputs, selection="gamma", gamma=30, method="stls",
                         savgol_window=51)
    cmp = compare_models(fit.model, s.true_model(p), rtol=0.02)
    assert not set(cmp.status) & {"missing", "off"}, cmp[cmp.status != "match"]
    fit15 = quiet_identify(x, res.u, res.dt, s.states, s.inputs, selection="gamma", gamma=15, method="stls",
                           savgol_window=51)
    assert fit15.model.coefficient("Voq", "Vod") == 0.0
    assert fit15.model.coefficient("Vod", "Voq") == 0.0


def test_noisy_closed_loop_two_stage(closed_loop):
    """Two-stage, d only in products with Vdc and Ipv: every physical entry within 2 %;
    with d as a linear term too, its huge coefficients dominate the threshold."""
    s = get_system("two_stage")
    res = closed_loop.identification_run("two_stage", seed=0)
    x = _noisy(res, 0.01)
    true = s.true_model(PVParams())
    fit = quiet_identify(x, res.u, res.dt, s.states, s.inputs, library="linear+rational+d*dc",
                         selection="gamma", gamma=30, method="stls", savgol_window=51)
    cmp = compare_models(fit.model, true, rtol=0.02)
    assert not set(cmp.status) & {"missing", "off"}, cmp[cmp.status != "match"]
    bad = quiet_identify(x, res.u, res.dt, s.states, s.inputs, library="linear+rational+d",
                         selection="gamma", gamma=30, method="stls", savgol_window=51)
    names = list(bad.features.names)
    dominant = np.argmax(np.abs(bad.xi_lstsq), axis=0) == names.index("d")
    assert dominant.sum() >= 4                         # d is the dominant term of most equations
    assert (compare_models(bad.model, true).status == "missing").sum() > 0


# ------------------------------------------------------------ the estimation set-up
from pvdse_helpers import identify as idf  # noqa: E402


def test_estimation_defaults_are_complete_and_sourced():
    for system, s in idf.ESTIMATION_DEFAULTS.items():
        assert s.library in LIBRARIES
        # every setting carries its reason, and the table shows each of them
        assert {k for k, _ in s.reasons} == set(idf.IdentificationSettings.FIELDS), system
        assert all(r for _, r in s.reasons)
    assert idf.ESTIMATION_DEFAULTS["two_stage"].library == "linear+rational+d*dc"
    assert "d" in LIBRARIES["linear+rational+d*dc"].bilinear_only
    table = idf.settings_table()
    assert list(table.index) == list(idf.IdentificationSettings.FIELDS)
    assert list(table.columns) == ["single_stage", "two_stage", "reason"]
    assert table.loc["library", "two_stage"] == "linear+rational+d*dc"


@pytest.mark.parametrize("kw,match", [
    (dict(gamma=0.0), "gamma"), (dict(method="lasso"), "method"),
    (dict(savgol_window=50), "savgol_window"), (dict(savgol_order=60), "savgol_order"),
    (dict(ident_noise_std=-1.0), "ident_noise_std"), (dict(library="cubic"), "library"),
    (dict(excitation=(("grid", 0.9),)), "grid"), (dict(excitation=(("seed", 3),)), "seed"),
    (dict(excitation=(("gird", 0.03),)), "'gird'"),
    (dict(ident_window=0.0), "ident_window")])
def test_identification_settings_name_bad_values(kw, match):
    with pytest.raises(ParameterError, match=match):
        idf.ESTIMATION_DEFAULTS["single_stage"].with_(**kw)


def test_contribution_is_the_default_and_algorithm1_its_named_variants(small):
    """identify() and IdentificationSettings choose the support without gamma unless
    Algorithm 1 is asked for; algorithm1() names its single pass and its re-fit."""
    x, u, xd, s = small
    fit = quiet_identify(x, u, DT, s.states, s.inputs, derivative="exact", xdot=xd)
    assert fit.settings.selection == "contribution" and fit.settings.gamma is None
    st = idf.IdentificationSettings(library="linear+rational")
    assert (st.selection, st.gamma, st.method) == ("contribution", None, None)
    one, refit = st.algorithm1(8.0), st.algorithm1(8.0, refit=True)
    assert (one.selection, one.gamma, one.method) == ("gamma", 8.0, "single")
    assert refit.method == "stls" and refit.contribution() == st
    assert one.identify(x, u, DT, s.states, s.inputs, derivative="exact", xdot=xd).settings.method == "single"
    with pytest.raises(ParameterError, match="gamma.*selection='gamma'"):
        st.with_(gamma=15.0)
    with pytest.raises(ParameterError, match="selection='gamma'"):
        gamma_sweep(x, u, DT, s.states, s.inputs, [8], st, progress=False)


def test_with_marks_only_changed_values_and_none_means_default():
    base = idf.ESTIMATION_DEFAULTS["single_stage"]
    same = idf.estimation_settings("single_stage", gamma=None, method=None)
    assert same == base and same.reason("gamma") == base.reason("gamma")
    s = idf.estimation_settings("single_stage", gamma=30.0, method="stls")
    assert s.gamma == 30.0 and s.reason("gamma") == "changed here from the default"
    assert s.reason("method") == base.reason("method")          # unchanged value, same reason
    assert base.gamma == 15.0                                     # the defaults stay frozen
    with pytest.raises(ParameterError, match="system"):
        idf.estimation_settings("three_stage")


def test_a_misspelt_setting_is_refused_by_name():
    base = idf.ESTIMATION_DEFAULTS["single_stage"]
    with pytest.raises(TypeError, match="'gama'"):
        base.with_(gama=30.0)
    with pytest.raises(TypeError, match="'ident_noise'"):
        idf.estimation_settings("single_stage", ident_noise=0.2)
    assert base.with_() == base and base.with_().reasons == base.reasons


def test_add_noise_is_seeded_and_scaled():
    s = idf.ESTIMATION_DEFAULTS["single_stage"]
    x = np.zeros((20000, 3))
    a, b = s.add_noise(x, 4), s.add_noise(x, 4)
    assert np.array_equal(a, b) and not np.array_equal(a, s.add_noise(x, 5))
    assert a.std() == pytest.approx(s.ident_noise_std, rel=0.02)
    assert np.array_equal(s.with_(ident_noise_std=0.0).add_noise(x, 4), x)


def _recovered(fit, system):
    cmp = compare_models(fit.model, get_system(system).true_model(PVParams()), rtol=0.02)
    return set(cmp.status) == {"match"}


@pytest.mark.parametrize("system", SYSTEM_NAMES)
def test_estimation_defaults_recover_the_plant_from_noisy_data(system):
    """Noise std 0.1 on every state: the estimation set-up recovers every entry of the
    plant's Xi within 2 %, with no spurious term, on each of three seeds."""
    for seed in (0, 1, 2):
        fit, _ = idf.identify_system(system, seed=seed)
        assert _recovered(fit, system), (system, seed)


def test_two_stage_noisy_needs_the_stronger_excitation():
    """With simulate.Excitation's defaults the same noisy identification fails on most
    of these seeds; and the duty dither alone hardly moves d (the boost loop cancels it),
    while the Vpv excitation does."""
    from pvdse_helpers.simulate import identification_run

    base = idf.ESTIMATION_DEFAULTS["two_stage"]
    weak = base.with_(excitation=())
    fails = sum(not _recovered(idf.identify_system("two_stage", weak, seed=s)[0], "two_stage")
                for s in (0, 1, 2, 3))
    assert fails >= 2
    d_std = {}
    for label, exc in (("default", ()), ("duty x5", (("duty", 1e-2),)),
                       ("Vpv x3", (("pv_voltage", 0.03),))):
        r = identification_run("two_stage", excitation=base.with_(excitation=exc).excitation_for(0))
        d_std[label] = r.u[:, -1].std()
    assert d_std["duty x5"] < 1.5 * d_std["default"]        # 5 times the dither, barely more d
    assert d_std["Vpv x3"] > 2 * d_std["default"]


def test_compare_summary_counts_each_status(single):
    from pvdse_helpers.identify import FeatureModel, compare_summary

    s = single[3]
    true = s.true_model(PVParams())
    assert compare_summary(true, true) == dict(match=int(true.support.sum()), off=0, missing=0,
                                               spurious=0, max_rel_error=0.0)
    xi = true.xi.copy()
    names = list(true.features.names)
    xi[names.index("I1d"), 0] *= 1.1        # off by 10 %
    xi[names.index("Vcd"), 0] = 0.0         # missing
    xi[names.index("Ipv"), 0] = 5.0         # spurious
    c = compare_summary(FeatureModel(true.features, xi), true)
    assert (c["off"], c["missing"], c["spurious"]) == (1, 1, 1)
    assert c["match"] == int(true.support.sum()) - 2
    assert c["max_rel_error"] == pytest.approx(0.1)


# ------------------------------------------------------------ derivatives: edges and alignment
def sinusoid_data(n=2000, seed=0):
    """Sinusoidal states and inputs (20-60 Hz) around the operating point, with their
    exact time derivatives: what the Savitzky-Golay derivative must reproduce."""
    s = get_system("single_stage")
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None] * DT
    xc, xa = np.array([20, 0, 20, 0, 325, 0, 1500.0]), np.array([5, 5, 5, 5, 20, 20, 30.0])
    w, ph = 2 * np.pi * rng.uniform(20, 60, 7), rng.uniform(0, 2 * np.pi, 7)
    uc, ua = np.array([330, 10, 325, 0, PVParams().w0, 20.0]), np.array([20, 20, 10, 10, 0, 3.0])
    wu = 2 * np.pi * rng.uniform(20, 60, 6)
    x = xc + xa * np.sin(w * t + ph)
    xdot = xa * w * np.cos(w * t + ph)
    u = uc + ua * np.sin(wu * t)
    return x, u, xdot, xa * w, s


def test_default_trim_drops_the_filter_edges():
    """Savitzky-Golay's edge samples (a one-sided fit) carry several times the interior
    derivative error; the default trim of half a window leaves only interior samples."""
    x, u, xdot, rate, s = sinusoid_data()
    fit = quiet_identify(x, u, DT, s.states, s.inputs, savgol_window=21, compute_cond=False)
    trim = fit.settings.trim
    assert trim == 21 // 2 and len(fit.x) == len(x) - 2 * trim
    err = np.max(np.abs(fit.xdot - xdot[trim:len(x) - trim]) / rate, axis=1)  # per sample
    assert err.max() < 2 * np.median(err), (err.max(), np.median(err))
    # the edges are indeed worse: without the trim the same bound fails
    raw = quiet_identify(x, u, DT, s.states, s.inputs, savgol_window=21, trim=0,
                         compute_cond=False)
    err0 = np.max(np.abs(raw.xdot - xdot) / rate, axis=1)
    assert err0.max() > 2 * np.median(err0)


def test_derivatives_states_and_inputs_stay_aligned():
    """Row k of the regression's xdot, x and u belong to one instant: against the exact
    signals, the best of the lags -3..3 is 0 for each (a one-sample shift of xdot costs
    over 100 times the lag-0 error here)."""
    x, u, xdot, rate, s = sinusoid_data(seed=1)
    fit = quiet_identify(x, u, DT, s.states, s.inputs, savgol_window=21, compute_cond=False)
    trim, N = fit.settings.trim, len(x)
    uscale = np.where(np.ptp(u, axis=0) > 0, np.ptp(u, axis=0), 1.0)
    for got, exact, scale in ((fit.xdot, xdot, rate), (fit.x, x, np.ptp(x, axis=0)),
                              (fit.u, u, uscale)):
        misfit = [np.sqrt(np.mean(((got - exact[trim + lag:N - trim + lag]) / scale) ** 2))
                  for lag in range(-3, 4)]
        assert int(np.argmin(misfit)) == 3, misfit


def test_the_excitation_setting_reads_in_words():
    from pvdse_helpers.identify.settings import excitation_text

    s = idf.ESTIMATION_DEFAULTS["two_stage"]
    assert s.value_text("excitation") == excitation_text(s.excitation)
    text = excitation_text((("vc_dither", 30.0), ("grid", 0.03), ("pv_voltage", 0.03)))
    assert text == "Vcd, Vcq dither 30 V RMS, grid voltage 3 % RMS, Vpv 3 % RMS, the rest as simulate.Excitation"
    assert "_" not in text.replace("simulate.Excitation", "")
    assert excitation_text(()) == "simulate.Excitation defaults"
