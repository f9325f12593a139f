"""The microgrid: feeder data, network solution, scenario events, local filters."""
import numpy as np
import pytest

from pvdse_helpers import microgrid as mg
from pvdse_helpers.systems import PVParams, get_system

W0 = 377.0


def _paper(claim_id):
    """The paper's value of a ledger claim (the paper's numbers live only in the ledger)."""
    from pvdse_helpers.paper import load_ledger
    return next(c["paper_value"] for c in load_ledger() if c["id"] == claim_id)


@pytest.fixture(scope="module")
def feeder():
    return mg.load_feeder()


def _random_unit_states(feeder, rng):
    """Plant states of every unit near an operating point, and their inputs."""
    xs, us = [], []
    for u in feeder.units:
        sysm = get_system(u.kind)
        x = np.array([30, -2, 30, -1, 810, -15, 1500] + ([20] if u.kind == "two_stage" else []), float)
        x = x + rng.normal(0, [3, 3, 3, 3, 20, 20, 10] + ([2] if u.kind == "two_stage" else []))
        uu = np.array([900, 20, 0, 0, W0] + ([20] if u.kind == "single_stage" else [700, 0.5]), float)
        uu[:2] += rng.normal(0, 30, 2)
        xs.append(x)
        us.append(uu)
        assert len(x) == sysm.n and len(uu) == sysm.d
    return xs, us


def _plant_dIo(feeder, xs, us, Vt, p=PVParams()):
    """dIo/dt of every unit from its own plant equations, with its terminal voltage as Vg."""
    out = []
    for j, u in enumerate(feeder.units):
        uu = us[j].copy()
        uu[2:4] = Vt[j]
        out.append(get_system(u.kind).rhs(xs[j], uu, p)[2:4])
    return np.array(out)


def test_feeder_file_has_the_papers_unit_mix(feeder):
    kinds = [u.kind for u in feeder.units]
    n_single, n_two = _paper("mg.units")
    assert len(kinds) == n_single + n_two
    assert kinds.count("single_stage") == n_single and kinds.count("two_stage") == n_two
    assert feeder.V_grid == _paper("mg.sag")[0]
    assert "chosen here" in feeder.provenance


@pytest.mark.parametrize("change, match", [
    (lambda f: f.with_(buses=f.buses + (mg.Bus("B9", "B8", 0.1, 1e-4),)), "parent 'B8'"),
    (lambda f: f.with_(units=f.units[:1] + (mg.UnitSpec("PV2", "three_stage", "B2"),)), "kind"),
    (lambda f: f.with_(units=(mg.UnitSpec("PV1", "single_stage", "B7"),)), "bus 'B7'"),
    (lambda f: f.with_(buses=(mg.Bus("B1", "B2", 0.1, 1e-4), mg.Bus("B2", "B1", 0.1, 1e-4)),
                       units=(mg.UnitSpec("PV1", "single_stage", "B1"),)), "radial"),
    (lambda f: f.with_(buses=(mg.Bus("B1", "grid", -0.1, 1e-4),),
                       units=(mg.UnitSpec("PV1", "single_stage", "B1"),)), "branch R"),
    (lambda f: f.with_(V_grid=0.0), "grid V"),
])
def test_bad_feeder_is_rejected_with_a_clear_message(feeder, change, match):
    with pytest.raises(ValueError, match=match):
        change(feeder)


