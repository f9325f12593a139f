"""The knobs that several chapters share, each declared once with its one name.

A chapter takes a knob from here as it is, or with its own default
(:func:`pvdse_helpers.config.chapter.with_default`); its range, unit and meaning stay
the same everywhere. One quantity has one name: the identification noise is always the
standard deviation ``ident_noise_std``, the measurement noise always the variance
``R_var``, the identification window always ``ident_window``.
"""
from __future__ import annotations

import psutil

from ..validation import ParameterError
from .knob import Knob

#: the book's two plants, by name (:data:`pvdse_helpers.systems.SYSTEMS` defines each); the
#: one place the tuple is written (tests/test_names.py)
SYSTEM_NAMES = ("single_stage", "two_stage")
#: the candidate libraries' names (:data:`pvdse_helpers.identify.LIBRARIES` defines each;
#: tests/test_config.py holds the two to the same names)
LIBRARY_NAMES = ("linear", "linear+rational", "linear+rational+d", "linear+rational+d*dc",
                 "poly2+rational", "paper")
#: chapter 12's systems and support rules (:data:`pvdse_helpers.studies.benchmark.ODE_SYSTEMS`
#: with ``PV_SYSTEMS``, and ``BENCHMARK_METHOD_WORDS``, define each; tests/test_config.py holds
#: them to the same names)
BENCHMARK_SYSTEMS = ("single_stiff_ac", "single_50hz", "single_low_loss", "single_high_power",
                     "two_small_boost", "two_50hz", "paper_single_stage", "paper_two_stage",
                     "lorenz", "forced_oscillator", "duffing", "van_der_pol", "lotka_volterra")
BENCHMARK_METHODS = ("contribution", "algorithm1", "stlsq_cv", "stlsq_0.1", "sr3", "ssr", "frols",
                     "ensemble", "ensemble_contribution")
UNIT_NAMES = tuple(f"PV{i}" for i in range(1, 8))
#: Algorithm 1's two variants: the single pass as printed, the re-fit (STLS)
ALGORITHM1_METHODS = ("single", "stls")
#: the UKF's engines: compiled, or filterpy's reference
ENGINES = ("numba", "filterpy")
#: the UKF's sigma-point variants (:class:`pvdse_helpers.estimate.UKFSettings`)
UKF_VARIANTS = ("julier", "paper")

FAST = Knob("fast", "bool", False, meaning="quick build")

DT = Knob("dt", "float", 1e-4, unit="s", low=1e-6, high=1e-3, paper=1e-4,
          meaning="integration step and sample time")

SEED = Knob("seed", "int", 0, low=0, high=2 ** 31 - 1, meaning="seed of the excitation and the noise")

N_SEEDS = Knob("n_seeds", "int", 5, low=1, high=1000, meaning="Monte-Carlo seeds")

SYSTEMS_KNOB = Knob("systems", "strs", ["two_stage", "single_stage"], choices=SYSTEM_NAMES,
                    meaning="systems")

# --- events (Section V) --------------------------------------------------------------
RG_AFTER = Knob("Rg_after", "float", 2.90, unit="ohm", low=0, low_open=True, high=100, paper=2.90,
                meaning="grid resistance after the change")

SAG = Knob("sag", "float", 0.8, low=0, low_open=True, high=1.5, paper=0.8,
           meaning="grid voltage after the sag, as a fraction of 800 V")

# --- identification (Section III) -------------------------------------------------
GAMMA = Knob("gamma", "float", None, low=1, high=1e4, optional=True,
             none_means="the estimation default (15)", resolves="gamma",
             meaning="sparsity factor of Algorithm 1 (below 1 it removes every term)")

GAMMAS = Knob("gammas", "floats", [5, 8, 10, 15, 20, 25, 30], low=GAMMA.low, high=GAMMA.high,
              meaning="sparsity factors of Algorithm 1 swept")

METHOD = Knob("method", "str", None, choices=ALGORITHM1_METHODS, optional=True,
              none_means='the estimation default ("stls")', resolves="method",
              meaning='Algorithm 1 variant: "single" (one pass, as printed) or "stls" (re-fitted)')

IDENT_WINDOW = Knob("ident_window", "float", None, unit="s", low=0.01, high=5, paper=0.5,
                    optional=True, none_means="the estimation default (the paper's 0.5 s)",
                    resolves="ident_window",
                    meaning="identification window")

IDENT_NOISE_STD = Knob("ident_noise_std", "float", None, unit="A or V", low=0, high=10,
                       optional=True, none_means="the estimation default (0.1)",
                       resolves="ident_noise_std",
                       meaning="std of the sensor noise on every state of the identification data")

SAVGOL_WINDOW = Knob("savgol_window", "int", None, unit="samples", low=5, high=2001, odd=True,
                     optional=True, none_means="the estimation default (51)",
                     resolves="savgol_window",
                     meaning="Savitzky-Golay window")

SAVGOL_ORDER = Knob("savgol_order", "int", 3, low=1, high=10,
                    meaning="Savitzky-Golay polynomial order (below the window)")


