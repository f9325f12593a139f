"""The batched engine: every filter of a batch equals its single run, spans, errors."""
import numpy as np
import pytest

from pvdse_helpers.estimate import (FilterDivergedError, UKFSettings, run_ukf, run_ukf_batch)
from pvdse_helpers.features import FeatureModel
from pvdse_helpers.validation import ParameterError

from test_estimate import DT, single_stage_record


def _models():
    """The physics model, a scaled copy, and a sparser copy (fewer features kept): models
    whose compiled arrays have different shapes, padded in the batch."""
    m, t, u, x, y = single_stage_record(N=800, seed=0)
    xi2 = m.xi.copy()
    xi2[np.abs(xi2) < np.abs(xi2).max() / 50] = 0.0
    return [m, FeatureModel(m.features, 1.01 * m.xi), FeatureModel(m.features, xi2), m]


def test_batch_equals_single_runs_to_1e_12():
    models = _models()
    B = len(models)
    recs = [single_stage_record(N=800, seed=s) for s in range(B)]
    t, u = recs[0][1], recs[0][2]
    y = np.stack([r[4] for r in recs])
    xt = np.stack([r[3] for r in recs])
    rng = np.random.default_rng(3)
    x0 = xt[:, 0] + rng.normal(0, 0.5, (B, 7))
    settings = [UKFSettings(Q=q) for q in (1e-4, 1e-4, 1e-3, 1e-5)]
    batch = run_ukf_batch(models, t, u, y, x0, np.eye(7), settings, x_true=xt, progress=False)
    assert len(batch) == B
    for b in range(B):
        one = run_ukf(models[b], t, u, y[b], x0[b], np.eye(7), settings[b], x_true=xt[b],
                      progress=False)
        for f in ("x", "P_diag", "innovation", "S", "nis", "nees"):
            np.testing.assert_allclose(getattr(batch[b], f), getattr(one, f), rtol=0, atol=1e-12,
                                       err_msg=f"filter {b}, {f}")
        assert batch[b].jitter_count == one.jitter_count
    # the filters differ from each other (the comparison is not between equal runs)
    assert np.abs(batch[0].x - batch[3].x).max() > 1e-3


def test_spans_start_filters_later_on_the_grid():
    m, t, u, x, y = single_stage_record(N=600, seed=1)
    k = 250
    x0 = np.stack([x[0], x[k] + 0.1])
    res = run_ukf_batch(m, t, u, np.stack([y, y]), x0, np.eye(7), UKFSettings(Q=1e-4),
                        spans=[(0, k + 1), (k, 600)], progress=False)
    a = run_ukf(m, t[:k + 1], u[:k + 1], y[:k + 1], x0[0], np.eye(7), UKFSettings(Q=1e-4), progress=False)
    b = run_ukf(m, t[k:], u[k:], y[k:], x0[1], np.eye(7), UKFSettings(Q=1e-4), progress=False)
    np.testing.assert_allclose(res[0].x, a.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res[1].x, b.x, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(res[1].t, t[k:])


def test_a_diverging_filter_is_named():
    ok = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0}, "b": {"b": -1.0}})
    bad = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0}, "b": {"b": 5000.0}})
    N = 200
    t = np.arange(N) * DT
    s = UKFSettings(measured=("a",), R=1e-2, Q=0.0)
    with pytest.raises(FilterDivergedError, match=r"filter 1 of the batch: .*state b") as info:
        run_ukf_batch([ok, bad], t, np.zeros((N, 1)), np.zeros((2, N, 1)), [[0.0, 1.0]] * 2,
                      np.eye(2), s, progress=False)
    assert info.value.filter == 1 and info.value.state == "b"


