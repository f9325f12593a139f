"""Rules of pvdse_helpers.identify.selection pinned on small systems: the elimination
path, the knee and the exchanges against a plain re-statement of the module docstring's
rule (every re-fit a least-squares solve), and each argument of ContributionSelection
(linear data with known coefficients, a few hundred samples)."""
import inspect
import warnings
from unittest import mock

import numpy as np
import pytest
from sklearn.exceptions import ConvergenceWarning

from pvdse_helpers.identify.selection import (ContributionSelection, SupportWarning,
                                              UnsupportedModelWarning, contributions)
from pvdse_helpers.validation import ParameterError

MIN_GAIN = 1e-9          # an exchange must lower the residual by more than this share


# ------------------------------------------------------------ the rule, re-stated
class Rule:
    """One equation's selection by the docstring's steps, each re-fit by np.linalg.lstsq
    on the column-normalised library; counts the re-fits as the optimizer does."""

    def __init__(self, raw, y, ratio=2.0):
        nrm = np.linalg.norm(raw, axis=0)
        nrm[nrm == 0] = 1.0
        self.A, self.nrm, self.y, self.ratio = raw / nrm, nrm, y, ratio
        self.spread = self.A.std(axis=0)
        self.sy = y.std() or 1.0
        self.floor = 1e-10 * (float(np.sum((y - y.mean()) ** 2)) or 1.0)

    def fit(self, sup):
        b = np.zeros(self.A.shape[1])
        sup = sorted(sup)
        if sup:
            b[sup] = np.linalg.lstsq(self.A[:, sup], self.y, rcond=None)[0]
        r = self.y - self.A @ b
        return b, float(r @ r)

    def knee(self, rt, rss):
        return rt > self.ratio * max(rss, self.floor)

    def smallest(self, b, sup):
        c = np.abs(b) * self.spread / self.sy
        return min(sup, key=lambda i: (c[i], i))

    def eliminate(self, chunk, start=None):
        L = self.A.shape[1]
        sup = set(range(L))
        b, rss = self.fit(sup)
        n = 1
        if start is not None and not start.all():
            sup = set(np.flatnonzero(start))
            b, rss = self.fit(sup)
            n += 1
        path = [(len(sup), rss)]
        single = False
        while len(sup) > 1:
            m = max(1, int(chunk * len(sup)))
            c = np.abs(b) * self.spread / self.sy
            drop = sorted(sup, key=lambda i: (c[i], i))[:m]
            bt, rt = self.fit(sup - set(drop))
            n += 1
            if self.knee(rt, rss):
                if m == 1:
                    return b, path, n, rss
                single = True
                break
            sup, b, rss = sup - set(drop), bt, rt
            path.append((len(sup), rss))
        while single and len(sup) > 1:
            i = self.smallest(b, sup)
            bt, rt = self.fit(sup - {i})
            n += 1
            if self.knee(rt, rss):
                break
            sup, b, rss = sup - {i}, bt, rt
            path.append((len(sup), rss))
        return b, path, n, rss

    def refine(self, b):
        L = self.A.shape[1]
        sup = set(np.flatnonzero(b))
        b, rss = self.fit(sup)
        n, n_swap, tried = 1, 0, set()
        while sup:
            if n_swap < 2 * len(sup):
                trials = [(self.fit(sup - {i} | {k})[1], tuple(sorted(sup - {i} | {k})))
                          for i in sorted(sup) for k in range(L) if k not in sup]
                if trials:
                    best, trial = min(trials)
                    if best < rss and trial not in tried:
                        tried.add(trial)
                        bt, rt = self.fit(set(trial))
                        n += 1
                        if rt < rss * (1 - MIN_GAIN):
                            sup, b, rss = set(trial), bt, rt
                            n_swap += 1
                            continue
            if len(sup) <= 1:
                break
            i = self.smallest(b, sup)
            bt, rt = self.fit(sup - {i})
            if self.knee(rt, rss):
                break
            n += 1
            sup, b, rss = sup - {i}, bt, rt
        return b, rss, n

    def select(self, chunks=(0.5, 0.2), swaps=True, start=None):
        ends, n = [], 0
        for chunk in chunks:
            b, path, n_fit, rss = self.eliminate(chunk, start)
            if swaps:
                b, rss, n_swap = self.refine(b)
                n_fit += n_swap
            ends.append((int((b != 0).sum()), rss, len(ends), b, path))
            n += n_fit
        k, rss, _, b, _ = min(ends, key=lambda e: e[:3])
        # ends of the same size whose residuals differ by rounding alone: either path
        paths = [e[4] for e in ends if e[0] == k and abs(e[1] - rss) <= 1e-9 * rss]
        return b / self.nrm, paths, n