def test_network_satisfies_every_branch_equation(feeder):
    """Bus voltages against R i + L (di/dt + j w i) along each branch, the derivatives
    taken from the units' own plant equations (not from the network's algebra)."""
    rng = np.random.default_rng(1)
    net = mg.Network.build(feeder)
    xs, us = _random_unit_states(feeder, rng)
    Vo = np.array([x[4:6] for x in xs])
    Io = np.array([x[2:4] for x in xs])
    vs = np.array([800.0, 5.0])
    Vt = net.terminal_voltages(vs, Vo, Io)
    Vb = net.bus_voltages(vs, Vo, Io)
    dIo = _plant_dIo(feeder, xs, us, Vt)
    T = feeder.path_matrix().T @ feeder.incidence()
    i, di = T @ Io, T @ dIo
    rot = W0 * np.stack([-i[:, 1], i[:, 0]], axis=1)          # j w i in (d, q)
    names = feeder.bus_names
    for k, b in enumerate(feeder.buses):
        v_parent = vs if b.parent == "grid" else Vb[names.index(b.parent)]
        drop = b.R * i[k] + b.L * (di[k] + rot[k])
        np.testing.assert_allclose(Vb[k] - v_parent, drop, rtol=1e-9, atol=1e-7)
    # each unit sees the voltage of its own bus
    for j, u in enumerate(feeder.units):
        np.testing.assert_allclose(Vt[j], Vb[names.index(u.bus)], rtol=1e-12)


def test_network_power_balance(feeder):
    """Power injected by the units = line losses + magnetic energy rate + power to the grid."""
    rng = np.random.default_rng(2)
    net = mg.Network.build(feeder)
    xs, us = _random_unit_states(feeder, rng)
    Vo = np.array([x[4:6] for x in xs])
    Io = np.array([x[2:4] for x in xs])
    vs = np.array([800.0, 0.0])
    Vt = net.terminal_voltages(vs, Vo, Io)
    dIo = _plant_dIo(feeder, xs, us, Vt)
    T = feeder.path_matrix().T @ feeder.incidence()
    i, di = T @ Io, T @ dIo
    R, L = feeder.branch_R(), feeder.branch_L()
    injected = 1.5 * np.sum(Vt * Io)
    to_grid = 1.5 * vs @ i[0]
    losses = 1.5 * np.sum(R[:, None] * i ** 2)
    stored = 1.5 * np.sum(L[:, None] * i * di)
    assert injected > 1e5                                   # seven units of tens of kW
    assert injected == pytest.approx(to_grid + losses + stored, rel=1e-10)
    pb = net.power_balance(vs, Vo, Io)
    assert pb["injected"] == pytest.approx(injected, rel=1e-12)
    assert pb["to_grid"] + pb["losses"] + pb["stored_rate"] == pytest.approx(injected, rel=1e-10)


def test_open_breaker_removes_the_units_injection(feeder):
    rng = np.random.default_rng(3)
    con = np.ones(7, bool)
    con[0] = False
    net = mg.Network.build(feeder, connected=con)
    xs, us = _random_unit_states(feeder, rng)
    Vo = np.array([x[4:6] for x in xs])
    Io = np.array([x[2:4] for x in xs])
    vs = np.array([800.0, 0.0])
    Vb = net.bus_voltages(vs, Vo, Io)
    Io2, Vo2 = Io.copy(), Vo.copy()
    Io2[0] += 50.0
    Vo2[0] += 100.0
    # nothing of unit 1 reaches the network any more
    np.testing.assert_allclose(net.bus_voltages(vs, Vo2, Io2), Vb, rtol=1e-13)
    np.testing.assert_allclose(net.branch_currents(Io2), net.branch_currents(Io), rtol=1e-13)
    # its own terminal reads its capacitor voltage, which keeps its plant's Io at zero
    Vt = net.terminal_voltages(vs, Vo, Io)
    np.testing.assert_allclose(Vt[0], Vo[0], rtol=1e-13)
    x0 = xs[0].copy()
    x0[2:4] = 0.0
    u0 = us[0].copy()
    u0[2:4] = Vt[0]
    np.testing.assert_allclose(get_system("single_stage").rhs(x0, u0)[2:4], 0.0, atol=1e-9)
    # while the closed breaker passes it on
    closed = mg.Network.build(feeder)
    assert not np.allclose(closed.bus_voltages(vs, Vo2, Io2), closed.bus_voltages(vs, Vo, Io))


