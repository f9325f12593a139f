"""pvdse_helpers.methods: each method recovers a known linear system, agrees with the
physics model on noise-free plant data, and refuses bad input before it computes."""
import inspect

import numpy as np
import pandas as pd
import pytest
from scipy.linalg import expm

from pvdse_helpers import studies as cs
from pvdse_helpers.config import configure
from pvdse_helpers.features import FeatureModel
from pvdse_helpers.identify import IdentificationSettings
from pvdse_helpers.methods import (fit_dmdc, fit_edmdc, fit_linear_ls, fit_method, fit_physics,
                                   fit_sparse, resolve)
from pvdse_helpers.studies import methods as mc
from pvdse_helpers.paper import methods as vd
from pvdse_helpers.methods.base import discrete_to_rhs
from pvdse_helpers.methods.edmdc import EDMD_VARIANTS, EdmdOptions, expand_monomial, lift, monomial_powers
from pvdse_helpers.methods.prediction import free_run, free_run_error, one_step_error
from pvdse_helpers.systems import get_system
from pvdse_helpers.validation import ParameterError
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES

DT = 1e-3
STATES, INPUTS = ("x1", "x2"), ("u1",)
# a damped oscillator (poles -20 +- 50j 1/s) on an offset, driven by one input
A = np.array([[-20.0, 50.0], [-50.0, -20.0]])
B = np.array([[30.0], [10.0]])
C = np.array([100.0, -40.0])          # constant drive: the states ride on an offset


@pytest.fixture(scope="module")
def linear_record():
    """Exact samples of xdot = A x + B u + C with u held over each step (zero-order hold)."""
    N = 4000
    t = np.arange(N) * DT
    u = (np.sin(2 * np.pi * 3 * t) + 0.5 * np.sin(2 * np.pi * 11 * t + 1)
         + 0.3 * np.sin(2 * np.pi * 23 * t))[:, None]
    M = np.zeros((4, 4))
    M[:2, :2], M[:2, 2:3], M[:2, 3] = A, B, C
    Phi = expm(M * DT)
    Ad, Bd, cd = Phi[:2, :2], Phi[:2, 2:3], Phi[:2, 3]
    x = np.zeros((N, 2))
    x[0] = -np.linalg.solve(A, C)
    for k in range(N - 1):
        x[k + 1] = Ad @ x[k] + Bd @ u[k] + cd
    return t, x, u, (Ad, Bd, cd)


@pytest.fixture(scope="module")
def smooth_record(linear_record):
    """The same system and input, the input now continuous (linear between samples,
    scipy's lsim): what a derivative-based method sees from a plant with continuous
    controllers (a held input puts the central derivative half a step out of line)."""
    from scipy.signal import lsim

    t, x, u, _ = linear_record
    sys = (A, np.column_stack([B, C]), np.eye(2), np.zeros((2, 2)))
    _, y, _ = lsim(sys, np.column_stack([u, np.ones(len(u))]), t, X0=x[0], interp=True)
    return t, y, u


def _linear_settings():
    return IdentificationSettings(library="linear", selection="gamma", gamma=1000.0, method="stls", savgol_window=21,
                                  ident_noise_std=0.0)


def _discrete_map(model, x, u):
    """x[k+1] predicted by the filter's Euler step of a FeatureModel."""
    return x + DT * model.rhs(x, u)


# ------------------------------------------------------------------ known linear system
def test_dmdc_recovers_the_exact_discrete_map(linear_record):
    t, x, u, (Ad, Bd, cd) = linear_record
    fit = fit_dmdc(x, u, DT, STATES, INPUTS, smooth_snapshots=False)
    assert fit.discrete and fit.dt == DT
    probe = np.array([[1.0, -2.0], [3.0, 0.5]])
    up = np.array([[0.7], [-0.2]])
    expected = probe @ Ad.T + up @ Bd.T + cd
    np.testing.assert_allclose(_discrete_map(fit.model, probe, up), expected, rtol=1e-7, atol=1e-7)


def test_edmdc_recovers_a_linear_map_and_leaves_no_quadratic_terms(linear_record):
    t, x, u, (Ad, Bd, cd) = linear_record
    fit = fit_edmdc(x, u, DT, STATES, INPUTS, degree=2, smooth_snapshots=False)
    probe = x[::500] + 0.1
    expected = probe @ Ad.T + u[::500] @ Bd.T + cd
    np.testing.assert_allclose(_discrete_map(fit.model, probe, u[::500]), expected, rtol=1e-7, atol=1e-6)
    quad = fit.model.features.powers[:, :2].sum(axis=1) == 2
    assert np.abs(fit.model.xi[quad]).max() * DT < 1e-8


@pytest.mark.parametrize("fitter,constant_input", [(fit_linear_ls, False), (fit_linear_ls, True),
                                                   (fit_sparse, True)])
def test_continuous_methods_recover_A_and_B_within_half_a_percent(smooth_record, fitter, constant_input):
    """The affine term comes from a constant input (w0 on the plants) or, for the linear
    least squares, from its own constant column."""
    t, x, u = smooth_record
    inputs = INPUTS
    if constant_input:
        u, inputs = np.column_stack([u, np.ones(len(u))]), INPUTS + ("c",)
    if True:
        m = fitter(x, u, DT, STATES, inputs, _linear_settings()).model
        for i, s in enumerate(STATES):
            for j, v in enumerate(STATES):
                assert m.coefficient(v, s) == pytest.approx(A[i, j], rel=5e-3, abs=0.05), (fitter, s, v)
            assert m.coefficient("u1", s) == pytest.approx(B[i, 0], rel=5e-3), (fitter, s)


