"""The simulator's rules (pvdse_helpers.simulate) one by one: each check refuses a value
just outside its range naming it and takes the bound itself; the excitation's arrays
hold the tones, amplitudes and steps its fields give; events split the run into
segments at their steps; covariances, seeds and PMU sampling follow their definitions."""
import re
from dataclasses import fields

import numpy as np
import pytest

from pvdse_helpers import simulate as S
from pvdse_helpers.simulate import (Event, Excitation, Scenario, covariance, identification_run, measure,
                                    pmu_resample, simulate)
from pvdse_helpers.systems import PVParams
from pvdse_helpers.systems import control as C
from pvdse_helpers.validation import ParameterError

OP1 = C.OperatingPoint.default("single_stage")
OP2 = C.OperatingPoint.default("two_stage")


def _esc(text):
    return re.escape(text)


# --------------------------------------------------------------------------- Excitation's checks
@pytest.mark.parametrize("name", ["vc_dither", "pv_current", "pv_steps", "pv_voltage", "start", "ramp"])
def test_an_excitation_size_is_at_least_zero(name):
    assert getattr(Excitation(**{name: 0.0}), name) == 0.0
    assert getattr(Excitation(**{name: 1e6}), name) == 1e6
    with pytest.raises(ParameterError, match=_esc(f"parameter 'Excitation.{name}' must be in [0, inf), got -1e-09")):
        Excitation(**{name: -1e-9})


@pytest.mark.parametrize("name, high", [("grid", 0.5), ("duty", 0.1)])
def test_grid_and_duty_have_an_upper_bound(name, high):
    assert getattr(Excitation(**{name: 0.0}), name) == 0.0
    assert getattr(Excitation(**{name: high}), name) == high
    with pytest.raises(ParameterError, match=_esc(f"parameter 'Excitation.{name}' must be in [0, inf)")):
        Excitation(**{name: -1e-9})
    with pytest.raises(ParameterError, match=_esc(f"parameter 'Excitation.{name}' must be in [0, {high:g}]")):
        Excitation(**{name: high * (1 + 1e-9)})


@pytest.mark.parametrize("name", ["step_interval", "step_rise", "f_min"])
def test_times_and_the_lowest_frequency_are_positive(name):
    assert getattr(Excitation(**{name: 1e-9}), name) == 1e-9
    with pytest.raises(ParameterError, match=_esc(f"parameter 'Excitation.{name}' must be in (0, inf), got 0.0")):
        Excitation(**{name: 0.0})


def test_the_band_and_the_counts():
    assert Excitation(f_min=7.0, f_max=7.0).f_max == 7.0                 # a single frequency
    with pytest.raises(ParameterError, match=_esc("parameter 'Excitation.f_max' must be in [7, inf), got 6.99")):
        Excitation(f_min=7.0, f_max=6.99)
    for k in (1, 100):
        assert Excitation(n_tones=k).n_tones == k
    for k in (0, 101):
        with pytest.raises(ParameterError, match=_esc("parameter 'Excitation.n_tones' must be in [1, 100]")):
            Excitation(n_tones=k)
    with pytest.raises(ParameterError, match="parameter 'Excitation.n_tones' must be a whole number"):
        Excitation(n_tones=2.5)
    assert Excitation(seed=0).seed == 0
    with pytest.raises(ParameterError, match=_esc("parameter 'Excitation.seed' must be in [0, inf), got -1")):
        Excitation(seed=-1)
    with pytest.raises(ParameterError, match="parameter 'Excitation.seed' must be a whole number"):
        Excitation(seed=0.5)


def test_changed_names_what_it_may_change():
    known = ["vc_dither", "grid", "pv_current", "pv_steps", "step_interval", "step_rise", "pv_voltage", "duty",
             "f_min", "f_max", "n_tones", "start", "ramp"]
    with pytest.raises(ParameterError, match=_esc(f"parameter 'excitation' names 'gird', not a field of "
                                                  f"Excitation it may change: {known}")):
        Excitation.changed((("gird", 0.1),), seed=3)
    assert Excitation.changed((), seed=3) == Excitation(seed=3)
    assert Excitation.changed((("n_tones", 4), ("f_max", 20.0)), seed=2) == Excitation(n_tones=4, f_max=20.0, seed=2)


