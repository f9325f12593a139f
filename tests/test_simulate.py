"""Simulator checks: integrator order, events, excitation, noise, PMU sampling, errors."""
import numpy as np
import pytest

from pvdse_helpers import simulate as S
from pvdse_helpers.simulate import (Event, Excitation, Scenario, identification_run, measure,
                                    pmu_resample, simulate)
from pvdse_helpers.systems import PVParams, get_system
from pvdse_helpers.systems import control as C
from pvdse_helpers.validation import ParameterError
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES



@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_starts_and_stays_at_steady_state(name):
    res = simulate(name, t_end=0.2, progress=False)
    ss = C.steady_state(name)
    assert res.x.shape == (2001, get_system(name).n)
    drift = np.abs(res.x - ss.x).max(axis=0) / np.maximum(np.abs(ss.x), 1.0)
    assert drift.max() < 1e-8
    np.testing.assert_allclose(res.u[0], ss.u, rtol=1e-10, atol=1e-8)


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_xdot_is_the_plant_at_the_logged_inputs(name):
    """xdot is f(x, u) exactly, and a central difference of the smooth trajectory agrees
    with it up to its truncation error: the logged inputs are the ones the plant received.

    Taylor: ``(x(t+h) - x(t-h)) / 2h - x'(t) = h^2/6 x''' + h^4/120 x^(5) + ...``. The
    derivatives come from the data, by differences of the exact ``xdot``: ``x'''`` by a
    second difference (itself off by ``h^2/12 x^(5)``), ``x^(5)`` by a fourth. So, per
    sample, the error minus ``h^2/6 x'''`` is within ``h^4 (1/120 + 1/72) max|x^(5)|``
    plus the rounding of the difference, ``2 eps max|x| / h``.
    """
    sys_ = get_system(name)
    res = simulate(name, t_end=0.1, excitation=Excitation(), progress=False)
    np.testing.assert_allclose(res.xdot, sys_.rhs(res.x, res.u, res.params), rtol=1e-12, atol=1e-9)
    h, f = res.dt, res.xdot
    cd = (res.x[2:] - res.x[:-2]) / (2 * h)                       # samples 1 .. N-2
    x3 = (f[2:] - 2 * f[1:-1] + f[:-2]) / h**2                    # samples 1 .. N-2
    x5 = (f[4:] - 4 * f[3:-1] + 6 * f[2:-2] - 4 * f[1:-3] + f[:-4]) / h**4
    err = cd - f[1:-1]
    next_term = h**4 * (1 / 120 + 1 / 72) * np.abs(x5).max(axis=0)
    rounding = 2 * np.finfo(float).eps * np.abs(res.x).max(axis=0) / h
    resid = np.abs(err - h**2 / 6 * x3)[1:-1]
    assert np.all(resid <= next_term + rounding), (resid.max(axis=0), next_term + rounding)
    # and it is not trivially true: with the inputs one sample late, every row the inputs
    # enter is off by more than the whole truncation error
    shifted = sys_.rhs(res.x[1:-1], res.u[2:], res.params)
    moved = np.abs(shifted - f[1:-1]).max(axis=0) > 0
    assert moved.any()
    trunc = h**2 / 6 * np.abs(x3).max(axis=0) + next_term + rounding
    assert np.all(np.abs(cd - shifted).max(axis=0)[moved] > trunc[moved])


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_rk4_is_fourth_order(name):
    exc = Excitation()
    ref = simulate(name, t_end=0.02, dt=2.5e-5, excitation=exc, progress=False).x[-1]
    errs = [np.abs(simulate(name, t_end=0.02, dt=dt, excitation=exc, progress=False).x[-1] - ref).max()
            for dt in (4e-4, 2e-4, 1e-4)]
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    # a fourth-order method's global error falls by 2^4 = 16 when dt halves; the band
    # leaves room for the next-order term, while a third-order (8) or fifth-order (32)
    # behaviour falls outside it
    for r in ratios:
        assert 12 < r < 20, (errs, ratios)


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_rk4_equals_the_closed_loop_evaluated_in_every_stage(name):
    """The compiled RK4 evaluates the excitation once per distinct time (the middle stages
    share t + dt/2; a step's last stage gives the next step's first when k dt + dt equals
    (k + 1) dt): bit for bit the plain RK4 over closed_loop_f, with its inputs."""
    dt, n_steps = 1e-4, 300
    exc = Excitation(start=0.0, ramp=0.001)     # on from the first steps
    r = S.simulate(get_system(name), t_end=n_steps * dt, excitation=exc, seed=2, progress=False)
    arrays = exc.arrays(name, r.operating_point, n_steps * dt)
    Z = np.hstack([r.x, r.c])
    z = Z[0].copy()

    def f(zz, t):
        return C.closed_loop_f(name, zz, t, r.params, r.operating_point, r.controller, arrays)

    reused = 0
    for k in range(n_steps):
        t = k * dt
        reused += (k > 0 and (k - 1) * dt + dt == t)
        k1 = f(z, t)
        assert np.array_equal(r.u[k], C.closed_loop_u(name, z, t, r.params, r.operating_point,
                                                      r.controller, arrays))
        k2 = f(z + 0.5 * dt * k1, t + 0.5 * dt)
        k3 = f(z + 0.5 * dt * k2, t + 0.5 * dt)
        k4 = f(z + dt * k3, t + dt)
        z = z + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        assert np.array_equal(Z[k + 1], z), f"step {k}"
    assert 0 < reused < n_steps - 1          # both ways (reused and evaluated) were taken


