"""Kalman rank tests of the PV systems, the FeatureModel Jacobian and the trajectory test."""
import warnings

import numpy as np
import pytest

from pvdse_helpers import observability as obs
from pvdse_helpers.features import FeatureModel
from pvdse_helpers.systems import PVParams, get_system, single_stage
from pvdse_helpers.validation import ParameterError
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES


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
    for name in SYSTEM_NAMES:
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


# ---- each rule's meaning, boundary and words (benchmarks/mutation_score.py)
_DI = np.array([[0.0, 1.0], [0.0, 0.0]])            # the double integrator


def test_system_matrices_of_other_shapes_are_refused_naming_both():
    for A, C in ((np.zeros((2, 3)), np.zeros((1, 3))), (_DI, [[1.0, 0.0, 0.0]]),
                 (_DI, [[1.0, 0.0, 0.0, 1.0]])):     # not two outputs of the two states
        for call in (obs.observability_matrix, obs.rank_test):
            with pytest.raises(ParameterError) as err:
                call(A, C)
            assert str(err.value) == (f"A must be square and C have as many columns, got "
                                      f"{np.shape(A)} and {np.atleast_2d(C).shape}")
    # one output may be given as a vector
    np.testing.assert_array_equal(obs.rank_test(_DI, [1.0, 0.0]).singular_values,
                                  obs.rank_test(_DI, [[1.0, 0.0]]).singular_values)


def test_rtol_is_a_fraction_strictly_between_zero_and_one():
    for bad in (0, 1, 1.5, -1e-9):
        with pytest.raises(ParameterError, match=r"parameter 'rtol' must be in \(0, 1\)"):
            obs.rank_test(_DI, [[1.0, 0.0]], rtol=bad)


def test_a_nilpotent_system_keeps_its_matrix_and_its_values():
    """All eigenvalues of the double integrator are zero: nothing to divide A by, so
    [C; C A] = I and both normalised singular values are 1."""
    r = obs.rank_test(_DI, [[1.0, 0.0]])
    np.testing.assert_allclose(r.singular_values, [1.0, 1.0], rtol=1e-15)
    assert r.rank == 2 and r.smallest == 1.0 and r.rtol == obs.DEFAULT_RTOL
    # the PBH value at lambda = 0: the singular values of [[0, 1], [0, 0], [1, 0]] are 1, 1
    assert r.pbh_min == pytest.approx(1.0, rel=1e-12) and r.unobservable_modes.size == 0


def test_nothing_measured_sees_no_mode():
    A = np.array([[-1.0, 2.0], [0.0, -3.0]])
    r = obs.rank_test(A, np.zeros((0, 2)), rtol=1e-6)
    assert (r.n, r.rank, r.rtol, r.pbh_min, r.smallest) == (2, 0, 1e-6, 0.0, 0.0)
    assert r.singular_values.shape == (0,) and not r.observable
    np.testing.assert_allclose(np.sort(r.unobservable_modes.real), [-3.0, -1.0])


def test_the_rank_counts_values_above_the_tolerance_and_pbh_below_it():
    r = obs.rank_test(_A0, _C_NEAR, rtol=1e-12)
    at = float(r.singular_values[1])                         # a value exactly at rtol
    assert r.rank == 2 and obs.rank_test(_A0, _C_NEAR, rtol=at).rank == 1
    assert obs.rank_test(_A0, _C_NEAR, rtol=np.nextafter(at, 0)).rank == 2
    A = np.array([[-1.0, 0.5], [0.0, -2.0]])
    pbh = obs.rank_test(A, [[1.0, 0.0]]).pbh_min
    assert 0 < pbh < 1
    assert obs.rank_test(A, [[1.0, 0.0]], rtol=pbh).unobservable_modes.size == 0   # not below
    assert obs.rank_test(A, [[1.0, 0.0]], rtol=np.nextafter(pbh, 1)).unobservable_modes.size == 1


