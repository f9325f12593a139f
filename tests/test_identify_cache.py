"""The identification cache (pvdse_helpers/identify/cache.py): a result stored under the
digest of its arguments and of the code, read back equal, warning as a fresh one does;
another argument, another code or a damaged entry computes again."""
from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest

from pvdse_helpers import build as B
from pvdse_helpers.identify import cache as C
from pvdse_helpers.identify import fit as F
from pvdse_helpers.identify import identify


@pytest.fixture
def record():
    rng = np.random.default_rng(0)
    t = np.arange(2000) * 1e-3
    u = np.column_stack([np.sin(7 * t), np.ones_like(t)])          # the second never varies
    x = np.zeros((len(t), 2))
    for k in range(1, len(t)):
        x[k] = x[k - 1] + 1e-3 * np.array([-3 * x[k - 1, 0] + u[k - 1, 0],
                                           x[k - 1, 0] - 2 * x[k - 1, 1]])
    return x + 1e-6 * rng.standard_normal(x.shape), u


@pytest.fixture
def counted(monkeypatch, tmp_path):
    """The cache on, in tmp_path, and the number of computed identifications."""
    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path / "cache"))
    calls = []
    inner = F.identify.uncached

    @functools.wraps(inner)              # the signature the cache binds is identify's
    def counting(*a, **k):
        calls.append(1)
        return inner(*a, **k)

    wrapped = C.cached(counting)
    return wrapped, calls, tmp_path / "cache"


def _fit(fn, x, u, **kw):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        fit = fn(x, u, 1e-3, ("a", "b"), ("s", "c"), library="linear", **kw)
    # ResourceWarnings are left out: the garbage collector may close another test's file
    # during the fit, and its warning is not the fit's
    return fit, sorted({str(m.message) for m in w if not issubclass(m.category, ResourceWarning)})


def test_a_stored_result_is_read_back_equal_and_warns_again(counted, record):
    fn, calls, folder = counted
    x, u = record
    first, warned = _fit(fn, x, u)
    again, warned_again = _fit(fn, x, u)
    assert len(calls) == 1 and len(list(folder.rglob("*.pkl"))) == 1
    np.testing.assert_array_equal(again.model.xi, first.model.xi)
    np.testing.assert_array_equal(again.model.rhs(x[:5], u[:5]), first.model.rhs(x[:5], u[:5]))
    np.testing.assert_array_equal(again.predict_pysindy(x[:5], u[:5]), first.predict_pysindy(x[:5], u[:5]))
    assert not hasattr(again.sindy.optimizer, "Theta_")         # stored without the fit's arrays
    assert isinstance(again.settings, F.FitSettings) and again.settings == first.settings
    assert again.settings.constant_inputs == ("c",) and again.settings.library == "linear"
    assert warned and warned_again == warned                 # e.g. the input that never varies
    assert C.use_counts(folder) == {"computed": 1, "reused": 1}


def test_another_argument_or_sample_is_another_entry(counted, record):
    fn, calls, folder = counted
    x, u = record
    _fit(fn, x, u)
    _fit(fn, x, u, savgol_window=31)
    y = x.copy()
    y[100, 1] += 1e-9
    _fit(fn, y, u)
    assert len(calls) == 3 and len(list(folder.rglob("*.pkl"))) == 3


def test_a_change_of_code_is_another_key(monkeypatch, record):
    x, u = record
    args = dict(x=x, u=u, dt=1e-3, state_names=("a", "b"))
    before = C.key_of(args)
    monkeypatch.setattr(C, "code_key", lambda: b"other code")
    assert C.key_of(args) != before


@pytest.mark.parametrize("damage", [lambda b: b[:len(b) // 2], lambda b: b[:-1] + bytes([b[-1] ^ 1]),
                                    lambda b: b"rubbish"])
def test_a_damaged_entry_is_computed_again_and_replaced(counted, record, damage):
    fn, calls, folder = counted
    x, u = record
    first, _ = _fit(fn, x, u)
    (entry,) = folder.rglob("*.pkl")
    good = entry.read_bytes()
    entry.write_bytes(damage(good))
    again, _ = _fit(fn, x, u)
    assert len(calls) == 2
    np.testing.assert_array_equal(again.model.xi, first.model.xi)
    assert C._load(entry)["result"].model.xi.tolist() == first.model.xi.tolist()   # replaced whole


def test_without_the_variable_nothing_is_stored(monkeypatch, tmp_path, record):
    monkeypatch.delenv(C.CACHE_ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    x, u = record
    identify(x, u, 1e-3, ("a", "b"), ("s", "c"), library="linear")
    assert not list(tmp_path.rglob("*.pkl"))


def test_inside_disabled_a_fit_runs_and_the_variable_comes_back(counted, record):
    fn, calls, folder = counted
    x, u = record
    _fit(fn, x, u)
    with C.disabled():
        _fit(fn, x, u)
        _fit(fn, x, u)
    assert len(calls) == 3 and C.use_counts(folder) == {"computed": 1, "reused": 0}   # both timed fits ran
    _fit(fn, x, u)
    assert len(calls) == 3 and C.use_counts(folder) == {"computed": 1, "reused": 1}


def test_an_argument_the_key_cannot_name_runs_uncached(counted, record):
    x, u = record
    assert C.key_of({"x": x, "f": object()}) is None


def test_the_build_names_the_same_variable():
    assert B.IDENT_CACHE_ENV == C.CACHE_ENV
    env = B.kernel_env("claims", ident_cache="/somewhere")
    assert env[C.CACHE_ENV] == "/somewhere"