def test_parameter_event_takes_effect_at_its_step():
    dt = 1e-4
    ev = Event(t=0.0123, kind="param", name="Rg", value=2.9)
    base = simulate("single_stage", t_end=0.03, dt=dt, progress=False)
    res = simulate("single_stage", t_end=0.03, dt=dt, scenario=Scenario(events=[ev]), progress=False)
    k = 123
    np.testing.assert_array_equal(res.x[:k + 1], base.x[:k + 1])
    assert np.abs(res.x[k + 1] - base.x[k + 1]).max() > 1e-6
    assert res.params_at(res.t[k - 1]).Rg == 3.5
    assert res.params_at(res.t[k]).Rg == 2.9
    sys_ = get_system("single_stage")
    np.testing.assert_allclose(res.xdot[k], sys_.rhs(res.x[k], res.u[k], PVParams(Rg=2.9)))
    np.testing.assert_allclose(res.xdot[k - 1], sys_.rhs(res.x[k - 1], res.u[k - 1], PVParams()))


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_grid_sag_and_disconnect_events(name):
    events = [Event(0.01, "grid_voltage", value=0.8), Event(0.03, "disconnect")]
    res = simulate(name, t_end=0.05, scenario=Scenario(events=events), progress=False)
    vgd = res.state("Vgd")
    assert np.all(vgd[:100] == 800.0) and np.all(vgd[100:] == pytest.approx(640.0))
    if name == "single_stage":
        ipv = res.state("Ipv")
        assert np.all(ipv[:300] == 20.0) and np.all(ipv[300:] == 0.0)
    else:
        # the boost current follows its reference down towards zero
        assert res.state("Ipv")[-1] < 0.5 * res.state("Ipv")[299]


def test_sag_recovers_to_new_steady_state():
    """Once the transient is small the closed loop is its linearisation ``dz' = J dz``
    about the new steady state, so ``|dz(T)| <= cond(V) |dz(t0)| exp(a (T - t0))``
    (``J = V diag(lam) V^-1``, ``a`` the slowest eigenvalue's real part). It is applied
    from the 2 % settling time after the sag, ``t0 = t_sag + ln(50) / |a|``."""
    import scipy.linalg as sl

    t_sag, t_end = 0.1, 1.5
    res = simulate("single_stage", t_end=t_end, progress=False,
                   scenario=Scenario(events=[Event(t_sag, "grid_voltage", value=0.8)]))
    op = C.OperatingPoint(Vgd=640.0)
    ss = C.steady_state("single_stage", operating_point=op)
    lam, V = sl.eig(C.closed_loop_jacobian("single_stage", ss.z, operating_point=op))
    a = lam.real.max()
    assert a < 0
    k0 = int(round((t_sag + np.log(50) / -a) / res.dt))
    dz = np.hstack([res.x, res.c]) - ss.z
    bound = np.linalg.cond(V) * np.linalg.norm(dz[k0]) * np.exp(a * (res.t[-1] - res.t[k0]))
    assert np.linalg.norm(dz[-1]) < bound, (np.linalg.norm(dz[-1]), bound)
    assert np.linalg.norm(dz[k0]) > 0                    # the sag did move the states


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_excitation_moves_every_input_but_w0(name):
    w = identification_run(name, window=0.5, settle=0.1)
    assert len(w.t) == 5001 and w.t[0] == pytest.approx(0.1)
    std = w.u.std(axis=0)
    mean = np.abs(w.u.mean(axis=0))
    for i, nm in enumerate(w.input_names):
        if nm == "w0":
            assert std[i] == 0.0
        else:
            assert std[i] > 1e-3 * max(mean[i], 1.0), nm
    # the true model's features are well conditioned on this data
    th = get_system(name).true_model().features.evaluate(w.x, w.u)
    th = (th - th.mean(axis=0)) / th.std(axis=0)
    assert np.linalg.cond(th) < 1e4


