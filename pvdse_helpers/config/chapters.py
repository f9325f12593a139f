"""Every chapter's parameters, declared once: the schema each notebook's ``parameters``
cell is written from and validated by (:func:`pvdse_helpers.config.configure`)."""
from __future__ import annotations

from ..knobs import catalogue as C
from ..knobs.knob import Knob
from ..methods.names import CHOICES as METHOD_CHOICES
from ..systems import get_system
from ..validation import ParameterError
from .chapter import Chapter, with_default


def _less(a, b, what=""):
    def rule(v):
        if not v[a] < v[b]:
            raise ParameterError(f"parameter {a!r} ({v[a]:g}) must be smaller than {b!r} ({v[b]:g}){what}")
    return rule


def _memory(chapter, t_name="t_end"):
    return lambda v: C.check_record_memory(v, chapter, t_name=t_name)


# ----------------------------------------------------------------------------- 01
def _fast_01(v):
    t_end = min(v["t_end"], 0.6)
    return {"t_end": t_end, "t_step": min(v["t_step"], 0.5 * t_end), "n_seeds": min(v["n_seeds"], 3)}


MODELS = Chapter(
    "01_models",
    knobs=(
        C.FAST,
        C.DT,
        Knob("t_end", "float", 1.5, unit="s", low=0.05, high=20, meaning="length of each step-response run"),
        Knob("t_step", "float", 0.1, unit="s", low=0, low_open=True, high=20,
             meaning="time of the steps (before t_end)"),
        Knob("pv_step", "float", 0.5, low=0, high=2,
             meaning="PV current after the step, as a fraction of the operating point's"),
        C.SAG,
        Knob("Rg", "float", 3.5, unit="ohm", low=0, low_open=True, high=50, paper=3.5,
             meaning="grid resistance before the change"),
        C.RG_AFTER,
        with_default(C.IDENT_WINDOW, 0.5, optional=False, meaning="identification window shown at the end"),
        with_default(C.N_SEEDS, 5, meaning="records of chapter 02's set-up identified with and without the "
                                           "q-axis DC-link term"),
    ),
    rules=(_less("t_step", "t_end"), _memory("01_models")),
    fast=_fast_01, fast_text="shorter step-response horizon, 3 records")


# ----------------------------------------------------------------------------- 02
def _fast_02(v):
    gammas = [g for g in v["gammas"] if g in (5, 8, 15, 30)] or v["gammas"][:3]
    levels = [x for x in v["noise_levels"] if x in (0.0, 0.01, 0.1)] or v["noise_levels"][:2]
    return {"n_seeds": min(v["n_seeds"], 2), "gammas": gammas, "noise_levels": levels,
            "n_noise_draws": min(v["n_noise_draws"], 2)}


def _savgol_fits(v):
    C.check_savgol(v["savgol_window"], v["savgol_order"])
    if v["ident_window"] / v["dt"] < 10 * v["savgol_window"]:
        raise ParameterError(f"parameter 'ident_window' / 'dt' = {v['ident_window'] / v['dt']:.0f} samples "
                             f"is too short for 'savgol_window' = {v['savgol_window']} (needs 10 windows)")


def _library_names():
    return C.LIBRARY_NAMES