def test_source_voltage_reaches_every_bus(feeder):
    net = mg.Network.build(feeder)
    # with the units' states frozen, a change of the source shifts every bus by a
    # positive fraction of it (the units' filters divide it with the lines)
    assert np.all(net.gs > 0.5) and np.all(net.gs <= 1.0 + 1e-12)


# ----------------------------------------------------------------------------- scenario
T_FAIL, T_SAG, T_END = 0.3, 0.6, 1.0


@pytest.fixture(scope="module")
def grid():
    return mg.Microgrid()


@pytest.fixture(scope="module")
def both_events(grid):
    return grid.simulate(T_END, events=mg.Events(t_fail=T_FAIL, t_sag=T_SAG), progress=False)


def test_coupled_steady_state_is_an_equilibrium(grid):
    Z = grid.steady_state()
    assert np.abs(grid.rhs(Z)).max() < 1e-6
    run = grid.simulate(0.05, events=mg.NO_EVENTS, Z0=Z, progress=False)
    for x in run.x:                       # and the RK4 loop keeps it there
        np.testing.assert_allclose(x[-1], x[0], rtol=1e-8, atol=1e-6)


def test_simulated_run_keeps_the_power_balance(grid, both_events):
    run = both_events
    k = int(0.45 / 1e-4)                  # after the failure, before the sag
    Vo = np.array([x[k, 4:6] for x in run.x])
    Io = np.array([x[k, 2:4] for x in run.x])
    net = grid.network(run.connected[k])
    pb = net.power_balance(run.v_source[k], Vo, Io)
    assert pb["injected"] == pytest.approx(pb["to_grid"] + pb["losses"] + pb["stored_rate"], rel=1e-9)
    np.testing.assert_allclose(pb["bus_voltages"], run.v_bus[k], rtol=1e-12)


def test_disconnection_removes_the_units_injection(grid, both_events):
    run = both_events
    P = run.injected_power()
    k = int(round(T_FAIL / 1e-4))
    assert P[k - 1, 0] > 2e4                               # about 27 kW before
    assert np.all(P[k:, 0] == 0.0)                         # nothing after the breaker opens
    assert np.all(run.x[0][k:, 2:4] == 0.0)
    assert not run.connected[k:, 0].any() and run.connected[:k, 0].all()
    # the others carry on near their power, and the feeder voltages fall with less injection
    assert np.all(P[k + 2000, 1:] > 0.9 * P[k - 1, 1:])
    assert np.all(run.v_bus[k + 2000, :, 0] < run.v_bus[k - 1, :, 0])


def test_sag_reaches_every_bus(grid, both_events):
    """After the sag every bus settles at the coupled steady state of the sagged source
    with the failed unit out. The run ends ``T_END - T_SAG`` after the sag; the slowest
    closed-loop mode (rate ``ln(50) / t_settle``, mg.settling_time at both grid voltages)
    has then decayed to ``exp(-rate (T_END - T_SAG))`` of the bus voltages' step, which
    is the gap allowed at the end of the run."""
    run = both_events
    k = int(round(T_SAG / 1e-4))
    v_before, v_after, _ = _paper("mg.sag")
    assert mg.sag_seen(run) == pytest.approx((v_before, v_after, T_SAG))
    con = run.connected[-1]
    Z = grid.steady_state(V_grid=v_after, connected=con)
    target = grid.network(con).bus_voltages(np.array([v_after, 0.0]), Z[:, 4:6], Z[:, 2:4])
    t_settle = mg.settling_time(grid, (v_before, v_after))
    assert T_END - T_SAG > t_settle                        # the run lasts past the settling
    rate = np.log(1 / 0.02) / t_settle                     # |Re| of the slowest mode [1/s]
    step = np.abs(run.v_bus[k - 1] - target).max()         # what the buses had to travel [V]
    gap = np.abs(run.v_bus[-1] - target).max()
    assert gap < step * np.exp(-rate * (T_END - T_SAG)), (gap, step)


