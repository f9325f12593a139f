"""The network algebra against the branch equations, the power balance and the breakers."""
import numpy as np
import pytest

import microgrid_cases as cases
from microgrid_cases import W0
from pvdse_helpers import microgrid as mg
from pvdse_helpers.systems import get_system


@pytest.fixture(scope="module")
def feeder():
    return mg.load_feeder()


def test_network_satisfies_every_branch_equation(feeder):
    """Bus voltages against R i + L (di/dt + j w i) along each branch, the derivatives
    taken from the units' own plant equations (not from the network's algebra)."""
    rng = np.random.default_rng(1)
    net = mg.Network.build(feeder)
    xs, us = cases.random_unit_states(feeder, rng)
    Vo = np.array([x[4:6] for x in xs])
    Io = np.array([x[2:4] for x in xs])
    vs = np.array([800.0, 5.0])
    Vt = net.terminal_voltages(vs, Vo, Io)
    Vb = net.bus_voltages(vs, Vo, Io)
    dIo = cases.plant_dIo(feeder, xs, us, Vt)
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
    xs, us = cases.random_unit_states(feeder, rng)
    Vo = np.array([x[4:6] for x in xs])
    Io = np.array([x[2:4] for x in xs])
    vs = np.array([800.0, 0.0])
    Vt = net.terminal_voltages(vs, Vo, Io)
    dIo = cases.plant_dIo(feeder, xs, us, Vt)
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
    xs, us = cases.random_unit_states(feeder, rng)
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