def correlated(seed, n=120, L=7, noise=0.1, share=0.3, amp=0.8):
    """Columns mixed from as many sources (a share of the pairs mixed with weights of std
    amp: near-collinear columns), a third of them offset (so their spreads differ), of
    scales 1e-2 to 1e2, and a derivative of 2-4 of them plus noise of noise times its std."""
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n, L))
    mix = np.eye(L) + amp * rng.standard_normal((L, L)) * (rng.random((L, L)) < share)
    raw = (z @ mix + rng.choice([0.0, 0.0, 2.0], L)) * 10.0 ** rng.integers(-2, 3, L)
    xi = np.zeros(L)
    true = rng.choice(L, rng.integers(2, 5), replace=False)
    xi[true] = rng.choice([-1, 1], len(true)) * rng.uniform(0.5, 3.0, len(true)) / np.abs(raw[:, true]).mean(0)
    y = raw @ xi
    y = y + noise * y.std() * rng.standard_normal(n)
    return raw, y


#: mild: few mixed pairs, noise 0.1; hard: half the pairs mixed, noise of the signal's std
#: (where the paths stop at wrong knees and the exchanges move them)
RECORDS = {"mild": {}, "hard": dict(n=60, L=6, noise=1.0, share=0.5, amp=2.0)}


def quiet_fit(opt, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SupportWarning)
        return opt.fit(*args, **kw)


@pytest.mark.parametrize("records", list(RECORDS))
@pytest.mark.parametrize("chunks", [(0.5,), (0.2,), (0.9,), (0.5, 0.2)])
@pytest.mark.parametrize("swaps", [False, True])
def test_the_selection_is_the_rule_restated(records, chunks, swaps):
    """On 12 records: the same support, coefficients, path and count of re-fits as the
    rule re-fitted by plain least squares at every step."""
    exchanged = 0
    for seed in range(12):
        raw, y = correlated(seed, **RECORDS[records])
        opt = quiet_fit(ContributionSelection(chunks=chunks, swaps=swaps, holdout=0.0), raw, y[:, None])
        b, paths, n = Rule(raw, y).select(chunks, swaps)
        np.testing.assert_array_equal(opt.coef_[0] != 0, b != 0, err_msg=f"seed {seed}")
        np.testing.assert_allclose(opt.coef_[0], b, rtol=1e-7, atol=1e-12 * np.abs(b).max())
        assert any([k for k, _ in opt.path_[0]] == [k for k, _ in p] and
                   np.allclose([r for _, r in opt.path_[0]], [r for _, r in p], rtol=1e-7) for p in paths)
        assert opt.n_passes_ == n, seed
        if swaps:
            plain = quiet_fit(ContributionSelection(chunks=chunks, swaps=False, holdout=0.0), raw, y[:, None])
            exchanged += not np.array_equal(plain.coef_ != 0, opt.coef_ != 0)
    if swaps and records == "hard":
        assert exchanged >= 1              # the records do exercise the exchanges


def test_a_start_support_is_eliminated_and_refined_as_the_rule_says():
    for seed in range(6):
        raw, y = correlated(seed + 20)
        start = np.random.default_rng(seed).random(raw.shape[1]) < 0.6
        start[0] = True
        opt = quiet_fit(ContributionSelection(initial_guess=start[None, :].astype(float), holdout=0.0),
                        raw, y[:, None])
        b, paths, n = Rule(raw, y).select(start=start)
        np.testing.assert_array_equal(opt.coef_[0] != 0, b != 0)
        np.testing.assert_allclose(opt.coef_[0], b, rtol=1e-7, atol=1e-12 * np.abs(b).max())
        assert [k for k, _ in opt.path_[0]] in [[k for k, _ in p] for p in paths] and opt.n_passes_ == n


