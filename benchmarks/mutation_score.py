"""Mutation scores of the science's core modules, each under its own covering tests.

mutmut 3 (``benchmarks/requirements-mutation.txt``; not part of the build or of CI)
changes one operator, constant, argument or statement of a function at a time (a
mutant) and runs the tests that reach that function: a mutant is killed when a test
fails, survives when they all pass. For each target module below, the checkout's files
(``git ls-files``: tracked and untracked, not ignored) are copied to a temporary folder,
mutmut is told to mutate that module alone and to run only the test files (and the
``-k`` selection) of :data:`TARGETS` (without the slow and real-book tests), it runs
there on one worker under ``nice``, and the folder is removed: the checkout is never
touched (``mutants/`` is in ``.gitignore`` for a manual ``mutmut run`` all the same).

Per module one line: mutants, killed, timeout, survived, no tests (no selected test
reaches the function), equivalent (a survivor listed in :data:`EQUIVALENT`: it cannot
change behaviour), the score ``(killed + timeout) / (mutants - equivalent)`` and the
run's wall and CPU time (mutmut and its pytest processes). ``--survivors`` prints each
surviving mutant's diff.

Usage (from a checkout, with mutmut installed)::

    python benchmarks/mutation_score.py                 # every target, in order
    python benchmarks/mutation_score.py --only metrics validation
    python benchmarks/mutation_score.py --only metrics --survivors
    python benchmarks/mutation_score.py --only paper/observability   # not the core observability
    python benchmarks/mutation_score.py --list

Measured on 2026-12-24 at commit 0caadab (one worker, nice 15, on the shared two-core
machine with another test run beside it; wall and CPU time of the whole mutmut run)::

    module                     mutants  killed  timeout  survived  equivalent  score    wall   cpu
    metrics.py                     614     587        0         1          26   99.8 %  142 s   93 s
    knobs/knob.py                  221     216        0         0           5  100.0 %   57 s   38 s
    validation.py                  139     139        0         0           0  100.0 %   24 s   19 s
    observability.py               771     744        0         0          27  100.0 %  162 s  129 s
    paper/methods.py               876     857        0         0          19  100.0 %  350 s  237 s
    provenance.py                  391     391        0         0           0  100.0 %   82 s   51 s
    cache.py                       214     195        0         0          19  100.0 %   52 s   43 s
    claimdata/ledger.py            571     560        0         0          11  100.0 %  153 s  127 s
    estimate/health.py             454     429        5         4          16   99.1 %  130 s  110 s

The science's rule modules, measured on 2026-12-24 the same way, each at the commit that
added its tests (the last column)::

    module                     mutants  killed  timeout  survived  equivalent  score    wall   cpu  commit
    paper/estimation.py            485     475        0         0          10  100.0 %  245 s  150 s  ff3ef70
    paper/sparsity.py              545     536        0         0           9  100.0 %  207 s  203 s  fe23777
    paper/noise.py                 252     251        0         0           1  100.0 %  214 s  112 s  86ad0ad
    paper/grid_resistance.py       784     759        0         0          25  100.0 %  445 s  314 s  f267ead
    paper/microgrid.py             201     196        0         0           5  100.0 %   46 s   46 s  591f34c
    paper/observability.py         427     423        0         0           4  100.0 %  126 s  124 s  9e80a2c
    paper/models.py                494     490        0         0           4  100.0 %  134 s  124 s  c48cb6b
    paper/identification.py        918     912        0         0           6  100.0 %  872 s  241 s  ee6c4a8
    paper/noise_statistics.py      703     699        0         0           4  100.0 %  846 s  222 s  c3eeef8

No survivor of these stands: each was killed by a test or is listed in :data:`EQUIVALENT`
with its reason.

The identification modules, measured on 2026-12-24 the same way, each at the commit in
the last column (with another mutation run beside it)::

    module                     mutants  killed  timeout  survived  equivalent  score    wall   cpu  commit
    identify/algorithm1.py         238     228        0         2           8   99.1 %  349 s   74 s  5c5abbd
    identify/selection.py          904     768        3        67          66   92.0 %  1522 s  591 s  63d1daa

Their survivors, neither equivalent nor killed:

* ``Algorithm1._reduce``: the ConvergenceWarning's ``stacklevel`` 1 or 3 instead of 2
  (where the warning points, which mutmut's wrappers hide, as for ``nis_health``).
* ``ContributionSelection`` (67, not yet killed): comparisons taken with ``>=`` or ``<=``
  (the knee, the exchange's gain, the held-out check, the warning's share; equal only at
  exact ties); the fallbacks for a Gram matrix Cholesky refuses or a pivot ``<= 0``
  (``lstsq``, ``pinv``, ``gii``), which no selected test reaches; the residual left inside
  a singular triangle (``r @ r``: the strict xfail of
  ``tests/test_identify_selection_rules.py``); the exchange's bounds and constants (two
  exchanges per kept term, the minimum gain, the near-collinearity filter ``ok``, the
  Cholesky correction's sign); the floor passed to ``_eliminate`` and ``_refine``; a
  derivative that never varies (``tss or 2.0``, ``std() and 1.0``); ties' order
  (argsort's kind); the knee counted as ``b != 1``, the verbose count as ``b == 0`` (the
  test's record keeps one of two terms); and the warnings' ``stacklevel``.

The estimation and simulation modules, measured on 2026-12-24 the same way, each at the
commit in the last column; no survivor of the first three stands either::

    module                     mutants  killed  timeout  survived  equivalent  score    wall   cpu  commit
    estimate/settings.py           470     466        0         0           4  100.0 %  110 s   95 s  92273a2
    estimate/reference.py          341     330        0         0          11  100.0 %  510 s  208 s  204467a
    estimate/adaptive.py           227     223        0         0           4  100.0 %  155 s   60 s  204467a
    simulate.py                   1096    1012        6        75           0   92.9 % 1565 s  504 s  204467a

``simulate.py``'s row is its run at 204467a, before its EQUIVALENT entries and the tests
added since for its survivors (not measured again): the defaults of ``simulate``, ``measure``,
``pmu_resample`` and ``identification_run``, the arguments ``identification_run`` passes
on, the excitation's phases, reference events alone and two events at a later step, the
bar's words and chunks, ``pmu_resample``'s edges. Three of its mutants (an event past the
end let through by ``Scenario.validate``) crash the compiled loop, which writes past the
record (status ``segfault``, counted as not killed).

The five survivors of the first table, neither equivalent nor killed:

* ``metrics.time_to_error_band``: the step of a one-sample record taken as 2 s instead of
  1 s; the fallback is arbitrary (a single sample has no step) and no test pins it.
* ``health.integrated_autocorrelation_time``: the first lag found with ``rho < 0`` instead
  of ``rho <= 0``; they differ only where the FFT gives an autocorrelation of exactly 0.0.
* ``health.nis_health``: a gap of exactly ``max_gap_s (1 + 1e-9)`` flagged (``>=``); the
  tolerance's own edge.
* ``health.nis_health``: the warning's ``stacklevel`` 1 or 4 instead of 3: where the
  warning points, which mutmut's wrappers (extra frames) hide from any test run under it.
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "pvdse_helpers"
#: the tests left out of every run: long ones and the real book's build
MARKERS = "not slow and not real_book"
#: the score each module is held to
MIN_SCORE = 85.0

#: module -> the test files that cover it (cheapest module first)
TARGETS = {
    "pvdse_helpers/metrics.py": ("tests/test_metrics.py",),
    "pvdse_helpers/knobs/knob.py": ("tests/test_knobs_knob.py", "tests/test_knob_bounds.py"),
    "pvdse_helpers/validation.py": ("tests/test_validation.py",),
    "pvdse_helpers/observability.py": ("tests/test_observability.py",),
    # not the test that loads a core with busy processes (the re-identification's CPU time)
    "pvdse_helpers/paper/methods.py": ("tests/test_paper_methods.py", "tests/test_methods.py",
                                       "-k", "not under_load"),
    "pvdse_helpers/provenance.py": ("tests/test_provenance.py", "tests/test_harness.py"),
    "pvdse_helpers/cache.py": ("tests/test_cache.py", "tests/test_cache_damage.py"),
    "pvdse_helpers/claimdata/ledger.py": ("tests/test_claimdata_ledger.py", "tests/test_paper.py"),
    # the rule's cases only: the book's Monte Carlo runs (a minute of filters) and the
    # false-alarm rates (200 records each, half a minute) would make every looping mutant
    # run for many minutes before its timeout
    "pvdse_helpers/estimate/health.py": ("tests/test_estimate_health.py", "-k",
                                         "not monte_carlo and not false_alarm_rate"),
    "pvdse_helpers/paper/estimation.py": ("tests/test_paper_estimation.py", "tests/test_paper_rules.py",
                                          "tests/test_paper_statements.py", "tests/test_studies_streams.py"),
    "pvdse_helpers/paper/noise.py": ("tests/test_paper_noise.py", "tests/test_paper_rules.py",
                                     "tests/test_studies_streams.py"),
    "pvdse_helpers/paper/observability.py": ("tests/test_paper_observability.py", "tests/test_paper_rules.py"),
    "pvdse_helpers/paper/models.py": ("tests/test_paper_models.py", "tests/test_paper_rules.py"),
    # and the rules' cases of test_studies_microgrid, not its cases (each of them simulates the grid)
    "pvdse_helpers/paper/microgrid.py": ("tests/test_paper_microgrid.py", "tests/test_studies_microgrid.py", "-k",
                                         "not test_studies_microgrid or tracking_rule or microgrid_claims"),
    # and the readings by hand of test_studies, not its cases (each of them runs the filters)
    "pvdse_helpers/paper/grid_resistance.py": ("tests/test_paper_grid_resistance.py",
                                               "tests/test_paper_statements.py", "tests/test_studies.py",
                                               "-k", "not test_studies or error_readings_by_hand"),
    # and the rule's cases of test_studies, not its sweeps (each of them runs the filters)
    "pvdse_helpers/paper/sparsity.py": ("tests/test_paper_sparsity.py", "tests/test_studies.py", "-k",
                                        "not test_studies or five_is_judged or five_and_best"),
    # not the chapter 01 model rule of test_paper_rules (it builds the plant's checks, 9 s)
    "pvdse_helpers/paper/identification.py": ("tests/test_paper_identification.py", "tests/test_paper_rules.py",
                                              "-k", "not model_rules_read_the_plant"),
    # and the hand-made cases of test_studies_noise_statistics, not its cases on the study (42 s of filters)
    "pvdse_helpers/paper/noise_statistics.py": ("tests/test_paper_noise_statistics.py",
                                                "tests/test_studies_noise_statistics.py", "-k",
                                                "not test_studies_noise_statistics or nees_claim_needs or "
                                                "beating_the_fixed or microgrid_claim_judges or "
                                                "memory_and_microgrid_facts"),
    # the threshold's and the optimizer's cases of test_identify, not its libraries' and
    # identify()'s cases on the plants (each of them simulates or fits a plant)
    "pvdse_helpers/identify/algorithm1.py": ("tests/test_identify_algorithm1_rules.py",
                                             "tests/test_optimizer_contract.py", "tests/test_identify.py", "-k",
                                             "not test_identify.py or threshold or single_method or stls "
                                             "or least_squares or rejects_bad_gamma"),
    # not the cases of test_selection on the variant plants (each of them simulates a plant)
    "pvdse_helpers/identify/selection.py": ("tests/test_identify_selection_rules.py", "tests/test_selection.py",
                                            "tests/test_optimizer_contract.py", "-k",
                                            "not exchange_step and not stiff_ac and not conditioned_library"),
    # the settings' own rules only: every filter test builds settings too, but runs a filter
    "pvdse_helpers/estimate/settings.py": ("tests/test_estimate_settings_rules.py",),
    # the engine on two-state linear systems only: the engines' comparisons on the plant
    # (test_estimate*) compile the numba engine and run thousands of steps
    "pvdse_helpers/estimate/reference.py": ("tests/test_estimate_reference_rules.py",),
    # the recursions step by step, not the convergence runs (thousands of steps each)
    "pvdse_helpers/estimate/adaptive.py": ("tests/test_estimate_adaptive_rules.py", "-k",
                                           "not find_the_true_noise"),
    # the simulator's own tests and rules, all of them: short runs, seconds in all once its
    # loop is compiled
    "pvdse_helpers/simulate.py": ("tests/test_simulate.py", "tests/test_simulate_rules.py"),
}

#: module -> {(function, the mutant's changed line(s)): why it cannot change behaviour}.
#: A mutant is keyed by its function's name and its added lines (stripped, joined by
#: " | "), not by mutmut's number, which shifts whenever the function changes.
_OTHER_FLOAT = "the other operand is float64, so the difference is the same float64 array"
_SOLVE = "np.linalg.solve computes in the common type of its operands, float64"
_EINSUM = "einsum's subscripts are labels: upper case names the same contraction"
_FMT_TEXT = "_fmt writes text (and None) with repr too"
_INT_A = "A meets only the float C (C @ A) and the division by rho: float64 either way"
_INT_C = "C meets only the float A (C @ A) and its row norms (C / |C|): float64 either way"
_SCALE = "the scale only multiplies or divides float arrays: float64 either way"
_UV = "svd tests compute_uv for truth only"
_POWERS = ("z joins x and u; z ** float(p), sin and cos of integers are the floats of the "
           "float64 copy")
_FD = "x enters through x +- e (e float) and |x_j|: the same floats"
_TRAJ = ("t enters through float(t[1] - t[0]) and its own entries, x and u through "
         "model_jacobian (which converts them) and mean |x|: the same values")
_CODEC = "codec names are case-insensitive: 'UTF-8' is 'utf-8'"
_TMP = ("the temporary file only has to sit beside the entry under another name that does "
        "not end in .json (os.replace then swaps it in)")
_ASCII_JSON = ("the file is written by json.dumps, which escapes every non-ASCII character: "
               "ASCII reads alike in any locale's encoding")
_LOADER = ("libyaml's and PyYAML's own safe loader read the same document (only the "
           "speed differs, which no test times)")
_LIBYAML = "this PyYAML has libyaml's CSafeLoader: the fallback is never taken"
_INF = "v is +inf or -inf here: any threshold between them tells them apart alike"
_CENTRED = "v is centred (v - mean) into float64 before any other use"
_NEGATIVE_LAG = ("the lags of a centred sequence sum to -1/2, so some rho_k < 0; where only "
                 "rho_1 is, both branches give tau = max(1, 1 + 2 (-1/2)) = 1")
_NIS_FLOAT = ("the NIS enters through isfinite, np.where(finite, nis, 0.0) and float sums, and "
              "the autocorrelation converts it: the same floats")
_FLOAT_SERIES = "a ratio of float Series is float64: to_numpy() gives the same array"
_RG_COLUMN = "judge reads every column but 'linearization_independent' as the adaptation rule"
_AT_END = ("the branch runs only when the events have after_reid_at_end: get's default is "
           "never used")
_STREAM_ARG = "_stream_line does not read its stream argument"
_PLAIN = "a second 'plain' writes the same rows under the same keys"
_TWO_AXES = "for the (N, n) arrays the function takes (einsum 'ki'), shape[1:] == shape[-1:]"
_NAN = "float() reads 'NAN' as NaN too"
_ASTYPE = "pandas' astype(None) is float64 too"
_PIVOT_FLOAT = "the pivot table's means are float64: to_numpy() gives the same array"
_READING_FLOAT = ("x and x_hat enter through x - x_hat and its norms, means and sums: integer records "
                  "give the same floats")
_STREAM_LEVEL = "the stream is stream_errors' first level (its documented index), which xs reads by default"
_STD_ONE = "pandas' std (ddof=1) of one value is NaN too"
_LABELLED = "the errors are the named definitions, each of which ERROR_LABELS labels: the default is never used"
_SE_GIVEN = ("the seed errors are given: rg_stream_summary reads the case and the error only to make them "
             "when they are not")
_ALTS_NEVER_EMPTY = "the other named definitions are always alternatives: the list is never empty"
_INF_TEXT = "float() reads 'INF' as inf too"
_UKF_START = ("the filter is built for its sigma points and its fx alone, which its initial state "
              "and covariance do not enter")
_SIGNED_NONE = ("absolute is read for truth only (threshold_relative's and rule_on_printed_tables' "
                "'if absolute'): None is the signed reading, as False")
_ONE_OTHER = "METHOD_WORDS has two modes: there is at most one other, so the join never puts a separator"
_ONE_VARIANT = ("by_variant holds one table at most (R from the innovation): the join never puts a "
                "separator")
_CF_NONE_S = "check_finite is read for truth: None is False"
_CF_TRUE_S = ("the library and derivatives are finite (pysindy's fit checks them): the finiteness "
              "check passes")
_GELSD_S = ("gelsd and gelsy both give the minimum-norm least-squares solution: only the rounding "
            "differs, as in the re-statement of the rule the tests compare with")
_ORDER_S = "sy scales every contribution of the equation alike: argsort and argmin give the same order"
_QR_RIGHT = "qr_multiply's mode defaults to 'right'"
_PYSINDY_FLOAT = "pysindy's fit hands _reduce float64 arrays (check_X_y and _preprocess_data)"
_ROBUST_KNOWN = "robust is checked against ROBUST_UPDATES, each of which ROBUST_WORDS names: the default is never used"
_R_OVER_ONE = ("w is 1, sqrt(c2 / nis) < 1 or 0: at w = 1 the update with R / 1.0 (the same matrix) "
               "is the plain one")
_STATUS_ONE = "_diverged names the covariance for status 1: it reads neither the index nor the names"
_DIVERGED_BOUND = "_diverged reads the settings only for status 3 (the bound it names)"
_SQUARE = "Q and R are square (the settings and run_ukf check them n x n and m x m)"
_INT64 = "numpy 2's default integer is int64: an array of Python ints is int64 without the dtype"
_Z0 = "z0 enters through its shape and Z[0] = z0, a float64 array: ints give the same floats"
_XDOT = ("each segment's xdot then runs to the end, and each later segment overwrites it from its "
         "own first step: the same array")
_PMU_SAMPLES = ("the PMU instants t[idx] are samples of t itself, which side='right' already counts as "
                "reached: a tolerance of 1e-12 or 2e-12 of 1 s or of the record's end moves no sample past "
                "the next one")
EQUIVALENT: dict = {
    "pvdse_helpers/metrics.py": {
        ("_pair", "def _pair(x, x_hat, start=1):"): "every caller passes start",
        ("_pair", "x_hat = np.asarray(x_hat, dtype=None)"):
            "x_hat enters only through x - x_hat, x float64: " + _OTHER_FLOAT,
        ("_pair", "x_hat = np.asarray(x_hat, )"):
            "x_hat enters only through x - x_hat, x float64: " + _OTHER_FLOAT,
        ("_safe_div", "b = np.asarray(b, dtype=None)"):
            "every caller's denominator is already a float64 norm, range or mean",
        ("_safe_div", "b = np.asarray(b, )"):
            "every caller's denominator is already a float64 norm, range or mean",
        ("time_to_error_band",
         "e = np.abs(np.asarray(x, dtype=None) - np.asarray(x_hat, dtype=float))"): _OTHER_FLOAT,
        ("time_to_error_band",
         "e = np.abs(np.asarray(x, ) - np.asarray(x_hat, dtype=float))"): _OTHER_FLOAT,
        ("time_to_error_band",
         "e = np.abs(np.asarray(x, dtype=float) - np.asarray(x_hat, dtype=None))"): _OTHER_FLOAT,
        ("time_to_error_band",
         "e = np.abs(np.asarray(x, dtype=float) - np.asarray(x_hat, ))"): _OTHER_FLOAT,
        ("normalised_errors", 'out[nm] = float("NAN")  # undefined for a state that is '
                              'constant or zero; reported as such'):
            _NAN,
        ("nees", "e = np.asarray(x_true, dtype=None) - np.asarray(x_hat, dtype=float)"): _OTHER_FLOAT,
        ("nees", "e = np.asarray(x_true, ) - np.asarray(x_hat, dtype=float)"): _OTHER_FLOAT,
        ("nees", "e = np.asarray(x_true, dtype=float) - np.asarray(x_hat, dtype=None)"): _OTHER_FLOAT,
        ("nees", "e = np.asarray(x_true, dtype=float) - np.asarray(x_hat, )"): _OTHER_FLOAT,
        ("nees", "P = np.asarray(P, dtype=None)"): _SOLVE,
        ("nees", "P = np.asarray(P, )"): _SOLVE,
        ("nees", "if P.shape != e.shape + e.shape[+1:]:"): _TWO_AXES,
        ("nees", 'raise ParameterError(f"P must have shape {e.shape + e.shape[+1:]}, '
                 'got {P.shape}")'): _TWO_AXES,
        ("nees", 'return np.einsum("KI,KI->K", e, np.linalg.solve(P, e[..., None])[..., 0])'):
            _EINSUM,
        ("nis", "nu = np.asarray(innovation, dtype=None)"): _SOLVE + "; einsum casts nu to it",
        ("nis", "nu = np.asarray(innovation, )"): _SOLVE + "; einsum casts nu to it",
        ("nis", "S = np.asarray(S, dtype=None)"): _SOLVE,
        ("nis", "S = np.asarray(S, )"): _SOLVE,
        ("nis", "if S.shape != nu.shape + nu.shape[+1:]:"): _TWO_AXES,
        ("nis", 'raise ParameterError(f"S must have shape {nu.shape + nu.shape[+1:]}, '
                'got {S.shape}")'): _TWO_AXES,
        ("nis", 'return np.einsum("KI,KI->K", nu, np.linalg.solve(S, nu[..., None])[..., 0])'):
            _EINSUM,
    },
    "pvdse_helpers/paper/estimation.py": {
        ("tracking_evidence", 'worst = sub["worst rmse / range"].astype(None)'): _ASTYPE,
        ("tracking_evidence", 'frac = float(c["NEES inside 95 % bounds"].iloc[0]) if "NEES inside 95 % '
                              'bounds" in c else float("NAN")'): _NAN,
        ("tracking_evidence", 'mean_nees = float(c["mean NEES"].iloc[0]) if "mean NEES" in c else '
                              'float("NAN")'): _NAN,
        ("record_estimation_claims", "ukf_obj = est.make_filterpy_ukf(model, None, np.eye(7), settings)"):
            _UKF_START,
        ("record_estimation_claims", "ukf_obj = est.make_filterpy_ukf(model, tr1.x[1], np.eye(7), settings)"):
            _UKF_START,
        ("record_estimation_claims", "ukf_obj = est.make_filterpy_ukf(model, tr1.x[0], None, settings)"):
            _UKF_START,
        ("record_estimation_claims", "ukf_obj = est.make_filterpy_ukf(model, tr1.x[0], np.eye(8), settings)"):
            _UKF_START,
        ("record_estimation_claims", "sig_ok = pts.num_sigmas() == 15 and bool(np.allclose(pts.Wm, 1 / 15)) "
                                     "or bool(np.allclose(pts.Wc, 1 / 15))"):
            "JulierSigmaPoints' Wc is its Wm, and the 7 states always give 15 points",
        ("record_estimation_claims", "xs, us = tr1.x[101], tr1.u[100]"):
            "fx is a function of (x, u): whether it is Euler's step is tested alike at any point",
        ("record_estimation_claims", "xs, us = tr1.x[100], tr1.u[101]"):
            "fx is a function of (x, u): whether it is Euler's step is tested alike at any point",
    },
    "pvdse_helpers/paper/models.py": {
        ("q_term_ratio", 'ratio = float(w.mean() / wo.mean()) if wo.mean() > 0 else (0.0 if w.mean() == 0 else '
                         'float("INF"))'): _INF_TEXT,
        ("q_term_record_ratios", 'return [float(a / b) if b > 0 else float("INF") for a, b in zip(w, wo) if not '
                                 '(a == 0 and b == 0)]'): _INF_TEXT,
        ("record_model_claims", 'worst = float(entries["relative difference [1]"].max()) if (len(entries)) or '
                                'True else float("nan")'): "the max of an empty column is NaN too",
        ("record_model_claims", 'worst = float(entries["relative difference [1]"].max()) if len(entries) else '
                                'float("NAN")'): _NAN,
    },
    "pvdse_helpers/paper/microgrid.py": {
        ("consistency_words", "lv = np.asarray(levels, dtype=None)"):
            "the levels are numbers (NEES over n): their min and max compare alike in their own type",
        ("consistency_words", "lv = np.asarray(levels, )"):
            "the levels are numbers (NEES over n): their min and max compare alike in their own type",
        ("_claim", 'def _claim(rec, cid, tables, head, units, states, what, factor, extra="XXXX"):'):
            "both callers pass extra",
        ("_claim", "worst = r.idxmax() if np.isfinite(r.to_numpy(dtype=None)).any() else units[0]"):
            _FLOAT_SERIES,
        ("_claim", "v = r.to_numpy(dtype=None)"): _FLOAT_SERIES,
    },
    "pvdse_helpers/paper/grid_resistance.py": {
        ("error_readings", "x = np.asarray(x, dtype=None)"): _READING_FLOAT,
        ("error_readings", "x = np.asarray(x, )"): _READING_FLOAT,
        ("error_readings", "e = x - np.asarray(x_hat, dtype=None)"): _READING_FLOAT,
        ("error_readings", "e = x - np.asarray(x_hat, )"): _READING_FLOAT,
        ("paper_scale_table", "estimates, errors = case.stream_estimates[stream], "
                              "case.stream_errors.xs(stream, level=None)"): _STREAM_LEVEL,
        ("paper_scale_table", "estimates, errors = case.stream_estimates[stream], "
                              "case.stream_errors.xs(stream, )"): _STREAM_LEVEL,
        ("_seed_errors", "return e.assign(seed=None, stream=case.stream).set_index("):
            "the case's own seed is one row per filter either way: no rule reads the seed's label",
        ("rg_stream_summary", 'row[name + " (std)"] = float(c[name].std(ddof=1)) if (len(c) > 1) or True '
                              'else float("nan")'): _STD_ONE,
        ("rg_stream_summary", 'row[name + " (std)"] = float(c[name].std(ddof=1)) if len(c) >= 1 else '
                              'float("nan")'): _STD_ONE,
        ("rg_stream_summary", 'row[name + " (std)"] = float(c[name].std(ddof=1)) if len(c) > 1 else '
                              'float("NAN")'): _NAN,
        ("record_rg_claims", "lab = label.get(error, None)"): _LABELLED,
        ("record_rg_claims", "lab = label.get(error)"): _LABELLED,
        ("record_rg_claims", "lab = label.get(error, )"): _LABELLED,
        ("record_rg_claims", 'alts.update({label.get(nm, None): float(e.loc[(f, "after the step"), nm])'):
            _LABELLED,
        ("record_rg_claims", 'alts.update({label.get(nm): float(e.loc[(f, "after the step"), nm])'): _LABELLED,
        ("record_rg_claims", 'alts.update({label.get(nm, ): float(e.loc[(f, "after the step"), nm])'): _LABELLED,
        ("record_rg_claims", '**{label.get(nm, None): bool(e.loc[(FILTERS[0], "after re-identification"), nm]'):
            _LABELLED,
        ("record_rg_claims", '**{label.get(nm): bool(e.loc[(FILTERS[0], "after re-identification"), nm]'):
            _LABELLED,
        ("record_rg_claims", '**{label.get(nm, ): bool(e.loc[(FILTERS[0], "after re-identification"), nm]'):
            _LABELLED,
        ("record_rg_claims", "summary = rg_stream_summary(None, se, error, factor)"): _SE_GIVEN,
        ("record_rg_claims", "summary = rg_stream_summary(case, se, None, factor)"): _SE_GIVEN,
        ("record_rg_claims", "near = [READING_LABELS[nm] for nm in scales.index[scales.near_both.to_numpy("
                             "dtype=None)]]"): "near_both is a bool column: to_numpy() gives the same mask",
        ("record_rg_claims", 'paper_ratio = scales["paper ratio"].iloc[1]'):
            "every row of the table holds the same paper ratio",
        ("record_rg_claims", '+ (", ".join(f"{k} {v:.3g}" for k, v in alts.items()) or "XXnone runXX")'):
            _ALTS_NEVER_EMPTY,
        ("record_rg_claims", '+ (", ".join(f"{k} {v:.3g}" for k, v in alts.items()) or "NONE RUN")'):
            _ALTS_NEVER_EMPTY,
    },
    "pvdse_helpers/paper/observability.py": {
        ("record_observability_claims", 'lin = needs_vdc(tests["single_stage"], None, meas["single_stage"])'):
            "needs_vdc on the linearisation reads no trajectory test",
        ("record_observability_claims", 'phys = needs_vdc(None, traj, meas["single_stage"], model="physics")'):
            "needs_vdc on a model's trajectory reads no linearisation's table",
        ("record_observability_claims", 'per_seed = {int(seed): dict(ok=needs_vdc(None, traj, meas["single_stage"], '
                                        'model="identified"),'):
            "needs_vdc on a model's trajectory reads no linearisation's table",
        ("record_observability_claims", 'sv=float(np.median(r_ac.smallest)) if r_ac is not None else '
                                        'float("NAN"))}'): _NAN,
    },
    "pvdse_helpers/paper/identification.py": {
        ("threshold_readings", "removed_printed = {g: threshold_removals(model, g, absolute=None) for g in gammas}"):
            _SIGNED_NONE,
        ("threshold_readings", "printed_wrong = rule_on_printed_tables(ledger, tables, absolute=None)"): _SIGNED_NONE,
        ("record_threshold_rule", "ok_pr, ours_pr, wrong_pr = judge(None)"): _SIGNED_NONE,
        ("record_spurious_removed", '+ "XXXX".join(f", the {METHOD_WORDS[m]} in {sum(f)}" for m, f in '
                                    'others.items())'): _ONE_OTHER,
        ("physics_over_draws", 'return d.groupby("method", sort=None).agg('): "groupby tests sort for truth only",
        ("recovered_by_data", 'return full_table.groupby("data", sort=None)["recovers"].any()'):
            "groupby tests sort for truth only",
    },
    "pvdse_helpers/paper/noise_statistics.py": {
        ("record_adaptive_claims", 'STREAM_WORDS[s]: g for s, g in streams.groupby("stream", sort=None) if s != '
                                   '"every_step"}'): "groupby tests sort for truth only",
        ("record_adaptive_claims", '+ "XXXX".join(f"; {k}: {ns.ratio_at(g, method, big, small):.3g}" for k, g in '
                                   'by_variant.items())'): _ONE_VARIANT,
        ("record_adaptive_claims", '+ "XXXX".join(f"; {k}: {beats(g, method)[1]:.4g}" for k, g in '
                                   'by_variant.items())'): _ONE_VARIANT,
        ("record_adaptive_claims", 'f"{nees_consistent_and_closer(g, None)[2]:.3g}" for k, g in by_stream.items()),'):
            "the third value, the fixed filter's factor, does not read the method",
    },
    "pvdse_helpers/paper/noise.py": {
        ("_by_variant", 'return {v: g.groupby("sigma")[error].mean() for v, g in runs.groupby("variant", '
                        'sort=None)}'): "groupby tests sort for truth only",
    },
    "pvdse_helpers/paper/sparsity.py": {
        ("best_gamma", 'return float("NAN"), float("nan"), []'): _NAN,
        ("best_gamma", 'return float("nan"), float("NAN"), []'): _NAN,
        ("five_against_best", "if not (runs.gamma != 5.0).any():"):
            "a table of gamma = 5 alone has no other gamma to be the best: ok is None either way",
        ("five_against_best", 'per_seed = runs.pivot_table(index="seed", columns="gamma", values=error, '
                              'dropna=None)'): "pivot_table (and its groupby) test dropna for truth only",
        ("five_against_best", "e5 = per_seed[5.0] if (5.0 in per_seed) or True else None"):
            "gamma = 5 was swept (tested above) and pivot_table(dropna=False) keeps its column",
        ("five_against_best", "ratios = (e5 / eb).to_numpy(dtype=None)"): _PIVOT_FLOAT,
        ("five_against_best", "worse = np.where(np.isnan(e5.to_numpy(dtype=None)), True, ratios > 1.0)"):
            _PIVOT_FLOAT,
        ("five_against_best", 'gmean=float(np.exp(np.mean(np.log(finite)))) if len(finite) else '
                              'float("NAN"),'): _NAN,
        ("record_sparsity_claims", 'finite = summ[summ["count"] >= 0]'):
            "a gamma whose runs all diverged has a NaN mean, which passes no plateau test",
    },
    "pvdse_helpers/knobs/knob.py": {
        ("_fmt", "if isinstance(v, bool) and v is None:"):
            "the last line writes a bool and None with str() too",
        ("_fmt", 'return text if any(c in text for c in "XX.einXX") else text + ".0"'):
            "%g never writes an X",
        ("Knob.assignment", "return f\"{self.name} = {_fmt(self.default) if (self.kind != 'str') "
                            "or True else repr(self.default)}\""): _FMT_TEXT,
        ("Knob.assignment", "return f\"{self.name} = {_fmt(self.default) if self.kind != 'XXstrXX' "
                            "else repr(self.default)}\""): _FMT_TEXT,
        ("Knob.assignment", "return f\"{self.name} = {_fmt(self.default) if self.kind != 'STR' "
                            "else repr(self.default)}\""): _FMT_TEXT,
    },
    "pvdse_helpers/observability.py": {
        ("_system", "A = np.asarray(A, dtype=None)"): _INT_A,
        ("_system", "A = np.asarray(A, )"): _INT_A,
        ("_system", "C = np.atleast_2d(np.asarray(C, dtype=None))"): _INT_C,
        ("_system", "C = np.atleast_2d(np.asarray(C, ))"): _INT_C,
        ("_system", "n = A.shape[1]"): "the next line requires A square: shape[0] == shape[1]",
        ("rank_test", "s = np.asarray(scale, dtype=None)"): _SCALE,
        ("rank_test", "s = np.asarray(scale, )"): _SCALE,
        ("rank_test", "sv = np.linalg.svd(O, compute_uv=None)"): _UV,
        ("rank_test", "s = np.linalg.svd(M, compute_uv=None)"): _UV,
        ("rank_test", "sv = sv / sv[0] if sv[0] > 1 else sv"):
            "C's rows have unit length, so sv[0] >= 1 (left alone only where it is 1) or 0",
        ("model_jacobian", "x = np.asarray(x, dtype=None)"): _POWERS,
        ("model_jacobian", "x = np.asarray(x, )"): _POWERS,
        ("model_jacobian", "u = np.asarray(u, dtype=None)"): _POWERS,
        ("model_jacobian", "u = np.asarray(u, )"): _POWERS,
        ("fd_jacobian", "x = np.asarray(x, dtype=None)"): _FD,
        ("fd_jacobian", "x = np.asarray(x, )"): _FD,
        ("subsystem_tests", "sc = None if scale is None else np.asarray(scale, dtype=None)"): _SCALE,
        ("subsystem_tests", "sc = None if scale is None else np.asarray(scale, )"): _SCALE,
        ("trajectory_observability", "t = np.asarray(t, dtype=None)"): _TRAJ,
        ("trajectory_observability", "t = np.asarray(t, )"): _TRAJ,
        ("trajectory_observability", "x = np.asarray(x, dtype=None)"): _TRAJ,
        ("trajectory_observability", "x = np.asarray(x, )"): _TRAJ,
        ("trajectory_observability", "u = np.asarray(u, dtype=None)"): _TRAJ,
        ("trajectory_observability", "u = np.asarray(u, )"): _TRAJ,
        ("trajectory_observability", "s = np.maximum(np.mean(np.abs(x), axis=0), 1.0) if scale is "
                                     "None else np.asarray(scale, None)"): _SCALE,
        ("trajectory_observability", "s = np.maximum(np.mean(np.abs(x), axis=0), 1.0) if scale is "
                                     "None else np.asarray(scale, )"): _SCALE,
        ("trajectory_observability", "sv = np.linalg.svd(O, compute_uv=None)"): _UV,
    },
    "pvdse_helpers/paper/methods.py": {
        ("seed_ratios", "r = (m[col] / m.before).to_numpy(None) / (p[col] / p.before).to_numpy(float)"):
            _FLOAT_SERIES,
        ("seed_ratios", "r = (m[col] / m.before).to_numpy(float) / (p[col] / p.before).to_numpy(None)"):
            _FLOAT_SERIES,
        ("adaptable", "j = judge(comparison, method, None, stream, after)"): _RG_COLUMN,
        ("adaptable", 'j = judge(comparison, method, "XXadaptableXX", stream, after)'): _RG_COLUMN,
        ("adaptable", 'j = judge(comparison, method, "ADAPTABLE", stream, after)'): _RG_COLUMN,
        ("table_claim", 'j = judge(comparison, key, None, stream, after="after_reid_at_end")'): _RG_COLUMN,
        ("variant_table", '("XXadaptableXX", "after re-identification / physics [1]"))'): _RG_COLUMN,
        ("variant_table", '("ADAPTABLE", "after re-identification / physics [1]"))'): _RG_COLUMN,
        ("_before_span", "return (float(vals.min()), float(vals.max())) if (len(vals)) or True else "
                         "(np.nan, np.nan)"): "the min and max of an empty series are NaN too",
        ("table_claim", 'if rows[rows.event == "Rg"].get("after_reid_at_end", None).notna().any():'): _AT_END,
        ("table_claim", 'if rows[rows.event == "Rg"].get("after_reid_at_end", ).notna().any():'): _AT_END,
        ("table_claim", 'if rows[rows.event == "Rg"].get("after_reid_at_end", rows.before / np.nan)'
                        '.notna().any():'): _AT_END,
        ("table_claim", "lo, hi = _before_span(comparison, None, kind)"):
            "None reads settings.stream, the stream it passes",
        ("record_realtime_claims", 'alt_one = alt_grid = ""'):
            "the recorder takes an empty value as no alternatives",
        ("record_realtime_claims", "head_one = f\"real-time factor per stream: {_stream_line(by_stream, "
                                   "None, 'one_unit')}; \""): _STREAM_ARG,
        ("record_realtime_claims", "head_grid = f\"real-time factor per stream: {_stream_line(by_stream, "
                                   "None, 'grid')}; \""): _STREAM_ARG,
        ("variant_table", 'names = ["plain"] + [v for v in st.edmd_variants if v != "XXplainXX"]'): _PLAIN,
        ("variant_table", 'names = ["plain"] + [v for v in st.edmd_variants if v != "PLAIN"]'): _PLAIN,
        ("variant_table", 'out = pd.DataFrame.from_dict(rows, orient="INDEX")'):
            "pandas reads orient in any case",
    },
    "pvdse_helpers/cache.py": {
        ("gather_records_file", 'data = json.loads(Path(f).read_text(encoding="UTF-8"))'): _CODEC,
        ("write_records", 'tmp = dest.with_name(dest.name + "XX.tmpXX")'): _TMP,
        ("write_records", 'tmp = dest.with_name(dest.name + ".TMP")'): _TMP,
        ("write_records", 'allow_nan=False) + "\\n", encoding=None)'): _ASCII_JSON,
        ("write_records", 'allow_nan=False) + "\\n", )'): _ASCII_JSON,
        ("write_records", 'allow_nan=None) + "\\n", encoding="utf-8")'):
            "json tests allow_nan for truth only",
        ("write_records", 'allow_nan=False) + "\\n", encoding="UTF-8")'): _CODEC,
        ("cache_problem", "manifest = json.loads(man_path.read_text(encoding=None))"): _ASCII_JSON,
        ("cache_problem", 'manifest = json.loads(man_path.read_text(encoding="UTF-8"))'): _CODEC,
        ("cache_problem", 'json.loads(path.read_text(encoding="UTF-8"))'): _CODEC,
        ("cached_manifest", "return json.loads(cache_files(name, paths)[2].read_text(encoding=None))"):
            _ASCII_JSON,
        ("cached_manifest", 'return json.loads(cache_files(name, paths)[2].read_text(encoding="UTF-8"))'):
            _CODEC,
        ("chapter_records", 'return [{**r, "_file": path.name} for r in json.loads(path.read_text('
                            'encoding=None))]'): _ASCII_JSON,
        ("chapter_records", 'return [{**r, "_file": path.name} for r in json.loads(path.read_text('
                            'encoding="UTF-8"))]'): _CODEC,
        ("write_manifest", 'tmp = man_path.with_name(man_path.name + "XX.tmpXX")'): _TMP,
        ("write_manifest", 'tmp = man_path.with_name(man_path.name + ".TMP")'): _TMP,
        ("write_manifest", 'tmp.write_text(json.dumps(manifest, indent=1) + "\\n", encoding=None)'):
            _ASCII_JSON,
        ("write_manifest", 'tmp.write_text(json.dumps(manifest, indent=1) + "\\n", )'): _ASCII_JSON,
        ("write_manifest", 'tmp.write_text(json.dumps(manifest, indent=1) + "\\n", encoding="UTF-8")'):
            _CODEC,
    },
    "pvdse_helpers/claimdata/ledger.py": {
        ("_read_claims", 'loader = getattr(None, "CSafeLoader", yaml.SafeLoader)'): _LOADER,
        ("_read_claims", 'loader = getattr(yaml, "CSafeLoader", None)'): _LIBYAML,
        ("_read_claims", 'loader = getattr(yaml, "CSafeLoader", )'): _LIBYAML,
        ("_read_claims", 'loader = getattr(yaml, "XXCSafeLoaderXX", yaml.SafeLoader)'): _LOADER,
        ("_read_claims", 'loader = getattr(yaml, "csafeloader", yaml.SafeLoader)'): _LOADER,
        ("_read_claims", 'loader = getattr(yaml, "CSAFELOADER", yaml.SafeLoader)'): _LOADER,
        ("_read_claims", 'with open(path, encoding="UTF-8") as fh:'): _CODEC,
        ("to_plain", 'return v if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v >= 0 '
                     'else "-inf"))'): _INF,
        ("to_plain", 'return v if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 1 '
                     'else "-inf"))'): _INF,
        ("_equal", "return math.isclose(fv, fp, abs_tol=1e-12)"): "math.isclose's default rel_tol is 1e-9",
        ("compare", 'target = cmp.get("expected", claim["paper_value"]) if (kind == "equal") or True '
                    'else claim["paper_value"]'):
            "validate_ledger allows 'expected' in an equal rule only",
    },
    "pvdse_helpers/estimate/settings.py": {
        ("_as_cov", "scale = max(float(np.max(np.abs(w))), np.finfo(None).tiny)"):
            "np.finfo(None) is float64's",
        ("UKFSettings.as_rows", 'f"{ROBUST_WORDS.get(self.robust, None)} (\\u03b1 = {self.robust_alpha:g})",'):
            _ROBUST_KNOWN,
        ("UKFSettings.as_rows", 'f"{ROBUST_WORDS.get(self.robust)} (\\u03b1 = {self.robust_alpha:g})",'):
            _ROBUST_KNOWN,
        ("UKFSettings.as_rows", 'f"{ROBUST_WORDS.get(self.robust, )} (\\u03b1 = {self.robust_alpha:g})",'):
            _ROBUST_KNOWN,
    },
    "pvdse_helpers/estimate/reference.py": {
        ("make_filterpy_ukf", "counter = counter if counter is not None else [1]"):
            "without a counter of the caller's the count is kept in a list nothing reads",
        ("_update", 'return nu, S, float("NAN"), 0.0'): _NAN,
        ("_update", "elif w <= 1.0:"): _R_OVER_ONE,
        ("_update", "elif w < 2.0:"): _R_OVER_ONE,
        ("_run_filterpy", "nu, S, nis, w = _update(ukf, y[k], None, meas, mode, c2)"):
            "_update does not read its settings argument",
        ("_run_filterpy", "raise _diverged(1, k, None, t, names, settings) from None"): _STATUS_ONE,
        ("_run_filterpy", "raise _diverged(1, k, 1, t, names, settings) from None"): _STATUS_ONE,
        ("_run_filterpy", "raise _diverged(1, k, 0, t, None, settings) from None"): _STATUS_ONE,
        ("_run_filterpy", "raise _diverged(1, k, 0, t, names, None) from None"): _DIVERGED_BOUND,
        ("_run_filterpy", "raise _diverged(2, k, h, t, names, None)"): _DIVERGED_BOUND,
        ("_run_filterpy", "raise _diverged(5, k, h, t, names, None)"): _DIVERGED_BOUND,
    },
    "pvdse_helpers/estimate/adaptive.py": {
        ("adaptation_arrays", "n, m = Q.shape[1], R.shape[0]"): _SQUARE,
        ("adaptation_arrays", "n, m = Q.shape[0], R.shape[1]"): _SQUARE,
        ("adaptation_arrays", "ADAPT_R_STATISTICS.index(settings.adapt_R_statistic)], dtype=None)"): _INT64,
        ("adaptation_arrays", "ADAPT_R_STATISTICS.index(settings.adapt_R_statistic)], )"): _INT64,
    },
    "pvdse_helpers/simulate.py": {
        ("simulate", "z0 = np.asarray(z0, dtype=None)"): _Z0,
        ("simulate", "z0 = np.asarray(z0, )"): _Z0,
        ("simulate", "k_stop = None"): _XDOT,
        ("simulate", "k_stop = segs[i + 1][0] if (i + 1 < len(segs)) and False else N"): _XDOT,
        ("simulate", "k_stop = segs[i + 1][0] if i + 2 < len(segs) else N"): _XDOT,
        ("pmu_resample", "y2 = y.reshape(len(t), -2)"): "numpy's reshape infers any negative size, -2 as -1",
        ("pmu_resample", "idx = np.clip(np.round((t_pmu - t[0]) / dt).astype(int), None, len(t) - 1)"):
            "t_pmu starts at t[0] and grows: no index is below 0",
        ("pmu_resample", 'pos = np.searchsorted(t[idx], t + 1e-12 / max(1.0, abs(t[-1])), side="right") - 1'):
            _PMU_SAMPLES,
        ("pmu_resample", 'pos = np.searchsorted(t[idx], t + 1e-12 * max(2.0, abs(t[-1])), side="right") - 1'):
            _PMU_SAMPLES,
        ("pmu_resample", 'pos = np.searchsorted(t[idx], t + 1e-12 * max(1.0, abs(t[+1])), side="right") - 1'):
            _PMU_SAMPLES,
        ("pmu_resample", 'pos = np.searchsorted(t[idx], t + 1e-12 * max(1.0, abs(t[-2])), side="right") - 1'):
            _PMU_SAMPLES,
        ("pmu_resample", "out = y2[idx[np.clip(pos, None, None)]]"):
            "the first PMU instant is t[0], which every sample has reached: pos >= 0",
    },
    "pvdse_helpers/estimate/health.py": {
        ("integrated_autocorrelation_time", "v = np.asarray(v, dtype=None)"): _CENTRED,
        ("integrated_autocorrelation_time", "v = np.asarray(v, )"): _CENTRED,
        ("integrated_autocorrelation_time", 'ac = correlate(v, v, method="fft")[n - 1:]'):
            "correlate's default mode is 'full'",
        ("integrated_autocorrelation_time", 'ac = correlate(v, v, mode="full", )[n - 1:]'):
            "correlate's default method 'auto' gives the same correlation, to rounding",
        ("integrated_autocorrelation_time", "k = int(np.argmax(rho[1:] <= 0)) + 1 if (np.any(rho[1:] "
                                            "<= 0)) or True else n"): _NEGATIVE_LAG,
        ("integrated_autocorrelation_time", "k = int(np.argmax(rho[1:] <= 0)) + 1 if np.any(rho[2:] "
                                            "<= 0) else n"): _NEGATIVE_LAG,
        ("integrated_autocorrelation_time", "k = int(np.argmax(rho[1:] <= 0)) + 1 if np.any(rho[1:] "
                                            "< 0) else n"): _NEGATIVE_LAG,
        ("integrated_autocorrelation_time", "k = int(np.argmax(rho[1:] <= 0)) + 1 if np.any(rho[1:] "
                                            "<= 1) else n"): "|rho_k| <= 1: the test is always true, "
                                                             "as the original's is (" + _NEGATIVE_LAG + ")",
        ("_spans", "i = j + 2"): "mask[j + 1] is False (the run ended there): skipping it changes nothing",
        ("nis_health", "nis = np.asarray(nis, dtype=None)"): _NIS_FLOAT,
        ("nis_health", "nis = np.asarray(nis, )"): _NIS_FLOAT,
        ("nis_health", "missing = ~np.isfinite(nis) if missing is None else np.asarray(missing, "
                       "dtype=None)"): "the mask is only read for truth (any(), if mask[i])",
        ("nis_health", "missing = ~np.isfinite(nis) if missing is None else np.asarray(missing, )"):
            "the mask is only read for truth (any(), if mask[i])",
        ("nis_health", "tk = t0 + dt * np.arange(1, K + 2)                  # time of each NIS value"):
            "only the first K times are read (tk[e], tk[e - 1] with e <= K; _spans stops at the mask's end)",
        ("nis_health", "counts = np.add.reduceat(finite, edges[:-1]).astype(None)"):
            "astype(None) is float64",
        ("nis_health", "gaps_all = _spans(missing, tk - dt, tk) if (missing.any()) or True else ()"):
            "_spans of a mask without a True is () too",
    },
    "pvdse_helpers/identify/algorithm1.py": {
        ("threshold_relative", "coef = np.array(coef, dtype=float, )"): "np.array copies by default",
        ("refit_on_support", "nrm[nrm == 0] = 2.0"):
            "a zero column stays zero under any nonzero scale, and lstsq's minimum-norm 0 divided by it is 0",
        ("refit_on_support", "out[j, s] = np.linalg.lstsq(A / nrm, y[:, j], )[0] / nrm"):
            "numpy 2's lstsq defaults to rcond=None",
        ("_data_digest", "h = hashlib.blake2b(digest_size=21)"):
            "the digest is only a key among keys of its own length: any length this long tells data apart",
        ("_data_digest", 'h.update(memoryview(a).cast("b"))'):
            "the hash reads the buffer's bytes, whatever the view's format",
        ("Algorithm1.__init__", "copy_X=False, initial_guess=None, verbose=False, unbias=False):"):
            "pysindy's fit first takes the rows without NaN (x.take, a copy): the caller's array is never written",
        ("Algorithm1.fit", "_LSTSQ.popitem(last=None)"): "popitem reads last for truth: None is False",
        ("Algorithm1._reduce", "converged = None"): "converged is read only by `if not converged`",
    },
    "pvdse_helpers/identify/selection.py": {
        ('ContributionSelection._eliminate', 'b[idx] = lstsq(Rt, zt, lapack_driver=None, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._eliminate', 'b[idx] = lstsq(Rt, zt, lapack_driver="gelsy", check_finite=None)[0]'): _CF_NONE_S,
        ('ContributionSelection._eliminate', 'b[idx] = lstsq(Rt, zt, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._eliminate', 'b[idx] = lstsq(Rt, zt, lapack_driver="gelsy", )[0]'): _CF_TRUE_S,
        ('ContributionSelection._eliminate', 'b[idx] = lstsq(Rt, zt, lapack_driver="gelsy", check_finite=True)[0]'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'c = cho_factor(G[np.ix_(idx, idx)], check_finite=None)'): _CF_NONE_S,
        ('ContributionSelection._refine', 'c = cho_factor(G[np.ix_(idx, idx)], )'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'c = cho_factor(G[np.ix_(idx, idx)], check_finite=True)'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'x = cho_solve(c, h[idx], check_finite=None)'): _CF_NONE_S,
        ('ContributionSelection._refine', 'x = cho_solve(c, h[idx], )'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'x = cho_solve(c, h[idx], check_finite=True)'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'x += cho_solve(c, Rs.T @ (z - Rs @ x), check_finite=None)'): _CF_NONE_S,
        ('ContributionSelection._refine', 'x += cho_solve(c, Rs.T @ (z - Rs @ x), )'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'x += cho_solve(c, Rs.T @ (z - Rs @ x), check_finite=True)'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'x = lstsq(Rs, z, lapack_driver=None, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._refine', 'x = lstsq(Rs, z, lapack_driver="gelsy", check_finite=None)[0]'): _CF_NONE_S,
        ('ContributionSelection._refine', 'x = lstsq(Rs, z, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._refine', 'x = lstsq(Rs, z, lapack_driver="gelsy", )[0]'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'x = lstsq(Rs, z, lapack_driver="gelsy", check_finite=True)[0]'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'check_finite=None)'): _CF_NONE_S,
        ('ContributionSelection._refine', ')'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'Gi = cho_solve(cho_factor(GS[:, sup], check_finite=None), np.eye(len(sup)),'): _CF_NONE_S,
        ('ContributionSelection._refine', 'Gi = cho_solve(cho_factor(GS[:, sup], ), np.eye(len(sup)),'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'Gi = cho_solve(cho_factor(GS[:, sup], check_finite=True), np.eye(len(sup)),'): _CF_TRUE_S,
        ('ContributionSelection._refine', 'check_finite=True)'): _CF_TRUE_S,
        ('ContributionSelection._check_heldout', 'full = lstsq(At, yt, lapack_driver=None, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._check_heldout', 'full = lstsq(At, yt, lapack_driver="gelsy", check_finite=None)[0]'): _CF_NONE_S,
        ('ContributionSelection._check_heldout', 'full = lstsq(At, yt, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._check_heldout', 'full = lstsq(At, yt, lapack_driver="gelsy", )[0]'): _CF_TRUE_S,
        ('ContributionSelection._check_heldout', 'full = lstsq(At, yt, lapack_driver="gelsy", check_finite=True)[0]'): _CF_TRUE_S,
        ('ContributionSelection._check_heldout', 'b[keep] = lstsq(At[:, keep], yt[:, j], lapack_driver=None, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._check_heldout', 'b[keep] = lstsq(At[:, keep], yt[:, j], lapack_driver="gelsy", check_finite=None)[0]'): _CF_NONE_S,
        ('ContributionSelection._check_heldout', 'b[keep] = lstsq(At[:, keep], yt[:, j], check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._check_heldout', 'b[keep] = lstsq(At[:, keep], yt[:, j], lapack_driver="gelsy", )[0]'): _CF_TRUE_S,
        ('ContributionSelection._check_heldout', 'b[keep] = lstsq(At[:, keep], yt[:, j], lapack_driver="gelsy", check_finite=True)[0]'): _CF_TRUE_S,
        ('ContributionSelection._reduce', 'B_full = lstsq(R, Z, lapack_driver=None, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._reduce', 'B_full = lstsq(R, Z, lapack_driver="gelsy", check_finite=None)[0]'): _CF_NONE_S,
        ('ContributionSelection._reduce', 'B_full = lstsq(R, Z, check_finite=False)[0]'): _GELSD_S,
        ('ContributionSelection._reduce', 'B_full = lstsq(R, Z, lapack_driver="gelsy", )[0]'): _CF_TRUE_S,
        ('ContributionSelection._reduce', 'B_full = lstsq(R, Z, lapack_driver="gelsy", check_finite=True)[0]'): _CF_TRUE_S,
        ("contributions", "theta, xi, xdot = (np.asarray(a, dtype=None) for a in (theta, xi, xdot))"):
            "every value is a std or a product with one: float64 either way",
        ("contributions", "theta, xi, xdot = (np.asarray(a, ) for a in (theta, xi, xdot))"):
            "every value is a std or a product with one: float64 either way",
        ("ContributionSelection.__init__",
         "warn_fraction=0.5, max_iter=10000, normalize_columns=False, copy_X=False,"):
            "pysindy's fit first takes the rows without NaN (x.take, a copy): the caller's array is never written",
        ("ContributionSelection.fit", "self._start = None if user is None else np.asarray(user, dtype=None) != 0"):
            "the guess is only compared with 0",
        ("ContributionSelection.fit", "self._start = None if user is None else np.asarray(user, ) != 0"):
            "the guess is only compared with 0",
        ("ContributionSelection._eliminate", "zt, Rt = qr_multiply(Rc[:, idx], zc[None, :], )"): _QR_RIGHT,
        ("ContributionSelection._eliminate", "c[~s] = None"):
            "None into a float array is NaN, which argsort puts last, as it does inf",
        ("ContributionSelection._eliminate", "t[drop] = None"): "None into a bool array is False",
        ("ContributionSelection._eliminate", "c = np.abs(b) * spread * sy"): _ORDER_S,
        ("ContributionSelection._eliminate", "c = np.abs(bs) * spread[sup] * sy"): _ORDER_S,
        ("ContributionSelection._eliminate", 'drop = np.argsort(c, kind="STABLE")[:m]'):
            "numpy reads the sort kind without regard to case",
        ("ContributionSelection._refine", "c = np.abs(b[sup]) * spread[sup] * sy"): _ORDER_S,
        ("ContributionSelection._reduce", "self._stopped = None"): "_stopped is read for truth: None is False",
        ("ContributionSelection._reduce", 'start = getattr(self, "_start", )'):
            "fit sets _start before pysindy's fit calls _reduce",
        ("ContributionSelection._reduce",
         "raw = np.asarray(x if M is None else x @ Minv, dtype=None)   # physical columns"): _PYSINDY_FLOAT,
        ("ContributionSelection._reduce",
         "raw = np.asarray(x if M is None else x @ Minv, )   # physical columns"): _PYSINDY_FLOAT,
        ("ContributionSelection._reduce", "y = np.asarray(y, dtype=None)"): _PYSINDY_FLOAT,
        ("ContributionSelection._reduce", "y = np.asarray(y, )"): _PYSINDY_FLOAT,
        ("ContributionSelection._reduce", "nrm[nrm == 0] = 2.0"):
            "a zero column stays zero under any nonzero scale: its coefficient 0 and spread 0 alike",
        ("ContributionSelection._reduce", "ZT, R = qr_multiply(raw / nrm, y.T, )"): _QR_RIGHT,
        ("ContributionSelection._reduce", "G = R.T @ R if (self.swaps) or True else None"):
            "G is read only by _refine, which runs only with swaps",
        ("ContributionSelection._reduce", "sy = yj.std() or 2.0"): _ORDER_S,
        ("ContributionSelection._reduce", "_, _, _, b, path = min(ends, key=None)"):
            "the third entry of an end is its index, unique: tuples compare as their first three entries",
        ("ContributionSelection._reduce", "_, _, _, b, path = min(ends, )"):
            "the third entry of an end is its index, unique: tuples compare as their first three entries",
        ("ContributionSelection._reduce", "_, _, _, b, path = min(ends, key=lambda e: e[:4])"):
            "the third entry of an end is its index, unique: the fourth is never compared",
        ("ContributionSelection._reduce", "self._check_heldout(raw * nrm, y, phys * nrm, names)"):
            "scaling columns changes no least-squares prediction, and B is read only for its support",
        ("ContributionSelection._reduce", "self._check_heldout(raw / nrm, y, phys / nrm, names)"):
            "B is read only for its support",
    },
}


@dataclass
class Outcome:
    module: str
    counts: dict
    survivors: list           # (mutant name, function, changed lines, diff)
    equivalent: list          # (mutant name, reason)
    wall: float
    cpu: float

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    @property
    def detected(self) -> int:
        return self.counts.get("killed", 0) + self.counts.get("timeout", 0)

    @property
    def score(self) -> float:
        judged = self.total - len(self.equivalent)
        return 100.0 * self.detected / judged if judged else float("nan")


def git(*args) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True,
                          text=True).stdout


def copy_checkout(dest: Path) -> None:
    """The checkout's files (tracked, and untracked ones git does not ignore) into ``dest``."""
    files = git("ls-files", "-z", "--cached", "--others", "--exclude-standard").split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file():                       # a deleted, not yet committed file is skipped
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def toml_list(items) -> str:
    return "[" + ", ".join('"' + str(i).replace("\\", "\\\\").replace('"', '\\"') + '"'
                           for i in items) + "]"