@pytest.fixture(scope="module")
def local(grid):
    """Every unit's model with the default set-up: the estimation chapters' one."""
    return mg.identify_units(grid, progress=False)


def test_local_identification_defaults_are_the_estimation_set_up():
    from pvdse_helpers.identify import ESTIMATION_DEFAULTS as D, estimation_settings

    s = mg.LocalIdentification()
    for kind in mg.KINDS:
        for name, f in mg.SHARED_SETTINGS.items():
            assert getattr(s, name) == getattr(D[kind], f), name
        assert s.libraries[kind] == D[kind].library
    # the chapter's route gives the same object, and a change reaches every unit
    assert mg.LocalIdentification.from_settings({k: estimation_settings(k) for k in mg.KINDS}) == s
    s30 = mg.LocalIdentification.from_settings({k: estimation_settings(k, gamma=30.0) for k in mg.KINDS},
                                               seed=3)
    assert (s30.gamma, s30.seed, s30.noise) == (30.0, 3, s.noise)
    assert s30.excitation_base().seed == 3 and s30.excitation_base().vc_dither == dict(s.excitation)["vc_dither"]


def test_local_identification_rejects_settings_the_units_cannot_share():
    from pvdse_helpers.identify import estimation_settings

    with pytest.raises(ValueError, match="'gamma'.*differ"):
        mg.LocalIdentification.from_settings({"single_stage": estimation_settings("single_stage", gamma=30.0),
                                              "two_stage": estimation_settings("two_stage")})
    with pytest.raises(ValueError, match="missing"):
        mg.LocalIdentification.from_settings({"single_stage": estimation_settings("single_stage")})
    with pytest.raises(ValueError, match="savgol_window"):
        mg.LocalIdentification(savgol_window=20)


def test_units_identify_their_exact_model_from_noise_free_data(grid):
    """Without sensor noise every unit, either kind, finds its plant's exact support;
    the coefficients are within 0.1 % (the Savitzky-Golay window differentiates the
    excitation band to 0.08 %: identify.ESTIMATION_DEFAULTS)."""
    cmp = mg.identify_units(grid, mg.LocalIdentification(noise=0.0), progress=False).compare(grid.params)
    assert len(cmp) == 7
    assert (cmp.missing == 0).all() and (cmp.spurious == 0).all() and (cmp.off == 0).all(), cmp
    assert (cmp["max rel. error"] < 1e-3).all(), cmp


def test_settling_time_is_the_slowest_closed_loop_mode(grid):
    from pvdse_helpers.systems import control

    ev = [control.closed_loop_eigenvalues(k) for k in mg.KINDS]
    slowest = max(e.real.max() for e in ev)
    assert mg.settling_time(grid) == pytest.approx(np.log(50) / -slowest, rel=1e-9)
    # the sag slows the loops down: the worst of both voltages is at least as long
    assert mg.settling_time(grid, (800.0, 640.0)) >= mg.settling_time(grid)
    with pytest.raises(ValueError, match="band"):
        mg.settling_time(grid, band=1.5)


