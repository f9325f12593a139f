"""FeatureSet / FeatureModel: parsing, evaluation against direct formulas, the plants' exact Xi."""
import numpy as np
import pytest

from pvdse_helpers.features import FeatureModel, FeatureSet
from pvdse_helpers.systems import PVParams, get_system
from pvdse_helpers.systems.single_stage import linear_ac
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES


def test_parse_and_name_round_trip():
    names = ["1", "x", "x^2", "x*y/u", "sin(y)", "cos(u)*x", "y^3/x^2"]
    fs = FeatureSet.from_names(("x", "y"), ("u",), names)
    again = FeatureSet(fs.state_names, fs.input_names, fs.powers, fs.trig, fs.trig_var)
    assert FeatureSet.from_names(("x", "y"), ("u",), list(again.names)).powers.tolist() == fs.powers.tolist()
    assert fs.powers[names.index("y^3/x^2")].tolist() == [-2, 3, 0]


def test_evaluate_matches_direct_formulas():
    rng = np.random.default_rng(3)
    x = rng.uniform(0.5, 2.0, size=(50, 2))
    u = rng.uniform(0.5, 2.0, size=(50, 1))
    fs = FeatureSet.from_names(("x", "y"), ("u",), ["1", "x*y/u", "sin(y)", "cos(u)*x", "y^3/x^2"])
    X, Y, U = x[:, 0], x[:, 1], u[:, 0]
    expected = np.stack([np.ones_like(X), X * Y / U, np.sin(Y), np.cos(U) * X, Y**3 / X**2], axis=-1)
    np.testing.assert_allclose(fs.evaluate(x, u), expected, rtol=1e-13)
    # broadcasting: one input vector for many states
    np.testing.assert_allclose(fs.evaluate(x, u[0]), fs.evaluate(x, np.repeat(u[:1], 50, 0)))


@pytest.mark.parametrize("bad", ["z", "sin(z)", "x*sin(y)*cos(u)", "1/sin(x)"])
def test_bad_feature_names_are_named_in_the_error(bad):
    with pytest.raises(ValueError, match="feature"):
        FeatureSet.from_names(("x", "y"), ("u",), [bad])


def test_wrong_shapes_are_rejected():
    m = FeatureModel.from_terms(("x",), ("u",), {"x": {"x": -1.0}})
    with pytest.raises(ValueError, match="columns"):
        m.rhs(np.ones((3, 2)), np.ones((3, 1)))
    with pytest.raises(ValueError, match="shape"):
        FeatureModel(m.features, np.ones((3, 1)))
    with pytest.raises(ValueError, match="unknown state"):
        FeatureModel.from_terms(("x",), ("u",), {"q": {"x": 1.0}})


@pytest.mark.parametrize("name", SYSTEM_NAMES)
@pytest.mark.parametrize("params", [PVParams(), PVParams(Rc=2.0, Lc=15e-3, Rg=2.0, Lg=15e-3, Cf=150e-6, Cdc=4e-3)])
def test_true_model_equals_plant_rhs(name, params):
    system = get_system(name)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(200, system.n)) * 30
    x[:, system.states.index("Vdc")] += 1500.0
    u = rng.normal(size=(200, system.d)) * 30
    u[:, system.inputs.index("w0")] = params.w0
    np.testing.assert_allclose(system.true_model(params).rhs(x, u), system.rhs(x, u, params),
                               rtol=1e-10, atol=1e-8)


def test_linear_ac_matches_rhs_and_table1_signs():
    p = PVParams()
    A, B = linear_ac(p)
    rng = np.random.default_rng(1)
    x = rng.normal(size=7) * 10
    x[6] = 1500.0
    u = rng.normal(size=6) * 10
    u[4] = p.w0
    np.testing.assert_allclose(A @ x[:6] + B @ u, get_system("single_stage").rhs(x, u, p)[:6], rtol=1e-12)
    # Table 1: x6 -> dx5 = +w0, x5 -> dx6 = -w0 (the printed A has +w0 in both)
    assert A[4, 5] == pytest.approx(p.w0) and A[5, 4] == pytest.approx(-p.w0)


def test_table_and_coefficient_lookup():
    p = PVParams()
    m = get_system("single_stage").true_model(p)
    t = m.table()
    assert t.shape[1] == 7 and (t != 0).any(axis=1).all()
    assert m.coefficient("Iod*Vod/Vdc", "Vdc") == pytest.approx(-1.5 / p.Cdc)
    assert m.coefficient("not a feature", "Vdc") == 0.0


def test_params_validation():
    with pytest.raises(ValueError, match="Lg"):
        PVParams(Lg=-1.0)
    with pytest.raises(ValueError, match="system must be one of"):
        get_system("three_stage")
