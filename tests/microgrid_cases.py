"""Shared, computed-once cases of the microgrid tests (tests/test_microgrid_*.py).

Plain cached functions rather than fixtures, so that every test file of the microgrid
reuses one simulated scenario and one identification per session.
"""
from functools import cache

import numpy as np

from pvdse_helpers import microgrid as mg
from pvdse_helpers.paper import load_ledger
from pvdse_helpers.systems import PVParams, get_system

W0 = 377.0
#: the scenario of the dynamics tests: failure, then sag, in one short run [s]
T_FAIL, T_SAG, T_END = 0.3, 0.6, 1.0


def paper(claim_id):
    """The paper's value of a ledger claim (the paper's numbers live only in the ledger)."""
    return next(c["paper_value"] for c in load_ledger() if c["id"] == claim_id)


@cache
def grid() -> mg.Microgrid:
    return mg.Microgrid()


@cache
def both_events() -> mg.MicrogridRun:
    """Both events in one run: the failure at T_FAIL, the sag at T_SAG."""
    return grid().simulate(T_END, events=mg.Events(t_fail=T_FAIL, t_sag=T_SAG), progress=False)


@cache
def local() -> mg.LocalModels:
    """Every unit's model with the default set-up: the estimation chapters' one."""
    return mg.identify_units(grid(), progress=False)


def random_unit_states(feeder, rng):
    """Plant states of every unit near an operating point, and their inputs."""
    xs, us = [], []
    for u in feeder.units:
        sysm = get_system(u.kind)
        x = np.array([30, -2, 30, -1, 810, -15, 1500] + ([20] if u.kind == "two_stage" else []), float)
        x = x + rng.normal(0, [3, 3, 3, 3, 20, 20, 10] + ([2] if u.kind == "two_stage" else []))
        uu = np.array([900, 20, 0, 0, W0] + ([20] if u.kind == "single_stage" else [700, 0.5]), float)
        uu[:2] += rng.normal(0, 30, 2)
        xs.append(x)
        us.append(uu)
        assert len(x) == sysm.n and len(uu) == sysm.d
    return xs, us


def plant_dIo(feeder, xs, us, Vt, p=PVParams()):
    """dIo/dt of every unit from its own plant equations, with its terminal voltage as Vg."""
    out = []
    for j, u in enumerate(feeder.units):
        uu = us[j].copy()
        uu[2:4] = Vt[j]
        out.append(get_system(u.kind).rhs(xs[j], uu, p)[2:4])
    return np.array(out)