def test_discrete_adapter_reproduces_the_map_through_the_euler_step():
    from pvdse_helpers.features import FeatureSet

    fs = FeatureSet.from_names(STATES, INPUTS, ["x1", "x2", "u1", "1"])
    W = np.array([[0.9, 0.1], [-0.2, 0.95], [0.3, 0.0], [1.5, -2.0]])
    m = discrete_to_rhs(fs, W, DT)
    x = np.array([[2.0, -1.0]])
    u = np.array([[4.0]])
    np.testing.assert_allclose(_discrete_map(m, x, u), fs.evaluate(x, u) @ W, rtol=1e-12)
    with pytest.raises(ParameterError, match="as a linear term"):
        discrete_to_rhs(FeatureSet.from_names(STATES, INPUTS, ["x1", "u1"]), np.zeros((2, 2)), DT)


def test_edmd_expansion_undoes_the_scaling():
    rng = np.random.default_rng(0)
    mean, std = np.array([1500.0, 20.0]), np.array([4.0, 0.5])
    P = monomial_powers(2, 3)
    xs = mean + std * rng.standard_normal((5, 2))
    scaled = lift((xs - mean) / std, P)
    for i, p in enumerate(P):
        raw = sum(c * np.prod(xs ** np.array(k), axis=1) for k, c in expand_monomial(p, mean, std).items())
        np.testing.assert_allclose(raw, scaled[:, i], rtol=1e-6, atol=1e-6)


def test_free_run_is_the_euler_recursion_and_flags_divergence(linear_record):
    t, x, u, _ = linear_record
    m = FeatureModel.from_terms(STATES, INPUTS, {"x1": {"x1": A[0, 0], "x2": A[0, 1], "u1": B[0, 0], "1": C[0]},
                                                 "x2": {"x1": A[1, 0], "x2": A[1, 1], "u1": B[1, 0], "1": C[1]}})
    xf = free_run(m, x[0], u[:200], DT)
    ref = np.empty((200, 2))
    ref[0] = x[0]
    for k in range(199):
        ref[k + 1] = ref[k] + DT * (A @ ref[k] + B @ u[k] + C)
    np.testing.assert_allclose(xf, ref, rtol=1e-12)
    unstable = FeatureModel.from_terms(STATES, INPUTS, {"x1": {"x1": 1e4}, "x2": {}})
    assert free_run_error(unstable, x[:3000] + 1.0, u[:3000], DT) == np.inf
    assert 0 < one_step_error(m, x, u, DT) < 0.05


# ------------------------------------------------------------------ the plant, noise-free
@pytest.fixture(scope="module")
def plant_records():
    case = cs.CaseSettings(ident_noise_std=0.0)
    train, x_meas = cs.training_data("single_stage", 0, case)
    held, _ = cs.training_data("single_stage", 1, case)
    return case, train, x_meas, held


def test_every_method_predicts_like_the_physics_model_on_noise_free_data(plant_records):
    """On noise-free data every identified model predicts one step within 20 % of the
    physics model's error (its Euler step is the reference's), and the sparse
    regression finds the physics model's coefficients within 2 %."""
    case, train, x_meas, held = plant_records
    S = get_system("single_stage")
    ident = case.ident("single_stage")
    phys = fit_physics("single_stage").model
    ref = one_step_error(phys, held.x, held.u, held.dt)
    for key in ("sparse", "dmdc", "linear_ls", "edmdc"):
        fit = fit_method(key, "single_stage", x_meas, train.u, train.dt, S.states, S.inputs, ident)
        assert one_step_error(fit.model, held.x, held.u, held.dt) <= 1.2 * ref, key
    sparse = fit_method("sparse", "single_stage", x_meas, train.u, train.dt, S.states, S.inputs, ident).model
    for feat, h in zip(*np.nonzero(phys.xi)):
        name, state = phys.features.names[feat], S.states[h]
        assert sparse.coefficient(name, state) == pytest.approx(phys.xi[feat, h], rel=0.02), (name, state)


# ------------------------------------------------------------------ verdict rules
def _fake(events):
    st = mc.ComparisonSettings(systems=("single_stage",), methods=("dmdc", "physics"))
    return mc.Comparison(st, pd.DataFrame(), pd.DataFrame(events))


def test_verdict_rules_can_fail_and_pass():
    ev = [dict(system="single_stage", method="physics", event="sag", seed=0, before=1.0, after=1.2),
          dict(system="single_stage", method="dmdc", event="sag", seed=0, before=1.0, after=3.0),
          dict(system="single_stage", method="physics", event="Rg", seed=0, before=1.0, after=30.0,
               after_reid=1.1, reid_seconds=0.001, reid_cpu_seconds=0.001),
          dict(system="single_stage", method="dmdc", event="Rg", seed=0, before=1.0, after=30.0,
               after_reid=1.9, reid_seconds=0.6, reid_cpu_seconds=0.6)]
    c = _fake(ev)
    assert vd.linearization_independent(c, "physics")[0]
    assert not vd.linearization_independent(c, "dmdc")[0]          # 3.0 / 1.2 = 2.5 > 2
    assert vd.adaptable(c, "physics")[0]
    assert not vd.adaptable(c, "dmdc")[0]                          # slower than the 0.5 s window
    ev[3]["reid_cpu_seconds"] = 0.01
    assert vd.adaptable(_fake(ev), "dmdc")[0]


def _two_seeds(dmdc_reid, physics_reid=(1.5, 1.5), dmdc_after=(2.0, 2.0)):
    ev = []
    for seed in (0, 1):
        ev += [dict(system="single_stage", method="physics", event="sag", seed=seed, before=1.0, after=1.2),
               dict(system="single_stage", method="dmdc", event="sag", seed=seed, before=1.0,
                    after=dmdc_after[seed]),
               dict(system="single_stage", method="physics", event="Rg", seed=seed, before=1.0, after=30.0,
                    after_reid=physics_reid[seed], reid_seconds=0.001, reid_cpu_seconds=0.001),
               dict(system="single_stage", method="dmdc", event="Rg", seed=seed, before=1.0, after=30.0,
                    after_reid=dmdc_reid[seed], reid_seconds=0.01, reid_cpu_seconds=0.01)]
    return _fake(ev)


