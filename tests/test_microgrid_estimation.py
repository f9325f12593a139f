"""Every unit's own identification and filter."""
import numpy as np
import pytest

import microgrid_cases as cases
from microgrid_cases import T_END, T_FAIL
from pvdse_helpers import microgrid as mg
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES
from pvdse_helpers.identify import ESTIMATION_DEFAULTS, compare_models, estimation_settings
from pvdse_helpers.metrics import chi2_bounds
from pvdse_helpers.systems import get_system
from pvdse_helpers.validation import ParameterError
from pvdse_helpers.timeseries import window_mask


@pytest.fixture(scope="module")
def grid():
    return cases.grid()


@pytest.fixture(scope="module")
def local():
    return cases.local()


def test_local_identification_defaults_are_the_estimation_set_up():
    D = ESTIMATION_DEFAULTS
    s = mg.LocalIdentification()
    for kind in SYSTEM_NAMES:
        for name in mg.SHARED_SETTINGS:
            assert getattr(s, name) == getattr(D[kind], name), name
        assert s.libraries[kind] == D[kind].library
    # the chapter's route gives the same object, and a change reaches every unit
    assert mg.LocalIdentification.from_settings({k: estimation_settings(k) for k in SYSTEM_NAMES}) == s
    s30 = mg.LocalIdentification.from_settings({k: estimation_settings(k, gamma=30.0) for k in SYSTEM_NAMES},
                                               seed=3)
    assert (s30.gamma, s30.seed, s30.ident_noise_std) == (30.0, 3, s.ident_noise_std)
    assert s30.excitation_base().seed == 3 and s30.excitation_base().vc_dither == dict(s.excitation)["vc_dither"]
    moved = mg.LocalIdentification.from_settings(
        {k: estimation_settings(k, ident_window=0.3, settle=0.1, ident_noise_std=0.05, method="single",
                                savgol_window=31, savgol_order=2, excitation=()) for k in SYSTEM_NAMES})
    assert (moved.ident_window, moved.settle, moved.ident_noise_std, moved.method, moved.savgol_window,
            moved.savgol_order, moved.excitation) == (0.3, 0.1, 0.05, "single", 31, 2, ())


def test_local_identification_rejects_settings_the_units_cannot_share():
    with pytest.raises(ValueError, match="'gamma'.*differ"):
        mg.LocalIdentification.from_settings({"single_stage": estimation_settings("single_stage", gamma=30.0),
                                              "two_stage": estimation_settings("two_stage")})
    with pytest.raises(ValueError, match="missing"):
        mg.LocalIdentification.from_settings({"single_stage": estimation_settings("single_stage")})
    with pytest.raises(ValueError, match="savgol_window"):
        mg.LocalIdentification(savgol_window=20)


def test_units_identify_their_exact_model_from_noise_free_data(grid):
    """Without sensor noise every unit, either kind, finds its plant's exact support;
    the coefficients are within 0.1 % (the Savitzky-Golay window differentiates the
    excitation band to 0.08 %: identify.ESTIMATION_DEFAULTS)."""
    cmp = mg.identify_units(grid, mg.LocalIdentification(ident_noise_std=0.0), progress=False).compare(grid.params)
    assert len(cmp) == 7
    assert (cmp.missing == 0).all() and (cmp.spurious == 0).all() and (cmp.off == 0).all(), cmp
    assert (cmp["max rel. error"] < 1e-3).all(), cmp


def test_units_identify_from_noisy_data_with_the_estimation_set_up(grid, local):
    """Chapter 08's identification, the default: the estimation set-up of
    pvdse_helpers.identify (noise std 0.1 on every state, its excitation, the d*dc
    library for two-stage units), judged over draws, not on one: over seeds 0-5 every
    unit keeps every physical term within 2 % on at least 5 of the 6 draws (measured:
    PV6 misses on seed 0, PV7 on seed 2, each on that draw alone), and a spurious term
    other than a DC-link power term appears at most once per unit."""
    assert local.settings == mg.LocalIdentification() and local.settings.ident_noise_std > 0
    draws = mg.identification_over_seeds(grid, local.settings, range(6))
    assert (draws.draws == 6).all()
    assert (draws.complete >= 5).all(), draws
    assert (draws.exact <= draws.complete).all()
    assert draws.attrs["all units complete"] <= draws.complete.min()
    assert (draws["spurious not DC-link"] <= 1).all(), draws
    # the table's counts are those of the draw's own comparison
    cmp = local.compare(grid.params)
    one = mg.identification_over_seeds(grid, local.settings, [local.settings.seed])
    assert one.complete.tolist() == ((cmp.missing == 0) & (cmp.off == 0)).astype(int).tolist()
    assert one["most spurious"].tolist() == cmp.spurious.tolist()


def test_identification_over_seeds_refuses_bad_seeds(grid, local):
    with pytest.raises(ParameterError, match="'seeds'"):
        mg.identification_over_seeds(grid, local.settings, [])
    with pytest.raises(ParameterError, match=r"'seeds\[0\]' must be in \[0, inf\)"):
        mg.identification_over_seeds(grid, local.settings, [-1])


