"""Model checks: the plants, their Jacobians, the controllers, the operating point."""
import numpy as np
import pytest

from pvdse_helpers.systems import PVParams, get_system, single_stage, two_stage
from pvdse_helpers.systems import control as C
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES



def _random_points(name, rng, k=20):
    """States and inputs scattered around the operating point (Vdc kept positive)."""
    ss = C.steady_state(name)
    x = ss.x * (1 + 0.3 * rng.standard_normal((k, ss.x.size))) + 5 * rng.standard_normal((k, ss.x.size))
    u = ss.u * (1 + 0.3 * rng.standard_normal((k, ss.u.size)))
    x[:, 6] = np.abs(x[:, 6]) + 100.0
    return x, u


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_true_model_equals_rhs(name):
    sys_ = get_system(name)
    rng = np.random.default_rng(0)
    x, u = _random_points(name, rng)
    p = PVParams(Rg=2.9, Cf=300e-6, Lb=4e-3)
    u[:, 4] = p.w0  # true_model folds w0 into its coefficients
    np.testing.assert_allclose(sys_.true_model(p).rhs(x, u), sys_.rhs(x, u, p), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_compiled_plant_equals_rhs(name):
    sys_ = get_system(name)
    rng = np.random.default_rng(1)
    x, u = _random_points(name, rng)
    p = PVParams(Rg=2.9)
    out = np.empty(sys_.n)
    for xi, ui in zip(x, u):
        C.plant_rhs(C.SYSTEM_IDS[name], xi, ui, C.pack_params(p), out)
        np.testing.assert_allclose(out, sys_.rhs(xi, ui, p), rtol=1e-12, atol=1e-9)


def _central_jacobian(f, z, rel=1e-6):
    z = np.asarray(z, dtype=float)
    J = np.empty((f(z).size, z.size))
    for j in range(z.size):
        h = rel * max(1.0, abs(z[j]))
        e = np.zeros_like(z)
        e[j] = h
        J[:, j] = (f(z + e) - f(z - e)) / (2 * h)
    return J


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_plant_jacobian_matches_finite_differences(name):
    sys_ = get_system(name)
    rng = np.random.default_rng(2)
    x, u = _random_points(name, rng, k=3)
    for xi, ui in zip(x, u):
        A, B = C.plant_jacobian(name, xi, ui)
        Afd = _central_jacobian(lambda v: sys_.rhs(v, ui), xi)
        Bfd = _central_jacobian(lambda v: sys_.rhs(xi, v), ui)
        scale = np.abs(Afd).max()
        np.testing.assert_allclose(A, Afd, rtol=1e-6, atol=1e-7 * scale)
        np.testing.assert_allclose(B, Bfd, rtol=1e-6, atol=1e-7 * np.abs(Bfd).max())


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_closed_loop_jacobian_matches_finite_differences(name):
    ss = C.steady_state(name)
    rng = np.random.default_rng(3)
    z = ss.z * (1 + 0.05 * rng.standard_normal(ss.z.size))
    J = C.closed_loop_jacobian(name, z)
    Jfd = _central_jacobian(lambda v: C.closed_loop_f(name, v), z)
    np.testing.assert_allclose(J, Jfd, rtol=1e-5, atol=1e-6 * np.abs(Jfd).max())


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_power_balance_at_operating_point(name):
    p = PVParams()
    op = C.OperatingPoint.default(name)
    ss = C.steady_state(name, p, op)
    s = ss.as_dict()
    assert ss.residual < 1e-6
    P_ac = 1.5 * (s["Vod"] * s["Iod"] + s["Voq"] * s["Ioq"])
    if name == "single_stage":
        P_dc = s["Vdc"] * s["Ipv"]
    else:
        P_dc = s["Vpv"] * s["Ipv"]
        # boost in steady state: (1 - d) Vdc = Vpv
        assert (1 - s["d"]) * s["Vdc"] == pytest.approx(s["Vpv"], rel=1e-9)
    assert P_ac == pytest.approx(P_dc, rel=1e-9)
    assert P_dc == pytest.approx(op.power(name), rel=1e-9)
    # the grid receives the PCC power less the grid resistance's loss
    P_grid = 1.5 * (s["Vgd"] * s["Iod"] + s["Vgq"] * s["Ioq"])
    assert P_grid == pytest.approx(P_ac - 1.5 * p.Rg * (s["Iod"] ** 2 + s["Ioq"] ** 2), rel=1e-9)
    # the controllers hold their references
    assert s["Vdc"] == pytest.approx(op.Vdc_ref, rel=1e-12)
    assert s["Ioq"] == pytest.approx(op.Ioq_ref, abs=1e-9)


def test_open_loop_dc_link_eigenvalue_is_analytic():
    for op in (C.OperatingPoint(), C.OperatingPoint(Ipv=35.0, Vdc_ref=1200.0)):
        ev = C.open_loop_eigenvalues("single_stage", operating_point=op)
        unstable = ev[ev.real > 0]
        assert len(unstable) == 1
        expected = op.Ipv / (PVParams().Cdc * op.Vdc_ref)
        assert unstable[0].real == pytest.approx(expected, rel=1e-9)
        assert C.dc_link_eigenvalue(operating_point=op) == pytest.approx(expected)


def test_open_loop_two_stage_boost_is_unstable():
    ss = C.steady_state("two_stage")
    p = PVParams()
    s = ss.as_dict()
    a = 1.5 * (s["Vod"] * s["Iod"] + s["Voq"] * s["Ioq"]) / (p.Cdc * s["Vdc"] ** 2)
    block = np.array([[a, (1 - s["d"]) / p.Cdc], [-(1 - s["d"]) / p.Lb, 0.0]])
    expected = np.sort_complex(np.linalg.eigvals(block))
    ev = C.open_loop_eigenvalues("two_stage", ss=ss)
    got = np.sort_complex(ev[ev.real > 0])
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    assert np.all(expected.real > 0)


@pytest.mark.parametrize("name", SYSTEM_NAMES)
@pytest.mark.parametrize("case", ["nominal", "sag", "rg", "disconnected", "low_power"])
def test_closed_loop_is_stable(name, case):
    op = C.OperatingPoint.default(name)
    p = PVParams()
    if case == "sag":
        op = op.with_(Vgd=0.8 * op.Vgd)
    elif case == "rg":
        p = p.with_(Rg=2.9)
    elif case == "disconnected":
        op = op.with_(Ipv=0.0)
    elif case == "low_power":
        op = op.with_(Ipv=0.25 * op.Ipv)
    ev = C.closed_loop_eigenvalues(name, p, op)
    assert ev.real.max() < -1.0, np.sort_complex(ev)


def test_corrected_ac_matrix_signs():
    p = PVParams()
    A, B = single_stage.linear_ac(p)
    assert A[4, 5] == pytest.approx(p.w0)      # dVod gets +w0 Voq
    assert A[5, 4] == pytest.approx(-p.w0)     # dVoq gets -w0 Vod (printed +w0)
    assert B.shape == (6, 6)
    assert B[0, 0] == pytest.approx(1 / p.Lc) and B[3, 3] == pytest.approx(-1 / p.Lg)


def test_operating_point_and_controller_validation():
    with pytest.raises(ValueError, match="Vdc_ref"):
        C.OperatingPoint(Vdc_ref=-1.0)
    with pytest.raises(ValueError, match="Ipv"):
        C.OperatingPoint(Ipv=-5.0)
    with pytest.raises(ValueError, match="kp"):
        C.Controller(dc_voltage=C.DCVoltagePI(kp=float("nan")))
    with pytest.raises(ValueError, match="system"):
        C.steady_state("three_stage")