def test_the_cpu_time_of_the_re_identification_decides_not_its_wall_time():
    """A wall time stretched by the machine's load (600 ms of a 500 ms window) does not
    fail a fit that took 10 ms of CPU time; 600 ms of CPU time does."""
    c = _two_seeds((2.4, 2.4))
    for seed_rows in (c.events.index[c.events.method == "dmdc"],):
        c.events.loc[seed_rows, "reid_seconds"] = 0.6
    ok, text = vd.adaptable(c, "dmdc")
    assert ok and "10 ms of CPU time (600 ms wall)" in text
    c.events.loc[c.events.method == "dmdc", "reid_cpu_seconds"] = 0.6
    assert not vd.adaptable(c, "dmdc")[0]


def test_adaptation_is_normalised_by_the_physics_model_told_the_new_Rg():
    """The physics model told the new Rg still has 1.5 times its error before the step; a
    method at 2.4 is 1.6 times that reference and passes (the old rule, 2.4 > 2 against
    the method's own error before the step, failed it), one at 3.3 (2.2 times) fails."""
    assert vd.adaptable(_two_seeds((2.4, 2.4)), "dmdc")[0]
    assert not vd.adaptable(_two_seeds((3.3, 3.3)), "dmdc")[0]
    # each record normalised by its own reference: 2.4 / 1.2 and 2.4 / 1.5 (mean 1.8) pass,
    # 2.4 / 1.0 and 2.4 / 1.5 (mean 2.0) too, at the limit; 4.0 / 1.0 and 2.4 / 1.5 (2.8) fail
    assert vd.adaptable(_two_seeds((2.4, 2.4), physics_reid=(1.2, 1.5)), "dmdc")[0]
    assert not vd.adaptable(_two_seeds((4.0, 2.4), physics_reid=(1.0, 1.5)), "dmdc")[0]


def test_verdicts_read_every_record_and_record_the_samples():
    """The mean of the per-record ratios decides (not the first record), and the record
    carries them as samples; a record of a diverged filter (inf) fails the rule."""
    from pvdse_helpers.paper import Recorder

    c = _two_seeds((1.5, 1.5), dmdc_after=(1.2, 6.0))      # sag: ratios 1.0 and 5.0, mean 3.0
    j = vd.judge(c, "dmdc", "linearization_independent")
    assert np.allclose(j["ratios"]["single_stage"], [1.0, 5.0]) and not j["verdict"]
    r = {x["id"]: x for x in vd.record_table_claims(Recorder("09_methods"), c)}
    lin = r["table_methods.dmd.linearization_independent"]
    assert lin["value"] is False and lin["samples"] == pytest.approx([1.0, 5.0])
    assert "mean over 2 records" in lin["quantity"]
    c = _two_seeds((1.5, np.inf))
    assert not vd.adaptable(c, "dmdc")[0]
    rec = vd.record_table_claims(Recorder("09_methods"), c)
    bad = [x for x in rec if x["id"] == "table_methods.dmd.adaptable"][0]
    assert len(bad["samples"]) == 1 and "1 of 2 records diverged" in bad["note"]


def test_a_verdict_that_another_stream_flips_is_fragile():
    """Judged on the chapter's stream; the same rule on every other stream is an
    alternative, and one that flips it makes the record fragile, named in words."""
    from pvdse_helpers.paper import Recorder
    from pvdse_helpers.streams import STREAM_WORDS

    ev = []
    for stream, after in (("pmu_interpolated", 1.25), ("every_step", 7.0)):
        for m, a in (("physics", 1.2), ("dmdc", after)):
            ev.append(dict(system="single_stage", method=m, event="sag", seed=0, stream=stream,
                           before=1.0, after=a))
            ev.append(dict(system="single_stage", method=m, event="Rg", seed=0, stream=stream, before=1.0,
                           after=30.0, after_reid=1.1, reid_seconds=0.01, reid_cpu_seconds=0.01))
    st = mc.ComparisonSettings(systems=("single_stage",), methods=("dmdc", "physics"),
                               streams=("every_step", "pmu_interpolated"))
    c = mc.Comparison(st, pd.DataFrame(), pd.DataFrame(ev))
    assert vd.linearization_independent(c, "dmdc")[0]                  # 1.25 / 1.2 on the paper's stream
    assert not vd.linearization_independent(c, "dmdc", stream="every_step")[0]
    out = {r["id"]: r for r in vd.record_table_claims(Recorder("09_methods"), c)}
    lin = out["table_methods.dmd.linearization_independent"]
    assert lin["status"] == "differs"                                 # the paper marks DMD ✗
    assert lin["robustness"] == f"fragile: flips under {STREAM_WORDS['every_step']}"
    assert "the paper's mark agrees with: every step" in lin["note"]
    assert out["table_methods.dmd.adaptable"]["robustness"] == "robust"


def test_the_least_squares_row_is_the_parameter_fit_with_the_black_box_beside_it():
    from pvdse_helpers.paper import Recorder

    ev = []
    for m, after, reid in (("physics", 1.2, 1.5), ("physics_ls", 1.2, 1.6), ("linear_ls", 5.0, 4.0)):
        ev.append(dict(system="single_stage", method=m, event="sag", seed=0, before=1.0, after=after))
        ev.append(dict(system="single_stage", method=m, event="Rg", seed=0, before=1.0, after=30.0,
                       after_reid=reid, reid_seconds=0.01, reid_cpu_seconds=0.01))
    st = mc.ComparisonSettings(systems=("single_stage",), methods=("linear_ls", "physics", "physics_ls"))
    out = {r["id"]: r for r in vd.record_table_claims(Recorder("09_methods"),
                                                      mc.Comparison(st, pd.DataFrame(), pd.DataFrame(ev)))}
    for col in ("linearization_independent", "adaptable"):
        r = out[f"table_methods.least_squares.{col}"]
        assert r["value"] is True and r["status"] == "reproduced"
        assert "(f) physics structure" in r["note"]
        assert r["robustness"] == "fragile: flips under the black-box linear model (c)"