IDENTIFICATION = Chapter(
    "02_identification",
    knobs=(
        C.FAST,
        with_default(C.IDENT_WINDOW, 0.5, optional=False),
        C.DT,
        C.SETTLE,
        with_default(C.IDENT_NOISE_STD, 0.1, optional=False),
        Knob("noise_levels", "floats", [0.0, 0.003, 0.01, 0.03, 0.1, 0.3], unit="A or V", low=0, high=10,
             meaning="noise stds of the noise sweep"),
        with_default(C.SAVGOL_WINDOW, 51, optional=False),
        C.SAVGOL_ORDER,
        Knob("library", "str", "linear+rational", choices=_library_names(),
             meaning="library of the regenerated tables"),
        with_default(C.METHOD, "single", optional=False),
        C.GAMMAS,
        # The excitation is the book's choice (the paper gives none): the estimation
        # chapters' (identify.ESTIMATION_EXCITATION), so the tables' data are as rich as theirs.
        Knob("vc_dither", "float", 30.0, unit="V", low=0, high=100,
             meaning="RMS dither on Vcd and Vcq (the book's choice, as the estimation chapters')"),
        Knob("grid_perturbation", "float", 0.03, low=0, high=0.2,
             meaning="RMS grid-voltage perturbation of both axes, relative to Vgd"),
        Knob("pv_current", "float", 0.05, low=0, high=0.5, meaning="RMS multisine on the PV current, relative"),
        Knob("pv_steps", "float", 0.1, low=0, high=0.5, meaning="size of the smooth PV-current steps, relative"),
        Knob("duty_dither", "float", 2e-3, low=0, high=0.05,
             meaning="RMS dither on the boost duty cycle d (two-stage)"),
        Knob("pv_voltage", "float", 0.03, low=0, high=0.2, meaning="RMS multisine on Vpv (two-stage), relative"),
        Knob("two_stage_library", "str", "linear+rational+d*dc", choices=_library_names(),
             meaning="two-stage library"),
        with_default(C.N_SEEDS, 6, meaning="seeds of the two-stage identifiability study"),
        with_default(C.SEED, 0, meaning="seed of the excitation"),
        with_default(C.SEED, 1, name="noise_seed", meaning="seed of the measurement noise"),
        Knob("n_excitation_draws", "int", 2, low=1, high=20,
             meaning="excitation seeds (from seed on) of the tables' draws, each one more record"),
        Knob("n_noise_draws", "int", 4, low=1, high=50,
             meaning="noise seeds (from noise_seed on) of the tables' draws, for every excitation seed"),
    ),
    rules=(_savgol_fits,),
    fast=_fast_02, fast_text="fewer sweep points and noise draws, no full-library two-stage fit")


# ----------------------------------------------------------------------------- 03
def _state_names():
    return tuple(get_system("two_stage").states)


OBSERVABILITY = Chapter(
    "03_observability",
    knobs=(
        C.FAST,
        Knob("rtol", "float", 1e-9, low=0, low_open=True, high=1e-3,
             meaning="relative singular-value tolerance of every rank"),
        Knob("measured", "strs", ["Vod", "Voq", "Vdc"], choices=_state_names(), paper="x5, x6, x7",
             meaning="measured states of the filter"),
        Knob("rg_values", "floats", [3.5, 2.9, 2.0], unit="ohm", low=0, low_open=True, high=100,
             meaning="grid resistances for the symmetry check"),
        C.IDENT_WINDOW, C.IDENT_NOISE_STD, C.GAMMA, C.SAVGOL_WINDOW,
        Knob("horizon", "float", 1.0, unit="s", low=0, low_open=True, high=100,
             meaning="length of the trajectory for the nonlinear test"),
        Knob("sample_every", "int", 20, low=1, high=1000, meaning="steps between output samples in a window"),
        Knob("n_windows", "int", 60, low=1, high=10000, meaning="windows along the trajectory"),
        C.SEED,
        with_default(C.N_SEEDS, 3, meaning="identification records (seeds from seed on) whose single-stage "
                                           "models the claims test along the trajectory"),
    ),
    fast=lambda v: {"n_windows": min(v["n_windows"], 15), "horizon": min(v["horizon"], 0.3),
                    "n_seeds": min(v["n_seeds"], 2)},
    fast_text="fewer trajectory windows, 2 identification records")


# ----------------------------------------------------------------------------- 04
def _paper_on_numba(v):
    if v["variant"] == "paper" and v["engine"] == "filterpy":
        raise ParameterError("parameter 'variant' = 'paper' runs on engine 'numba' only")


def _pmu_period(v):
    C.check_pmu_period(v["pmu_period"], v["dt"])


