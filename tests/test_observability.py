"""Kalman rank tests of the PV systems, the FeatureModel Jacobian and the trajectory test."""
import numpy as np
import pytest

from pvdse_helpers import observability as obs
from pvdse_helpers.features import FeatureModel
from pvdse_helpers.systems import PVParams, get_system, single_stage
from pvdse_helpers.validation import ParameterError


def operating_point(system="single_stage", p=PVParams(), Vgd=800.0, Vcd=830.0, Vcq=300.0,
                    Vdc=1500.0, Ipv=40.0, d=0.5):
    """An equilibrium of the plant with its inputs held (ac side solved linearly)."""
    A, B = single_stage.linear_ac(p)
    u = np.array([Vcd, Vcq, Vgd, 0.0, p.w0, 0.0])
    xa = -np.linalg.solve(A, B @ u)
    power = 1.5 * (xa[4] * xa[2] + xa[5] * xa[3])
    if system == "single_stage":
        u[5] = power / Vdc
        return np.r_[xa, Vdc], u
    # two-stage: (1 - d) Ipv Vdc = power and Vpv = (1 - d) Vdc
    Ipv = power / ((1 - d) * Vdc)
    return np.r_[xa, Vdc, Ipv], np.r_[u[:5], (1 - d) * Vdc, d]


