"""The knobs that several chapters share, each declared once with its one name.

A chapter takes a knob from here as it is, or with its own default
(:func:`pvdse_helpers.config.chapter.with_default`); its range, unit and meaning stay
the same everywhere. One quantity has one name: the identification noise is always the
standard deviation ``ident_noise_std``, the measurement noise always the variance
``R_var``, the identification window always ``ident_window``.
"""
from __future__ import annotations

from .knob import Knob

SYSTEM_NAMES = ("single_stage", "two_stage")
UNIT_NAMES = tuple(f"PV{i}" for i in range(1, 8))
METHODS = ("single", "stls")
ENGINES = ("numba", "filterpy")
VARIANTS = ("julier", "paper")

FAST = Knob("fast", "bool", False, meaning="quick build")

DT = Knob("dt", "float", 1e-4, unit="s", low=1e-6, high=1e-3, paper=1e-4,
          meaning="integration step and sample time")

SEED = Knob("seed", "int", 0, low=0, high=2 ** 31 - 1, meaning="seed of the excitation and the noise")

N_SEEDS = Knob("n_seeds", "int", 5, low=1, high=1000, meaning="Monte-Carlo seeds")

SYSTEMS = Knob("systems", "strs", ["two_stage", "single_stage"], choices=SYSTEM_NAMES,
               meaning="systems")

# --- identification (Section III) -------------------------------------------------
GAMMA = Knob("gamma", "float", None, low=1, high=1e4, optional=True,
             none_means="the estimation default (15)",
             meaning="sparsity factor of Algorithm 1 (below 1 it removes every term)")

GAMMAS = Knob("gammas", "floats", [5, 8, 10, 15, 20, 25, 30], low=1, high=1e4,
              meaning="sparsity factors of Algorithm 1 swept")

METHOD = Knob("method", "str", None, choices=METHODS, optional=True,
              none_means='the estimation default ("stls")',
              meaning='Algorithm 1 variant: "single" (one pass, as printed) or "stls" (re-fitted)')

IDENT_WINDOW = Knob("ident_window", "float", None, unit="s", low=0.01, high=5, paper=0.5,
                    optional=True, none_means="the estimation default (the paper's 0.5 s)",
                    meaning="identification window")

IDENT_NOISE_STD = Knob("ident_noise_std", "float", None, unit="A or V", low=0, high=10,
                       optional=True, none_means="the estimation default (0.1)",
                       meaning="std of the sensor noise on every state of the identification data")

SAVGOL_WINDOW = Knob("savgol_window", "int", None, unit="samples", low=5, high=2001, odd=True,
                     optional=True, none_means="the estimation default (51)",
                     meaning="Savitzky-Golay window")

SAVGOL_ORDER = Knob("savgol_order", "int", 3, low=1, high=10,
                    meaning="Savitzky-Golay polynomial order (below the window)")

SETTLE = Knob("settle", "float", 0.2, unit="s", low=0, high=5,
              meaning="excited time dropped before the identification window")

# --- estimation (Section IV-V) ------------------------------------------------------
R_VAR = Knob("R_var", "float", 1e-2, unit="V^2", low=0, low_open=True, high=100, paper=1e-2,
             meaning="measurement-noise variance of each of Vod, Voq, Vdc")

PMU = Knob("pmu", "bool", False,
           meaning="headline run with PMU-rate measurements interpolated to dt (Section V-A)")

PMU_PERIOD = Knob("pmu_period", "float", 0.01, unit="s", low=1e-6, high=1, paper=0.01,
                  meaning="PMU reporting period (at least dt)")

T_ESTIMATE = Knob("t_estimate", "float", 2.0, unit="s", low=0.001, high=100,
                  meaning="length of each estimation record")

# Memory of a record, estimated from what a run keeps per sample for one unit of n = 8
# states, m = 7 inputs and p = 3 outputs, as 8-byte floats: the truth, its derivative and
# the estimate (3n), the estimate's covariance (n^2, for NEES), the inputs and the
# controller states (2m), the measurements and innovations (2p): 108 floats, rounded up
# to 1 kB for the copies numpy makes on the way.
BYTES_PER_SAMPLE = 1024
MAX_RECORD_BYTES = 4 * 2 ** 30


def check_record_memory(values: dict, t_name: str = "t_end", dt_name: str = "dt", factor: int = 1):
    """Refuse a horizon and step whose record would not fit, with the estimate."""
    from ..validation import ParameterError

    dt = values.get(dt_name, DT.default)     # chapters without a dt knob run at the paper's
    n = values[t_name] / dt
    need = n * BYTES_PER_SAMPLE * factor
    if need > MAX_RECORD_BYTES:
        raise ParameterError(
            f"parameters {t_name!r} = {values[t_name]:g} s and {dt_name!r} = {dt:g} s "
            f"give {n:.3g} samples, about {need / 2 ** 30:.1f} GiB of records "
            f"(limit {MAX_RECORD_BYTES / 2 ** 30:.0f} GiB): shorten {t_name!r} or enlarge {dt_name!r}")