@pytest.mark.xfail(strict=True, reason=(
    "an exactly repeated column makes the triangle singular, and gelsy (rank cut at eps) "
    "keeps its last pivot of rounding: the full fit also fits that direction, and its RSS "
    "falls below least squares' (1.948 against 1.964 on this record)"))
def test_the_residuals_of_a_library_with_a_repeated_column_are_least_squares():
    """A repeated column makes the triangle singular: the residual left inside it is part
    of each step's RSS."""
    rng = np.random.default_rng(11)
    x = rng.standard_normal((200, 6))
    raw = np.column_stack([x[:, :2], x[:, 1], x[:, 2:]])
    y = x[:, 0] + x[:, 1] + 0.1 * rng.standard_normal(200)
    opt = quiet_fit(ContributionSelection(holdout=0.0, swaps=False, chunks=(0.2,)), raw, y[:, None])
    full = float(np.sum((y - raw @ np.linalg.lstsq(raw, y, rcond=None)[0]) ** 2))
    assert opt.path_[0][0] == (7, pytest.approx(full, rel=1e-9))
    b, paths, _ = Rule(raw, y).select((0.2,), swaps=False)
    assert any(np.allclose([r for _, r in opt.path_[0]], [r for _, r in p], rtol=1e-9) for p in paths)


def test_an_all_zero_row_of_the_initial_guess_is_an_equation_without_terms():
    rng = np.random.default_rng(0)
    X = rng.standard_normal((100, 4))
    y = X @ np.array([[1.0, 0, 2, 0], [0, 1, 0, 0]]).T + 0.01 * rng.standard_normal((100, 2))
    guess = np.array([[1.0, 1, 1, 1], [0, 0, 0, 0]])
    for swaps in (False, True):
        opt = quiet_fit(ContributionSelection(initial_guess=guess, swaps=swaps, holdout=0.0), X, y)
        assert (opt.coef_ != 0).tolist() == [[True, False, True, False], [False] * 4]
        assert opt.path_[1] == [(0, pytest.approx(float(y[:, 1] @ y[:, 1]), rel=1e-12))]


# ------------------------------------------------------------ the knee's constants
def _orthogonal(b, noise=1.0, n=200, seed=0):
    """y = 3 q0 + b q1 + e with q0, q1 orthonormal and e orthogonal to both, |e|^2 = noise:
    removing q1 multiplies the residual by exactly 1 + b^2 / noise."""
    q = np.linalg.qr(np.random.default_rng(seed).standard_normal((n, 3)))[0]
    return q[:, :2], (3 * q[:, 0] + b * q[:, 1] + np.sqrt(noise) * q[:, 2])[:, None]


@pytest.mark.parametrize("rise, kept", [(1.9, False), (2.1, True)])
def test_the_default_ratio_is_2(rise, kept):
    theta, y = _orthogonal(np.sqrt(rise - 1.0))
    opt = ContributionSelection(holdout=0.0).fit(theta, y)
    assert (opt.coef_[0, 1] != 0) == kept


def test_a_rise_below_the_floor_is_rounding_on_exact_data():
    """Exact data (residual ~1e-28) and a term whose removal leaves 1e-12 of the variance:
    below the floor 1e-10 of the variance, so it is removed."""
    rng = np.random.default_rng(1)
    theta = rng.standard_normal((300, 3))
    y = (1e3 * (theta[:, 0] + 1e-6 * theta[:, 1]))[:, None]
    opt = ContributionSelection(holdout=0.0).fit(theta, y)
    assert (opt.coef_ != 0).tolist() == [[True, False, False]]


def test_the_documented_defaults():
    p = inspect.signature(ContributionSelection).parameters
    assert p["ratio"].default == 2.0 and tuple(p["chunks"].default) == (0.5, 0.2)
    assert p["swaps"].default is True and p["warn_fraction"].default == 0.5
    assert p["holdout"].default == 0.3 and p["heldout_margin"].default == 0.01
    assert p["max_iter"].default == 10000 and p["unbias"].default is False
    opt = ContributionSelection()
    assert opt.get_params() == {k: v.default for k, v in p.items()}


