"""The book's two selection rules as first-class pysindy optimizers, in the style of
pysindy's generic optimizer tests: every constructor argument pysindy users pass is
accepted, honoured and round-trips through get_params / set_params / clone; a re-fit
stopped at max_iter warns; nothing a user sets is silently discarded."""
import warnings

import numpy as np
import pysindy as ps
import pytest
from sklearn.base import clone
from sklearn.exceptions import ConvergenceWarning

from pvdse_helpers.identify import Algorithm1
from pvdse_helpers.identify.selection import ContributionSelection
from pvdse_helpers.validation import ParameterError

OPTIMIZERS = [Algorithm1, ContributionSelection]
COMMON = dict(normalize_columns=True, copy_X=False, initial_guess=None, verbose=True, unbias=True,
              max_iter=7)


def _data(seed=0, n=600):
    """y = X @ coef with three active columns of very different scales, plus noise."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, 6)) * np.array([1.0, 100.0, 0.01, 1.0, 5.0, 1.0])
    coef = np.array([[2.0, 0.03, 0.0, 0.0, -1.5, 0.0],
                     [0.0, 0.0, 300.0, -4.0, 0.0, 0.0]])
    y = X @ coef.T + 1e-3 * rng.standard_normal((n, 2))
    return X, y, coef


@pytest.mark.parametrize("cls", OPTIMIZERS)
def test_constructor_takes_pysindys_common_arguments_and_round_trips(cls):
    opt = cls(**COMMON)
    params = opt.get_params()
    for k, v in COMMON.items():
        assert params[k] == v if v is not None else params[k] is None, k
    twin = clone(opt)
    assert twin.get_params() == params
    opt.set_params(max_iter=3, normalize_columns=False)
    assert opt.get_params()["max_iter"] == 3 and opt.normalize_columns is False


def test_algorithm1s_method_is_the_knobs_name_and_round_trips():
    opt = Algorithm1(gamma=40.0, method="stls")
    params = opt.get_params()
    assert params["method"] == "stls" and "mode" not in params
    assert clone(opt).method == "stls"
    X, y, _ = _data()
    assert clone(opt).fit(X, y).n_passes_ > 1                   # stls re-fits
    opt.set_params(method="single")
    assert opt.method == "single" and opt.fit(X, y).n_passes_ == 1
    with pytest.raises(ParameterError, match=r"parameter 'method' must be one of \['single', 'stls'\]"):
        Algorithm1(method="lasso").fit(X, y)


@pytest.mark.parametrize("cls", OPTIMIZERS)
def test_fits_inside_sindy_and_recovers_the_support(cls):
    X, y, coef = _data()
    kw = dict(gamma=200.0, method="stls") if cls is Algorithm1 else {}
    opt = cls(**kw).fit(X, y)
    np.testing.assert_array_equal(opt.coef_ != 0, coef != 0)
    np.testing.assert_allclose(opt.coef_, coef, rtol=1e-2, atol=1e-6)
    t = np.arange(300) * 1e-2
    xs = np.column_stack([np.sin(t), np.cos(t)])
    model = ps.SINDy(optimizer=cls(**kw), feature_library=ps.PolynomialLibrary(degree=1))
    model.fit(xs, t=t)
    assert model.coefficients().shape == (2, 3)


@pytest.mark.parametrize("cls", OPTIMIZERS)
def test_copy_x_leaves_the_data_alone(cls):
    X, y, _ = _data()
    before = X.copy()
    kw = dict(gamma=200.0) if cls is Algorithm1 else {}
    cls(copy_X=True, normalize_columns=True, **kw).fit(X, y)
    np.testing.assert_array_equal(X, before)


def test_algorithm1_normalize_columns_thresholds_the_unit_norm_coefficients():
    """With normalize_columns the relative threshold compares the coefficients of the
    unit-norm columns: the 0.03 coefficient of the column of scale 100 (3 on the
    unit-norm column) then survives a gamma the physical rule removes it at."""
    X, y, coef = _data()
    phys = Algorithm1(gamma=10.0).fit(X, y)
    norm = Algorithm1(gamma=10.0, normalize_columns=True).fit(X, y)
    assert phys.coef_[0, 1] == 0.0 and norm.coef_[0, 1] != 0.0
    assert norm.coef_[0, 1] == pytest.approx(0.03, rel=1e-2)       # scaled back to physical units


def test_algorithm1_initial_guess_is_what_it_thresholds():
    X, y, _ = _data()
    guess = np.array([[1.0, 0.5, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.9, 0.0, 0.0]])
    opt = Algorithm1(gamma=1.5, initial_guess=guess).fit(X, y)
    np.testing.assert_array_equal(opt.coef_lstsq_physical_, guess)
    np.testing.assert_array_equal(opt.coef_ != 0, np.abs(guess) >= np.abs(guess).max(axis=1, keepdims=True) / 1.5)
    assert opt.initial_guess is guess                                # kept as the user set it


def test_algorithm1_unbias_refits_the_single_pass():
    X, y, _ = _data(seed=3)
    single = Algorithm1(gamma=30.0).fit(X, y)
    unb = Algorithm1(gamma=30.0, unbias=True).fit(X, y)
    np.testing.assert_array_equal(single.coef_ != 0, unb.coef_ != 0)
    for j in range(2):
        s = np.flatnonzero(unb.coef_[j])
        np.testing.assert_allclose(unb.coef_[j, s], np.linalg.lstsq(X[:, s], y[:, j], rcond=None)[0],
                                   rtol=1e-9)


def test_algorithm1_warns_when_stls_stops_at_max_iter():
    X, y, _ = _data()
    X = X + np.random.default_rng(1).standard_normal(X.shape) * 0.5     # a support that moves
    with pytest.warns(ConvergenceWarning, match="max_iter = 1"):
        Algorithm1(gamma=40.0, method="stls", max_iter=1).fit(X, y)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        Algorithm1(gamma=40.0, method="stls", max_iter=50).fit(X, y)     # converges: no warning
        Algorithm1(gamma=40.0, method="single", max_iter=1).fit(X, y)    # one pass is the method


def test_contribution_initial_guess_starts_the_path_from_its_support():
    X, y, coef = _data()
    guess = np.where(coef != 0, 1.0, 0.0)
    guess[0, 3] = 1.0                                                  # one extra term to remove
    opt = ContributionSelection(initial_guess=guess).fit(X, y)
    np.testing.assert_array_equal(opt.coef_ != 0, coef != 0)
    assert opt.initial_guess is guess
    assert all(p[0][0] == int((guess[j] != 0).sum()) for j, p in enumerate(opt.path_))
    full = ContributionSelection().fit(X, y)
    assert full.path_[0][0][0] == X.shape[1] and full.initial_guess is None


def test_contribution_max_iter_bounds_the_path_and_warns():
    X, y, _ = _data()
    with pytest.warns(ConvergenceWarning, match="max_iter = 1"):
        ContributionSelection(max_iter=1).fit(X, y)


@pytest.mark.parametrize("cls", OPTIMIZERS)
def test_verbose_prints_and_quiet_does_not(cls, capsys):
    X, y, _ = _data()
    kw = dict(gamma=200.0, method="stls") if cls is Algorithm1 else {}
    cls(verbose=True, **kw).fit(X, y)
    assert "kept" in capsys.readouterr().out
    cls(**kw).fit(X, y)
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("cls", OPTIMIZERS)
def test_bad_max_iter_is_named(cls):
    with pytest.raises(ValueError, match="max_iter"):
        cls(max_iter=0)