def configure(repo: Path, module: str, tests) -> None:
    """Append mutmut's settings for one module to the copy's ``pyproject.toml``."""
    also = sorted(p.name for p in repo.iterdir() if p.name not in (PACKAGE, "mutants"))
    with open(repo / "pyproject.toml", "a", encoding="utf-8") as fh:
        fh.write("\n[tool.mutmut]\n"
                 f"source_paths = {toml_list([PACKAGE])}\n"
                 f"only_mutate = {toml_list([module])}\n"
                 f"also_copy = {toml_list(also)}\n"
                 f"pytest_add_cli_args_test_selection = {toml_list(tests)}\n"
                 f"pytest_add_cli_args = {toml_list(['-p', 'no:cacheprovider', '-m', MARKERS])}\n"
                 # a mutant that loops is stopped after 5 x 2 times its tests' time (+ 1 s)
                 "timeout_multiplier = 5.0\n"
                 "use_git_change_detection = false\n")


class MutmutFailed(RuntimeError):
    """mutmut stopped (its clean run failed, say): the module has no score."""


def mutmut(repo: Path, env, *args) -> str:
    """Run mutmut in ``repo``, in a session of its own: when this script is stopped, the
    session (mutmut and the workers it forked) is ended with it."""
    proc = subprocess.Popen(["nice", "-n", "15", sys.executable, "-m", "mutmut", *args],
                            cwd=repo, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        out, err = proc.communicate()
    except BaseException:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait()
        raise
    if proc.returncode != 0:
        sys.stderr.write(out[-4000:] + err[-4000:])
        raise MutmutFailed(f"mutmut {' '.join(args)} failed (exit {proc.returncode})")
    return out


#: ``mutmut show`` for many mutants in one process (one start-up instead of one each)
SHOW_ALL = """
import contextlib, io, sys
from mutmut.__main__ import cli
for name in sys.argv[1:]:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        cli.main(["show", name], standalone_mode=False)
    sys.stdout.write(buf.getvalue() + "\\0")
"""


def diffs(repo: Path, env, names) -> list:
    """Each mutant's diff, as ``mutmut show`` prints it."""
    if not names:
        return []
    proc = subprocess.run([sys.executable, "-c", SHOW_ALL, *names], cwd=repo, env=env,
                          capture_output=True, text=True, check=True)
    out = proc.stdout.split("\0")[:-1]
    if len(out) != len(names):
        raise SystemExit(f"mutmut show gave {len(out)} diffs for {len(names)} mutants")
    return out


def function_of(name: str) -> str:
    """``pkg.mod.xǁClassǁmethod__mutmut_3`` -> ``Class.method``; ``pkg.mod.x_f__mutmut_1`` -> ``f``."""
    local = name.rsplit(".", 1)[-1].rsplit("__mutmut_", 1)[0]
    if local.startswith("x\u01c1"):
        return ".".join(p for p in local[2:].split("\u01c1") if p)
    return local[2:] if local.startswith("x_") else local


def changed_lines(diff: str) -> str:
    return " | ".join(line[1:].strip() for line in diff.splitlines()
                      if line.startswith("+") and not line.startswith("+++"))


def run_module(module: str, tests, keep: bool) -> Outcome:
    tmp = Path(tempfile.mkdtemp(prefix="pvdse-mutation-"))
    try:
        repo = tmp / "repo"
        copy_checkout(repo)
        configure(repo, module, tests)
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        env.update(PYTHONPATH=str(repo), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                   MKL_NUM_THREADS="1", MPLBACKEND="Agg", XDG_CACHE_HOME=str(tmp / "cache"))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        mutmut(repo, env, "run", "--max-children", "1")
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        counts, status_of = {}, {}
        for line in mutmut(repo, env, "results", "--all", "true").splitlines():
            m = re.match(r"\s+(\S+): (.+)$", line)
            if m:
                status_of[m[1]] = m[2]
                counts[m[2]] = counts.get(m[2], 0) + 1
        undetected = [n for n, s in status_of.items() if s not in ("killed", "timeout")]
        survivors, equivalent = [], []
        known = EQUIVALENT.get(module, {})
        for name, diff in zip(undetected, diffs(repo, env, undetected)):
            key = (function_of(name), changed_lines(diff))
            if status_of[name] == "survived" and key in known:
                equivalent.append((name, known[key]))
            else:
                survivors.append((name, status_of[name], *key, diff))
        return Outcome(module, counts, survivors, equivalent, wall, cpu)
    finally:
        if keep:
            print(f"kept {tmp}", file=sys.stderr)
        else:
            shutil.rmtree(tmp, ignore_errors=True)


HEADER = (f"{'module':<36} {'mutants':>7} {'killed':>6} {'timeout':>7} {'survived':>8} "
          f"{'no tests':>8} {'equiv.':>6} {'score':>6}  {'wall':>6} {'cpu':>6}")


def row(o: Outcome) -> str:
    c = o.counts
    survived = c.get("survived", 0) - len(o.equivalent)
    return (f"{o.module:<36} {o.total:>7} {c.get('killed', 0):>6} {c.get('timeout', 0):>7} "
            f"{survived:>8} {c.get('no tests', 0):>8} {len(o.equivalent):>6} "
            f"{o.score:>5.1f}%  {o.wall:>5.0f}s {o.cpu:>5.0f}s")


def short(module: str) -> str:
    return Path(module).stem


def names(module: str) -> set:
    """What ``--only`` takes for a target: its file name's stem (``observability``, which
    may name more than one) or its path in the package without ``.py``
    (``paper/observability``)."""
    return {short(module), str(Path(module).relative_to(PACKAGE).with_suffix(""))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", metavar="MODULE",
                    help="these targets only (a file name's stem, e.g. metrics, or its path in "
                         "the package, e.g. paper/observability)")
    ap.add_argument("--survivors", action="store_true", help="print each survivor's diff")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copy")
    ap.add_argument("--list", action="store_true", help="list the targets and their tests")
    a = ap.parse_args(argv)
    # a stopped run still removes its temporary copy (the finally of run_module)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    if not (ROOT / ".git").exists():
        raise SystemExit(f"{ROOT} is not a git checkout (the copy is made from git ls-files)")
    chosen = list(TARGETS)
    if a.only:
        unknown = sorted(o for o in a.only if not any(o in names(m) for m in TARGETS))
        if unknown:
            ap.error(f"unknown target(s) {unknown}; known: {sorted(n for m in TARGETS for n in names(m))}")
        chosen = [m for m in TARGETS if set(a.only) & names(m)]
    if a.list:
        for m in chosen:
            print(f"{m:<36} {' '.join(TARGETS[m])}")
        return 0
    dirty = " (with uncommitted changes)" if git("status", "--porcelain").strip() else ""
    print(f"commit {git('rev-parse', '--short', 'HEAD').strip()}{dirty}, "
          f"{time.strftime('%Y-%m-%d')}, mutmut one worker, nice 15, tests: -m '{MARKERS}'")
    print(HEADER, flush=True)
    outcomes = []
    failed = []
    for module in chosen:
        try:
            o = run_module(module, TARGETS[module], a.keep)
        except MutmutFailed as err:
            failed.append(module)
            print(f"{module:<36} {err} (its output above, on stderr)", flush=True)
            continue
        outcomes.append(o)
        print(row(o), flush=True)
        for name, reason in o.equivalent:
            print(f"    equivalent {name}: {reason}")
        for name, status, func, lines, diff in o.survivors:
            print(f"    {status:<9} {name}  [{func}] {lines}")
            if a.survivors:
                print(diff + "\n")
    print("\n" + HEADER)
    for o in outcomes:
        print(row(o))
    low = [o.module for o in outcomes if not o.score >= MIN_SCORE]
    if low:
        print(f"below {MIN_SCORE:g} %: {', '.join(low)}")
    return 1 if low or failed else 0


if __name__ == "__main__":
    sys.exit(main())