def test_swaps_by_default():
    raw, y = next((r, y) for r, y in (correlated(s) for s in range(12))
                  if Rule(r, y).select(swaps=True)[2] != Rule(r, y).select(swaps=False)[2])
    default = quiet_fit(ContributionSelection(holdout=0.0), raw, y[:, None])
    on = quiet_fit(ContributionSelection(swaps=True, holdout=0.0), raw, y[:, None])
    assert default.n_passes_ == on.n_passes_


# ------------------------------------------------------------ contributions
def test_contributions_of_a_constant_derivative_count_its_spread_as_one():
    theta = np.random.default_rng(2).standard_normal((50, 3))
    xi = np.array([[1.0], [-2.0], [0.0]])
    c = contributions(theta, xi, np.full((50, 1), 4.0))
    np.testing.assert_allclose(c[:, 0], np.abs(xi[:, 0]) * theta.std(axis=0), rtol=1e-14)


# ------------------------------------------------------------ coef_map and the fit basis
def test_coef_map_selects_on_the_physical_columns():
    rng = np.random.default_rng(3)
    raw = rng.standard_normal((300, 3)) + np.array([5.0, -2.0, 1.0])
    xi = np.array([[4.0, 0.0, 0.0], [0.0, 2.0, -1.0]])
    y = raw @ xi.T + 1e-3 * rng.standard_normal((300, 2))
    M = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, -2.0], [0.3, 0.0, 1.0]])
    opt = ContributionSelection(coef_map=M).fit(raw @ M, y)
    direct = ContributionSelection().fit(raw, y)
    np.testing.assert_array_equal(opt.coef_physical_ != 0, xi != 0)
    np.testing.assert_allclose(opt.coef_physical_, direct.coef_, rtol=1e-9)
    np.testing.assert_allclose(opt.coef_lstsq_physical_, direct.coef_lstsq_physical_, rtol=1e-9)
    np.testing.assert_allclose(opt.coef_, opt.coef_physical_ @ np.linalg.inv(M).T, rtol=1e-12)


def test_the_full_fit_and_the_explained_variance_are_their_definitions():
    rng = np.random.default_rng(4)
    raw = rng.standard_normal((400, 4)) * np.array([1e3, 1.0, 1e-2, 5.0]) + 7.0
    y = (raw @ np.array([2e-3, 1.0, 0.0, 0.0]) + 30.0 + 0.5 * rng.standard_normal(400))[:, None]
    opt = ContributionSelection(holdout=0.0).fit(raw, y)
    ls = np.linalg.lstsq(raw, y[:, 0], rcond=None)[0]
    np.testing.assert_allclose(opt.coef_lstsq_physical_[0], ls, rtol=1e-8)
    tss = float(np.sum((y[:, 0] - y[:, 0].mean()) ** 2))
    rss = [float(np.sum((y[:, 0] - raw @ c) ** 2)) for c in (ls, opt.coef_physical_[0])]
    np.testing.assert_allclose(opt.explained_[0], [1 - rss[0] / tss, 1 - rss[1] / tss], rtol=1e-9)


def test_a_zero_column_is_never_kept_and_breaks_nothing():
    rng = np.random.default_rng(5)
    raw = np.column_stack([rng.standard_normal(200), np.zeros(200), rng.standard_normal(200)])
    y = (2 * raw[:, 0] - raw[:, 2] + 1e-3 * rng.standard_normal(200))[:, None]
    opt = ContributionSelection().fit(raw, y)
    assert (opt.coef_ != 0).tolist() == [[True, False, True]]
    assert np.all(np.isfinite(opt.coef_lstsq_physical_)) and opt.coef_lstsq_physical_[0, 1] == 0.0


# ------------------------------------------------------------ fit's arguments
def test_one_dimensional_derivatives_are_one_equation():
    theta, y = _orthogonal(3.0)
    opt = ContributionSelection(holdout=0.0).fit(theta, y[:, 0])
    assert opt.coef_.shape == (1, 2) and np.count_nonzero(opt.coef_) == 2


def test_the_base_class_least_squares_is_skipped_and_a_bad_guess_refused():
    theta, y = _orthogonal(3.0)
    with mock.patch("pysindy.optimizers.base.np.linalg.lstsq", side_effect=np.linalg.lstsq) as spy:
        ContributionSelection(holdout=0.0).fit(theta, y)
        ContributionSelection(holdout=0.0, initial_guess=np.ones((1, 2))).fit(theta, y)
    assert spy.call_count == 0
    with pytest.raises(ValueError, match="initial_guess shape"):
        ContributionSelection(initial_guess=np.ones((2, 2))).fit(theta, y)