def _fast_04(v):
    t_end = min(v["t_end"], 0.6)
    return {"t_end": t_end, "n_seeds": min(v["n_seeds"], 2),
            "consistency_horizon": min(v["consistency_horizon"], 0.3),
            "pv_step_time": min(v["pv_step_time"], 0.5 * t_end), "burn_in": min(v["burn_in"], 0.05)}


UKF = Chapter(
    "04_ukf",
    knobs=(
        C.FAST,
        Knob("t_end", "float", 5.0, unit="s", low=0, low_open=True, high=100, meaning="length of the estimation run"),
        C.DT,
        C.R_VAR,
        Knob("q_filter", "float", 1e-4, unit="A^2 or V^2", low=0, high=100,
             meaning="process-noise variance per step assumed by the filter"),
        Knob("q_truth", "float", 0.0, unit="A^2 or V^2", low=0, high=100,
             meaning="process-noise variance per step of the truth in the main run"),
        Knob("init_error", "float", 0.05, low=0, high=0.5,
             meaning="relative error of the initial estimate of every state"),
        Knob("burn_in", "float", 0.1, unit="s", low=0, high=10,
             meaning="initial transient left out of the error measures (before t_end)"),
        Knob("pv_step_time", "float", 2.5, unit="s", low=0, low_open=True, high=100,
             meaning="time of a PV-current step in the truth"),
        Knob("pv_step_factor", "float", 0.75, low=0, low_open=True, high=2,
             meaning="the PV current after the step, relative to nominal"),
        Knob("excite", "bool", True, meaning="excite the inputs during the run, as in identification"),
        C.STREAM,
        C.R_MODEL,
        C.PMU_PERIOD,
        Knob("engine", "str", "numba", choices=C.ENGINES, meaning="filter engine"),
        Knob("variant", "str", "julier", choices=C.UKF_VARIANTS,
             meaning='sigma-point formulas: "julier" (filterpy) or "paper" (literal eqs. 27-36)'),
        with_default(C.N_SEEDS, 5, meaning="seeds of the NEES/NIS consistency runs, the stream comparison and the excitation comparison"),
        Knob("consistency_horizon", "float", 1.0, unit="s", low=0, low_open=True, high=100,
             meaning="length of each consistency run"),
        C.IDENT_WINDOW, C.IDENT_NOISE_STD, C.GAMMA, C.SAVGOL_WINDOW,
        C.SEED,
    ),
    rules=(_paper_on_numba, _pmu_period, _less("burn_in", "t_end"), _memory("04_ukf")),
    fast=_fast_04, fast_text="shorter horizon, fewer seeds")


# ----------------------------------------------------------------------------- 05
SPARSITY = Chapter(
    "05_sparsity_sweep",
    knobs=(
        with_default(C.GAMMAS, [5, 8, 10, 15, 20, 25, 30], paper="8, 15, 20, 25, 30 (plus 5 and 10 in the text)"),
        C.SYSTEMS_KNOB,
        with_default(C.N_SEEDS, 5, meaning="seeds per (system, gamma)"),
        C.T_ESTIMATE,
        C.METHOD,
        C.IDENT_NOISE_STD,
        C.SAVGOL_WINDOW,
        Knob("compare_single_pass", "bool", True,
             meaning="also sweep the single-pass Algorithm 1 on the first system"),
        C.STREAM,
        C.PMU_PERIOD,
        C.FAST,
    ),
    rules=(_memory("05_sparsity_sweep", "t_estimate"),),
    fast=lambda v: {"n_seeds": min(v["n_seeds"], 2), "t_estimate": min(v["t_estimate"], 0.3)},
    fast_text="2 seeds, 0.3 s records")