# --------------------------------------------------------------------------- Excitation's arrays
@pytest.mark.parametrize("system, op", [("single_stage", OP1), ("two_stage", OP2)])
def test_the_tones_hold_the_band_the_rms_and_the_phases(system, op):
    exc = Excitation(vc_dither=3.0, grid=0.02, pv_current=0.04, pv_voltage=0.03, duty=0.01, n_tones=5,
                     f_min=3.0, f_max=40.0, seed=9)
    tones, steps, shape = exc.arrays(system, op, 0.3)
    assert tones.shape == (7, 5, 3)
    f = tones[:, :, 0] / (2 * np.pi)
    assert np.all((f >= 3.0) & (f <= 40.0))
    assert len(np.unique(f)) == 35                                   # a draw per channel and tone
    assert np.all((tones[:, :, 2] >= 0) & (tones[:, :, 2] < 2 * np.pi))
    # uniform on [0, 2 pi): the largest of 35 draws is below 3/4 of the way with chance 0.75^35 = 4e-5
    assert tones[:, :, 2].max() > 0.75 * 2 * np.pi
    assert all(len(np.unique(tones[c, :, 2])) == 5 for c in range(7))     # a phase per tone
    two = system == "two_stage"
    rms = [3.0, 3.0, 0.02 * op.Vgd, 0.02 * op.Vgd, 0.04 * op.Ipv, 0.03 * op.Vpv if two else 0.0,
           0.01 if two else 0.0]
    for c, r in enumerate(rms):
        np.testing.assert_allclose(tones[c, :, 1], r * np.sqrt(2.0 / 5), rtol=1e-14)
        # a multisine of K tones of amplitude a has the RMS sqrt(K a^2 / 2)
        np.testing.assert_allclose(np.sqrt(np.sum(tones[c, :, 1] ** 2) / 2), r, rtol=1e-14)
    np.testing.assert_array_equal(shape, [exc.start, exc.ramp, exc.step_rise])
    again = exc.arrays(system, op, 0.3)
    for a, b in zip((tones, steps, shape), again):
        np.testing.assert_array_equal(a, b)
    other = Excitation(vc_dither=3.0, grid=0.02, pv_current=0.04, pv_voltage=0.03, duty=0.01, n_tones=5,
                       f_min=3.0, f_max=40.0, seed=10).arrays(system, op, 0.3)[0]
    assert not np.any(other[:, :, 0] == tones[:, :, 0])


def test_the_frequencies_are_log_uniform():
    tones = Excitation(n_tones=100, f_min=1.0, f_max=100.0, seed=1).arrays("single_stage", OP1, 0.1)[0]
    lf = np.log10(tones[:, :, 0].ravel() / (2 * np.pi))                # 700 draws, uniform on [0, 2]
    assert np.all((tones[:, :, 2] >= 0) & (tones[:, :, 2] < 2 * np.pi))   # and 700 phases in [0, 2 pi)
    # the mean and the share below the middle of the log band: 1 and 1/2, within 5 of
    # their standard errors (2 / sqrt(12 * 700) = 0.022 and 0.019)
    assert abs(lf.mean() - 1.0) < 5 * 2 / np.sqrt(12 * 700)
    assert abs(np.mean(lf < 1.0) - 0.5) < 5 * 0.5 / np.sqrt(700)


def test_the_steps_toggle_the_pv_current_from_the_end_of_the_ramp():
    exc = Excitation(pv_steps=0.1, step_interval=0.05, start=0.02, ramp=0.03, seed=4)
    tones, steps, shape = exc.arrays("single_stage", OP1, 0.6)
    times = steps[4, :, 0]
    J = steps.shape[1]
    assert times[0] == 0.05 and np.all(times < 0.6)
    gaps = np.diff(times)
    assert np.all((gaps >= 0.05 * 0.75) & (gaps <= 0.05 * 1.25))
    # one step more would come at or after the end: the last gap reaches past it at most by 1.25 intervals
    assert times[-1] + 0.05 * 1.25 >= 0.6 and J >= 0.55 / (0.05 * 1.25)
    np.testing.assert_array_equal(steps[4, :, 1], 0.1 * OP1.Ipv * (-1.0) ** np.arange(J))
    np.testing.assert_allclose(steps[4, :, 2], np.cumsum(steps[4, :, 1]), rtol=1e-15)
    np.testing.assert_array_equal(steps[4, :, 2][::2], 0.1 * OP1.Ipv)   # up, down, up, ...
    others = np.delete(steps, 4, axis=0)
    assert np.all(np.isinf(others[:, :, 0])) and not others[:, :, 1:].any()
    assert len(np.unique(np.round(gaps, 12))) > 1                       # jittered
    # both ways: of 11 or more gaps uniform in [0.75, 1.25] intervals, none longer than one
    # interval has the chance 0.5^11 = 5e-4
    assert gaps.max() > 0.05 and gaps.min() < 0.05