@pytest.mark.parametrize("chunk", [7, 5000])
def test_a_diverged_filter_is_returned_and_the_others_run_on(chunk):
    """``on_divergence="return"``: the diverged filter's place holds the error its single
    run raises (same step, time and state, the filter's index), and every other filter
    equals its single run over the whole record, also when the divergence falls in the
    middle of a chunk of the others (chunk 7) or in the only one (chunk 5000)."""
    ok = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0, "u": 1.0}, "b": {"b": -1.0}})
    bad = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0}, "b": {"b": 5000.0}})
    N = 200
    t = np.arange(N) * DT
    u = np.sin(np.arange(N) * 0.05)[:, None]
    y = np.random.default_rng(4).normal(0, 0.1, (3, N, 1))
    s = UKFSettings(measured=("a",), R=1e-2, Q=1e-6)
    x0 = [[0.0, 1.0]] * 3
    res = run_ukf_batch([ok, bad, ok], t, u, y, x0, np.eye(2), s, progress=False, chunk=chunk,
                        on_divergence="return")
    with pytest.raises(FilterDivergedError) as single:
        run_ukf(bad, t, u, y[1], x0[1], np.eye(2), s, progress=False)
    assert isinstance(res[1], FilterDivergedError) and res[1].filter == 1
    assert str(res[1]) == str(single.value)
    assert (res[1].step, res[1].state) == (single.value.step, single.value.state)
    for b in (0, 2):
        one = run_ukf(ok, t, u, y[b], x0[b], np.eye(2), s, progress=False)
        np.testing.assert_array_equal(res[b].x, one.x)
        assert len(res[b].x) == N
    with pytest.raises(FilterDivergedError, match="filter 1 of the batch"):
        run_ukf_batch([ok, bad, ok], t, u, y, x0, np.eye(2), s, progress=False, chunk=chunk)
    # the first filter diverging, on a span of its own: its estimates until then and the
    # states it kept before, on its own span
    k = single.value.step
    first = run_ukf_batch([bad, ok], t, u, y[[1, 0]], x0[:2], np.eye(2), s, spans=[(0, N), (5, N)],
                          keep=[(k - 1,), ()], progress=False, chunk=chunk, on_divergence="return")
    err = first[0]
    assert isinstance(err, FilterDivergedError) and err.filter == 0 and len(err.x) == N
    np.testing.assert_array_equal(err.x[:k], res[1].x[:k])
    assert np.isnan(err.x[k + 1:]).all() and set(err.kept) == {k - 1}
    np.testing.assert_array_equal(err.kept[k - 1][0], res[1].x[k - 1])
    assert len(first[1].x) == N - 5
    with pytest.raises(ParameterError, match="'on_divergence'.*raise.*return"):
        run_ukf_batch([ok, bad, ok], t, u, y, x0, np.eye(2), s, progress=False, on_divergence="skip")


def test_bad_batch_input_gets_clear_errors():
    m, t, u, x, y = single_stage_record(N=50, seed=0)
    ys = np.stack([y, y])
    x0 = np.stack([x[0], x[0]])
    with pytest.raises(ParameterError, match="'y' must have shape"):
        run_ukf_batch(m, t, u, y, x0, np.eye(7), progress=False)
    with pytest.raises(ParameterError, match="'x0' must have shape"):
        run_ukf_batch(m, t, u, ys, x[0], np.eye(7), progress=False)
    with pytest.raises(ParameterError, match=r"settings\[1\].dt"):
        run_ukf_batch(m, t, u, ys, x0, np.eye(7), [UKFSettings(), UKFSettings(dt=2e-4)], progress=False)
    with pytest.raises(ParameterError, match="'spans'"):
        run_ukf_batch(m, t, u, ys, x0, np.eye(7), spans=[(0, 50), (49, 50)], progress=False)
    yn = ys.copy()
    yn[1, 7, 2] = np.inf
    with pytest.raises(ParameterError, match=r"'y' must be finite or NaN \(a dropout\); y\[1, 7, 2\]"):
        run_ukf_batch(m, t, u, yn, x0, np.eye(7), progress=False)
    with pytest.raises(ParameterError, match="switches models"):
        run_ukf_batch([[(0.0, m), (0.002, m)]], t, u, ys, x0, np.eye(7), progress=False)


def test_a_restart_equals_a_second_run_from_the_reset_state():
    m, t, u, x, y = single_stage_record(N=600, seed=2)
    k = 300
    s = UKFSettings(Q=1e-4)
    ys, x0 = np.stack([y, y]), np.stack([x[0], x[0]])
    res = run_ukf_batch(m, t, u, ys, x0, np.eye(7), s, x_true=x, chunk=128,
                        restarts=[None, (k, ("Iod", "Ioq"))], progress=False)
    a = run_ukf(m, t[:k + 1], u[:k + 1], y[:k + 1], x[0], np.eye(7), s, x_true=x[:k + 1], progress=False)
    xk = a.x[k].copy()
    xk[[2, 3]] = 0.0
    b = run_ukf(m, t[k:], u[k:], y[k:], xk, np.diag(a.P_diag[k]), s, x_true=x[k:], progress=False)
    for f in ("x", "P_diag", "nees"):
        joined = np.concatenate([getattr(a, f)[:k], getattr(b, f)])
        np.testing.assert_allclose(getattr(res[1], f), joined, rtol=1e-12, atol=1e-12, err_msg=f)
    for f in ("innovation", "S", "nis"):
        joined = np.concatenate([getattr(a, f), getattr(b, f)])
        np.testing.assert_allclose(getattr(res[1], f), joined, rtol=0, atol=1e-12, err_msg=f)
    assert res[1].switch_steps == [1, k + 1] and res[0].switch_steps == [1]
    np.testing.assert_array_equal(res[0].x[:k], res[1].x[:k])   # the same run before it
    assert np.abs(res[0].x[k + 1:] - res[1].x[k + 1:]).max() > 1e-3


