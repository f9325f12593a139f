"""pvdse_helpers.identify.coefficient_uncertainty: a bootstrap of an identification, on a
known linear system with sensor noise."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pvdse_helpers.identify import CoefficientUncertainty, coefficient_uncertainty, identify
from pvdse_helpers.identify.uncertainty import default_block
from pvdse_helpers.seeding import PURPOSES
from pvdse_helpers.validation import ParameterError

DT, N = 1e-3, 3000
#: x' = A x + B u; the third input ``r`` is white noise the plant never sees
A = np.array([[-5.0, 2.0], [-1.0, -4.0]])
B = np.array([[3.0, 0.0, 0.0], [0.0, 1.5, 0.0]])
STATES, INPUTS = ["x1", "x2"], ["u1", "u2", "r"]


def _inputs(t):
    return np.array([np.sin(2 * np.pi * 3 * t) + 0.5 * np.sin(2 * np.pi * 7 * t + 1),
                     np.cos(2 * np.pi * 2 * t) + 0.4 * np.sin(2 * np.pi * 9 * t)])


def _record():
    t = np.arange(N) * DT
    sol = solve_ivp(lambda tt, z: A @ z + B[:, :2] @ _inputs(tt), (0, t[-1]), [0.5, -0.5],
                    t_eval=t, rtol=1e-10, atol=1e-12)
    return sol.y.T, _inputs(t).T


X_TRUE, U_SMOOTH = _record()
#: Xi of the plant, (features, states): the linear library's columns are x1, x2, u1, u2, r
TRUE_XI = np.vstack([A.T, B.T])


def fit_of(noise_std, seed, selection="contribution", **kw):
    rng = np.random.default_rng(seed)
    u = np.column_stack([U_SMOOTH, rng.standard_normal(N)])
    x = X_TRUE + noise_std * rng.standard_normal(X_TRUE.shape)
    opts = dict(selection="gamma", gamma=20.0, method="stls") if selection == "gamma" else {}
    return identify(x, u, DT, STATES, INPUTS, library="linear", savgol_window=21, **opts, **kw)


@pytest.fixture(scope="module")
def noisy():
    fit = fit_of(1e-3, 0)
    return fit, coefficient_uncertainty(fit, 100, seed=1, progress=False)


def test_the_library_is_the_plants():
    fit = fit_of(0.0, 0)
    assert list(fit.features.names) == ["x1", "x2", "u1", "u2", "r"]
    assert np.allclose(fit.model.xi, TRUE_XI, atol=1e-3)


@pytest.mark.parametrize("selection", ["contribution", "gamma"])
def test_true_terms_are_kept_and_bracketed_the_noise_input_is_not(selection):
    """Over three records, every true term is kept by (nearly) every resample and its
    5-95 % interval holds the true value in most cases; the noise input ``r`` is rarely
    kept."""
    true = TRUE_XI != 0
    covered, total = 0, 0
    for seed in range(3):
        fit = fit_of(1e-3, seed, selection)
        cu = coefficient_uncertainty(fit, 60, seed=seed, progress=False)
        assert (cu.inclusion[true] >= 0.95).all(), cu.table()
        assert (cu.inclusion[~true] <= 0.2).all(), cu.table()
        assert (cu.inclusion[4] <= 0.1).all(), cu.table()          # r, in both equations
        inside = (cu.low[true] <= TRUE_XI[true]) & (TRUE_XI[true] <= cu.high[true])
        covered, total = covered + int(inside.sum()), total + int(true.sum())
    assert covered >= 0.7 * total, (covered, total)


def test_the_spread_shrinks_with_the_noise():
    true = TRUE_XI != 0
    for seed in range(3):
        spread = [np.median(coefficient_uncertainty(fit_of(s, seed), 30, seed=seed,
                                                    progress=False).std[true])
                  for s in (1e-3, 3e-4, 1e-4)]
        assert spread[0] > spread[1] > spread[2] > 0, spread


def test_blocks_are_nearer_the_actual_spread_than_single_rows(noisy):
    """The spread over 20 other noise draws against each scheme's bootstrap spread. Here
    the regressors are slow against the smoothing window, and the differentiated noise
    nearly cancels over its lags, so both schemes overstate the spread; single rows more,
    blocks (which see part of the cancellation) less. On the PV record, whose residuals
    are correlated the other way, rows understate it (benchmarks/bench_uncertainty.py)."""
    fit, blocks = noisy
    rows = coefficient_uncertainty(fit, 100, resampling="rows", seed=1, progress=False)
    assert rows.block == 1 and blocks.block == default_block(fit) == 4 * 21
    true = TRUE_XI != 0
    actual = np.array([fit_of(1e-3, s).model.xi for s in range(1, 21)]).std(axis=0, ddof=1)[true]
    r_rows, r_blocks = np.median(rows.std[true] / actual), np.median(blocks.std[true] / actual)
    assert r_rows > r_blocks >= 1, (r_rows, r_blocks)


def test_result_and_table(noisy):
    fit, cu = noisy
    assert isinstance(cu, CoefficientUncertainty)
    assert cu.draws.shape == (100, 5, 2) and cu.n_models == 100
    assert np.array_equal(cu.value, fit.model.xi) and np.array_equal(cu.kept, fit.support)
    assert np.allclose(cu.inclusion, (cu.draws != 0).mean(axis=0))
    t = cu.table()
    assert list(t.columns) == ["state", "feature", "value", "kept", "inclusion", "low", "high", "std"]
    assert len(t) == 10 and list(t.state) == ["x1"] * 5 + ["x2"] * 5
    row = t.set_index(["state", "feature"]).loc[("x2", "u2")]
    assert row.value == fit.model.coefficient("u2", "x2")
    assert row.low <= row.high and row["std"] > 0
    kept = cu.table(kept_only=True)
    assert len(kept) == int(fit.support.sum()) and kept.kept.all()
    # a term never kept has no spread
    never = cu.inclusion == 0
    assert never.any() and np.isnan(cu.low[never]).all() and np.isnan(cu.std[never]).all()


def test_fixed_support_refits_only_the_selected_terms(noisy):
    fit, _ = noisy
    cu = coefficient_uncertainty(fit, 20, reselect=False, seed=0, progress=False)
    assert np.array_equal(cu.inclusion, fit.support.astype(float))
    assert not cu.reselect


def test_fraction_below_one_widens_the_spread(noisy):
    fit, full = noisy
    half = coefficient_uncertainty(fit, 100, fraction=0.25, seed=1, progress=False)
    true = TRUE_XI != 0
    assert np.median(half.std[true] / full.std[true]) > 1.3


def test_conditioned_library_gives_physical_coefficients():
    """The centred library (its optimizer fits other coefficients, and adds the constant
    feature '1') gives the raw library's physical draws: the re-fit of Algorithm 1 (stls)
    on the support acts on the physical columns."""
    raw, cond = fit_of(1e-3, 0, "gamma"), fit_of(1e-3, 0, "gamma", conditioned=True)
    opt = cond.sindy.optimizer
    assert cond.features.names[0] == "1" and not np.allclose(opt.coef_, opt.coef_physical_)
    a = coefficient_uncertainty(raw, 20, seed=3, progress=False)
    b = coefficient_uncertainty(cond, 20, seed=3, progress=False)
    assert (b.draws[:, 0] == 0).all()
    assert np.allclose(b.draws[:, 1:], a.draws, rtol=1e-9, atol=1e-12)


def test_seed_reproducibility(noisy):
    fit, _ = noisy
    one = coefficient_uncertainty(fit, 15, seed=7, progress=False)
    two = coefficient_uncertainty(fit, 15, seed=7, progress=False)
    other = coefficient_uncertainty(fit, 15, seed=8, progress=False)
    # an int seed is the stream (seed, "bootstrap") of pvdse_helpers.seeding: numpy's
    # SeedSequence of the seed with that purpose's code as its spawn key
    stream = np.random.SeedSequence(7, spawn_key=(PURPOSES["bootstrap"],))
    gen = coefficient_uncertainty(fit, 15, seed=np.random.default_rng(stream), progress=False)
    assert np.array_equal(one.draws, two.draws) and np.array_equal(one.draws, gen.draws)
    assert not np.array_equal(one.draws, other.draws)


@pytest.mark.parametrize("kwargs, name", [
    (dict(n_models=5), "n_models"),
    (dict(n_models=20.5), "n_models"),
    (dict(fraction=0.0), "fraction"),
    (dict(fraction=1.5), "fraction"),
    (dict(resampling="iid"), "resampling"),
    (dict(block=0), "block"),
    (dict(block=10 ** 6), "block"),
    (dict(resampling="rows", block=5), "block"),
    (dict(quantiles=(0.9, 0.1)), r"quantiles\[1\]"),
    (dict(quantiles=(0.05,)), "quantiles"),
    (dict(quantiles=(-0.1, 0.9)), r"quantiles\[0\]"),
    (dict(seed=-1), "seed"),
    (dict(reselect="yes"), "reselect"),
])
def test_bad_inputs_name_the_parameter(noisy, kwargs, name):
    fit, _ = noisy
    with pytest.raises(ParameterError, match=name):
        coefficient_uncertainty(fit, **{"n_models": 20, "progress": False, **kwargs})


def test_a_non_fit_is_refused():
    with pytest.raises(ParameterError, match="'fit' must be an IdentifiedModel"):
        coefficient_uncertainty(np.zeros((10, 2)))


def test_a_cached_fit_gives_the_same_bootstrap(monkeypatch, tmp_path):
    """identify() results stored by the build's cache (their fit-time arrays left out)
    serve as well as fresh ones."""
    from pvdse_helpers.identify.cache import CACHE_ENV

    fresh = coefficient_uncertainty(fit_of(1e-3, 0, "gamma"), 10, seed=2, progress=False)
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    fit_of(1e-3, 0, "gamma")                      # computed and stored
    stored = fit_of(1e-3, 0, "gamma")             # read back
    assert "Theta_" not in vars(stored.sindy.optimizer)
    again = coefficient_uncertainty(stored, 10, seed=2, progress=False)
    assert np.array_equal(fresh.draws, again.draws)
