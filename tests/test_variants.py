"""The variant plants: stable closed loops, consistent steady states, retuned gains."""
import numpy as np
import pytest

from pvdse_helpers.systems import get_system
from pvdse_helpers.systems.control import Controller, closed_loop_f, steady_state
from pvdse_helpers.systems.variants import VARIANTS, check_variant, retuned_controller
from pvdse_helpers.validation import ParameterError
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES


def test_there_are_four_single_and_two_two_stage_sets_one_of_each_at_50hz():
    systems = [v.system for v in VARIANTS.values()]
    assert systems.count("single_stage") >= 4 and systems.count("two_stage") >= 2
    for system in SYSTEM_NAMES:
        assert any(v.system == system and abs(v.params.w0 - 2 * np.pi * 50) < 1e-9
                   for v in VARIANTS.values())


@pytest.mark.parametrize("name", sorted(VARIANTS))
@pytest.mark.parametrize("grid_factor", [1.0, 0.8])
def test_closed_loop_is_stable_and_steady_state_consistent(name, grid_factor):
    c = check_variant(name, grid_factor)
    assert c.max_real < 0, c
    assert c.residual < 1e-6
    assert c.power_error < 1e-9           # PV power = DC-link power = grid power + Rg loss


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_steady_state_holds_the_references(name):
    v = VARIANTS[name]
    ss = steady_state(v.system, v.params, v.operating_point, v.controller)
    x = ss.as_dict()
    assert x["Vdc"] == pytest.approx(v.operating_point.Vdc_ref, rel=1e-9)
    assert x["Ioq"] == pytest.approx(v.operating_point.Ioq_ref, abs=1e-6)
    # the plant part of the closed loop is the plant of get_system
    S = get_system(v.system)
    f = closed_loop_f(v.system, ss.z, 0.0, v.params, v.operating_point, v.controller)
    np.testing.assert_allclose(S.rhs(ss.x, ss.u, v.params), f[:S.n], atol=1e-6)


def test_retuning_reproduces_the_nominal_controller_on_the_nominal_plant():
    from pvdse_helpers.systems.control import OperatingPoint
    from pvdse_helpers.systems.parameters import PVParams

    for system in SYSTEM_NAMES:
        c = retuned_controller(system, PVParams(), OperatingPoint.default(system))
        np.testing.assert_allclose(c.packed(), Controller().packed(), rtol=1e-12)


def test_nominal_gains_on_a_variant_differ_from_the_retuned_ones():
    v = VARIANTS["single_high_power"]
    assert not np.allclose(v.controller.packed(), Controller().packed())


def test_bad_variant_name_and_grid_factor_are_named():
    with pytest.raises(ParameterError, match="variant"):
        check_variant("no_such_plant")
    with pytest.raises(ParameterError, match="grid_factor"):
        check_variant("single_50hz", grid_factor=2.0)