# ----------------------------------------------------------------------------- 06
NOISE = Chapter(
    "06_noise_sweep",
    knobs=(
        Knob("sigmas", "floats", [0.001, 0.01, 0.1, 1.0], unit="A^2 or V^2", low=0, high=10,
             paper=[0.001, 0.01, 0.1, 1.0], meaning="process-noise variances per step"),
        with_default(C.N_SEEDS, 20, meaning="Monte-Carlo seeds per sigma"),
        C.T_ESTIMATE,
        C.GAMMA,
        C.METHOD,
        C.STREAM,
        C.R_MODEL,
        C.PMU_PERIOD,
        C.FAST,
    ),
    rules=(_memory("06_noise_sweep", "t_estimate"),),
    fast=lambda v: {"n_seeds": min(v["n_seeds"], 3), "t_estimate": min(v["t_estimate"], 0.3)},
    fast_text="3 seeds, 0.3 s records")


# ----------------------------------------------------------------------------- 07
def _rg_times(v):
    # the identification before the step needs its settle time and window
    first = C.SETTLE.default + (v["ident_window"] or 0.5)
    if not v["t_step"] > first:
        raise ParameterError(f"parameter 't_step' ({v['t_step']:g} s) must be later than the first "
                             f"identification (settle + ident_window = {first:g} s)")
    if not v["t_step"] + (v["ident_window"] or 0.5) < v["t_end"]:
        raise ParameterError(f"parameter 't_end' ({v['t_end']:g} s) must be later than "
                             f"'t_step' + 'ident_window' ({v['t_step'] + (v['ident_window'] or 0.5):g} s)")


PARAMETER_CHANGE = Chapter(
    "07_parameter_change",
    knobs=(
        Knob("t_step", "float", 20.0, unit="s", low=0, low_open=True, high=1000, paper=20.0,
             meaning="time of the Rg step (after the first identification)"),
        Knob("t_end", "float", 25.0, unit="s", low=0.01, high=1000, paper=25.0,
             meaning="end of the record (after t_step + ident_window)"),
        Knob("Rg_before", "float", 3.5, unit="ohm", low=0, low_open=True, high=100, paper=3.5,
             meaning="grid resistance before the step"),
        with_default(C.RG_AFTER, 2.90, meaning="grid resistance after the step"),
        with_default(C.IDENT_WINDOW, 0.5, optional=False,
                     meaning="identification window, before the step and after it"),
        C.GAMMA,
        C.METHOD,
        with_default(C.SYSTEMS_KNOB, ["two_stage", "single_stage"], paper="the two-stage system"),
        Knob("excitation_levels", "floats", [0.0, 0.1, 0.3, 1.0], low=0, high=10,
             meaning="excitation factors for the re-identification study"),
        C.SEED,
        with_default(C.N_SEEDS, 3,
                     meaning="seeds of the claim system's record (from seed on), each its own truth and noise"),
        C.STREAM,
        C.PMU_PERIOD,
        C.FAST,
    ),
    rules=(_rg_times, _memory("07_parameter_change")),
    fast=lambda v: {"t_end": min(v["t_end"], v["t_step"] + v["ident_window"] + 0.5),
                    "n_seeds": min(v["n_seeds"], 2)},
    fast_text="the paper's event times; the record ends 0.5 s after the window; 2 seeds")


# ----------------------------------------------------------------------------- 08
def _events_inside(v):
    for name in ("t_fail", "t_sag"):
        if not 0 < v[name] < v["t_end"]:
            raise ParameterError(f"parameter {name!r} must be in (0, t_end = {v['t_end']:g}) s, got {v[name]:g}")


def _fast_08(v):
    # each case stops 1 s after its event; the event times are kept, so that the claims
    # are judged on the same events as a full build; three identification draws
    return {"t_after": 1.0 if v["t_after"] is None else min(v["t_after"], 1.0),
            "n_ident_draws": min(v["n_ident_draws"], 3)}