def test_excitation_is_continuous():
    exc = Excitation(pv_steps=0.2)
    res = simulate("single_stage", t_end=0.5, excitation=exc, progress=False)
    jumps = np.abs(np.diff(res.u, axis=0)).max(axis=0)
    spread = res.u.max(axis=0) - res.u.min(axis=0)
    ok = spread > 0
    assert np.all(jumps[ok] < 0.05 * spread[ok])


def test_process_noise_is_added_per_step_with_covariance_Q():
    Q = np.array([1e-2, 2e-2, 1e-2, 1e-2, 5e-2, 5e-2, 1e-1])
    Q = np.diag(Q)
    Q[0, 1] = Q[1, 0] = 0.5e-2
    res = simulate("single_stage", t_end=0.5, process_noise=Q, seed=7, progress=False)
    again = simulate("single_stage", t_end=0.5, process_noise=Q, seed=7, progress=False)
    other = simulate("single_stage", t_end=0.5, process_noise=Q, seed=8, progress=False)
    np.testing.assert_array_equal(res.x, again.x)
    assert np.abs(res.x - other.x).max() > 1e-3
    # residual of each step against a noise-free RK4 step from the same state
    Z = np.hstack([res.x, res.c])
    sid = C.SYSTEM_IDS["single_stage"]
    tones, steps, shape = C.no_excitation()
    p = C.pack_params(res.params)
    r = res.operating_point.packed()
    g = res.controller.packed()
    w = np.empty((len(Z) - 1, 7))
    pair = np.empty((2, Z.shape[1]))
    U = np.empty((2, 6))
    for k in range(len(Z) - 1):
        pair[0] = Z[k]
        S._rk4_segment(sid, pair, U, 0, 1, res.dt, p, r, g, tones, steps, shape,
                       np.zeros((7, 7)), np.zeros((0, 7)))
        w[k] = Z[k + 1, :7] - pair[1, :7]
    cov = np.cov(w.T)
    n = len(w)
    # 5 standard errors of a sample mean (sqrt(Q/n)) and of a sample variance
    # (sqrt(2/n) relative, 2 % at n = 5000, so rtol 0.1 is 5 of them)
    assert np.abs(w.mean(axis=0)).max() < 5 * np.sqrt(Q.diagonal().max() / n)
    assert 0.1 >= 5 * np.sqrt(2 / n)
    np.testing.assert_allclose(cov.diagonal(), Q.diagonal(), rtol=0.1)
    assert cov[0, 1] == pytest.approx(Q[0, 1], abs=0.1 * Q[0, 0])
    assert abs(cov[2, 3]) < 0.1 * Q[2, 2]


def test_measurement_noise_statistics_and_seeds():
    res = simulate("single_stage", t_end=1.0, progress=False)
    y1 = measure(res, R=1e-2, seed=1)
    y2 = measure(res, R=1e-2, seed=1)
    y3 = measure(res, R=1e-2, seed=np.random.default_rng(2))
    np.testing.assert_array_equal(y1, y2)
    assert not np.array_equal(y1, y3)
    v = y1 - res.x[:, [4, 5, 6]]
    # 5 standard errors of the mean (0.1 / sqrt(n)); the sample variance's relative
    # standard error is sqrt(2/n) = 1.4 % at n = 10001, so rtol 0.05 is 3.5 of them
    assert np.abs(v.mean(axis=0)).max() < 5 * 0.1 / np.sqrt(len(v))
    assert 0.05 >= 3.5 * np.sqrt(2 / len(v))
    np.testing.assert_allclose(v.var(axis=0), 1e-2, rtol=0.05)
    yR = measure(res, names=("Vdc",), R=[[4.0]], seed=3)
    assert yR.shape == (len(res.t), 1)
    assert np.var(yR[:, 0] - res.x[:, 6]) == pytest.approx(4.0, rel=0.05)


def test_pmu_resample():
    t = np.arange(0, 0.1 + 1e-12, 1e-4)
    y = np.column_stack([3 * t + 1, np.sin(50 * t)])
    out = pmu_resample(t, y, period=0.01)
    np.testing.assert_allclose(out[:, 0], y[:, 0], rtol=1e-12)  # linear: exact
    idx = np.arange(0, len(t), 100)
    np.testing.assert_allclose(out[idx], y[idx], rtol=1e-12, atol=1e-14)
    mid = 50
    assert out[mid, 1] == pytest.approx(0.5 * (y[0, 1] + y[100, 1]))
    hold = pmu_resample(t, y, period=0.01, method="hold")
    assert np.all(hold[:100] == y[0]) and np.all(hold[100:200] == y[100])
    assert pmu_resample(t, y[:, 1], period=0.01).shape == t.shape
    with pytest.raises(ParameterError, match="period"):
        pmu_resample(t, y, period=1e-5)