def test_pbh_value_is_its_definition():
    """min over the eigenvalues lambda of A/rho of s_min / s_max of [A/rho - lambda I; C],
    C's rows of unit length."""
    A = np.array([[-1.0, 3.0, 0.0], [0.0, -2.0, 1.0], [0.5, 0.0, -4.0]])
    C = np.array([[2.0, 0.0, 1.0]])
    rho = np.max(np.abs(np.linalg.eigvals(A)))
    An, Cn = A / rho, C / np.linalg.norm(C)
    values = []
    for lam in np.linalg.eigvals(An):
        sv = np.linalg.svd(np.vstack([An - lam * np.eye(3), Cn]), compute_uv=False)
        values.append(sv[-1] / sv[0])
    want = min(values)
    r = obs.rank_test(A, C, rtol=1e-6)
    assert r.pbh_min == pytest.approx(want, rel=1e-9) and r.rtol == 1e-6
    sv = np.linalg.svd(obs.observability_matrix(An, Cn), compute_uv=False)
    np.testing.assert_allclose(r.singular_values, sv / sv[0], rtol=1e-9)


def test_a_sensors_gain_changes_nothing():
    """Each output row is normalised: reading a voltage in kV instead of V (one row times
    1e-3) or another sensor's gain leaves every value of the test."""
    A = np.array([[-1.0, 3.0, 0.0], [0.0, -2.0, 1.0], [0.5, 0.0, -4.0]])
    C = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    a = obs.rank_test(A, C)
    b = obs.rank_test(A, np.diag([1e-3, 50.0]) @ C)
    np.testing.assert_allclose(b.singular_values, a.singular_values, rtol=1e-9)
    assert b.pbh_min == pytest.approx(a.pbh_min, rel=1e-9) and b.rank == a.rank


def test_a_sensor_that_reads_nothing_adds_nothing_and_breaks_nothing():
    A = np.array([[-1.0, 3.0], [0.0, -2.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with_zero = obs.rank_test(A, [[1.0, 0.0], [0.0, 0.0]])
        blind = obs.rank_test(A, [[0.0, 0.0]])
    np.testing.assert_allclose(with_zero.singular_values[:2],
                               obs.rank_test(A, [[1.0, 0.0]]).singular_values, rtol=1e-12)
    assert blind.rank == 0 and np.all(blind.singular_values == 0)
    assert blind.unobservable_modes.size == 2


def test_scale_is_a_change_of_units():
    """x = diag(s) x_bar: the test with ``scale`` is the unscaled test of (S^-1 A S, C S),
    here with outputs that mix states (a selection's rows, once normalised, do not tell
    C S from C S^-1; tests/test_properties.py varies A and s); a bad scale is refused
    naming its length."""
    A = np.array([[-1.0, 3.0, 0.0], [0.0, -2.0, 1.0], [0.5, 0.0, -4.0]])
    C = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0]])
    s = np.array([0.5, 20.0, 3.0])
    S = np.diag(s)
    a = obs.rank_test(A, C, scale=s)
    b = obs.rank_test(np.linalg.solve(S, A @ S), C @ S)
    np.testing.assert_allclose(a.singular_values, b.singular_values, rtol=1e-9)
    assert a.pbh_min == pytest.approx(b.pbh_min, rel=1e-9)
    assert not np.allclose(a.singular_values, obs.rank_test(A, C).singular_values, rtol=1e-3)
    for bad in ([1.0, 2.0], [1.0, 0.0, 2.0], [1.0, -1.0, 2.0]):
        with pytest.raises(ParameterError) as err:
            obs.rank_test(A, C, scale=bad)
        assert str(err.value) == f"scale must be 3 positive numbers, got {bad!r}"


