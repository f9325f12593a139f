"""The diagnostics: the settling time and the error table's transient column."""
import numpy as np
import pytest

import microgrid_cases as cases
from microgrid_cases import T_SAG
from pvdse_helpers import microgrid as mg
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES
from pvdse_helpers.systems import control
from pvdse_helpers.timeseries import window_mask


@pytest.fixture(scope="module")
def grid():
    return cases.grid()


@pytest.fixture(scope="module")
def both_events():
    return cases.both_events()


@pytest.fixture(scope="module")
def local():
    return cases.local()


def test_settling_time_is_the_slowest_closed_loop_mode(grid):
    ev = [control.closed_loop_eigenvalues(k) for k in SYSTEM_NAMES]
    slowest = max(e.real.max() for e in ev)
    assert mg.settling_time(grid) == pytest.approx(np.log(50) / -slowest, rel=1e-9)
    # the sag slows the loops down: the worst of both voltages is at least as long
    assert mg.settling_time(grid, (800.0, 640.0)) >= mg.settling_time(grid)
    with pytest.raises(ValueError, match="band"):
        mg.settling_time(grid, band=1.5)


def test_error_table_shows_the_transient_it_leaves_out(grid, local, both_events):
    run = both_events
    est = mg.estimate_units(run, local, units=["PV2"], progress=False)
    full = mg.error_table(run, est, T_SAG)
    late = mg.error_table(run, est, T_SAG, skip=0.1)
    assert ("transient", "currents, peak") not in full.columns
    peak = late.loc["PV2", ("transient", "currents, peak")]
    # the peak of the per-step error over the left-out window, recomputed here
    r = run.unit("PV2")
    x, sn = r.x, r.state_names
    ci = [sn.index(s) for s in ("I1d", "I1q", "Iod", "Ioq", "Ipv")]
    w = window_mask(run.t, T_SAG, T_SAG + 0.1)
    rel = np.linalg.norm(x[w][:, ci] - est["PV2"].x[w][:, ci], axis=1) / np.linalg.norm(x[w][:, ci], axis=1)
    assert peak == pytest.approx(rel.max(), rel=1e-12)
    assert peak >= full.loc["PV2", ("after", "currents")]
    assert late.loc["PV2", ("before", "currents")] == full.loc["PV2", ("before", "currents")]


def test_a_filter_that_never_recovers_has_no_recovery_time():
    """NEES above the bound to the record's end: the recovery time is missing (NaN), not
    the rest of the record, and the filter did not recover in time."""
    import types

    import numpy as np

    from pvdse_helpers import microgrid as mg
    from pvdse_helpers.metrics import chi2_bounds

    t = np.arange(0, 2.0, 1e-3)
    hi = chi2_bounds(7)[1]
    ok = np.full(t.size, 7.0)
    ok[(t >= 1.0) & (t < 1.1)] = 10 * hi                     # recovers 0.1 s after the event
    bad = ok.copy()
    bad[t >= 1.0] = 10 * hi                                   # never does
    run = types.SimpleNamespace(t=t, dt=1e-3)
    est = {name: types.SimpleNamespace(x=np.zeros((t.size, 7)), nees=nees)
           for name, nees in (("PV1", ok), ("PV2", bad))}
    s = mg.nees_summary(run, est, 1.0, t_settle=0.5)
    assert 0.09 < s.loc["PV1", "recovery time [s]"] < 0.12 and s.loc["PV1", "recovered in time"]
    assert np.isnan(s.loc["PV2", "recovery time [s]"]) and not s.loc["PV2", "recovered in time"]


def test_stream_summary_has_every_stream_and_the_nees_windows(grid, local):
    """stream_summary: one row per (stream, unit), the NEES over n in its windows (by hand
    for one unit), the errors those of error_table; a summary that lost a stream fails here."""
    from pvdse_helpers.streams import STREAMS

    run = grid.simulate(0.4, events=mg.only(mg.Events(t_sag=0.2), "sag"), progress=False)
    by = mg.estimate_units_streams(run, local, mg.LocalFilter(), units=["PV1", "PV6"])
    s = mg.stream_summary(run, by, 0.2, 0.05, burn=0.05)
    assert list(dict.fromkeys(s.index.get_level_values("stream"))) == list(STREAMS)
    e = by["pmu_causal"]["PV6"]
    n = e.x.shape[1]
    row = s.loc[("pmu_causal", "PV6")]
    assert row["NEES/n before"] == pytest.approx(np.mean(e.nees[window_mask(run.t, 0.05, 0.2)]) / n)
    assert row["NEES/n in the transient"] == pytest.approx(np.mean(e.nees[window_mask(run.t, 0.2, 0.25)]) / n)
    assert row["NEES/n after"] == pytest.approx(np.mean(e.nees[window_mask(run.t, 0.25)]) / n)
    err = mg.error_table(run, by["pmu_causal"], 0.2, burn=0.05, skip=0.05)
    assert row["error after"] == err.loc["PV6", ("after", "all states")]
    with pytest.raises(Exception, match="t_settle"):
        mg.stream_summary(run, by, 0.2, -1.0)