def check_savgol(window, order, samples=None):
    """The Savitzky-Golay ``window`` and ``order``, each by its knob (:data:`SAVGOL_WINDOW`,
    :data:`SAVGOL_ORDER`), the order below the window and, given the record's number of
    ``samples``, the window within them; returns ``(window, order)``."""
    window, order = SAVGOL_WINDOW.require(window), SAVGOL_ORDER.require(order)
    if order >= window:
        raise ParameterError(f"parameter 'savgol_order' ({order}) must be smaller than "
                             f"'savgol_window' ({window})")
    if samples is not None and window > samples:
        raise ParameterError(f"parameter 'savgol_window' ({window}) must be at most the record's "
                             f"{samples} samples")
    return window, order

SETTLE = Knob("settle", "float", 0.2, unit="s", low=0, high=5,
              meaning="excited time dropped before the identification window")

# --- estimation (Section IV-V) ------------------------------------------------------
R_VAR = Knob("R_var", "float", 1e-2, unit="V^2", low=0, low_open=True, high=100, paper=1e-2,
             meaning="measurement-noise variance of each of Vod, Voq, Vdc")

STREAM = Knob("stream", "str", "pmu_interpolated", choices=("every_step", "pmu_interpolated", "pmu_causal",
                                                           "pmu_hold"), paper="pmu_interpolated",
              meaning="how measurements reach the filter (pvdse_helpers.streams; pmu_interpolated "
                      "is non-causal, one PMU period of look-ahead)")

R_MODEL = Knob("R_model", "str", "sensor", choices=("sensor", "sensor+stream"), paper="sensor",
               meaning="the filter's R: the sensor noise alone, or plus the measured variance of the "
                       "stream's own error")

PMU_PERIOD = Knob("pmu_period", "float", 0.01, unit="s", low=1e-6, high=1, paper=0.01,
                  meaning="PMU reporting period (at least dt)")


def check_pmu_period(period, dt):
    """The PMU ``period`` by its knob (:data:`PMU_PERIOD`), and at least the step ``dt``."""
    period = PMU_PERIOD.check(period)
    if period < dt:
        raise ParameterError(f"parameter 'pmu_period' ({period:g} s) must be at least the step "
                             f"'dt' ({dt:g} s)")
    return period

T_ESTIMATE = Knob("t_estimate", "float", 2.0, unit="s", low=0.001, high=100,
                  meaning="length of each estimation record")

# Memory of a chapter's records, per simulated step. One simulate() run keeps 233 B per
# step and peaks at 450 B per step (measured with tracemalloc on the two-stage plant,
# t_end 0.5-1 s, dt 1e-4 s). A filter run adds its estimates and covariances (8 + 64
# floats) and measurements (3 floats): 600 B, from the array shapes. Chapter 01 keeps six
# step-response runs, one run's peak and their drawn lines (6 runs x 8 states x t and x);
# chapter 04 a truth run and a filter run, twice; chapter 07 one truth run and its three
# filters on each of the four measurement streams, batched at once; the microgrid seven
# units' truth and their filters on each of the four streams, batched at once.
RUN_BYTES, PEAK_BYTES, FILTER_BYTES = 233, 450, (8 + 64 + 3) * 8
N_STREAMS = len(STREAM.choices)
BYTES_PER_STEP = {"01_models": 6 * RUN_BYTES + PEAK_BYTES + 6 * 8 * 2 * 8,
                  "04_ukf": 2 * (RUN_BYTES + FILTER_BYTES),
                  "07_parameter_change": RUN_BYTES + PEAK_BYTES + N_STREAMS * 3 * FILTER_BYTES,
                  "08_microgrid": 7 * (RUN_BYTES + N_STREAMS * FILTER_BYTES) + PEAK_BYTES}
DEFAULT_BYTES_PER_STEP = RUN_BYTES + PEAK_BYTES + FILTER_BYTES
#: a chapter may use this share of the memory available when it is configured
MEMORY_FRACTION = 0.5


def memory_need(chapter: str, t_end: float, dt: float) -> float:
    """Bytes a chapter's records need over ``t_end`` at step ``dt``."""
    return (t_end / dt + 1) * BYTES_PER_STEP.get(chapter, DEFAULT_BYTES_PER_STEP)


def check_record_memory(values: dict, chapter: str, t_name: str = "t_end", dt_name: str = "dt",
                        available: float | None = None):
    """Refuse a horizon and step whose records would need more than
    :data:`MEMORY_FRACTION` of the memory available, with the estimate."""
    dt = values.get(dt_name, DT.default)     # chapters without a dt knob run at the paper's
    need = memory_need(chapter, values[t_name], dt)
    if available is None:
        available = psutil.virtual_memory().available
    if need > MEMORY_FRACTION * available:
        raise ParameterError(
            f"parameters {t_name!r} = {values[t_name]:g} s and {dt_name!r} = {dt:g} s of {chapter} "
            f"need about {need / 2 ** 30:.1f} GiB ({values[t_name] / dt:.3g} steps), more than "
            f"{MEMORY_FRACTION:.0%} of the {available / 2 ** 30:.1f} GiB available: "
            f"shorten {t_name!r} or enlarge {dt_name!r}")
    return need