def test_no_steps_when_their_size_is_zero_or_the_run_ends_first():
    for exc, t_end in ((Excitation(pv_steps=0.0), 1.0), (Excitation(start=0.5, ramp=0.1), 0.6)):
        steps = exc.arrays("single_stage", OP1, t_end)[1]
        assert steps.shape == (7, 1, 3)
        assert np.all(np.isinf(steps[:, 0, 0])) and not steps[:, 0, 1:].any()
    steps = Excitation(start=0.5, ramp=0.1).arrays("single_stage", OP1, 0.6 + 1e-9)[1]
    assert steps.shape[1] == 1 and steps[4, 0, 0] == 0.6


# --------------------------------------------------------------------------- scenario
def test_a_scenario_sorts_its_events_and_holds_only_events():
    a, b = Event(0.3, "disconnect"), Event(0.1, "grid_voltage", value=0.9)
    sc = Scenario(events=[a, b])
    assert sc.events == (b, a) and isinstance(sc.events, tuple)
    with pytest.raises(ParameterError, match=r"Scenario.events must hold Event objects, got \(0.1, 'disconnect'\)"):
        Scenario(events=[a, (0.1, "disconnect")])


def _valid(system, *events, t_end=1.0):
    Scenario(events=events).validate(system, t_end, PVParams())


def _invalid(match, system, *events, t_end=1.0):
    with pytest.raises(ParameterError, match=match):
        _valid(system, *events, t_end=t_end)


def test_events_happen_inside_the_run():
    _valid("single_stage", Event(1e-9, "disconnect"), Event(1.0 - 1e-9, "disconnect"))
    for t in (0.0, 1.0):
        _invalid(_esc(f"parameter 'Event.t' must be in (0, 1), got {t!r}"), "single_stage", Event(t, "disconnect"))
    _invalid(_esc("Event.kind must be one of ['param', 'grid_voltage', 'pv_current', 'pv_voltage', "
                  "'disconnect', 'reference'], got 'flood'"), "single_stage", Event(0.5, "flood"))


def test_each_kind_of_event_checks_its_value():
    pnames = [f.name for f in fields(PVParams)]
    _invalid(_esc(f"Event.name for kind 'param' must be one of {pnames}, got 'Rx'"), "single_stage",
             Event(0.5, "param", "Rx", 1.0))
    _valid("single_stage", Event(0.5, "param", "Rg", 1e-9))
    _invalid(_esc("parameter 'Event.value (Rg)' must be in (0, inf), got 0.0"), "single_stage",
             Event(0.5, "param", "Rg", 0.0))
    _valid("single_stage", Event(0.5, "grid_voltage", value=2.0), Event(0.6, "grid_voltage", value=1e-9))
    for v in (0.0, 2.000001):
        _invalid(_esc("parameter 'Event.value (grid_voltage factor)' must be in (0, 2]"), "single_stage",
                 Event(0.5, "grid_voltage", value=v))
    _valid("single_stage", Event(0.5, "pv_current", value=0.0), Event(0.6, "pv_current", value=1e4))
    for v in (-1e-9, 1e4 + 1e-6):
        _invalid(_esc("parameter 'Event.value (pv_current, A)' must be in [0, 10000]"), "single_stage",
                 Event(0.5, "pv_current", value=v))
    _invalid("^Event kind 'pv_voltage' needs the two_stage system$", "single_stage",
             Event(0.5, "pv_voltage", value=700.0))
    _valid("two_stage", Event(0.5, "pv_voltage", value=1e4), Event(0.6, "pv_voltage", value=1e-9))
    for v in (0.0, 1e4 + 1e-6):
        _invalid(_esc("parameter 'Event.value (pv_voltage, V)' must be in (0, 10000]"), "two_stage",
                 Event(0.5, "pv_voltage", value=v))
    _invalid(_esc("Event.name for kind 'reference' must be one of ['Vdc_ref', 'Ioq_ref'], got 'Vgd'"),
             "single_stage", Event(0.5, "reference", "Vgd", 1.0))
    _valid("two_stage", Event(0.5, "reference", "Vdc_ref", 1e4), Event(0.6, "reference", "Ioq_ref", -1e4))
    for v in (-1e4 - 1e-6, 1e4 + 1e-6):
        _invalid(_esc("parameter 'Event.value (Ioq_ref)' must be in [-10000, 10000]"), "single_stage",
                 Event(0.5, "reference", "Ioq_ref", v))
    _valid("two_stage", Event(0.5, "disconnect", "anything", -5.0))     # a disconnection has no value