MICROGRID = Chapter(
    "08_microgrid",
    knobs=(
        C.FAST,
        Knob("t_end", "float", 12.0, unit="s", low=0, low_open=True, high=60,
             meaning="horizon of each case study (the paper shows about 12 s)"),
        Knob("t_fail", "float", 4.0, unit="s", low=0, low_open=True, high=60,
             meaning="time the failing unit trips (before t_end; the paper gives none)"),
        Knob("failed_unit", "str", "PV1", choices=C.UNIT_NAMES, paper="PV1", meaning="the unit that fails"),
        Knob("t_sag", "float", 8.0, unit="s", low=0, low_open=True, high=60, paper=8.0,
             meaning="time of the grid under-voltage (before t_end)"),
        Knob("V_sag", "float", 640.0, unit="V", low=0, low_open=True, high=800, paper=640.0,
             meaning="grid voltage after the sag"),
        Knob("t_after", "float", None, unit="s", low=0, low_open=True, high=60, optional=True,
             none_means="each case runs to t_end",
             meaning="how long each case runs after its event (at most to t_end)"),
        Knob("shown_units", "strs", ["PV1", "PV6"], choices=C.UNIT_NAMES, paper="PV1 and PV6",
             meaning="units whose estimates are drawn"),
        C.GAMMA,
        C.IDENT_WINDOW,
        C.IDENT_NOISE_STD,
        C.R_VAR,
        C.STREAM,
        C.PMU_PERIOD,
        C.SEED,
        Knob("n_ident_draws", "int", 10, low=1, high=100,
             meaning="identification draws (seeds from seed on) over which each unit's identification is judged"),
    ),
    rules=(_events_inside, _memory("08_microgrid")),
    fast=_fast_08, fast_text="each case stops 1 s after its event; event times kept; 3 identification draws")


# ----------------------------------------------------------------------------- 09
def _method_names():
    return METHOD_CHOICES


def _fast_09(v):
    levels = [x for x in v["noise_levels"] if x in (0.01, 1.0)] or v["noise_levels"][:2]
    return {"t_estimate": min(v["t_estimate"], 0.3), "t_event": min(v["t_event"], 0.3),
            "t_after": min(v["t_after"], 0.3), "noise_levels": levels, "repeats": 1,
            "n_seeds": min(v["n_seeds"], 3)}


def _event_after_burn(v):
    if not v["t_event"] > 0.05:
        raise ParameterError(f"parameter 't_event' ({v['t_event']:g} s) must be later than the "
                             "0.05 s burn-in of the error measures")


IDENTIFICATION_METHODS = Chapter(
    "09_methods",
    knobs=(
        Knob("ident_method", "str", "all", choices=_method_names(),
             meaning='identification method: "a" sparse regression, "b" DMD with control, "c" '
                     'least-squares linear, "d" EDMD with control, "e" physics (or its name); '
                     '"all" every one; the physics bound always runs'),
        with_default(C.SYSTEMS_KNOB, ["single_stage", "two_stage"]),
        Knob("noise_levels", "floats", [0.01, 0.1, 1.0], unit="A or V", low=0, high=10,
             meaning="identification noise stds of the degradation study"),
        with_default(C.IDENT_NOISE_STD, 0.1, optional=False,
                     meaning="std of the sensor noise on every state of the main comparison's identification data"),
        with_default(C.IDENT_WINDOW, 0.5, optional=False,
                     meaning="identification window, before and after the Rg step"),
        with_default(C.T_ESTIMATE, 1.0),
        Knob("t_event", "float", 0.5, unit="s", low=0, low_open=True, high=100,
             meaning="time of the Rg step and of the grid sag in the event records"),
        Knob("t_after", "float", 0.5, unit="s", low=0.01, high=100,
             meaning="record length after t_event + ident_window"),
        with_default(C.RG_AFTER, 2.90, meaning="grid resistance after the step (before: 3.5)"),
        C.SAG,
        Knob("edmd_degree", "int", 2, low=1, high=3, meaning="highest degree of the EDMD dictionary"),
        with_default(C.N_SEEDS, 3, meaning="records per event (Rg step, sag), each its own excitation and noise"),
        Knob("repeats", "int", 3, low=1, high=100, meaning="timed repeats of each real-time figure (the best is kept)"),
        with_default(C.STREAM, "pmu_interpolated",
                     meaning="the stream of the main table, the noise study and the verdicts (every "
                             "stream is also run and shown; pmu_interpolated, the paper's, is "
                             "non-causal, one PMU period of look-ahead)"),
        C.PMU_PERIOD,
        C.SEED,
        C.FAST,
    ),
    rules=(_event_after_burn, _memory("09_methods", "t_estimate")),
    fast=_fast_09, fast_text="0.3 s records, noise stds 0.01 and 1, at most 3 records per event, one timed repeat")