def test_textbook_rank_tests():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])        # double integrator
    assert obs.rank_test(A, [[1.0, 0.0]]).observable
    r = obs.rank_test(A, [[0.0, 1.0]])              # velocity only: position unobservable
    assert r.rank == 1 and not r.observable and r.pbh_min < 1e-12
    assert obs.rank_test(A, np.zeros((0, 2))).rank == 0
    O = obs.observability_matrix(A, [[1.0, 0.0]])
    np.testing.assert_array_equal(O, [[1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ParameterError, match="'rtol'"):
        obs.rank_test(A, [[1.0, 0.0]], rtol=0)


def test_symmetric_lcl_filter_hides_the_sum_mode_from_the_pcc_voltages():
    # with Rc = Rg and Lc = Lg (what Table 1 implies) the sum I1 + Io obeys its own
    # equation, untouched by Vo: rank 4 of 6, the unobservable pair -R/L +- j w0
    p = PVParams()
    A, _ = single_stage.linear_ac(p)
    C = obs.selection_matrix(single_stage.STATES[:6], ("Vod", "Voq"))
    r = obs.rank_test(A, C)
    assert r.rank == 4
    expected = sorted([complex(-p.Rc / p.Lc, p.w0), complex(-p.Rc / p.Lc, -p.w0)], key=lambda z: z.imag)
    np.testing.assert_allclose(sorted(r.unobservable_modes, key=lambda z: z.imag), expected, rtol=1e-9)
    # break the symmetry and the ac subsystem is observable from Vod, Voq, as the paper says
    for q in (p.with_(Rg=2.9), p.with_(Lg=20e-3)):
        A2, _ = single_stage.linear_ac(q)
        assert obs.rank_test(A2, C).observable


def test_paper_measurement_set_makes_both_systems_observable():
    for name, n in (("single_stage", 7), ("two_stage", 8)):
        m = get_system(name).true_model(PVParams())
        x, u = operating_point(name)
        np.testing.assert_allclose(m.rhs(x, u), 0, atol=1e-8)
        df = obs.subsystem_tests(m, x, u)
        whole = df[df.subsystem == "whole"].set_index("measured")
        assert whole.loc["Vod, Voq, Vdc", "rank"] == n
        assert not whole.loc["Vod, Voq", "observable"]
        assert df.attrs["coupling dc->ac"] == 0.0           # the cascade of the paper
        dc = df[df.subsystem == "dc"].set_index("measured")
        assert not dc.loc["(none)", "observable"]
        if name == "two_stage":
            assert dc.loc["Vdc", "observable"] and dc.loc["Ipv", "observable"]


def test_measurement_sets_minimal_flags():
    # a chain x1 <- x2 <- x3: measuring x1 sees everything, x3 sees only itself
    A = np.array([[-1.0, 1.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -3.0]])
    df = obs.measurement_sets(A, ("x1", "x2", "x3")).set_index("measured")
    assert df.loc["x1", "observable"] and df.loc["x1", "minimal"]
    assert not df.loc["x3", "observable"]
    assert df.loc["x1, x2", "observable"] and not df.loc["x1, x2", "minimal"]
    assert df["minimal"].sum() == 1


def test_single_stage_needs_vdc_in_every_observable_set():
    m = get_system("single_stage").true_model(PVParams())
    x, u = operating_point()
    J = obs.model_jacobian(m, x, u)
    df = obs.measurement_sets(J, m.state_names)
    assert all("Vdc" in s for s in df.loc[df.observable, "states"])
    assert len(df) == 2 ** 7 - 1


def test_model_jacobian_matches_finite_differences_and_the_plant():
    names, inputs = ("a", "b", "c"), ("u",)
    m = FeatureModel.from_terms(names, inputs, {
        "a": {"sin(b)*c": 2.0, "a^2*u": -0.5},
        "b": {"a*b/c": 3.0, "cos(a)": 1.5},
        "c": {"c^3": -0.1, "u/a": 0.7}})
    x, u = np.array([0.7, -1.2, 2.1]), np.array([0.3])
    J = obs.model_jacobian(m, x, u)
    np.testing.assert_allclose(J, obs.fd_jacobian(m.rhs, x, u), rtol=1e-7, atol=1e-9)
    # vectorised over leading axes
    X = np.stack([x, x + 0.1])
    JJ = obs.model_jacobian(m, X, np.stack([u, u]))
    np.testing.assert_allclose(JJ[0], J, rtol=1e-14)
    # zero-valued variables are fine (no division by z_j)
    x0 = np.array([0.5, 0.0, 1.0])
    np.testing.assert_allclose(obs.model_jacobian(m, x0, u), obs.fd_jacobian(m.rhs, x0, u),
                               rtol=1e-7, atol=1e-8)
    for name in ("single_stage", "two_stage"):
        sysm = get_system(name)
        xs, us = operating_point(name)
        Jm = obs.model_jacobian(sysm.true_model(PVParams()), xs, us)
        np.testing.assert_allclose(Jm, obs.fd_jacobian(sysm.rhs, xs, us), rtol=1e-6, atol=1e-6)


def test_trajectory_observability_of_the_euler_model():
    m = get_system("single_stage").true_model(PVParams())
    x0, u0 = operating_point()
    N, dt = 400, 1e-4
    t = np.arange(N) * dt
    u = np.tile(u0, (N, 1))
    u[:, 0] += 20 * np.sin(2 * np.pi * 30 * t)
    x = np.empty((N, 7))
    x[0] = x0
    for k in range(1, N):
        x[k] = x[k - 1] + dt * m.rhs(x[k - 1], u[k - 1])
    full = obs.trajectory_observability(m, t, x, u, ("Vod", "Voq", "Vdc"), sample_every=20, n_windows=5)
    assert full.fraction_full_rank == 1.0 and np.all(full.smallest > 0)
    part = obs.trajectory_observability(m, t, x, u, ("Vod", "Voq"), sample_every=20, n_windows=5)
    assert np.all(part.rank < 7)
    with pytest.raises(ParameterError, match="longer than the record"):
        obs.trajectory_observability(m, t, x, u, sample_every=100)


# ------------------------------------------------------------ the numerical rank's tolerance
# Two sensors reading nearly the same combination of two states (A = 0): the second
# direction is seen eps/2 times as strongly as the first (singular values of
# [[1, 0], [1, eps]]: sqrt(2) and eps/sqrt(2), their product the determinant eps).
_EPS = 1e-9
_A0 = np.zeros((2, 2))
_C_NEAR = np.array([[1.0, 0.0], [1.0, _EPS]])


def test_rank_counts_singular_values_relative_to_the_largest():
    once = obs.rank_test(_A0, _C_NEAR)
    many = obs.rank_test(_A0, np.vstack([_C_NEAR] * 100))   # the same outputs, read 100 times
    assert once.singular_values[0] == 1.0
    np.testing.assert_allclose(once.singular_values[1], _EPS / 2, rtol=1e-4)
    # reading the same outputs again adds no information: same verdict, same values
    assert once.rank == many.rank == 1
    np.testing.assert_allclose(many.singular_values, once.singular_values, rtol=1e-6)


def test_rank_follows_the_stated_tolerance():
    # eps/2 = 5e-10 lies between the two tolerances; numpy's matrix_rank, whose
    # tolerance is s_max * max(m, n) * machine epsilon (~1e-15), would count it
    assert obs.rank_test(_A0, _C_NEAR).rank == 1                  # rtol = 1e-9
    assert obs.rank_test(_A0, _C_NEAR, rtol=1e-10).rank == 2
    assert obs.rank_test(_A0, _C_NEAR, rtol=1e-8).rank == 1


def test_trajectory_rank_is_unchanged_by_a_common_change_of_units():
    m = get_system("single_stage").true_model(PVParams())
    x0, u0 = operating_point()
    N, dt = 200, 1e-4
    t = np.arange(N) * dt
    u = np.tile(u0, (N, 1))
    u[:, 0] += 20 * np.sin(2 * np.pi * 30 * t)
    x = np.empty((N, 7))
    x[0] = x0
    for k in range(1, N):
        x[k] = x[k - 1] + dt * m.rhs(x[k - 1], u[k - 1])
    s = np.maximum(np.mean(np.abs(x), axis=0), 1.0)      # the default scale
    a = obs.trajectory_observability(m, t, x, u, sample_every=20, n_windows=3)
    b = obs.trajectory_observability(m, t, x, u, sample_every=20, n_windows=3, scale=1e6 * s)
    np.testing.assert_array_equal(a.rank, b.rank)
    np.testing.assert_allclose(b.smallest, a.smallest, rtol=1e-9)
    assert np.all(a.smallest <= 1.0) and np.all(a.smallest > 0)


def test_modes_are_written_as_a_reader_reads_them():
    from pvdse_helpers.observability import modes_text

    assert modes_text([]) == "none"
    assert modes_text([complex(-133.58, 377.0), complex(-133.58, -377.0)]) == "-133.6 \u00b1 377j"
    assert modes_text([complex(2.2222, 0.0), complex(-1.0, 1e-14)]) == "-1, 2.222"   # real ones as numbers