def test_selection_matrix_picks_the_named_states_in_their_order():
    np.testing.assert_array_equal(obs.selection_matrix(("a", "b", "c"), ("c", "a")),
                                  [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    with pytest.raises(ParameterError) as err:
        obs.selection_matrix(("a", "b"), ("Ipv",))
    assert str(err.value) == "measured: unknown state 'Ipv'; known: ['a', 'b']"


def _coupled_model():
    """A feature in every equation with coefficient 1 (a*b), and a trig factor times a power
    of its own variable (b*sin(b))."""
    return FeatureModel.from_terms(("a", "b", "c"), ("u",), {
        "a": {"a*b": 1.0, "b*sin(b)": 2.0},
        "b": {"a*b": 1.0, "c^2": -1.0, "cos(c)*u": 0.5},
        "c": {"a*b": 1.0, "a": -3.0}})


def test_model_jacobian_of_features_shared_by_all_equations_and_trig_times_power():
    m = _coupled_model()
    x, u = np.array([0.7, -1.2, 2.1]), np.array([0.3])
    np.testing.assert_allclose(obs.model_jacobian(m, x, u), obs.fd_jacobian(m.rhs, x, u),
                               rtol=1e-7, atol=1e-8)


def test_model_jacobian_broadcasts_states_against_inputs():
    m = _coupled_model()
    x, u = np.array([0.7, -1.2, 2.1]), np.array([0.3])
    one = obs.model_jacobian(m, x, u)
    xs = np.stack([x, 2 * x])
    us = np.array([[0.3], [-0.4], [1.0]])
    by_x = obs.model_jacobian(m, xs, u)                # two states, one input
    by_u = obs.model_jacobian(m, x, us)                # one state, three inputs
    assert by_x.shape == (2, 3, 3) and by_u.shape == (3, 3, 3)
    np.testing.assert_allclose(by_x[0], one, rtol=1e-14)
    np.testing.assert_allclose(by_x[1], obs.model_jacobian(m, 2 * x, u), rtol=1e-14)
    for k in range(3):
        np.testing.assert_allclose(by_u[k], obs.model_jacobian(m, x, us[k]), rtol=1e-14)


def test_fd_jacobian_steps_rel_times_the_value_at_least_rel():
    """For f = x^3 the central difference is 3 x^2 + h^2 exactly: h = rel max(|x|, 1)."""
    cube = lambda x, u: x ** 3                                        # noqa: E731
    assert obs.fd_jacobian(cube, [0.0], None, rel=1e-3)[0, 0] == pytest.approx(1e-6, rel=1e-6)
    assert obs.fd_jacobian(cube, [0.5], None, rel=1e-3)[0, 0] == pytest.approx(0.75 + 1e-6, rel=1e-9)
    assert obs.fd_jacobian(cube, [10.0], None, rel=1e-3)[0, 0] == pytest.approx(300 + 1e-4, rel=1e-9)
    assert obs.fd_jacobian(cube, [0.0], None)[0, 0] == pytest.approx(1e-12, rel=1e-3)   # rel 1e-6


def test_a_mode_is_real_when_its_imaginary_part_is_rounding_of_its_size():
    """|imag| at most 1e-9 times max(1, |real|) is rounding: the mode is written real."""
    assert obs.modes_text([complex(-0.5, 1e-9)]) == "-0.5"                    # on the edge
    assert obs.modes_text([complex(-0.5, 1.5e-9)]) == "-0.5 \u00b1 1.5e-09j"  # 1 is the least size
    assert obs.modes_text([complex(-1000.0, 1e-7)]) == "-1000"                # relative to the size
    assert obs.modes_text([complex(-1000.0, 2e-6)]) == "-1000 \u00b1 2e-06j"
    assert obs.modes_text([complex(-1.0, 0.5)]) == "-1 \u00b1 0.5j"


def test_subsystem_tests_rows_columns_and_scale():
    m = get_system("single_stage").true_model(PVParams())
    x, u = operating_point()
    s = np.array([40.0, 10.0, 40.0, 10.0, 800.0, 50.0, 1500.0])
    df = obs.subsystem_tests(m, x, u, scale=s)
    assert list(df.columns) == ["subsystem", "measured", "n", "rank", "observable", "smallest sv",
                                "PBH", "unobservable modes [1/s]"]
    assert df.subsystem.tolist() == ["ac", "dc", "dc", "whole", "whole"]
    assert df.measured.tolist() == ["Vod, Voq", "Vdc", "(none)", "Vod, Voq, Vdc", "Vod, Voq"]
    assert df.n.tolist() == [6, 1, 1, 7, 7]
    J = obs.model_jacobian(m, x, u)
    ac = list(range(6))
    r = obs.rank_test(J[np.ix_(ac, ac)], obs.selection_matrix(m.state_names[:6], ("Vod", "Voq")),
                      scale=s[:6])
    assert df.loc[0, "smallest sv"] == pytest.approx(r.smallest, rel=1e-12)
    assert df.loc[0, "PBH"] == pytest.approx(r.pbh_min, rel=1e-12)
    assert df.loc[0, "unobservable modes [1/s]"] == obs.modes_text(r.unobservable_modes)
    whole = obs.rank_test(J, obs.selection_matrix(m.state_names, ("Vod", "Voq", "Vdc")), scale=s)
    assert df.loc[3, "smallest sv"] == pytest.approx(whole.smallest, rel=1e-12)
    assert df.loc[3, "smallest sv"] != pytest.approx(obs.subsystem_tests(m, x, u).loc[3, "smallest sv"],
                                                      rel=1e-3)


def test_measurement_sets_up_to_a_size_with_a_scale():
    A = np.array([[-1.0, 1.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -3.0]])
    names = ("x1", "x2", "x3")
    two = obs.measurement_sets(A, names, max_size=2)
    assert two["size"].tolist() == [1, 1, 1, 2, 2, 2]
    assert list(two.columns) == ["measured", "states", "size", "rank", "observable", "smallest sv",
                                 "minimal"]
    assert obs.measurement_sets(A, names, max_size=1)["size"].tolist() == [1, 1, 1]
    assert len(obs.measurement_sets(A, names, max_size=3)) == 7
    for bad, words in ((0, r"in \[1, 3\]"), (4, r"in \[1, 3\]"), (1.5, "a whole number")):
        with pytest.raises(ParameterError, match=rf"parameter 'max_size' must be (in )?{words}"):
            obs.measurement_sets(A, names, max_size=bad)
    s = np.array([1.0, 30.0, 0.01])
    scaled = obs.measurement_sets(A, names, scale=s).set_index("measured")
    r = obs.rank_test(A, obs.selection_matrix(names, ("x1",)), scale=s)
    assert scaled.loc["x1", "smallest sv"] == pytest.approx(r.smallest, rel=1e-12)
    assert scaled.loc["x1", "rank"] == r.rank


# -- the trajectory test on a linear model (states named as the measured ones), where
# every step Jacobian is A
_A_LIN = np.array([[-1.0, 2.0, 0.0], [-3.0, -0.5, 1.0], [0.0, 0.4, -2.0]])


def _linear_record(N=60, dt=1e-2, t0=0.0):
    m = FeatureModel.from_terms(("Vod", "Voq", "Vdc"), ("u",), {
        "Vod": {"Vod": -1.0, "Voq": 2.0}, "Voq": {"Vod": -3.0, "Voq": -0.5, "Vdc": 1.0, "u": 1.0},
        "Vdc": {"Voq": 0.4, "Vdc": -2.0}})
    t = t0 + np.arange(N) * dt
    u = np.sin(3 * t)[:, None]
    x = np.empty((N, 3))
    x[0] = [0.3, -0.2, 0.1]
    for k in range(1, N):
        x[k] = x[k - 1] + dt * m.rhs(x[k - 1], u[k - 1])
    return m, t, x, u


def _expected(t, x, measured_rows, n_samples, every, scale):
    """[H; H Phi^s; H Phi^(2s); ...] with Phi = I + dt A, times the scale, normalised."""
    dt = t[1] - t[0]
    Phi = np.linalg.matrix_power(np.eye(3) + dt * _A_LIN, every)
    H = np.eye(3)[measured_rows]
    O = np.vstack([H @ np.linalg.matrix_power(Phi, k) for k in range(n_samples)]) * scale
    sv = np.linalg.svd(O, compute_uv=False)
    return sv / sv[0]


def test_trajectory_observability_is_its_definition_on_a_linear_model():
    m, t, x, u = _linear_record(t0=1.0)                 # a record that does not start at 0
    r = obs.trajectory_observability(m, t, x, u, measured=("Vod",), sample_every=4, n_windows=3,
                                     rtol=1e-6)
    s = np.maximum(np.mean(np.abs(x), axis=0), 1.0)
    sv = _expected(t, x, [0], 3, 4, s)
    np.testing.assert_allclose(r.smallest, sv[2], rtol=1e-9)
    assert r.rank.tolist() == [3, 3, 3] and r.n == 3 and r.rtol == 1e-6
    assert r.window_s == pytest.approx(2 * 4 * (t[1] - t[0]), rel=1e-12)
    # the windows spread from the record's start to the last full window
    np.testing.assert_array_equal(r.t, t[[0, (60 - 1 - 8) // 2, 60 - 1 - 8]])
    # a value exactly at the tolerance is not counted
    assert obs.trajectory_observability(m, t, x, u, measured=("Vod",), sample_every=4, n_windows=1,
                                        rtol=float(r.smallest[0])).rank.tolist() == [2]


def test_trajectory_scale_defaults_to_the_mean_magnitude_at_least_one():
    m, t, x, u = _linear_record()
    x = x * [1.0, 1.0, 40.0]                             # a state of size about 4 (the others below 1)
    kw = dict(measured=("Vod", "Voq"), sample_every=5, n_windows=2)
    s = np.maximum(np.mean(np.abs(x), axis=0), 1.0)
    default = obs.trajectory_observability(m, t, x, u, **kw)
    np.testing.assert_array_equal(default.smallest,
                                  obs.trajectory_observability(m, t, x, u, scale=s, **kw).smallest)
    other = obs.trajectory_observability(m, t, x, u, scale=2 * np.maximum(s, 2.0) / s * s, **kw)
    assert not np.allclose(other.smallest, default.smallest, rtol=1e-6)
    np.testing.assert_allclose(default.smallest, _expected(t, x, [0, 1], 3, 5, s)[2], rtol=1e-9)


def test_trajectory_defaults_sample_every_ten_steps_over_fifty_windows():
    m, t, x, u = _linear_record(N=40)
    r = obs.trajectory_observability(m, t, x, u)
    same = obs.trajectory_observability(m, t, x, u, n_samples=3, sample_every=10, n_windows=50)
    assert len(r.t) == 50 and np.array_equal(r.smallest, same.smallest)
    assert r.window_s == pytest.approx(20 * (t[1] - t[0]), rel=1e-12)


def test_one_output_sample_sees_only_the_measured_states():
    m, t, x, u = _linear_record()
    r = obs.trajectory_observability(m, t, x, u, measured=("Vod", "Voq"), n_samples=1, n_windows=2)
    assert r.rank.tolist() == [2, 2] and r.smallest.tolist() == [0.0, 0.0] and r.window_s == 0.0
    two = obs.trajectory_observability(m, t, x, u, measured=("Vod",), n_samples=2, sample_every=1,
                                       n_windows=1)
    assert two.window_s == pytest.approx(t[1] - t[0], rel=1e-12) and two.rank.tolist() == [2]


def test_trajectory_windows_fit_the_record():
    m, t, x, u = _linear_record(N=30)
    ok = obs.trajectory_observability(m, t, x, u, n_samples=2, sample_every=29, n_windows=4)
    assert ok.t.tolist() == [t[0]] * 4                   # one full window: it starts at 0
    with pytest.raises(ParameterError) as err:
        obs.trajectory_observability(m, t, x, u, n_samples=2, sample_every=30)
    assert str(err.value) == "the window (30 steps) is longer than the record (30 steps)"


@pytest.mark.parametrize("kw,message", [
    (dict(n_samples=0), r"parameter 'n_samples' must be in \[1, inf\)"),
    (dict(n_samples=1.5), r"parameter 'n_samples' must be a whole number"),
    (dict(sample_every=0), r"parameter 'sample_every' must be in \[1, inf\)"),
    (dict(sample_every=2.5), r"parameter 'sample_every' must be a whole number"),
    (dict(n_windows=0), r"parameter 'n_windows' must be in \[1, inf\)"),
    (dict(n_windows=2.5), r"parameter 'n_windows' must be a whole number"),
])
def test_trajectory_parameters_are_refused_naming_them(kw, message):
    m, t, x, u = _linear_record()
    with pytest.raises(ParameterError, match=message):
        obs.trajectory_observability(m, t, x, u, **kw)


def test_trajectory_record_shapes_are_refused_naming_them():
    m, t, x, u = _linear_record(N=20)
    for xs, us in ((x[:, :2], u), (x, u[:10])):
        with pytest.raises(ParameterError) as err:
            obs.trajectory_observability(m, t, xs, us)
        assert str(err.value) == f"x must be (20, 3) and u have 20 rows, got {xs.shape}, {us.shape}"