def test_switch_waits_for_the_fit():
    """The re-identified filter switches at the window's end plus the fit's CPU time,
    rounded up to whole steps (the old comparison switched at the window's end)."""
    assert mc.switch_step(100, 0.0, 1e-4) == 100
    assert mc.switch_step(100, 0.01051, 1e-4) == 206
    assert mc.switch_step(100, 0.01, 1e-4) == 200


def _busy_process(core):
    """A process spinning on ``core`` (the machine's load, as a neighbour makes it)."""
    import os
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    os.sched_setaffinity(proc.pid, {core})
    return proc


@pytest.mark.skipif(not hasattr(__import__("os"), "sched_setaffinity"), reason="needs CPU affinity")
def test_the_reidentification_verdict_does_not_change_under_load(linear_record):
    """fit_method's CPU time (what the 'adaptable' rule reads) stays put when a busy
    process shares the core, and so does the verdict; the window is set between the
    unloaded CPU time and the wall time the load would give, so a wall-clock verdict
    would flip."""
    import os

    t, x, u, _ = linear_record
    x, u = np.tile(x, (3, 1)), np.tile(u, (3, 1))       # a heavier fit: steadier timings
    def reid():
        fit = fit_method("edmdc", "single_stage", x, u, DT, STATES, INPUTS, _linear_settings())
        return fit.cpu_seconds, fit.fit_seconds

    def verdict(cpu, wall, window):
        ev = [dict(system="single_stage", method="dmdc", event="Rg", seed=0, before=1.0,
                   after=30.0, after_reid=1.1, reid_seconds=wall, reid_cpu_seconds=cpu),
              dict(system="single_stage", method="physics", event="Rg", seed=0, before=1.0,   # the reference
                   after=30.0, after_reid=1.0, reid_seconds=0.0, reid_cpu_seconds=0.0)]
        st = mc.ComparisonSettings(systems=("single_stage",), methods=("dmdc", "physics"),
                                   ident_window=window)
        return vd.adaptable(mc.Comparison(st, pd.DataFrame(), pd.DataFrame(ev)), "dmdc")[0]

    mask = os.sched_getaffinity(0)
    core = min(mask)
    os.sched_setaffinity(0, {core})                     # this test and the load on one core
    try:
        reid()                                          # warm-up
        quiet = sorted(reid() for _ in range(3))[1]     # the median run
        window = 1.5 * quiet[0]
        busy = [_busy_process(core) for _ in range(2)]
        try:
            loaded = sorted(reid() for _ in range(3))[1]
        finally:
            for proc in busy:
                proc.kill()
                proc.wait()
    finally:
        os.sched_setaffinity(0, mask)
    assert loaded[1] > 1.5 * loaded[0], "the load did not stretch the wall time: no test"
    assert verdict(*quiet, window) is True
    assert verdict(*loaded, window) is True             # the CPU time decides
    assert verdict(loaded[1], loaded[1], window) is False   # the wall time would have flipped it


# ------------------------------------------------------------------ bad input
def test_bad_input_is_refused_naming_the_parameter(linear_record):
    t, x, u, _ = linear_record
    with pytest.raises(ParameterError, match="'x'"):
        fit_dmdc(x[:, :1], u, DT, STATES, INPUTS)
    bad = x.copy()
    bad[5, 0] = np.nan
    with pytest.raises(ParameterError, match="'x' must be finite"):
        fit_edmdc(bad, u, DT, STATES, INPUTS)
    with pytest.raises(ParameterError, match="'degree'"):
        fit_edmdc(x, u, DT, STATES, INPUTS, degree=4)
    with pytest.raises(ParameterError, match="'u'"):
        fit_linear_ls(x, u[:-1], DT, STATES, INPUTS, _linear_settings())
    with pytest.raises(ParameterError, match="'settings'"):
        fit_sparse(x, u, DT, STATES, INPUTS, settings="linear")
    with pytest.raises(ParameterError, match="'dt'"):
        fit_dmdc(x, u, -1.0, STATES, INPUTS)
    with pytest.raises(ParameterError, match="'svd_rank'"):
        fit_dmdc(x, u, DT, STATES, INPUTS, svd_rank=0)
    with pytest.raises(ParameterError, match="'method'"):
        resolve("neural_network")
    with pytest.raises(ParameterError, match=r"'methods\[0\]'"):
        mc.ComparisonSettings(methods=("koopman",))
    with pytest.raises(ParameterError, match="'method'"):
        configure("09_methods", method="z")
    with pytest.raises(ParameterError, match="'t_event'"):
        configure("09_methods", t_event=0.01)


def test_a_discrete_model_is_refused_at_another_step(linear_record):
    t, x, u, _ = linear_record
    fit = fit_dmdc(x, u, DT, STATES, INPUTS)
    with pytest.raises(ParameterError, match="discrete map"):
        mc.check_dt(fit, 2 * DT)
    mc.check_dt(fit, DT)


def test_method_letters_and_the_physics_bound():
    assert resolve("a") == ["sparse", "physics"]
    assert resolve("edmdc") == ["edmdc", "physics"]
    assert resolve("e") == ["physics"]
    assert resolve("all") == ["sparse", "dmdc", "linear_ls", "edmdc", "physics", "physics_ls"]
    assert resolve("f") == ["physics_ls", "physics"]
    cfg = configure("09_methods", {"fast": True})
    assert cfg.t_estimate <= 0.3 and cfg.repeats == 1