@pytest.mark.parametrize("which", ["failure", "sag"])
def test_every_filter_stays_consistent_through_the_events(grid, local, which):
    """NEES: never overconfident away from the events, and back inside its bound once
    the plant has settled. The criterion is the plant's, not the filter's: right after
    a step the Euler model's one-step error exceeds the Q measured on smooth data (see
    chapter 08) for as long as the closed loop's transient lasts, so each filter gets
    the 2 % settling time of the slowest closed-loop mode (mg.settling_time, at the
    grid voltages before and after the sag) and must be consistent from then on."""
    ev = mg.only(mg.Events(t_fail=T_FAIL, t_sag=T_FAIL), which)
    t_settle = mg.settling_time(grid, (grid.feeder.V_grid, ev.V_sag))
    assert T_FAIL + t_settle < T_END - 0.2             # the run goes on well after it
    run = grid.simulate(T_END, events=ev, progress=False)
    est = mg.estimate_units(run, local, progress=False)
    summary = mg.nees_summary(run, est, T_FAIL, t_settle=t_settle)
    # chi2_bounds(n)[1] is the 97.5 % quantile of chi-square(n): a consistent filter's
    # NEES exceeds it on 2.5 % of the steps in expectation, so 0.025 is that expectation
    # (strict: no allowance is made for the sampling spread of a fraction of correlated steps)
    assert (summary["above bound before"] <= 0.025).all(), summary
    assert summary["recovered in time"].all(), summary
    for name, e in est.items():
        n = e.x.shape[1]
        late = window_mask(run.t, T_FAIL + t_settle)
        assert np.mean(e.nees[late] > chi2_bounds(n)[1]) <= 0.025, name
        assert np.all(np.isfinite(e.x))
    errs = mg.error_table(run, est, T_FAIL)
    assert (errs[("after", "all states")] < 1e-3).all()


def test_a_trip_on_the_last_sample_leaves_the_filter_as_it_was(grid, local):
    """A record that ends at the failed unit's trip: nothing is left to restart the
    filter on, so it runs to the end as before the trip (this raised in run_ukf, a
    restart on one sample, before)."""
    run = grid.simulate(T_FAIL, events=mg.only(mg.Events(t_fail=T_FAIL), "failure"), progress=False)
    assert run.connected[:-1, 0].all() and not run.connected[-1, 0]
    est = mg.estimate_units(run, local, units=["PV1", "PV2"], progress=False)
    for name, e in est.items():
        assert e.x.shape == (len(run.t), run.unit(name).x.shape[1])
        assert np.all(np.isfinite(e.x)), name


def test_batched_filters_equal_the_one_unit_loop_through_a_trip(grid, local):
    """The batched path (one call per kind, the trip's restart inside the call) gives
    every unit the filter of the one-unit-at-a-time loop (two runs joined at the trip)."""
    run = grid.simulate(T_END, events=mg.only(mg.Events(t_fail=T_FAIL), "failure"), progress=False)
    k = int(np.flatnonzero(~run.connected[:, 0])[0])
    assert 0 < k < len(run.t) - 1                       # a restart inside the record
    s = mg.LocalFilter()
    batched = mg.estimate_units(run, local, s, progress=False)
    loop = mg.estimation._estimate_units_loop(run, local, s, list(run.feeder.unit_names), run.dt, "numba")
    for name in run.feeder.unit_names:
        a, b = batched[name], loop[name]
        for f in ("x", "P_diag", "innovation", "S", "nis", "nees", "weight"):
            np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-9,
                                       err_msg=f"{name}, {f}")
        assert a.switch_steps == b.switch_steps and a.jitter_count == b.jitter_count, name
    tripped = batched[run.feeder.unit_names[0]]
    assert tripped.switch_steps == [1, k + 1]
    np.testing.assert_array_equal(tripped.x[k, [2, 3]], 0.0)          # Iod, Ioq cut at the trip
    assert np.all(tripped.x[k - 1, [2, 3]] != 0.0)


def test_every_stream_in_one_call_equals_each_stream_alone(grid, local):
    """estimate_units_streams: every stream of the same noise draw in one batched call,
    each equal to estimate_units on that stream; no stream lost."""
    from pvdse_helpers.streams import STREAMS

    run = grid.simulate(0.2, events=mg.NO_EVENTS, progress=False)
    units = ["PV1", "PV6"]
    both = mg.estimate_units_streams(run, local, mg.LocalFilter(), units=units)
    assert list(both) == list(STREAMS)
    for st in STREAMS:
        alone = mg.estimate_units(run, local, mg.LocalFilter(stream=st), units=units, progress=False)
        assert list(both[st]) == units
        for name in units:
            np.testing.assert_allclose(both[st][name].x, alone[name].x, rtol=0, atol=1e-9, err_msg=f"{st}, {name}")
            np.testing.assert_allclose(both[st][name].nees, alone[name].nees, rtol=0, atol=1e-6)
    # the streams differ: the interpolated stream is not the every-step one
    assert not np.allclose(both["every_step"]["PV1"].x, both["pmu_interpolated"]["PV1"].x)
    with pytest.raises(ValueError, match="repeat"):
        mg.estimate_units_streams(run, local, mg.LocalFilter(), ["every_step", "every_step"], units=units)