@pytest.mark.parametrize("kwargs, match", [
    (dict(dt=-1e-4), "dt"),
    (dict(t_end=0.0), "t_end"),
    (dict(system="three_stage"), "system"),
    (dict(scenario=Scenario(events=[Event(0.01, "earthquake")])), "kind"),
    (dict(scenario=Scenario(events=[Event(0.01, "param", name="Rx", value=1.0)])), "name"),
    (dict(scenario=Scenario(events=[Event(0.5, "param", name="Rg", value=2.9)])), "Event.t"),
    (dict(scenario=Scenario(events=[Event(0.01, "param", name="Rg", value=-2.9)])), "value"),
    (dict(scenario=Scenario(events=[Event(0.01, "pv_voltage", value=700.0)])), "two_stage"),
    (dict(process_noise=np.ones(3)), "process_noise"),
    (dict(process_noise=-np.eye(7)), "positive"),
    (dict(seed=-1, process_noise=1e-3), "seed"),
])
def test_bad_input_is_rejected_with_a_clear_message(kwargs, match):
    args = dict(system="single_stage", t_end=0.1, progress=False)
    args.update(kwargs)
    with pytest.raises(ParameterError, match=match):
        simulate(**args)


def test_bad_excitation_and_measurement_arguments():
    with pytest.raises(ParameterError, match="f_max"):
        Excitation(f_min=10.0, f_max=5.0)
    with pytest.raises(ParameterError, match="grid"):
        Excitation(grid=-0.1)
    assert Excitation.changed((("grid", 0.03), ("duty", 0.0)), seed=5) == Excitation(grid=0.03, duty=0.0, seed=5)
    for misnamed in ("gird", "seed"):
        with pytest.raises(ParameterError, match=f"'{misnamed}'"):
            Excitation.changed(((misnamed, 0.03),), seed=5)
    res = simulate("single_stage", t_end=0.01, progress=False)
    with pytest.raises(ParameterError, match="names"):
        measure(res, names=("Vxx",))
    with pytest.raises(ParameterError, match="R"):
        measure(res, R=np.ones(2))


def test_pv_current_steps_toggle_smoothly():
    exc = Excitation(vc_dither=0, grid=0, pv_current=0, pv_voltage=0, duty=0, pv_steps=0.1,
                     step_interval=0.05, step_rise=5e-3, ramp=0.0)
    res = simulate("single_stage", t_end=0.6, excitation=exc, progress=False)
    _, steps, _ = exc.arrays("single_stage", res.operating_point, 0.6)
    times = steps[4, np.isfinite(steps[4, :, 0]), 0]
    assert len(times) >= 8
    ipv = res.state("Ipv")
    for j, t0 in enumerate(times[:-1]):
        settled = (res.t >= t0 + 5e-3) & (res.t < times[j + 1])
        expected = 22.0 if j % 2 == 0 else 20.0
        np.testing.assert_allclose(ipv[settled], expected, rtol=1e-12)
        rising = (res.t > t0) & (res.t < t0 + 5e-3)
        assert np.all((ipv[rising] > 20.0) & (ipv[rising] < 22.0))


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_default_excitation_suits_smoothed_derivatives(name):
    """Least squares on Savitzky-Golay derivatives (cubic, 51 samples) of noise-free
    identification data recovers the exact coefficients: the excitation's band is within
    what the smoothed derivative resolves (a 200 Hz band fails this by tens of percent)."""
    from scipy.signal import savgol_filter

    from pvdse_helpers.features import FeatureSet

    sys_ = get_system(name)
    tm = sys_.true_model()
    names = list(sys_.states) + [u for u in sys_.inputs if u != "w0"] + ["1", "Iod*Vod/Vdc", "Ioq*Voq/Vdc"]
    if name == "two_stage":
        names += ["Ipv*d", "Vdc*d"]
    fs = FeatureSet.from_names(sys_.states, sys_.inputs, names)
    w = identification_run(name, window=0.5, settle=0.2)
    xd = savgol_filter(w.x, 51, 3, deriv=1, delta=w.dt, axis=0)
    th = fs.evaluate(w.x, w.u)
    xi = np.linalg.lstsq(th[60:-60], xd[60:-60], rcond=None)[0]
    for j, st in enumerate(sys_.states):
        for i, f in enumerate(names):
            c = tm.coefficient(f, st)
            if c != 0:
                assert xi[i, j] == pytest.approx(c, rel=0.01), (f, st)