def test_table_claims_say_in_words_what_differs_and_the_machine_once():
    """A verdict against the paper's mark says so in words (not the comparison's
    "expected True"), with the status the ledger's rule gives; the machine of the
    real-time figures is stated in one note, which the others refer to."""
    from pvdse_helpers.studies import realtime as rt
    from pvdse_helpers.paper import Recorder

    ev = [dict(system="single_stage", method=m, event="sag", seed=0, before=1.0, after=a)
          for m, a in (("physics", 1.2), ("edmdc", 3.0))]
    ev += [dict(system="single_stage", method=m, event="Rg", seed=0, before=1.0, after=30.0,
                after_reid=1.1, reid_seconds=0.001, reid_cpu_seconds=0.001) for m in ("physics", "edmdc")]
    st = mc.ComparisonSettings(systems=("single_stage",), methods=("edmdc", "physics"))
    out = {r["id"]: r for r in vd.record_table_claims(Recorder("09_methods"), mc.Comparison(st, pd.DataFrame(),
                                                                                       pd.DataFrame(ev)))}
    lin = out["table_methods.koopman.linearization_independent"]
    assert lin["value"] is False and lin["status"] == "differs"           # the paper marks it True
    assert "expected" not in lin["note"] and "marks it ✓, the measurement ✗" in lin["note"]
    assert "single-stage" in lin["note"] and "single_stage" not in lin["note"]
    assert out["table_methods.koopman.adaptable"]["status"] == "differs"  # paper: not adaptable
    m = {"platform": "Linux-x", "cpu": "CPU X", "cpu_count": 4, "usable_cores": 2, "load_1min": 0.5,
         "python": "3.11"}
    line = rt.machine_text(m)
    one = dict(rtf=50.0, steps_per_s=5e5, steps=3000, seconds=0.006, wall_seconds=0.006)
    grid = dict(rtf=7.0, units=7, single_stage=3, two_stage=4, sim_seconds=0.3, seconds=0.04,
                wall_seconds=0.04, max_units=49)
    reid = dict(seconds=0.02, wall_seconds=0.02, samples=5001, ident_window=0.5)
    notes = [r["note"] for r in vd.record_realtime_claims(Recorder("09_methods"), one, grid, reid, line)]
    assert sum("Linux-x" in n for n in notes) == 1 and "CPU X" in notes[0]
    assert all("same machine as rt.filter_one_unit" in n for n in notes[1:])


def test_table_one_for_the_page_has_words_and_dashes():
    from pvdse_helpers import plots

    df = pd.DataFrame({"paper's row": ["DMD", "(the bound)"],
                       "linearization_independent: paper": ["✗", "-"],
                       "linearization_independent: measured": ["✗", "✓"],
                       "adaptable: paper": ["✗", "-"], "adaptable: measured": ["✗", "✓"],
                       "prior knowledge (judged)": ["independent", "the whole model"]},
                      index=pd.Index(["(b) DMD", "(e) physics"], name="method"))
    html = plots.ch09_methods.table_one(df).to_html()
    assert "linearization-independent" in html and "linearization_independent" not in html
    assert "adaptable for model variation" in html and ">-<" not in html and ">—<" in html
    assert "min-width" in html                            # room for the judgement's sentences


# ------------------------------------------------------------------ (f) and the EDMDc variants
def test_fit_method_passes_the_edmdc_variant_and_the_smoothing_by_name(linear_record):
    """fit_method's EDMDc is fit_edmdc with the variant's options and the settings'
    smoothing; the chapter's own variant is fit_edmdc's defaults; a variant given as
    anything but EdmdOptions, or an unknown regularisation, is refused by name."""
    _, x, u, _ = linear_record
    st = _linear_settings()
    assert EDMD_VARIANTS["plain"][0] == EdmdOptions()
    defaults = inspect.signature(fit_edmdc).parameters
    assert (defaults["regularisation"].default, defaults["input_products"].default) == (
        EdmdOptions().regularisation, EdmdOptions().input_products)
    via = fit_method("edmdc", "single_stage", x, u, DT, STATES, INPUTS, st, edmd_degree=1,
                     edmd=EdmdOptions(regularisation="ridge", input_products=True))
    direct = fit_edmdc(x, u, DT, STATES, INPUTS, degree=1, regularisation="ridge", input_products=True,
                       savgol_window=st.savgol_window, savgol_order=st.savgol_order)
    assert np.array_equal(via.model.xi, direct.model.xi)
    assert not np.array_equal(via.model.xi, fit_method("edmdc", "single_stage", x, u, DT, STATES, INPUTS, st,
                                                       edmd_degree=1).model.xi)
    with pytest.raises(ParameterError, match="'edmd'"):
        fit_method("edmdc", "single_stage", x, u, DT, STATES, INPUTS, st, edmd={"regularisation": "ridge"})
    with pytest.raises(ParameterError, match="'regularisation'"):
        EdmdOptions(regularisation="rigde")


def test_least_squares_parameter_fit_recovers_the_plant_and_its_new_Rg():
    """(f) keeps the physics structure and re-fits its coefficients: on noise-free data of
    the plant with Rg = 2.9 ohm it finds that plant's coefficients within 1 %, not the
    nominal plant's where Rg enters."""
    from pvdse_helpers.methods import fit_physics_ls
    from pvdse_helpers.systems import PVParams

    case = cs.CaseSettings(ident_noise_std=0.0)
    S = get_system("single_stage")
    new = PVParams().with_(Rg=2.9)
    train, x_meas = cs.training_data("single_stage", 0, case, params=new)
    fit = fit_physics_ls("single_stage", x_meas, train.u, train.dt, S.states, S.inputs)
    truth, nominal = S.true_model(new).xi, S.true_model().xi
    nz = truth != 0
    assert np.array_equal(fit.model.xi != 0, nz)                        # the structure, nothing else
    assert np.allclose(fit.model.xi[nz], truth[nz], rtol=0.01)
    moved = nz & ~np.isclose(truth, nominal, rtol=0.02)
    assert moved.any() and np.allclose(fit.model.xi[moved], truth[moved], rtol=0.01)
    with pytest.raises(ParameterError, match="'state_names'"):
        fit_physics_ls("two_stage", x_meas, train.u, train.dt, S.states, S.inputs)


