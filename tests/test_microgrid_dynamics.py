"""The coupled simulation: its equilibrium, its power balance, the two events, bad input."""
import numpy as np
import pytest

import microgrid_cases as cases
from microgrid_cases import T_END, T_FAIL, T_SAG
from pvdse_helpers import microgrid as mg


@pytest.fixture(scope="module")
def grid():
    return cases.grid()


@pytest.fixture(scope="module")
def both_events():
    return cases.both_events()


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
    v_before, v_after, _ = cases.paper("mg.sag")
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