def test_bad_restarts_are_refused_naming_the_filter():
    m, t, u, x, y = single_stage_record(N=50, seed=0)
    ys, x0 = np.stack([y, y]), np.stack([x[0], x[0]])
    with pytest.raises(ParameterError, match="'restarts' must hold 2"):
        run_ukf_batch(m, t, u, ys, x0, np.eye(7), restarts=[None], progress=False)
    with pytest.raises(ParameterError, match=r"restarts\[1\] step"):
        run_ukf_batch(m, t, u, ys, x0, np.eye(7), restarts=[None, (49, ("Iod",))], progress=False)
    with pytest.raises(ParameterError, match=r"restarts\[0\].*unknown state 'Ix'"):
        run_ukf_batch(m, t, u, ys, x0, np.eye(7), restarts=[(10, ("Ix",)), None], progress=False)


def test_batches_sharing_the_threads_equal_their_own_calls():
    """run_ukf_batches: batches of other states and sizes, stepped together by the shared
    scheduler (small chunks, so the threads interleave them), give each call's results."""
    from pvdse_helpers.estimate import run_ukf_batches

    models = _models()[:3]
    recs = [single_stage_record(N=700, seed=s) for s in range(3)]
    t, u = recs[0][1], recs[0][2]
    y7, xt = np.stack([r[4] for r in recs]), np.stack([r[3] for r in recs])
    x0 = xt[:, 0] + 0.3
    two = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"b": 1.0}, "b": {"a": -4.0}})
    y2 = np.random.default_rng(5).normal(0, 0.1, (2, 700, 1))
    s2 = UKFSettings(dt=DT, measured=("a",), R=[[1e-2]], Q=1e-4)
    calls = [dict(models=models, t=t, u=u, y=y7, x0=x0, P0=np.eye(7), settings=UKFSettings(Q=1e-4),
                  x_true=xt, chunk=37),
             dict(models=two, t=t, u=np.zeros((700, 1)), y=y2, x0=np.zeros((2, 2)), P0=np.eye(2),
                  settings=s2, chunk=53)]
    together = run_ukf_batches(calls, progress=False)
    assert [len(r) for r in together] == [3, 2]
    for call, res in zip(calls, together):
        alone = run_ukf_batch(**call, progress=False)
        for a, b in zip(res, alone):
            for f in ("x", "P_diag", "nis"):
                np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert np.abs(together[0][0].x - together[0][2].x).max() > 1e-3
    with pytest.raises(ParameterError, match=r"calls\[1\].*'x0'"):
        run_ukf_batches([calls[0], dict(calls[1], x0=np.zeros((3, 2)))], progress=False)
    with pytest.raises(ParameterError, match="calls"):
        run_ukf_batches([], progress=False)


def test_kept_states_start_the_switched_filter_of_a_model_schedule():
    """A filter kept at sample k and a second filter of the new model started there from
    its (x, P) give, joined, exactly the run whose ModelSchedule switches at t[k]; the
    kept samples do not change the run (its chunks end on them), and a kept sample outside
    the span is refused by name."""
    from pvdse_helpers.estimate import ModelSchedule

    models = _models()
    old, new = models[0], models[1]
    m, t, u, x, y = single_stage_record(N=800, seed=2)
    s = UKFSettings(Q=1e-4)
    ks = (300, 517)
    kept = run_ukf_batch([old, old], t, u, np.stack([y, y]), np.stack([x[0], x[0]]), np.eye(7), s,
                         keep=[ks, ()], chunk=64, progress=False)
    np.testing.assert_array_equal(kept[0].x, kept[1].x)      # keeping changes nothing
    assert set(kept[0].kept) == set(ks) and kept[1].kept == {}
    starts = [(k, N) for k in ks for N in (len(t),)]
    x0 = np.stack([kept[0].kept[k][0] for k in ks])
    P0 = np.stack([kept[0].kept[k][1] for k in ks])
    after = run_ukf_batch(new, t, u, np.stack([y, y]), x0, P0, s, spans=starts, progress=False)
    for k, tail in zip(ks, after):
        np.testing.assert_array_equal(kept[0].kept[k][0], kept[0].x[k])
        joined = np.concatenate([kept[0].x[:k + 1], tail.x[1:]])
        sched = run_ukf(ModelSchedule((0.0, float(t[k])), (old, new)), t, u, y, x[0], np.eye(7), s,
                        progress=False)
        np.testing.assert_array_equal(joined, sched.x)
    with pytest.raises(ParameterError, match=r"keep\[0\]"):
        run_ukf_batch(old, t, u, y[None], x[:1], np.eye(7), s, keep=[(800,)], progress=False)
    with pytest.raises(ParameterError, match="'keep' must hold 1"):
        run_ukf_batch(old, t, u, y[None], x[:1], np.eye(7), s, keep=[(5,), (6,)], progress=False)