def _bilinear_record(N=3000, seed=0):
    """x[k+1] = 0.9 x + 0.05 u x + 0.1 u (a state x input product, as d*Vdc)."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 1, size=(N, 1))
    x = np.zeros((N, 1))
    x[0] = 1.0
    for k in range(N - 1):
        x[k + 1] = 0.9 * x[k] + 0.05 * u[k] * x[k] + 0.1 * u[k] + 0.2
    return x, u


def test_edmdc_with_input_products_represents_a_state_times_input_term():
    """A dictionary with linear inputs cannot fit x*u; with the products it is exact."""
    from pvdse_helpers.features import FeatureSet  # noqa: F401  (the model type)

    x, u = _bilinear_record()
    kw = dict(degree=1, smooth_snapshots=False)
    plain = fit_edmdc(x, u, 1e-3, ("x",), ("u",), **kw)
    prod = fit_edmdc(x, u, 1e-3, ("x",), ("u",), input_products=True, **kw)
    step = lambda fit: x[:-1] + 1e-3 * fit.model.rhs(x[:-1], u[:-1])       # the filter's Euler step
    assert np.abs(step(prod) - x[1:]).max() < 1e-9
    assert np.abs(step(plain) - x[1:]).max() > 1e-3
    assert prod.model.coefficient("x*u", "x") == pytest.approx(0.05 / 1e-3, rel=1e-6)


def test_ridge_by_cross_validation_and_svd_truncation():
    """Ridge with its weight by GCV returns the least squares on a well-posed problem and
    shrinks a near-collinear one; the SVD truncation changes the plant's EDMDc (it
    truncates), the plain fit is pydmd's exact one."""
    from pvdse_helpers.methods.edmdc import ridge_gcv

    rng = np.random.default_rng(1)
    A = rng.normal(size=(400, 3))
    W = np.array([[1.0], [-2.0], [0.5]])
    Y = A @ W + 1e-3 * rng.normal(size=(400, 1))
    Wr, lam = ridge_gcv(A, Y)
    assert np.allclose(Wr, W, atol=1e-2) and lam >= 0
    B = np.column_stack([A[:, 0], A[:, 0] + 1e-9 * rng.normal(size=400)])
    Wb, _ = ridge_gcv(B, B[:, :1] * 2.0)
    assert np.abs(Wb).max() < 10                                        # lstsq: huge cancelling weights
    with pytest.raises(ParameterError, match="'regularisation'"):
        fit_edmdc(*_bilinear_record(), 1e-3, ("x",), ("u",), regularisation="lasso")


def test_claims_table_fits_the_column_and_folds_long_notes():
    from pvdse_helpers import plots

    df = pd.DataFrame({"id": ["table_methods.sparse_regression.linearization_independent"],
                       "where": ["Table I"], "paper value": ["True"], "this book's value": ["False"],
                       "status": ["differs"], "note": ["the first clause, long enough to be a head; " + "x " * 200 + "<b>"]})
    html = plots.ch09_methods.claims_table(df).to_html()
    assert "<details><summary>the first clause, long enough to be a head; <em>(more)</em></summary>" in html
    assert "&lt;b&gt;" in html and "width: 100%" in html and "table-layout: fixed" in html
    assert "linearization_<wbr>independent" in html and ">Table I<" not in html


def test_realtime_records_state_the_look_ahead_and_the_causal_stream():
    from pvdse_helpers.studies import realtime as rt
    from pvdse_helpers.paper import Recorder

    one = dict(rtf=0.8, steps_per_s=8e3, steps=3000, seconds=0.4, wall_seconds=0.5)
    grid = dict(rtf=0.5, units=7, single_stage=3, two_stage=4, sim_seconds=0.3, seconds=0.6,
                wall_seconds=0.7, max_units=3)
    fast_one, fast_grid = dict(one, rtf=1.6), dict(grid, rtf=1.2, max_units=8)
    by_stream = {"pmu_interpolated": {"one_unit": one, "grid": grid, "look_ahead": 0.01},
                 "pmu_causal": {"one_unit": fast_one, "grid": fast_grid, "look_ahead": 0.0}}
    reid = dict(seconds=0.02, wall_seconds=0.03, samples=5001, ident_window=0.5)
    switch = {"pmu_interpolated": {"delay": 0.02, "after_reid": 2e-3, "after_reid_at_end": 1e-3}}
    out = {r["id"]: r for r in vd.record_realtime_claims(
        Recorder("09_methods"), one, grid, reid, rt.machine_text(), by_stream=by_stream,
        stream="pmu_interpolated", switch=switch)}
    r = out["rt.filter_one_unit"]
    assert "waits for the sample at t + 10 ms" in r["note"] and "causal, no look-ahead" in r["note"]
    assert r["status"] == "differs" and r["robustness"].startswith("fragile: flips under PMU, update")
    assert "20 ms later on average" in out["rt.reidentification"]["note"]


def test_ch09_figures_fit_the_column():
    from types import SimpleNamespace

    from pvdse_helpers import plots

    methods = ("sparse", "dmdc")
    rows = [dict(system=s, method=m, ident_noise_std=lv, one_step=0.1 * lv + 0.01, free_run=lv,
                 ukf_currents=0.01 + lv)
            for s in SYSTEM_NAMES for m in methods for lv in (0.01, 1.0)]
    settings = SimpleNamespace(systems=SYSTEM_NAMES, methods=methods, t_event=0.1,
                               ident_window=0.05, stream="pmu_interpolated")
    t = np.arange(0, 0.3, 1e-4)
    x = np.ones((len(t), 8))
    comparison = SimpleNamespace(runs=pd.DataFrame(rows),
                                 examples={("two_stage", "Rg"): (t, x, {"sparse": x * 1.01})})
    label = {"sparse": "(a) sparse", "dmdc": "(b) dmdc"}
    for fig in (plots.ch09_methods.noise_degradation(comparison, settings, label),
                plots.ch09_methods.event_errors(comparison, settings, label)):
        assert fig.get_size_inches()[0] * fig.dpi <= 690
        assert "interpolated" in fig.get_suptitle()