def test_sample_weight_is_honoured_and_unknown_keywords_refused():
    rng = np.random.default_rng(6)
    theta = rng.standard_normal((200, 3))
    y = (theta @ np.array([3.0, -1.0, 0.5]) + 1e-4 * rng.standard_normal(200))[:, None]
    bad = y.copy()
    bad[:40] += 10.0 * rng.standard_normal((40, 1))
    w = np.ones(200)
    w[:40] = 0.0
    opt = ContributionSelection(holdout=0.0).fit(theta, bad, sample_weight=w)
    np.testing.assert_allclose(opt.coef_, [[3.0, -1.0, 0.5]], rtol=1e-3)
    with pytest.raises(TypeError, match="not_an_option"):
        ContributionSelection().fit(theta, y, not_an_option=1)


def test_verbose_prints_each_equations_support_size(capsys):
    theta, y = _orthogonal(np.sqrt(0.5))          # q1's removal: residual x 1.5, removed
    opt = ContributionSelection(verbose=True, names=["a"], holdout=0.0).fit(theta, y)
    assert capsys.readouterr().out.splitlines() == [
        f"ContributionSelection da/dt: {np.count_nonzero(opt.coef_)} of 2 terms kept"]
    assert np.count_nonzero(opt.coef_) == 1


# ------------------------------------------------------------ the checks of the settings
@pytest.mark.parametrize("kw, text", [
    (dict(ratio=1e6 + 1.0), "parameter 'ratio' must be in"),
    (dict(ratio=2e6), "parameter 'ratio' must be in"),
    (dict(swaps="yes"), "parameter 'swaps'"),
    (dict(chunks=(0.0,)), r"parameter 'chunks\[0\]' must be in \(0, "),
    (dict(chunks=(0.5, -0.1)), r"parameter 'chunks\[1\]' must be in \(0, "),
    (dict(warn_fraction=-0.1), "parameter 'warn_fraction' must"),
    (dict(holdout=0.6), "parameter 'holdout' must"),
    (dict(heldout_margin=0.6), "parameter 'heldout_margin' must")])
def test_bad_settings_are_refused_by_their_names(kw, text):
    theta, y = _orthogonal(3.0, n=50)
    with pytest.raises(ParameterError, match=text):
        ContributionSelection(**kw).fit(theta, y)


def test_the_bounds_themselves_are_allowed():
    theta, y = _orthogonal(3.0, n=50)
    ContributionSelection(ratio=1e6, chunks=(0.9,), warn_fraction=0.0, holdout=0.5,
                          heldout_margin=0.5).fit(theta, y)


def test_invalid_max_iter_set_after_construction_is_named():
    theta, y = _orthogonal(3.0, n=50)
    for bad, why in ((0, r"in \[1, "), (2.5, "a whole number")):
        opt = ContributionSelection()
        opt.set_params(max_iter=bad)
        with pytest.raises(ParameterError, match=r"parameter 'max_iter' must be " + why):
            opt.fit(theta, y)


# ------------------------------------------------------------ the warnings
def _lost(n=3000):
    """Twenty weak terms under noise: the path removes most, and the selected support
    explains a small part of what the full fit explains."""
    rng = np.random.default_rng(3)
    theta = rng.standard_normal((n, 20))
    return theta, (theta @ np.full(20, 0.1) + rng.standard_normal(n))[:, None]


def test_the_support_warning_says_what_was_lost():
    theta, y = _lost()
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        opt = ContributionSelection(names=["Vod"], holdout=0.0).fit(theta, y)
    e_full, e_sel = opt.explained_[0]
    assert [w.category for w in rec] == [SupportWarning]
    assert str(rec[0].message) == (
        f"equation dVod/dt: the selected support explains {e_sel:.3g} of the variance, the full "
        f"least-squares fit {e_full:.3g}; the selection removed terms the data need (is the library "
        "missing a term?)")