@pytest.mark.parametrize("which", ["failure", "sag"])
def test_every_filter_stays_consistent_through_the_events(grid, local, which):
    """NEES: never overconfident away from the events, and back inside its bound once
    the plant has settled. The criterion is the plant's, not the filter's: right after
    a step the Euler model's one-step error exceeds the Q measured on smooth data (see
    chapter 08) for as long as the closed loop's transient lasts, so each filter gets
    the 2 % settling time of the slowest closed-loop mode (mg.settling_time, at the
    grid voltages before and after the sag) and must be consistent from then on."""
    from pvdse_helpers.metrics import chi2_bounds

    ev = mg.only(mg.Events(t_fail=T_FAIL, t_sag=T_FAIL), which)
    t_settle = mg.settling_time(grid, (grid.feeder.V_grid, ev.V_sag))
    assert T_FAIL + t_settle < T_END - 0.2             # the run goes on well after it
    run = grid.simulate(T_END, events=ev, progress=False)
    est = mg.estimate_units(run, local, progress=False)
    summary = mg.nees_summary(run, est, T_FAIL, t_settle=t_settle)
    # chi2_bounds(n)[1] is the 97.5 % quantile of chi-square(n): a consistent filter's
    # NEES exceeds it on 2.5 % of the steps in expectation, so 0.025 is that expectation
    # (strict: no allowance is made for the sampling spread of a fraction of correlated steps)
    assert (summary["above bound before"] <= 0.025).all(), summary
    assert summary["recovered in time"].all(), summary
    for name, e in est.items():
        n = e.x.shape[1]
        late = run.window(T_FAIL + t_settle, T_END + 1)
        assert np.mean(e.nees[late] > chi2_bounds(n)[1]) <= 0.025, name
        assert np.all(np.isfinite(e.x))
    errs = mg.error_table(run, est, T_FAIL)
    assert (errs[("after", "all states")] < 1e-3).all()


def test_bad_scenario_input_is_named(grid):
    with pytest.raises(ValueError, match="t_end"):
        grid.simulate(-1.0, progress=False)
    with pytest.raises(ValueError, match="dt"):
        grid.simulate(1.0, dt=0.1, progress=False)
    with pytest.raises(ValueError, match="unknown unit 'PV9'"):
        grid.simulate(0.1, events=mg.Events(failed_unit="PV9"), progress=False)
    with pytest.raises(ValueError, match="V_sag"):
        mg.Events(V_sag=-5.0)
    with pytest.raises(ValueError, match="gamma"):
        mg.LocalIdentification(gamma=0.0)
    with pytest.raises(ValueError, match="engine"):
        mg.LocalFilter(engine="kalman")


def test_units_identify_from_noisy_data_with_the_estimation_set_up(grid, local):
    """Chapter 08's identification, the default: the estimation set-up of
    pvdse_helpers.identify (noise std 0.1 on every state, its excitation, the d*dc
    library for two-stage units). Every unit keeps every physical term within 2 %;
    noise may leave at most one spurious DC-link power term per unit."""
    from pvdse_helpers.identify import compare_models

    assert local.settings == mg.LocalIdentification() and local.settings.noise > 0
    cmp = local.compare(grid.params)
    assert (cmp.missing == 0).all() and (cmp.off == 0).all(), cmp
    assert (cmp.spurious <= 1).all(), cmp
    for i, name in enumerate(local.names):
        kind = grid.feeder.units[i].kind
        c = compare_models(local.model(name), get_system(kind).true_model(grid.params[i]))
        spur = c[c.status == "spurious"].feature
        assert all(f.endswith("/Vdc") for f in spur), (name, list(spur))   # DC-link power terms only


def test_error_table_shows_the_transient_it_leaves_out(grid, local, both_events):
    run = both_events
    est = mg.estimate_units(run, local, units=["PV2"], progress=False)
    full = mg.error_table(run, est, T_SAG)
    late = mg.error_table(run, est, T_SAG, skip=0.1)
    assert ("transient", "currents, peak") not in full.columns
    peak = late.loc["PV2", ("transient", "currents, peak")]
    # the peak of the per-step error over the left-out window, recomputed here
    x, _, sn, _ = run.unit("PV2")
    ci = [sn.index(s) for s in ("I1d", "I1q", "Iod", "Ioq", "Ipv")]
    w = run.window(T_SAG, T_SAG + 0.1)
    rel = np.linalg.norm(x[w][:, ci] - est["PV2"].x[w][:, ci], axis=1) / np.linalg.norm(x[w][:, ci], axis=1)
    assert peak == pytest.approx(rel.max(), rel=1e-12)
    assert peak >= full.loc["PV2", ("after", "currents")]
    assert late.loc["PV2", ("before", "currents")] == full.loc["PV2", ("before", "currents")]
