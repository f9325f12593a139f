"""The feeder as data: the file's unit mix, and bad topologies rejected by name."""
import pytest

import microgrid_cases as cases
from pvdse_helpers import microgrid as mg


@pytest.fixture(scope="module")
def feeder():
    return mg.load_feeder()


def test_feeder_file_has_the_papers_unit_mix(feeder):
    kinds = [u.kind for u in feeder.units]
    n_single, n_two = cases.paper("mg.units")
    assert len(kinds) == n_single + n_two
    assert kinds.count("single_stage") == n_single and kinds.count("two_stage") == n_two
    assert feeder.V_grid == cases.paper("mg.sag")[0]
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