def test_warn_fraction_is_the_share_of_the_full_fits_explained_variance():
    theta, y = _lost()
    opt = quiet_fit(ContributionSelection(holdout=0.0), theta, y)
    share = opt.explained_[0, 1] / opt.explained_[0, 0]
    for f, warns in ((0.99 * share, False), (1.01 * share, True)):
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            ContributionSelection(holdout=0.0, warn_fraction=f).fit(theta, y)
        assert bool(rec) == warns, f


def test_no_warning_when_nothing_is_lost():
    theta, y = _orthogonal(3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ContributionSelection().fit(theta, y)


def test_the_convergence_warning_says_what_to_raise():
    theta, y = _lost(n=400)
    msg = (r"^ContributionSelection stopped a path at max_iter = 2 re-fits; its support may not be "
           r"final \(raise max_iter\)$")
    with pytest.warns(ConvergenceWarning, match=msg):
        quiet_fit(ContributionSelection(max_iter=2, holdout=0.0, swaps=False), theta, y)
    with pytest.warns(ConvergenceWarning, match=msg):
        quiet_fit(ContributionSelection(max_iter=2, holdout=0.0, chunks=(0.9,)), theta, y)


def test_max_iter_counts_the_re_fits():
    """A path of n re-fits is not stopped at max_iter = n + 1."""
    theta, y = _orthogonal(0.5)
    free = ContributionSelection(holdout=0.0, chunks=(0.5,)).fit(theta, y)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        ContributionSelection(holdout=0.0, chunks=(0.5,), max_iter=free.n_passes_ + 1).fit(theta, y)


# ------------------------------------------------------------ the held-out check
def test_heldout_errors_are_shares_of_the_heldout_variance_about_its_mean():
    rng = np.random.default_rng(8)
    A = rng.standard_normal((1000, 4))
    y = (3 * A[:, 0] + A[:, 1] + 50.0 + 0.3 * rng.standard_normal(1000))[:, None]
    theta = np.column_stack([A, np.ones(1000)])
    opt = ContributionSelection(holdout=0.3).fit(theta, y)
    sel = np.flatnonzero(opt.coef_[0])
    tr, te = slice(0, 700), slice(700, None)
    tss = float(np.sum((y[te, 0] - y[te, 0].mean()) ** 2))
    errs = []
    for cols in (np.arange(5), sel):
        c = np.linalg.lstsq(theta[tr][:, cols], y[tr, 0], rcond=None)[0]
        errs.append(float(np.sum((y[te, 0] - theta[te][:, cols] @ c) ** 2)) / tss)
    np.testing.assert_allclose(opt.heldout_error_[0], errs, rtol=1e-7)
    assert opt.unsupported_.dtype == bool and not opt.unsupported_[0]


def test_heldout_errors_below_the_floor_count_as_it():
    theta, y = _orthogonal(3.0, noise=0.0)
    opt = ContributionSelection().fit(theta, y)
    np.testing.assert_allclose(opt.heldout_error_[0], [1e-10, 1e-10], rtol=1e-9)


@pytest.mark.parametrize("n, checked", [(10, True), (6, False), (9, True)])
def test_heldout_check_needs_two_rows_held_out_beside_a_full_fit(n, checked):
    """holdout 0.3 of n rows: 3 held out of 10, 2 of 6 (4 training rows for 4 columns: no
    full fit beside them), 3 of 9."""
    rng = np.random.default_rng(9)
    theta = rng.standard_normal((n, 4 if n == 6 else 3))
    y = theta[:, :1] + 0.1 * rng.standard_normal((n, 1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        opt = ContributionSelection(holdout=0.3).fit(theta, y)
    assert np.isfinite(opt.heldout_error_).all() == checked


def test_the_unsupported_warning_says_what_to_try():
    rng = np.random.default_rng(7)
    theta = rng.standard_normal((3000, 8))
    y = rng.standard_normal((3000, 1))
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        opt = ContributionSelection(names=["v"]).fit(theta, y)
    e_full, e_sel = opt.heldout_error_[0]
    msgs = [str(w.message) for w in rec if w.category is UnsupportedModelWarning]
    assert msgs == [
        f"equation dv/dt: on the held-out last 30% of the record the selected model leaves "
        f"{e_sel:.3g} of the derivative's variance unexplained, least squares on the whole library "
        f"{e_full:.3g}; the record does not support this model (try a longer or less noisy record, "
        "a wider smoothing window, or several records)"]