# ----------------------------------------------------------------------------- 10
def _noise_statistics_rules(v):
    # here, not at the top: the estimate package (filterpy, the compiled kernels) takes
    # seconds to import, and only this chapter's rule needs its constant
    from ..estimate.health import MAX_GAP_S

    if 1.0 not in v["factors"]:
        raise ParameterError(f"parameter 'factors' must hold 1 (the filter given the true Q and R, "
                             f"the bound), got {v['factors']!r}")
    if not v["long_gap"] > MAX_GAP_S:
        raise ParameterError(f"parameter 'long_gap' ({v['long_gap']:g} s) must be longer than the "
                             f"health verdict's max_gap_s ({MAX_GAP_S:g} s)")
    if not v["max_gap"] < v["t_robust"] - v["burn_in"]:
        raise ParameterError(f"parameter 'max_gap' ({v['max_gap']:g} s) must be shorter than "
                             f"'t_robust' - 'burn_in' ({v['t_robust'] - v['burn_in']:g} s)")
    bad = [m for m in v["memories"] if m != int(m)]
    if bad:
        raise ParameterError(f"parameter 'memories' must hold whole numbers of updates, got {bad!r}")
    for t_name in ("t_estimate", "t_microgrid"):
        if not v["burn_in"] < v[t_name]:
            raise ParameterError(f"parameter 'burn_in' ({v['burn_in']:g} s) must be smaller than "
                                 f"{t_name!r} ({v[t_name]:g} s)")
    if not v["burn_in"] < min(v["memory_records"]):
        raise ParameterError(f"parameter 'memory_records' must be longer than 'burn_in' "
                             f"({v['burn_in']:g} s), got {v['memory_records']!r}")


def _fast_10(v):
    ends = {min(v["factors"]), 1.0, max(v["factors"])}
    return {"factors": [f for f in v["factors"] if f in ends],
            "n_seeds": 1, "t_estimate": min(v["t_estimate"], 0.2), "t_robust": min(v["t_robust"], 0.8),
            "max_gap": min(v["max_gap"], 0.4), "t_microgrid": min(v["t_microgrid"], 0.15),
            "burn_in": min(v["burn_in"], 0.05), "memories": sorted(v["memories"])[:2],
            "memory_records": sorted({min(r, 0.6) for r in sorted(v["memory_records"])[:2]})}