# --------------------------------------------------------------------------- covariances and seeds
def test_a_covariance_is_a_scalar_a_vector_or_a_matrix():
    np.testing.assert_array_equal(covariance("Q", 2, 3), 2.0 * np.eye(3))
    np.testing.assert_array_equal(covariance("Q", [1, 2], 2), np.diag([1.0, 2.0]))
    M = np.array([[2.0, 1.0], [1.0, 2.0]])
    np.testing.assert_array_equal(covariance("Q", M, 2), M)
    assert covariance("Q", [[1, 0], [0, 1]], 2).dtype == float
    np.testing.assert_array_equal(covariance("Q", 0.0, 2), np.zeros((2, 2)))
    with pytest.raises(ParameterError, match=_esc("parameter 'Q' as a vector must have 3 entries, got (2,)")):
        covariance("Q", [1.0, 2.0], 3)
    with pytest.raises(ParameterError, match=_esc("parameter 'Q' must be a scalar, a length-3 vector or a 3x3 "
                                                  "matrix, got shape (2, 2)")):
        covariance("Q", np.eye(2), 3)
    for bad in ([[1.0, 0.5], [0.0, 1.0]], [[np.nan, 0.0], [0.0, 1.0]], np.inf):
        with pytest.raises(ParameterError, match="parameter 'Q' must be a finite symmetric matrix"):
            covariance("Q", bad, 2)
    covariance("Q", np.diag([1.0, -1e-12]), 2)                        # the edge: taken
    covariance("Q", np.diag([1e-6, -1e-12]), 2)                       # relative to max(1, |Q|)
    covariance("Q", np.diag([1e3, -1e-9]), 2)
    for bad in (np.diag([1.0, -2e-12]), np.diag([1e3, -2e-9]), np.diag([1e-6, -2e-12])):
        with pytest.raises(ParameterError, match="parameter 'Q' must be positive semi-definite"):
            covariance("Q", bad, 2)


def test_the_square_root_of_a_semi_definite_covariance():
    for Cm in (np.array([[4.0, 2.0], [2.0, 1.0]]), np.diag([1e-3, 0.0]), np.array([[2.0, 1.0], [1.0, 3.0]])):
        L = S._sqrtm_psd(Cm)
        np.testing.assert_allclose(L @ L.T, Cm, atol=1e-15)
    L = S._sqrtm_psd(np.diag([1.0, -1e-13]))                          # a rounding-level negative: cut to 0
    assert np.all(np.isfinite(L))
    np.testing.assert_allclose(L @ L.T, np.diag([1.0, 0.0]), atol=1e-15)


def test_a_seed_is_a_whole_number_or_a_generator():
    g = np.random.default_rng(3)
    assert S._rng(g) is g
    for seed in (0, 5, np.int64(5)):
        np.testing.assert_array_equal(S._rng(seed).random(3), np.random.default_rng(int(seed)).random(3))
    for bad in (-1, True, 1.5, "3", None):
        with pytest.raises(ParameterError, match=_esc(f"parameter 'seed' must be an int >= 0 or a numpy "
                                                      f"Generator, got {bad!r}")):
            S._rng(bad)


# --------------------------------------------------------------------------- measurements and PMU sampling
@pytest.fixture(scope="module")
def short():
    return simulate("single_stage", t_end=0.005, progress=False)


def test_measurements_are_the_states_plus_their_noise(short):
    np.testing.assert_array_equal(measure(short, R=0.0), short.x[:, [4, 5, 6]])
    y = measure(short, names=["Vdc", "Iod"], R=[0.0, 0.0])
    np.testing.assert_array_equal(y, short.x[:, [6, 2]])
    a = measure(short, names=("Vdc",), R=4.0, seed=3)
    b = measure(short, names=("Vdc",), R=1.0, seed=3)
    # (the noise is a difference with states of 1500 V: rounded to 1e-12 V)
    np.testing.assert_allclose(a - short.x[:, [6]], 2.0 * (b - short.x[:, [6]]), rtol=0, atol=1e-9)
    v = measure(short, names=("Vdc",), R=1.0, seed=np.random.default_rng(8)) - short.x[:, [6]]
    np.testing.assert_allclose(np.abs(v), np.abs(np.random.default_rng(8).standard_normal((len(short), 1))),
                               rtol=0, atol=1e-9)
    with pytest.raises(ParameterError, match=_esc("parameter 'names' must hold states of single_stage")):
        measure(short, names=("Vod", "Vxx"))
    with pytest.raises(ParameterError, match=_esc("parameter 'R' as a vector must have 3 entries")):
        measure(short, R=np.ones(2))