def test_comparison_streams_are_checked_and_the_event_streams_default():
    st = mc.ComparisonSettings()
    assert st.stream == "pmu_interpolated"
    assert st.event_streams == ("pmu_interpolated", "every_step", "pmu_causal")
    assert mc.ComparisonSettings(stream="every_step", streams=("every_step",)).event_streams == ("every_step",)
    with pytest.raises(ParameterError, match="'streams' must hold the stream"):
        mc.ComparisonSettings(streams=("every_step",))
    with pytest.raises(ParameterError, match="'stream'"):
        mc.ComparisonSettings(stream="pmu")
    with pytest.raises(ParameterError, match=r"'event_streams\[0\]'"):
        mc.ComparisonSettings(streams=("pmu_interpolated",), event_streams=("every_step",))
    with pytest.raises(ParameterError, match=r"'edmd_variants\[0\]'"):
        mc.ComparisonSettings(edmd_variants=("lasso",))
    assert mc.variant_key("plain") == "edmdc" and mc.variant_key("svd") == "edmdc/svd"
    assert "edmdc/ridge" in st.event_methods
    assert "edmdc/ridge" not in mc.ComparisonSettings(methods=("sparse", "physics")).event_methods


# ------------------------------------------------------------------ chapter 09's page
def test_the_chapters_settings_and_set_up_in_words():
    from pvdse_helpers.numtext import listed

    assert (listed(["a", "b", "c"]), listed([1]), listed([])) == ("a, b and c", "1", "")
    cfg = configure("09_methods", {"ident_method": "b", "n_seeds": 2, "stream": "every_step"})
    st = mc.chapter_settings(cfg)
    assert st.methods == ("dmdc", "physics") and st.n_event_seeds == 2 and st.stream == "every_step"
    assert (st.t_estimate, st.Rg_after, st.seed) == (cfg.t_estimate, cfg.Rg_after, cfg.seed)
    facts = mc.setup_facts(configure("09_methods", {}))
    assert facts["noise_std_text"] == "at every noise std of 0.01, 0.1 and 1 A or V (the main comparison at 0.1)"
    assert facts["look_ahead_ms"] == pytest.approx(10.0) and facts["causal_look_ahead_ms"] == 0
    beside = mc.setup_facts(configure("09_methods", {"ident_noise_std": 0.3}))["noise_std_text"]
    assert beside == "at every noise std of 0.01, 0.1 and 1 A or V, and at 0.3 A or V (the main comparison)"
    assert facts["repeats_text"] == "the best of 3 runs"
    assert mc.setup_facts(configure("09_methods", {"fast": True}))["repeats_text"] == "its one timed run"


def test_one_step_and_free_run_facts_read_the_runs():
    st = mc.ComparisonSettings(systems=SYSTEM_NAMES, methods=("dmdc", "edmdc", "physics"))
    idx = pd.MultiIndex.from_product([st.systems, st.methods], names=["system", "method"])
    main = pd.DataFrame({"one_step": [0.5, 2.0, 1.0, 0.5, 2.0, 1.0]}, index=idx)   # dmdc better on both
    text = mc.one_step_facts(main, st)["one_step_text"]
    assert text.endswith("for (b) on the single-stage and two-stage systems and for (d) on neither system")
    only_physics = mc.ComparisonSettings(systems=("single_stage",), methods=("sparse", "physics"))
    assert mc.one_step_facts(main, only_physics)["one_step_text"] == "no discrete-time method ran here"
    runs = pd.DataFrame({"ident_noise_std": [0.1, 1.0, 1.0], "free_run": [0.2, np.inf, 0.3]})
    text = mc.free_run_facts(runs, 0.1)["free_run_text"]
    assert text.startswith("1 of the 3 free runs diverged here (at noise std 1; left out of the figure):")
    assert ", inf in the first table" in mc.free_run_facts(runs, 1.0)["free_run_text"]
    assert mc.free_run_facts(runs.iloc[[0, 2]], 0.1)["free_run_text"].startswith("No model's free run diverged")


def test_ukf_errors_by_stream_and_their_span():
    st = mc.ComparisonSettings(systems=("single_stage",), methods=("sparse", "physics"),
                               stream="every_step", streams=("every_step", "pmu_causal"))
    rows = [dict(system="single_stage", method=m, stream=s, ukf_all=v)
            for (m, s), v in {("sparse", "every_step"): 2.0, ("physics", "every_step"): 1.0,
                              ("sparse", "pmu_causal"): 3.0, ("physics", "pmu_causal"): 3.0}.items()]
    c = mc.Comparison(st, pd.DataFrame(), pd.DataFrame(), streams=pd.DataFrame(rows))
    by = mc.ukf_by_stream(c)
    assert list(by.columns) == ["every_step", "pmu_causal"]
    assert list(by.index) == [("single_stage", "sparse"), ("single_stage", "physics")]
    text = mc.stream_span_facts(by, st)["stream_span_text"]
    causal = mc.sm.STREAM_WORDS["pmu_causal"]
    assert f"(the larger of the two systems): every step: 2; {causal}: 1. On the stream “every step”" in text
    assert "*" not in text                      # glued text is plain: no markdown marks
    assert text.endswith("the stream's own error sets every method's error when this ratio is near 1.")


def test_koopman_and_table_facts():
    assert vd.koopman_facts(None) == {"koopman_text": "EDMDc is not among the methods of this run."}
    rule = "growth over the sag / physics [1]"
    cols = pd.MultiIndex.from_tuples([(rule, "every step"), ("nonzero coefficients", "")])
    idx = pd.MultiIndex.from_tuples([("plain", "single-stage"), ("plain", "two-stage"), ("ridge", "single-stage"),
                                     ("ridge", "two-stage")], names=["EDMDc variant", "system"])
    variants = pd.DataFrame([[1.5, 10], [2.5, 12], [1.2, 9], [1.9, 9]], index=idx, columns=cols)
    text = vd.koopman_facts(variants)["koopman_text"]
    assert text.startswith("The linearization rule passes on both systems for: every step: ridge. ")
    records = [{"status": "reproduced", "robustness": "robust"}, {"status": "differs", "robustness": "fragile: x"},
               {"status": "reproduced", "robustness": "fragile: y"}]
    text = vd.table_facts(records, "every_step")["table_text"]
    assert text.startswith("On the stream “every step”, 2 of the 3 Table I marks this chapter decides agree "
                           "with the paper; 2 of the 3 verdicts flip")


