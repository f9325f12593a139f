"""What a microgrid simulation returns: the run and one unit's typed record of it."""
import dataclasses

import numpy as np
import pytest

import microgrid_cases as cases
from pvdse_helpers import microgrid as mg
from pvdse_helpers.simulate import measure
from pvdse_helpers.systems import get_system


@pytest.fixture(scope="module")
def run():
    return cases.both_events()


def test_unit_record_is_a_frozen_view_of_the_run(run):
    rec = run.unit("PV6")
    assert isinstance(rec, mg.UnitRun)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rec.x = None
    i = run.feeder.unit_index("PV6")
    assert run.unit(i).name == "PV6" and run.unit(i).x is rec.x     # by index, the same record
    assert rec.name == "PV6" and rec.system == run.feeder.units[i].kind
    s = get_system(rec.system)
    assert rec.state_names == s.states and rec.input_names == s.inputs
    assert rec.x is run.x[i] and rec.u is run.u[i] and rec.c is run.c[i]
    np.testing.assert_array_equal(rec.connected, run.connected[:, i])
    np.testing.assert_array_equal(rec.state("Vdc"), run.x[i][:, s.states.index("Vdc")])
    np.testing.assert_array_equal(rec.state("Vgd"), run.u[i][:, s.inputs.index("Vgd")])
    with pytest.raises(ValueError, match="Vxx"):
        rec.state("Vxx")
    assert run.dt == pytest.approx(1e-4)


def test_the_failed_units_record_shows_its_trip(run):
    rec = run.unit("PV1")
    k = int(round(cases.T_FAIL / run.dt))
    assert rec.connected[:k].all() and not rec.connected[k:].any()


def test_measure_reads_a_unit_record(run):
    """simulate.measure takes the unit's record as it takes a single-unit SimResult."""
    rec = run.unit("PV2")
    R = 1e-2
    y = measure(rec, mg.MEASURED, R=R, seed=5)
    idx = [rec.state_names.index(n) for n in mg.MEASURED]
    v = y - rec.x[:, idx]
    assert y.shape == (len(run.t), 3)
    # the noise has the variance asked for: 3 x 10001 draws, so the sample variance is
    # within 5 standard errors (sqrt(2/N) relative) of R
    assert np.var(v) == pytest.approx(R, rel=5 * np.sqrt(2 / v.size))
    with pytest.raises(ValueError, match="names"):
        measure(run.unit("PV4"), ("Vod", "Ipv"))        # PV4 is single-stage: no Ipv state