def test_the_noise_is_the_seeds_normal_draws_through_the_square_root_of_R(short):
    z = np.random.default_rng(8).standard_normal((len(short), 1))
    v = measure(short, names=("Vdc",), R=4.0, seed=8) - short.x[:, [6]]
    np.testing.assert_allclose(v, 2.0 * z, rtol=0, atol=1e-9)
    # the paper's defaults: Vod, Voq, Vdc with R = 1e-2 I, seed 1
    np.testing.assert_array_equal(measure(short), measure(short, ("Vod", "Voq", "Vdc"), R=1e-2, seed=1))
    assert not np.array_equal(measure(short), measure(short, seed=2))
    assert not np.array_equal(measure(short), measure(short, R=2e-2, seed=1))


def test_pmu_sampling_keeps_every_period_and_fills_between():
    t = np.arange(31) * 0.1
    y = np.column_stack([t ** 2, -t])
    lin = pmu_resample(t, y, period=0.5)
    keep = np.arange(0, 31, 5)
    np.testing.assert_array_equal(lin[keep], y[keep])
    np.testing.assert_allclose(lin[:, 0], np.interp(t, t[keep], y[keep, 0]), rtol=1e-14)
    hold = pmu_resample(t, y, period=0.5, method="hold")
    np.testing.assert_array_equal(hold, y[(np.arange(31) // 5) * 5])
    # a period that is not a whole number of steps: the PMU instants are rounded to samples
    hold = pmu_resample(t, y[:, 1], period=0.45, method="hold")
    inst = np.clip(np.round(np.arange(0, 3.05, 0.45) / 0.1).astype(int), 0, 30)
    np.testing.assert_array_equal(np.unique(hold), np.unique(y[inst, 1]))
    # the bounds: one step (to 1e-9) up to the whole record plus a step
    np.testing.assert_array_equal(pmu_resample(t, y, period=0.1 * (1 - 1e-10)), y)
    assert pmu_resample(t, y, period=3.1).shape == y.shape
    np.testing.assert_array_equal(pmu_resample(t, y, period=3.1, method="hold"), np.tile(y[0], (31, 1)))
    for p in (0.1 * (1 - 2e-9), 3.1 * (1 + 1e-9)):
        with pytest.raises(ParameterError, match="parameter 'period' must be in"):
            pmu_resample(t, y, period=p)
    with pytest.raises(ParameterError, match=_esc("parameter 'method' must be one of ['linear', 'hold'], got 'cubic'")):
        pmu_resample(t, y, period=0.5, method="cubic")
    for tt, yy in ((t[:1], y[:1]), (t, y[:-1]), (np.tile(t, (2, 1)), y)):
        with pytest.raises(ParameterError, match="^parameters 't' and 'y' must have the same length N >= 2 along "
                                                 "axis 0$"):
            pmu_resample(tt, yy)
    np.testing.assert_array_equal(pmu_resample(t[:2], y[:2], period=0.1), y[:2])     # two samples suffice
    # integers are read as floats: the linear fill between 0 and 1 is 0.5
    lin = pmu_resample(np.arange(5), np.array([0, 7, 1, 9, 2]), period=2)
    np.testing.assert_array_equal(lin, [0.0, 0.5, 1.0, 1.5, 2.0])


def test_the_default_period_is_the_papers_pmu_rate():
    t = np.arange(201) * 1e-3
    y = np.cos(7 * t)
    np.testing.assert_array_equal(pmu_resample(t, y), pmu_resample(t, y, period=0.01))
    assert not np.array_equal(pmu_resample(t, y), pmu_resample(t, y, period=0.02))


def test_a_last_pmu_instant_rounded_past_the_record_is_its_last_sample():
    # arange(0, 0.7 + 0.05, 0.25) holds 0.75 (0.7 is 0.7000000000000001): 7.5 steps,
    # rounded to 8, one past the last sample, which it is clipped to
    t = np.arange(8) * 0.1
    y = np.arange(8.0) ** 2
    hold = pmu_resample(t, y, period=0.25, method="hold")
    assert hold[-1] == y[7]
    np.testing.assert_array_equal(pmu_resample(t, y, period=0.25)[[0, 2, 5, 7]], y[[0, 2, 5, 7]])


def test_a_hold_at_large_times_counts_an_instant_as_reached():
    # near -1e6 s a step of 1e-12 s is below the rounding: the instant itself is held
    t = np.arange(-10, 1) * 1e5
    y = np.arange(11.0)
    np.testing.assert_array_equal(pmu_resample(t, y, period=2e5, method="hold"), (np.arange(11) // 2) * 2)


def test_pmu_sampling_from_a_late_start_and_a_hold_at_the_instant():
    t = 5.0 + np.arange(21) * 0.25
    y = np.sin(t)
    hold = pmu_resample(t, y, period=1.0, method="hold")
    np.testing.assert_array_equal(hold, y[(np.arange(21) // 4) * 4])
    lin = pmu_resample(list(t), list(y), period=1.0)
    np.testing.assert_array_equal(lin[::4], y[::4])
    assert pmu_resample(t, y, period=5.25).shape == y.shape            # the record's length plus a step
    with pytest.raises(ParameterError, match=_esc("parameter 'period' must be in [0.25, 5.25], got 5.3")):
        pmu_resample(t, y, period=5.3)


# --------------------------------------------------------------------------- the run
def test_simulate_checks_its_arguments_by_name():
    ok = dict(system="single_stage", t_end=0.001, progress=False)
    cases = [
        (dict(system="three_stage"), _esc("parameter 'system' must be one of ['single_stage', 'two_stage'], "
                                          "got 'three_stage'")),
        (dict(t_end=1e4 + 1), _esc("parameter 't_end' must be in (0, 10000]")),
        (dict(t_end=0.4e-4), _esc("parameter 't_end' must be at least one step dt = 0.0001, got 4e-05")),
        (dict(params="Rg=2.9"), "parameter 'params' must be a PVParams, got 'Rg=2.9'"),
        (dict(scenario=[Event(0.0005, "disconnect")]), "parameter 'scenario' must be a Scenario"),
        (dict(excitation=dict(grid=0.1)), "parameter 'excitation' must be an Excitation or None"),
        (dict(z0=np.zeros(7)), _esc("parameter 'z0' must have shape (11,), got (7,)")),
        (dict(dt=2e-3), "parameter 'dt' must be in"),
    ]
    for kw, match in cases:
        with pytest.raises(ParameterError, match=match):
            simulate(**{**ok, **kw})
    r = simulate(**{**ok, "t_end": 0.6e-4})                            # rounds to one step
    assert len(r) == 2 and r.t[1] == 1e-4


def test_a_run_records_what_it_was_given(short):
    r = short
    assert r.system == "single_stage" and len(r) == 51 and r.x.shape == (51, 7) and r.c.shape == (51, 4)
    np.testing.assert_array_equal(r.t, np.arange(51) * 1e-4)
    sys_ = S.get_system("single_stage")
    assert r.state_names == sys_.states and r.input_names == sys_.inputs
    assert r.controller_states == C.CONTROLLER_STATES["single_stage"]
    assert r.dt == 1e-4 and r.params == PVParams() and r.excitation is None and r.process_noise is None
    assert r.operating_point == OP1 and r.segments == ((0, PVParams()),)
    ss = C.steady_state("single_stage")
    np.testing.assert_allclose(r.x[0], ss.x, rtol=1e-12)
    np.testing.assert_allclose(r.c[0], ss.z[7:], rtol=1e-12)
    r2 = simulate(sys_, t_end=0.001, progress=False,
                  z0=np.hstack([r.x[-1], r.c[-1]]))                    # a system object, a given start
    np.testing.assert_array_equal(r2.x[0], r.x[-1])
    q = simulate("single_stage", t_end=0.001, progress=False, process_noise=[1e-4] * 7, seed=2)
    np.testing.assert_array_equal(q.process_noise, 1e-4 * np.eye(7))
    assert np.abs(q.x[1:] - r.x[1:11]).max() > 1e-4


def test_events_make_segments_at_their_steps():
    ev = [Event(0.00234, "param", "Rg", 2.9), Event(0.0015, "grid_voltage", value=0.9),
          Event(0.003, "reference", "Ioq_ref", 2.0), Event(0.003, "pv_current", value=15.0),
          Event(0.0035, "disconnect"), Event(0.004, "reference", "Vdc_ref", 1450.0)]
    sc = Scenario(events=ev)
    r = simulate("single_stage", t_end=0.005, scenario=sc, progress=False)
    assert r.scenario is sc
    assert [k for k, _ in r.segments] == [0, 15, 23, 30, 35, 40]       # two events at one step: one segment
    assert r.segments[2][1].Rg == 2.9 and r.segments[1][1].Rg == 3.5 and r.segments[-1][1].Rg == 2.9
    vgd, ipv = r.state("Vgd"), r.state("Ipv")
    np.testing.assert_array_equal(vgd[:15], OP1.Vgd)
    np.testing.assert_allclose(vgd[15:], 0.9 * OP1.Vgd, rtol=1e-15)
    np.testing.assert_allclose(r.state("Vgq")[15:], 0.9 * OP1.Vgq, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(ipv[:30], OP1.Ipv)
    np.testing.assert_array_equal(ipv[30:35], 15.0)
    np.testing.assert_array_equal(ipv[35:], 0.0)
    assert r.params_at(0.00234).Rg == 2.9 and r.params_at(0.0022).Rg == 3.5 and r.params_at(0.0).Rg == 3.5
    assert r.params_at(1.0).Rg == 2.9 and r.params_at(-1e-3) == PVParams()    # before the start: the start's
    sys_ = S.get_system("single_stage")
    for k in (0, 14, 22, 23, 50):
        np.testing.assert_allclose(r.xdot[k], sys_.rhs(r.x[k], r.u[k], r.params_at(r.t[k])), rtol=1e-12, atol=1e-9)
    assert simulate("single_stage", t_end=0.001, progress=False).scenario == Scenario()


@pytest.mark.parametrize("name, value", [("Ioq_ref", 2.0), ("Vdc_ref", 1450.0)])
def test_a_reference_event_moves_the_controllers_target(name, value):
    base = simulate("single_stage", t_end=0.004, progress=False)
    r = simulate("single_stage", t_end=0.004, scenario=Scenario(events=[Event(0.002, "reference", name, value)]),
                 progress=False)
    np.testing.assert_array_equal(r.x[:21], base.x[:21])                # the step from t_20 on uses it
    assert np.abs(r.x[21:] - base.x[21:]).max() > 1e-9


def test_a_two_stage_pv_voltage_event_and_a_window():
    r = simulate("two_stage", t_end=0.004, scenario=Scenario(events=[Event(0.002, "pv_voltage", value=700.0)]),
                 progress=False)
    vpv = r.state("Vpv")
    np.testing.assert_array_equal(vpv[:20], OP2.Vpv)
    np.testing.assert_array_equal(vpv[20:], 700.0)
    w = r.window(0.001, 0.003)
    np.testing.assert_array_equal(w.t, r.t[10:30])
    for f in ("x", "u", "xdot", "c"):
        np.testing.assert_array_equal(getattr(w, f), getattr(r, f)[10:30])
    assert len(r.window(0.002)) == 21


def test_a_diverging_run_is_stopped_naming_the_time():
    z0 = C.steady_state("single_stage").z.copy()
    z0[6] = 1e300
    with pytest.raises(FloatingPointError, match=r"simulation of single_stage diverged before t = 0.002 s"):
        simulate("single_stage", t_end=0.002, z0=z0, progress=False)


def test_the_progress_bar_counts_every_step(monkeypatch):
    got = []

    class Bar:
        def __init__(self, total, **kw):
            got.append(("total", total))
            assert kw == dict(desc="simulate single_stage", unit="step", unit_scale=True)

        def update(self, k):
            got.append(k)

        def close(self):
            got.append("closed")

    monkeypatch.setattr(S, "tqdm", Bar)
    simulate("single_stage", t_end=0.003, scenario=Scenario(events=[Event(0.001, "disconnect")]))
    assert got == [("total", 30), 10, 20, "closed"]
    got.clear()
    simulate("single_stage", t_end=3.0)                                # compiled calls of 20000 steps
    assert got == [("total", 30000), 20000, 10000, "closed"]


def test_an_identification_run_is_the_window_after_settling():
    w = identification_run("single_stage", window=0.002, settle=0.001, seed=3)
    assert len(w) == 21 and w.t[0] == pytest.approx(0.001) and w.t[-1] == pytest.approx(0.003)
    assert w.excitation.seed == S.seeding.derive(3, "ident_excitation")
    assert identification_run("single_stage", window=0.002, settle=0.0, seed=np.random.default_rng(1)).excitation.seed == 0
    for kw, match in ((dict(window=0.0), "parameter 'window' must be in"),
                      (dict(window=100.0 + 1e-6), _esc("parameter 'window' must be in (0, 100]")),
                      (dict(settle=-1e-3), "parameter 'settle' must be in")):
        with pytest.raises(ParameterError, match=match):
            identification_run("single_stage", **{"window": 0.002, "settle": 0.001, **kw})


def test_the_defaults_of_a_run():
    r = simulate("single_stage", progress=False)
    assert len(r) == 5001 and r.dt == 1e-4                          # 0.5 s at the paper's step
    q = simulate("single_stage", t_end=0.002, process_noise=1e-4, progress=False)
    np.testing.assert_array_equal(q.x, simulate("single_stage", t_end=0.002, process_noise=1e-4, seed=0,
                                                progress=False).x)


def test_an_identification_run_passes_its_arguments_on(monkeypatch):
    made = []

    class Bar:
        def __init__(self, total, **kw):
            made.append(total)

        def update(self, k):
            pass

        def close(self):
            pass

    monkeypatch.setattr(S, "tqdm", Bar)
    op = C.OperatingPoint(Vgd=780.0)
    ctrl = C.Controller.default("single_stage")
    ctrl = type(ctrl)(**{**ctrl.__dict__})
    w = identification_run("single_stage", params=PVParams(Rg=2.9), window=0.002, settle=0.001, seed=4, dt=2e-4,
                           operating_point=op, controller=ctrl, process_noise=1e-4)
    assert made == []                                                # no bar by default
    assert w.params == PVParams(Rg=2.9) and w.operating_point == op and w.controller is ctrl
    assert w.dt == 2e-4 and len(w) == 11
    np.testing.assert_array_equal(w.process_noise, 1e-4 * np.eye(7))
    # the excitation and the process noise from the seed's named streams
    again = simulate("single_stage", t_end=0.003, dt=2e-4, params=PVParams(Rg=2.9), operating_point=op,
                     controller=ctrl, excitation=Excitation(seed=S.seeding.derive(4, "ident_excitation")),
                     process_noise=1e-4, seed=S.seeding.rng(4, "ident_process_noise"), progress=False)
    np.testing.assert_array_equal(w.x, again.window(0.001).x)
    identification_run("single_stage", window=0.002, settle=0.001, progress=True)
    assert made == [30]


def test_the_defaults_of_an_identification_run():
    w = identification_run("single_stage")
    assert len(w) == 5001 and w.t[0] == pytest.approx(0.2)              # the paper's 0.5 s after 0.2 s
    np.testing.assert_array_equal(w.x, identification_run("single_stage", window=0.5, settle=0.2, seed=0).x)


def test_a_run_starts_at_the_steady_state_of_what_it_is_given():
    from dataclasses import replace

    p, op = PVParams(Rg=2.9), C.OperatingPoint(Vgd=780.0)
    ctrl = replace(C.Controller.default("single_stage"),
                   current=replace(C.Controller.default("single_stage").current,
                                   L_hat=2 * C.Controller.default("single_stage").current.L_hat))
    r = simulate("single_stage", t_end=0.001, params=p, operating_point=op, controller=ctrl, progress=False)
    assert r.operating_point is op and r.controller is ctrl and r.params is p
    ss = C.steady_state("single_stage", p, op, ctrl)
    np.testing.assert_array_equal(np.hstack([r.x[0], r.c[0]]), ss.z)
    for other in (C.steady_state("single_stage", None, op, ctrl), C.steady_state("single_stage", p, None, ctrl),
                  C.steady_state("single_stage", p, op, None)):
        assert np.abs(other.z - ss.z).max() > 1e-6                     # each of the three moves it
    np.testing.assert_array_equal(r.state("Vgd"), 780.0)
    with pytest.raises(ParameterError, match=_esc("parameter 'process_noise' as a vector must have 7 entries")):
        simulate("single_stage", t_end=0.001, process_noise=np.ones(3), progress=False)


def test_an_event_at_the_end_of_the_run_is_refused():
    with pytest.raises(ParameterError, match=_esc("parameter 'Event.t' must be in (0, 0.002), got 0.002")):
        simulate("single_stage", t_end=0.002, scenario=Scenario(events=[Event(0.002, "disconnect")]), progress=False)


def test_a_float32_grid_is_read_as_its_float64_values():
    t = (0.04 + np.arange(11) * 0.1).astype(np.float32)
    t64 = t.astype(float)
    longest = float(t64[-1] - t64[0]) + float(t64[1] - t64[0])       # the record's length plus a step
    y = np.arange(11.0)
    np.testing.assert_array_equal(pmu_resample(t, y, period=longest, method="hold"), 0.0)
