"""Chapter 03's claim rules (:mod:`pvdse_helpers.paper.observability`) on hand-made rank
tests: the trajectory test's full rank at its edge, each half of ``needs_vdc``, the
identified-model half over seeds, and the ``obs.*`` records' notes and quantities in full."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES
from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import observability as rules

Y3 = ("Vod", "Voq", "Vdc")
AC = ("Vod", "Voq")
MEAS = {"single_stage": Y3, "two_stage": Y3}


def _tests(rows):
    """A subsystem_tests table from ``{(subsystem, measured): (observable, rank, smallest sv)}``."""
    return pd.DataFrame([dict(subsystem=s, measured=m, observable=o, rank=r, **{"smallest sv": sv})
                         for (s, m), (o, r, sv) in rows.items()])


def _single(with_vdc=True, without=False):
    return _tests({("whole", "Vod, Voq, Vdc"): (with_vdc, 7 if with_vdc else 6, 2.5e-4),
                   ("whole", "Vod, Voq"): (without, 7 if without else 5, 3e-18),
                   ("ac", "Vod, Voq"): (False, 4, 1e-17)})


def _two(vdc=True, ipv=True, whole=True):
    return _tests({("dc", "Vdc"): (vdc, 2 if vdc else 1, 0.1), ("dc", "Ipv"): (ipv, 2 if ipv else 1, 0.2),
                   ("whole", "Vod, Voq, Vdc"): (whole, 8 if whole else 7, 1.25e-3)})


def _traj(fraction, smallest=1e-3):
    return SimpleNamespace(fraction_full_rank=fraction, smallest=np.array(smallest))


# ------------------------------------------------------------------ trajectory_full_rank, needs_vdc
def test_trajectory_full_rank_only_in_every_window():
    traj = {("single_stage", "physics", Y3): _traj(1.0), ("single_stage", "identified", Y3): _traj(0.999)}
    assert rules.trajectory_full_rank(traj, "single_stage", list(Y3)) is True
    assert rules.trajectory_full_rank(traj, "single_stage", Y3, model="identified") is False
    assert rules.trajectory_full_rank(traj, "two_stage", Y3) is None
    assert rules.trajectory_full_rank(traj, "single_stage", AC) is None


@pytest.mark.parametrize("with_vdc,without,needs", [
    (True, False, True), (True, True, False), (False, False, False), (False, True, False),
])
def test_needs_vdc_on_the_linearisation(with_vdc, without, needs):
    assert rules.needs_vdc(_single(with_vdc, without), {}, Y3) is needs


@pytest.mark.parametrize("full,ac_only,needs", [
    (1.0, 0.5, True), (1.0, 1.0, False), (0.5, 0.0, False), (1.0, None, False), (None, 0.0, False),
])
def test_needs_vdc_along_a_trajectory(full, ac_only, needs):
    traj = {}
    if full is not None:
        traj[("single_stage", "identified", Y3)] = _traj(full)
    if ac_only is not None:
        traj[("single_stage", "identified", AC)] = _traj(ac_only)
    # the linearisation says otherwise: it is not read for a model's trajectory
    assert rules.needs_vdc(_single(False, True), traj, Y3, model="identified") is needs
    assert rules.needs_vdc(_single(False, True), traj, Y3, model="physics") is False


# ------------------------------------------------------------------ the records
AC_TEST = SimpleNamespace(observable=False, rank=4, n=6, smallest=1.5e-17,
                          unobservable_modes=[complex(-133.6, 377), complex(-133.6, -377)])
RG = {2.9: SimpleNamespace(observable=True, rank=6, n=6), 4.0: SimpleNamespace(observable=False, rank=5, n=6)}


def _good_traj():
    return {(s, m, ms): _traj(1.0 if ms == Y3 else 0.0, 1e-3 if ms == Y3 else [1e-19, 3e-19, 2e-19])
            for s in SYSTEM_NAMES for m in ("physics", "identified") for ms in (Y3, AC)}


def _records(ac=AC_TEST, rg=RG, single=None, two=None, traj=None, **kw):
    tests = {"single_stage": _single() if single is None else single, "two_stage": _two() if two is None else two}
    out = rules.record_observability_claims(Recorder("03_observability"), ac, rg, tests,
                                            _good_traj() if traj is None else traj, MEAS, 1e-9, **kw)
    return {r["id"]: r for r in out}


def test_ac_full_rank_in_full():
    a = _records()["obs.ac_full_rank"]
    assert a["value"] is False and a["status"] == "differs"
    assert a["alternatives"] == {"Rg = 2.9 ohm": {"value": True, "status": "reproduced"},
                                 "Rg = 4 ohm": {"value": False, "status": "differs"}}
    assert a["note"].startswith(
        "rank 4 of 6 (rtol 1e-09) at Table 1's parameters: with Rc = Rg and Lc = Lg the current sums I1 + Io "
        "evolve on their own and never reach Vod, Voq; unobservable modes -133.6+377j, -133.6-377j 1/s "
        "(−R/L ± j w0, stable). At the other grid resistances the chapter tests: Rg = 2.9 ohm: rank 6 of 6, "
        "Rg = 4 ohm: rank 5 of 6")
    assert a["quantity"] == ("rank of the ac observability matrix from Vod, Voq: 4 of 6, smallest singular value / "
                             "largest 1.5e-17")
    full = SimpleNamespace(observable=True, rank=6, n=6, smallest=0.02, unobservable_modes=[])
    a = _records(ac=full, rg={})["obs.ac_full_rank"]
    assert a["value"] is True and a["status"] == "reproduced" and a["alternatives"] is None
    assert a["note"] == ("rank 6 of 6 (rtol 1e-09) at Table 1's parameters: with Rc = Rg and Lc = Lg the current "
                         "sums I1 + Io evolve on their own and never reach Vod, Voq; unobservable modes none 1/s "
                         "(−R/L ± j w0, stable). At the other grid resistances the chapter tests: ")


def test_needs_vdc_in_full_on_every_evidence():
    n = _records(seed=3)["obs.single_stage_needs_vdc"]
    assert n["value"] is True and n["status"] == "reproduced" and n["samples"] == [1.0]
    assert n["alternatives"] == {k: {"value": True, "status": "reproduced"} for k in (
        "linearised plant alone", "physics model along the trajectory", "identified model along the trajectory")}
    assert n["note"] == ("linearised plant: observable with Vdc, not without; physics model along the trajectory: "
                         "the same; identified model along the trajectory: the same on every one of 1 "
                         "identification records")
    assert n["quantity"] == "single-stage whole-system rank with [Vod, Voq, Vdc]: 7, with [Vod, Voq]: 5 of 7"


def test_needs_vdc_fails_on_the_identified_model_of_some_seeds():
    more = {5: dict(full=True, ac_only=True, sv_ac_only=4e-9), 6: dict(full=True, ac_only=False, sv_ac_only=1e-19),
            "7": dict(full=False, ac_only=False, sv_ac_only=1e-12)}
    n = _records(seed=3, more_seeds=more)["obs.single_stage_needs_vdc"]
    assert n["value"] is False and n["status"] == "differs" and n["samples"] == [1.0, 0.0, 1.0, 0.0]
    assert n["alternatives"]["identified model along the trajectory"] == {"value": False, "status": "differs"}
    # the largest of the seeds' median smallest singular values: seed 5's
    assert n["note"].startswith(
        "linearised plant: observable with Vdc, not without; physics model along the trajectory: the same; "
        "identified model along the trajectory: formally observable without Vdc too on records 5, 7 of 4 (seeds), "
        "its fit errors making Vdc and the current sum weakly visible in Vod, Voq (median smallest sv up to 4e-09)")
    # the first seed's own: the median over the trajectory's windows
    traj = _good_traj()
    traj[("single_stage", "identified", AC)] = _traj(1.0, [3e-8, 1e-8, 2e-8])
    n = _records(traj=traj, more_seeds={5: dict(full=True, ac_only=True, sv_ac_only=4e-9)})["obs.single_stage_needs_vdc"]
    assert "records 0, 5 of 2 (seeds), " in n["note"] and "(median smallest sv up to 2e-08)" in n["note"]


def test_needs_vdc_without_the_trajectory_tests():
    n = _records(traj={})["obs.single_stage_needs_vdc"]
    assert n["value"] is False and n["samples"] == [0.0]
    assert n["note"].startswith("linearised plant: observable with Vdc, not without; physics model along the "
                                "trajectory: the criterion fails; identified model along the trajectory: formally "
                                "observable without Vdc too on records 0 of 1 (seeds), ")
    assert "(median smallest sv up to nan)" in n["note"]
    # the linearisation failing alone
    n = _records(single=_single(True, True))["obs.single_stage_needs_vdc"]
    assert n["value"] is False and n["note"].startswith("linearised plant: the criterion fails; physics model "
                                                         "along the trajectory: the same; identified model")
    assert n["quantity"] == "single-stage whole-system rank with [Vod, Voq, Vdc]: 7, with [Vod, Voq]: 7 of 7"


@pytest.mark.parametrize("vdc,ipv", [(True, True), (True, False), (False, True)])
def test_two_stage_dc_block_needs_both_measurements(vdc, ipv):
    d = _records(two=_two(vdc, ipv))["obs.two_stage_dc_one_of_two"]
    assert d["value"] is (vdc and ipv)
    rv, ri = 2 if vdc else 1, 2 if ipv else 1
    # (a verdict that differs gets the ledger's criterion appended)
    assert d["status"] == ("reproduced" if vdc and ipv else "differs")
    assert d["note"].startswith(f"dc block rank {rv} from Vdc, {ri} from Ipv (the two states are coupled through "
                                "(1 - d), not decoupled as the paper says)")
    assert d["quantity"] == f"rank of the two-stage dc block: {rv} from Vdc, {ri} from Ipv, of 2"


def test_y567_claims_with_and_along_the_trajectory():
    out = _records()
    s, t = out["obs.single_stage_y567"], out["obs.two_stage_y567"]
    assert s["value"] is True and s["status"] == "reproduced"
    assert s["note"] == ("rank 7 of 7, smallest sv 0.00025 (linearisation at the operating point); along the "
                         "trajectory: physics model along the trajectory: full rank in every window, identified "
                         "model along the trajectory: full rank in every window")
    assert s["alternatives"] == {"physics model along the trajectory": {"value": True, "status": "reproduced"},
                                 "identified model along the trajectory": {"value": True, "status": "reproduced"}}
    assert s["quantity"] == "rank of the single-stage linearisation with [Vod, Voq, Vdc]: 7 of 7"
    assert t["quantity"] == "rank of the two-stage linearisation with [Vod, Voq, Vdc]: 8 of 8"
    assert t["note"].startswith("rank 8 of 8, smallest sv 0.0013 (linearisation")
    # the identified two-stage model not full rank everywhere, its physics model's test not run
    traj = _good_traj()
    traj[("two_stage", "identified", Y3)] = _traj(0.9)
    del traj[("two_stage", "physics", Y3)]
    t = _records(two=_two(whole=False), traj=traj)["obs.two_stage_y567"]
    assert t["value"] is False and t["status"] == "differs"
    assert t["alternatives"] == {"identified model along the trajectory": {"value": False, "status": "differs"}}
    assert t["note"].startswith("rank 7 of 8, smallest sv 0.0013 (linearisation at the operating point); along the "
                                "trajectory: identified model along the trajectory: not full rank everywhere (")