NOISE_STATISTICS = Chapter(
    "10_noise_statistics",
    knobs=(
        C.FAST,
        with_default(C.SYSTEMS_KNOB, ["single_stage", "two_stage"]),
        Knob("factors", "floats", [0.01, 0.1, 1.0, 10.0, 100.0], low=1e-6, high=1e6,
             meaning="factors by which the filter's Q and R are mis-specified (1: the true ones)"),
        Knob("methods", "strs", ["sage_husa", "matching"], choices=("sage_husa", "matching"),
             meaning="adaptive methods compared"),
        Knob("adapt_forgetting", "float", 0.999, low=0.5, high=0.999999,
             meaning="Sage-Husa's forgetting factor b (memory 1 / (1 - b) updates) of the headline "
                     "filters; the estimator's default"),
        Knob("adapt_window", "int", 1000, unit="samples", low=2, high=10 ** 6,
             meaning="updates averaged by covariance matching in the headline filters; the "
                     "estimator's default"),
        Knob("memories", "floats", [200.0, 1000.0, 3000.0], unit="updates", low=2, high=10 ** 6,
             meaning="adaptation memories of the memory-by-record study (the window, and Sage-Husa's "
                     "b set to 1 - 1 / memory), whole numbers"),
        Knob("memory_records", "floats", [0.3, 1.5, 3.0], unit="s", low=0.001, high=100,
             meaning="record lengths of the memory-by-record study"),
        with_default(C.N_SEEDS, 2, meaning="Monte-Carlo records per system"),
        with_default(C.T_ESTIMATE, 0.3, meaning="length of each record of the mis-specification study"),
        Knob("burn_in", "float", 0.05, unit="s", low=0, high=10,
             meaning="initial transient left out of the error measures"),
        Knob("q_truth", "float", 1e-4, unit="A^2 or V^2", low=0, low_open=True, high=100,
             meaning="process-noise variance per step of the truth: the true Q"),
        with_default(C.R_VAR, 1e-2, meaning="measurement-noise variance: the true R"),
        Knob("t_robust", "float", 1.5, unit="s", low=0.1, high=100,
             meaning="length of each record of the dropout and outlier study"),
        C.PMU_PERIOD,
        Knob("frame_loss", "float", 0.1, low=0, high=0.9, meaning="share of PMU frames lost"),
        Knob("max_gap", "float", 1.0, unit="s", low=0, high=100,
             meaning="longest gap of a dropout record (each has one, of a length up to this)"),
        Knob("outlier_share", "float", 0.05, low=0, low_open=True, high=0.5,
             meaning="share of samples in outlier bursts (10 to 50 sigma off)"),
        Knob("long_gap", "float", 1.2, unit="s", low=0, low_open=True, high=100,
             meaning="gap shown to fail the health verdict (longer than its max_gap_s)"),
        Knob("t_microgrid", "float", 0.3, unit="s", low=0.01, high=60,
             meaning="horizon of the microgrid case"),
        Knob("mg_R_factor", "float", 100.0, low=1e-6, high=1e6,
             meaning="factor by which the microgrid filters' R is mis-specified"),
        C.DT,
        C.SEED,
    ),
    rules=(_noise_statistics_rules, _memory("10_noise_statistics", "t_robust")),
    fast=_fast_10, fast_text="the smallest, 1 and the largest factor, one record per system, 0.2 s records, "
                    "0.8 s dropout records, 0.15 s microgrid, the two shortest memories on the two "
                    "shortest memory records, at most 0.6 s")


# ----------------------------------------------------------------------------- 11
_SS_STATES = ["I1d", "I1q", "Iod", "Ioq", "Vod", "Voq", "Vdc"]
_SS_INPUTS = ["Vcd", "Vcq", "Vgd", "Vgq", "w0", "Ipv"]

OWN_RECORD = Chapter(
    "11_own_record",
    knobs=(
        C.FAST,
        Knob("record", "str", "data/sample_record.csv",
             meaning="the record's CSV file (a path, or relative to the repository)"),
        Knob("states", "strs", _SS_STATES, meaning="the signals that are states, in the model's order"),
        Knob("inputs", "strs", _SS_INPUTS, meaning="the signals that are inputs"),
        Knob("measured", "strs", ["Vod", "Voq", "Vdc"], meaning="the states the filter measures"),
        Knob("columns", "strs", [], min_len=0,
             meaning="the user's column names, each a signal and its column joined by an equals sign"),
        Knob("resample", "bool", False, meaning="interpolate an unevenly sampled record onto an even grid"),
        Knob("fit_fraction", "float", 0.625, low=0, low_open=True, high=1, high_open=True,
             meaning="share of the record, from its start, that identifies the model; the rest is held out"),
        Knob("library", "str", "linear+rational", choices=("linear", "linear+rational", "linear+rational+d",
                                                           "linear+rational+d*dc", "poly2+rational", "paper"),
             meaning="the identification library (pvdse_helpers.identify.LIBRARIES)"),
        Knob("selection", "str", "gamma", choices=("gamma", "contribution"),
             meaning="the paper's Algorithm 1 (re-fitted) at gamma, or the contribution rule (no gamma)"),
        with_default(C.GAMMA, 15.0, optional=False, paper=15, meaning="sparsity factor of Algorithm 1"),
        with_default(C.SAVGOL_WINDOW, 51, optional=False),
        Knob("n_boot", "int", 200, low=10, high=10000, meaning="bootstrap draws of the coefficients"),
        with_default(C.R_VAR, 1e-2, paper=None, meaning="the filter's measurement-noise variance of each measured channel"),
        C.SEED,
    ),
    fast=lambda v: {"n_boot": min(v["n_boot"], 50)}, fast_text="50 bootstrap draws")