def test_realtime_facts_and_table():
    from pvdse_helpers.studies import realtime as rt

    one = dict(rtf=0.8, steps_per_s=8e3, steps=3000, seconds=0.4, wall_seconds=0.5)
    grid = dict(rtf=0.5, units=7, sim_seconds=0.3, seconds=0.6, wall_seconds=0.7, max_units=3)
    figures = {"one_unit": one, "grid": grid, "reid": dict(seconds=0.02, wall_seconds=0.05, system="two_stage", repeats=1), "machine": rt.machine(),
               "by_stream": {"pmu_interpolated": {"one_unit": one, "grid": grid, "look_ahead": 0.01},
                             "pmu_causal": {"one_unit": dict(one, rtf=1.6), "grid": grid, "look_ahead": 0.0}}}
    facts = rt.realtime_facts(figures)
    assert (facts["rtf_one_unit"], facts["rtf_grid"], facts["rtf_one_unit_causal"]) == (0.8, 0.5, 1.6)
    assert facts["max_units"] == 3 and facts["machine_text"] == rt.machine_text(figures["machine"])
    table = rt.realtime_table(figures)
    assert list(table.columns) == [mc.sm.STREAM_WORDS[s] for s in ("pmu_interpolated", "pmu_causal")]
    col = table[mc.sm.STREAM_WORDS["pmu_interpolated"]]
    assert col["look-ahead [ms]"] == "10" and col["one unit: filter steps/s (CPU time)"] == "8,000"
    assert col["one unit: wall time / CPU time"] == "1.25" and col["seven units: CPU time per simulated second [s]"] == "2.000"
    assert table.index.name == "figure (re-identification of the two-stage model on 0.5 s: 20 ms CPU)"
    assert facts["reid_best_of"] == "its one timed fit"
    assert rt.realtime_facts({**figures, "reid": dict(figures["reid"], repeats=3)})["reid_best_of"] == "the best of 3 fits"


def test_timing_facts_give_each_measure_of_one_fit_apart():
    from pvdse_helpers.studies import realtime as rt

    main = pd.DataFrame({"fit_seconds": [0.1, 0.2]},
                        index=pd.MultiIndex.from_tuples([("single_stage", "sparse"), ("two_stage", "sparse")]))
    ev = pd.DataFrame({"reid_seconds": [0.15, 0.3], "reid_cpu_seconds": [0.04, 0.05]},
                      index=pd.MultiIndex.from_tuples([("two_stage", "Rg", "sparse"), ("two_stage", "sag", "sparse")]))

    class Comparison:
        def main(self):
            return main

        def event_means(self):
            return ev

    facts = rt.timing_facts(Comparison(), {"reid": dict(seconds=0.004, wall_seconds=0.012)})
    assert facts["reid_system"] == "two-stage"
    assert facts["fit_wall_ms"] == pytest.approx(200) and facts["event_wall_ms"] == pytest.approx(150)
    assert facts["event_cpu_ms"] == pytest.approx(40) and facts["reid_ms"] == pytest.approx(4)
    assert facts["reid_wall_ms"] == pytest.approx(12) and facts["wall_over_cpu"] == pytest.approx(3)
    other = rt.timing_facts(Comparison(), {"reid": dict(seconds=0.004, wall_seconds=0.012)}, system="single_stage")
    assert np.isnan(other["event_cpu_ms"]) and other["fit_wall_ms"] == pytest.approx(100)


def test_compare_methods_end_to_end_on_short_records():
    """The whole comparison on 0.25 s records, one system, four methods and one EDMDc
    variant (run on the chapter's stream and every step only): every table has a row for
    each (method, level), (method, event, stream) and (method, stream) it promises, with
    finite errors, the re-identified filters switch no earlier than the window's end and
    run on the Rg step only, and the examples and measurements hold what the page reads."""
    st = mc.ComparisonSettings(systems=("single_stage",), methods=("sparse", "linear_ls", "edmdc", "physics"),
                               noise_levels=(0.01,), ident_noise_std=0.01, t_estimate=0.25,
                               ident_window=0.1, t_event=0.1, t_after=0.05,
                               streams=("every_step", "pmu_interpolated", "pmu_causal"),
                               stream="pmu_interpolated", edmd_variants=("ridge",))
    c = mc.compare_methods(st, progress=False)
    runs = c.runs.set_index(["method", "ident_noise_std"])
    assert sorted(runs.index) == sorted((m, 0.01) for m in st.methods)
    # (a model's free run may leave the plant on so short a window: free_run is then inf)
    assert not runs.diverged.any() and np.isfinite(runs[["one_step", "ukf_all", "ukf_currents"]]).all().all()
    ev = c.events
    rg = ev[ev.event == "Rg"]
    assert st.event_streams == ("pmu_interpolated", "every_step", "pmu_causal")
    want = {(m, e, s) for m in st.methods for e in ("Rg", "sag") for s in st.event_streams}
    want |= {("edmdc/ridge", e, s) for e in ("Rg", "sag") for s in ("pmu_interpolated", "every_step")}
    assert set(zip(ev.method, ev.event, ev.stream)) == want and len(ev) == len(want)
    # the switch at the window's end: on the chapter's stream and every step, not the variant's
    at_end = rg.dropna(subset=["after_reid_at_end"])
    assert set(zip(at_end.method, at_end.stream)) == {(m, s) for m in st.methods
                                                      for s in ("pmu_interpolated", "every_step")}
    assert (rg.switch_delay >= 0).all() and rg.after_reid.notna().all()
    assert ev[ev.event == "sag"].after_reid.isna().all()
    assert set(zip(c.streams.method, c.streams.stream)) == {(m, s) for m in st.methods for s in st.streams}
    assert set(c.examples) == {("single_stage", "Rg"), ("single_stage", "sag")}
    assert set(c.examples[("single_stage", "Rg")][2]) >= {"physics", "physics (re-identified)"}
    assert set(c.measurements["single_stage"]) == set(st.streams)