# ----------------------------------------------------------------------------- 12
def _benchmark_names(what):
    return C.BENCHMARK_SYSTEMS if what == "systems" else C.BENCHMARK_METHODS


def _fast_12(v):
    keep = [s for s in v["bench_systems"] if s in ("paper_single_stage", "lorenz")]
    return {"bench_systems": keep or v["bench_systems"][:2], "n_seeds": 1,
            "noise_levels": [x for x in v["noise_levels"] if x in (0.0, 1.0)] or v["noise_levels"][:2],
            "intervals": [k for k in v["intervals"] if k in (1, 10)] or v["intervals"][:2],
            "lengths": [1.0]}


def _integer_intervals(v):
    bad = [k for k in v["intervals"] if not float(k).is_integer()]
    if bad:
        raise ParameterError(f"parameter 'intervals' must hold whole multiples of the base interval, got {bad}")


def _book_rules_measured(v):
    missing = [m for m in ("contribution", "algorithm1") if m not in v["bench_methods"]]
    if missing:
        raise ParameterError(f"parameter 'bench_methods' must include {missing} (the chapter sets the "
                             f"book's two rules beside the others), got {v['bench_methods']}")


IDENTIFICATION_BENCHMARK = Chapter(
    "12_identification_benchmark",
    knobs=(
        C.FAST,
        Knob("bench_systems", "strs", list(_benchmark_names("systems")), choices=_benchmark_names("systems"),
             meaning="the systems: the book's 8 plants and pysindy's standard systems"),
        Knob("bench_methods", "strs", ["contribution", "algorithm1", "stlsq_cv", "stlsq_0.1", "sr3", "ssr",
                                       "frols", "ensemble"], choices=_benchmark_names("methods"),
             meaning="the support rules: the book's two and pysindy's peers"),
        with_default(C.N_SEEDS, 1, meaning="held-out records per system and condition, from seed 9"),
        Knob("noise_levels", "floats", [0.0, 0.1, 0.3, 1.0, 3.0], low=0, high=10,
             meaning="noise stds: in A or V for the plants, as a fraction of each state's std otherwise"),
        Knob("intervals", "floats", [1, 2, 5, 10], low=1, high=100,
             meaning="sample intervals, as multiples of each system's base interval"),
        Knob("lengths", "floats", [0.5, 1.0], low=0.05, high=10,
             meaning="record lengths, as multiples of each system's base length"),
        Knob("base_noise_pv", "float", 0.1, unit="A or V", low=0, high=10,
             meaning="the plants' noise std of the interval and length sweeps"),
        Knob("base_noise_ode", "float", 0.01, low=0, high=10,
             meaning="pysindy's systems' noise of the interval and length sweeps, a fraction of each state's std"),
    ),
    rules=(_integer_intervals, _book_rules_measured),
    fast=_fast_12, fast_text="the paper's single-stage plant and Lorenz, one record, noise 0 and 1, "
                              "intervals 1 and 10, the base length")


CHAPTERS = {c.name: c for c in (MODELS, IDENTIFICATION, OBSERVABILITY, UKF, SPARSITY, NOISE,
                                PARAMETER_CHANGE, MICROGRID, IDENTIFICATION_METHODS, NOISE_STATISTICS, OWN_RECORD,
                                IDENTIFICATION_BENCHMARK)}
