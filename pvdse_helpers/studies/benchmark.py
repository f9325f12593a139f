"""Identification beyond the paper: the book's plants and pysindy's standard systems, each
swept over noise, sample interval and record length, scored against the exact model.

Every support rule but the integral candidate is fitted on the same library matrix and
derivative of a record, so the rules differ only in how they choose the support:

* the book's rules: :class:`~pvdse_helpers.identify.selection.ContributionSelection`
  (``"contribution"``, no gamma) and the paper's Algorithm 1 re-fitted at the estimation
  chapters' gamma 15 (``"algorithm1"``);
* pysindy's: ``STLSQ`` with its threshold chosen by cross-validation (``"stlsq_cv"``,
  :func:`stlsq_cv_threshold`) and at the value of pysindy's examples, its default 0.1
  (``"stlsq_0.1"``); ``SR3`` at its defaults; the greedy ``SSR`` and ``FROLS`` at the
  set-ups of pysindy's feature overview (``SSR(alpha=0.05, criteria="model_residual",
  kappa=1e-3)``, ``FROLS(alpha=0.05, kappa=1e-7)``); ``EnsembleOptimizer`` bagging
  ``STLSQ`` at the cross-validated threshold, its support the terms whose inclusion
  probability over the bags is at least :data:`INCLUSION` (``"ensemble"``);
* candidates (:data:`CANDIDATES`), measured and not adopted: the contribution rule bagged
  the same way (``"ensemble_contribution"``); the contribution rule on the integral (weak)
  regression of the record's raw samples (``"integral_contribution"``,
  :func:`pvdse_helpers.identify.integral.integral_fit`, which reads neither ``theta`` nor
  the derivative, but the same library of the raw states and inputs), and that regression
  bagged (``"ensemble_integral"``); the Savitzky-Golay window chosen per record by
  cross-validation on held-out time blocks (:func:`smoothing_cv`) for the derivative's
  rule (``"cv_contribution"``) and for the integral rule on the smoothed states
  (``"cv_integral"``), and of the two the one whose held-out score is higher
  (``"cv_either"``); :data:`N_TRAJECTORIES` records of the same condition, their rows
  stacked as a pysindy multiple-trajectory fit stacks them (``"multi_contribution"``,
  ``"multi_integral"``; the record's other trajectories, :attr:`RegressionRecord.trajectory`);
  and the contribution rule's support with total least squares coefficients
  (``"tls_contribution"``). ``benchmarks/bench_beyond.py`` runs them and states what they
  measured; chapter 12's ``bench_methods`` knob offers only the first (:data:`SCRIPT_ONLY`).

Systems (:data:`BENCHMARK_SYSTEMS`, their names, declared with the knobs):

* the book's 8 plants (:data:`pvdse_helpers.systems.variants.VARIANTS` and the paper's
  two), records of :func:`pvdse_helpers.studies.identification_choices.variant_record`
  (the estimation chapters' excitation, 1e-4 s, 0.5 s) on seeds from
  :data:`HELD_OUT_SEED` on (seeds 0-8 chose the contribution rule's steps), the
  estimation chapters' library and Savitzky-Golay smoothing (its window kept at the same
  time span when the sampling is coarser), noise in the system's units [A or V];
* pysindy's systems (``pysindy.utils.odes``) at the set-ups of its examples where they
  give one (each system's ``source``), integrated as pysindy's examples do (LSODA,
  rtol = atol = 1e-12), a polynomial library, pysindy's ``SmoothedFiniteDifference`` at
  its defaults, noise as a fraction of each state's standard deviation.

:func:`run_benchmark` sweeps one axis at a time around a base record (noise at the base
interval and length; interval and length at the family's ``base_noise``);
:func:`summarise` gives the exact-support and success rates over seeds and the largest
relative coefficient error. :func:`score` is the one scoring rule: exact support, and
success when every true coefficient is also within :data:`SUCCESS_TOL`.

Examples
--------
>>> score([[1.0, 0.0, 2.1]], [[1.0, 0.0, 2.0]])["exact"]
True
>>> round(score([[1.0, 0.0, 2.1]], [[1.0, 0.0, 2.0]])["max_rel_error"], 3)
0.05
>>> score([[1.0, 0.3, 0.0]], [[1.0, 0.0, 2.0]])["missing"], score([[1.0, 0.3, 0.0]], [[1.0, 0.0, 2.0]])["spurious"]
(1, 1)
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
import pandas as pd
import pysindy as ps

from scipy.integrate import solve_ivp
from sklearn import config_context
from sklearn.metrics import r2_score
from sklearn.model_selection import TimeSeriesSplit
from tqdm import tqdm

from .. import seeding
from ..knobs.catalogue import BENCHMARK_SYSTEMS, IDENT_NOISE_STD, SEED
from ..numtext import listed
from ..identify import ESTIMATION_DEFAULTS, Algorithm1, ContributionSelection, integral_fit, integral_regression
from ..identify.integral import default_window
from ..identify.lean import lean_checks
from ..systems.variants import VARIANTS
from ..validation import ParameterError, check, check_list
from .identification_choices import variant_record

__all__ = ["OdeSystem", "BENCHMARK_SYSTEMS", "PV_SYSTEMS", "ODE_SYSTEMS", "BENCHMARK_METHOD_WORDS", "PEERS",
           "CANDIDATES", "SCRIPT_ONLY",
           "NOISE_LEVELS", "INTERVALS", "LENGTHS", "HELD_OUT_SEED", "SUCCESS_TOL", "INCLUSION",
           "RegressionRecord", "score", "ode_record", "pv_record", "fit_method", "stlsq_cv_threshold",
           "smoothing_cv", "CV_WINDOWS", "CV_SPLITS", "N_TRAJECTORIES",
           "lean_checks", "run_benchmark", "summarise", "frontier", "frontier_level", "frontier_words", "headline", "holds_everywhere",
           "systems_table"]

#: Noise levels of the sweep: std in the system's units (the plants, A or V) or as a
#: fraction of each state's standard deviation (pysindy's systems).
NOISE_LEVELS = (0.0, 0.1, 0.3, 1.0, 3.0)
#: Sample intervals, as multiples of each system's base interval.
INTERVALS = (1, 2, 5, 10)
#: Record lengths, as multiples of each system's base length.
LENGTHS = (0.25, 0.5, 1.0, 2.0)
#: First held-out seed of the plants: seeds 0-5 chose the contribution rule's elimination
#: paths and exchange step, 6-8 held them out (tests/test_selection.py); these are new.
HELD_OUT_SEED = 9
#: A record is a success when its support is exact and every true coefficient is within
#: this relative error (the issue's criterion, 5 %).
SUCCESS_TOL = 0.05
#: Ensemble support: terms kept in at least this share of the bags (chosen here: a term
#: most bags keep).
INCLUSION = 0.5
#: Bags of the ensembles (pysindy's EnsembleOptimizer default, 20).
N_MODELS = 20


# ------------------------------------------------------------------------------- scoring
def score(coef, truth, tol=SUCCESS_TOL):
    """Support and coefficient error of one identified coefficient matrix.

    Parameters
    ----------
    coef, truth : array_like, shape (n_equations, n_features)
        Identified and exact coefficients, in the same feature order.
    tol : float
        Relative error under which a true coefficient counts as right, in [0, 1].

    Returns
    -------
    dict
        ``exact`` (same support), ``success`` (exact and every true coefficient within
        ``tol``), ``missing`` and ``spurious`` (entry counts), ``max_rel_error`` (largest
        relative error of a true coefficient; a missing one counts 1).
    """
    coef, truth = np.asarray(coef, dtype=float), np.asarray(truth, dtype=float)
    if coef.shape != truth.shape:
        raise ParameterError(f"parameters 'coef' and 'truth' must have the same shape, got "
                             f"{coef.shape} and {truth.shape}")
    if not np.all(np.isfinite(coef)):
        raise ParameterError("parameter 'coef' has NaN or infinite entries; all must be finite")
    tol = check("tol", tol, low=0, high=1)
    on, kept = truth != 0, coef != 0
    missing = int(np.sum(on & ~kept))
    spurious = int(np.sum(~on & kept))
    rel = np.abs(coef[on] - truth[on]) / np.abs(truth[on])
    err = float(rel.max()) if rel.size else 0.0
    exact = missing == 0 and spurious == 0
    return dict(exact=bool(exact), success=bool(exact and err <= tol), missing=missing,
                spurious=spurious, max_rel_error=err)


# ------------------------------------------------------------------------------- systems
@dataclass(frozen=True)
class OdeSystem:
    """One of pysindy's standard systems at one set-up.

    Attributes
    ----------
    name, title : str
    rhs : callable
        ``rhs(t, x)`` (``pysindy.utils.odes``, or one of them with a forcing input).
    x0 : tuple of float
    dt : float
        Base sample interval [s].
    t_end : float
        Base record length [s] (records start at 0).
    degree : int
        Degree of the polynomial library over the states and inputs.
    terms : tuple of dict
        The exact model, per equation: ``{exponents: coefficient}``, the exponents over
        ``states + inputs`` as pysindy's ``PolynomialLibrary.powers_`` orders them.
    states, inputs : tuple of str
    forcing : callable or None
        ``u(t)``, shape (N, n_inputs), for a system with inputs.
    source : str
        Where the set-up comes from.
    """

    name: str
    title: str
    rhs: object
    x0: tuple
    dt: float
    t_end: float
    degree: int
    terms: tuple
    states: tuple
    inputs: tuple = ()
    forcing: object = None
    source: str = ""


def _sin2t(t):
    return np.sin(2 * np.asarray(t, dtype=float)).reshape(-1, 1)


def _forced_sho(t, x):
    # pysindy.utils.linear_damped_SHO with a force on the second equation: pysindy's
    # utilities have no forced oscillator, so the force is added here
    dx = ps.utils.linear_damped_SHO(t, x)
    return [dx[0], dx[1] + float(np.sin(2 * t))]


_BETA = 2.66667          # pysindy.utils.lorenz's default beta (not 8/3)
_ODE = (
    OdeSystem("lorenz", "Lorenz", ps.utils.lorenz, (-8.0, 8.0, 27.0), 0.002, 10.0, 2,
              ({(1, 0, 0): -10.0, (0, 1, 0): 10.0},
               {(1, 0, 0): 28.0, (0, 1, 0): -1.0, (1, 0, 1): -1.0},
               {(1, 1, 0): 1.0, (0, 0, 1): -_BETA}),
              ("x", "y", "z"),
              source="pysindy examples/1_feature_overview: dt 0.002, t 0-10, x0 [-8, 8, 27], "
                     "polynomial library of degree 2"),
    OdeSystem("forced_oscillator", "damped oscillator with a force", _forced_sho, (2.0, 0.0), 0.01, 10.0, 2,
              ({(1, 0, 0): -0.1, (0, 1, 0): 2.0},
               {(1, 0, 0): -2.0, (0, 1, 0): -0.1, (0, 0, 1): 1.0}),
              ("x", "y"), ("u",), _sin2t,
              source="pysindy's linear_damped_SHO at its example's dt 0.01, t 0-10, x0 [2, 0] "
                     "(examples/5_differentiation), forced by u = sin 2t (the first input of "
                     "pysindy's SINDYc example) on the second equation; degree 2 over x, y, u"),
    OdeSystem("duffing", "Duffing", ps.utils.duffing, (1.0, 0.0), 0.01, 25.0, 3,
              ({(0, 1): 1.0}, {(0, 1): -0.2, (1, 0): -0.05, (3, 0): -1.0}),
              ("x", "y"),
              source="pysindy.utils.duffing's parameters; dt 0.01 as pysindy's oscillator "
                     "example, chosen here: t 0-25 (the oscillation decays at rate 0.1), "
                     "x0 [1, 0], degree 3"),
    OdeSystem("van_der_pol", "Van der Pol", ps.utils.van_der_pol, (2.0, 0.0), 0.01, 25.0, 3,
              ({(0, 1): 1.0}, {(1, 0): -1.0, (0, 1): 0.5, (2, 1): -0.5}),
              ("x", "y"),
              source="pysindy.utils.van_der_pol's mu 0.5; dt 0.01 as pysindy's oscillator "
                     "example, chosen here: t 0-25 (about four periods), x0 [2, 0] near its "
                     "limit cycle, degree 3"),
    OdeSystem("lotka_volterra", "Lotka-Volterra", ps.utils.lotka, (0.5, 0.2), 0.01, 10.0, 2,
              ({(1, 0): 1.0, (1, 1): -10.0}, {(1, 1): 10.0, (0, 1): -2.0}),
              ("x", "y"),
              source="pysindy.utils.lotka's parameters; dt 0.01 as pysindy's oscillator "
                     "example, chosen here: t 0-10, x0 [0.5, 0.2], degree 2"),
)
ODE_SYSTEMS = {s.name: s for s in _ODE}
#: The book's plants: its 6 variants and the paper's two.
PV_SYSTEMS = ("single_stiff_ac", "single_50hz", "single_low_loss", "single_high_power",
              "two_small_boost", "two_50hz", "paper_single_stage", "paper_two_stage")
#: :data:`BENCHMARK_SYSTEMS` (the knobs' names) is these and :data:`ODE_SYSTEMS`, in that order
#: (tests/test_config.py).


def _check_system(name):
    return check("system", name, choices=BENCHMARK_SYSTEMS)


def _pv_system(name):
    """``"single_stage"`` or ``"two_stage"``: the system of one of the book's plants."""
    return VARIANTS[name].system if name in VARIANTS else name.removeprefix("paper_")


@dataclass(frozen=True)
class RegressionRecord:
    """One record's regression problem: ``xdot ~ theta @ truth.T``.

    Attributes
    ----------
    theta : ndarray, shape (N, L)
        Library matrix (physical units).
    xdot : ndarray, shape (N, n)
    truth : ndarray, shape (n, L)
        Exact coefficients in the library's feature order.
    features : tuple of str
    states : tuple of str
    dt : float
        Sample interval [s].
    contribution : ndarray or None
        The contribution rule's coefficients when the record's own pipeline fitted them
        (the plants: :func:`pvdse_helpers.identify.identify`'s default), else None;
        :func:`fit_method` fits the rule again on ``theta`` (the same coefficients to
        rounding), so that its time is measured like the others'.
    t : ndarray, shape (M,), optional
        Sample times of the whole raw record [s], the smoothing's trimmed edges included.
    x_raw : ndarray, shape (M, n), optional
        The states as recorded at ``t``: noisy, not smoothed.
    u_raw : ndarray, shape (M, d), optional
        The inputs at ``t``, not smoothed (``d`` may be 0).
    library : callable, optional
        ``library(x, u)``: the record's library (``theta``'s columns, in ``features``'
        order) evaluated on any states and inputs.
    trajectory : callable, optional
        ``trajectory(k)``, k >= 1: another record of the same system, seed and condition
        (noise, interval, length) on another trajectory (:func:`record`'s
        ``trajectory``), for the multiple-trajectory candidates.

    ``t``, ``x_raw``, ``u_raw`` and ``library`` are what the integral formulation
    (``"integral_contribution"``) and the cross-validated smoothing need; both record
    builders fill them, :func:`record` also ``trajectory``; a hand-made record may leave
    them None.
    """

    theta: np.ndarray
    xdot: np.ndarray
    truth: np.ndarray
    features: tuple
    states: tuple
    dt: float
    contribution: np.ndarray | None = None
    t: np.ndarray | None = None
    x_raw: np.ndarray | None = None
    u_raw: np.ndarray | None = None
    library: object = None
    trajectory: object = None


def _truth_matrix(system: OdeSystem, powers):
    powers = [tuple(int(p) for p in row) for row in np.asarray(powers)]
    out = np.zeros((len(system.states), len(powers)))
    for j, eq in enumerate(system.terms):
        for exps, c in eq.items():
            if exps not in powers:
                raise ParameterError(f"system {system.name!r}: the term {exps} of equation {j} is "
                                     f"not in the degree-{system.degree} library")
            out[j, powers.index(exps)] = c
    return out


def _simulate_ode(system: OdeSystem, t_end):
    t = np.arange(0.0, t_end + 0.5 * system.dt, system.dt)
    sol = solve_ivp(system.rhs, (t[0], t[-1]), system.x0, t_eval=t, method="LSODA",
                    rtol=1e-12, atol=1e-12)
    return t, sol.y.T


def _library_of(lib, x, u):
    """A fitted pysindy library evaluated on states ``x`` and inputs ``u``."""
    return np.asarray(lib.transform(np.column_stack([x, u])))


_ODE_CACHE: dict = {}


def ode_record(name, seed=HELD_OUT_SEED, noise=0.0, interval=1, length=1.0, trajectory=0):
    """A noisy record of one of pysindy's systems, as a regression problem.

    Parameters
    ----------
    name : str
        A name of :data:`ODE_SYSTEMS`.
    seed : int
        Seed of the noise draw (the knob ``seed``).
    noise : float
        Noise std as a fraction of each state's standard deviation [1], in [0, 10].
    interval : int
        Sample interval as a multiple of the system's ``dt``, in [1, 100].
    length : float
        Record length as a multiple of the system's ``t_end``, in [0.05, 10].
    trajectory : int
        0: the system's set-up; k >= 1 (in [0, 100]): another trajectory, from the set-up's
        initial state with each component scaled by ``exp(0.2 z)``, ``z`` standard normal
        (the stream ``bench_trajectory`` of ``seed``, index k), its noise the stream
        ``ident_noise`` of ``seed`` with index k.

    Returns
    -------
    RegressionRecord
    """
    check("name", name, choices=tuple(ODE_SYSTEMS))
    seed = SEED.check(seed)
    noise = check("noise", noise, low=0, high=10)
    interval = check("interval", interval, low=1, high=100, integer=True)
    length = check("length", length, low=0.05, high=10)
    trajectory = check("trajectory", trajectory, low=0, high=100, integer=True)
    s = ODE_SYSTEMS[name]
    if trajectory:
        z = seeding.rng(seed, "bench_trajectory", trajectory).standard_normal(len(s.x0))
        s = replace(s, x0=tuple(np.asarray(s.x0) * np.exp(0.2 * z)))
    key = (name, s.x0)
    if key not in _ODE_CACHE or _ODE_CACHE[key][0] < length:
        if any(k[0] != name for k in _ODE_CACHE):
            _ODE_CACHE.clear()       # one system at a time: the sweep runs system by system
        _ODE_CACHE[key] = (max(length, 1.0), *_simulate_ode(s, s.t_end * max(length, 1.0)))
    _, t, x = _ODE_CACHE[key]
    n = int(round(length * s.t_end / s.dt)) + 1
    t, x = t[:n], x[:n]
    rng = seeding.rng(seed, "ident_noise", trajectory) if trajectory else seeding.rng(seed, "ident_noise")
    x = x + noise * x.std(axis=0) * rng.standard_normal(x.shape)
    t, x = t[::interval], x[::interval]
    dt = s.dt * interval
    diff = ps.SmoothedFiniteDifference(save_smooth=True)
    xdot = np.asarray(diff(x, t))
    xs = np.asarray(diff.smoothed_x_)
    u = np.zeros((len(t), 0)) if s.forcing is None else np.asarray(s.forcing(t), dtype=float)
    lib = ps.PolynomialLibrary(degree=s.degree)
    names = list(s.states) + list(s.inputs)
    theta = np.asarray(lib.fit_transform(np.column_stack([xs, u])))
    trim = 5          # half of SmoothedFiniteDifference's default window of 11: its edges
    sl = slice(trim, len(t) - trim)
    return RegressionRecord(theta[sl], xdot[sl], _truth_matrix(s, lib.powers_),
                  tuple(lib.get_feature_names(names)), tuple(s.states), dt,
                  t=t, x_raw=x, u_raw=u, library=partial(_library_of, lib))


_PV_CACHE: dict = {}


def pv_record(name, seed=HELD_OUT_SEED, noise=0.1, interval=1, length=1.0, trajectory=0):
    """A noisy record of one of the book's plants, as a regression problem.

    The plant's record of the estimation chapters' set-up
    (:data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS`: excitation, 0.5 s at 1e-4 s,
    Savitzky-Golay window 51, order 3), its noise-free simulation cut to ``length`` and
    sampled every ``interval`` samples, with white noise of std ``noise`` [A or V] on
    every state drawn at the base rate. The Savitzky-Golay window keeps its time span
    (51 samples at 1e-4 s; at least 5 samples); :func:`pvdse_helpers.identify.identify`
    with the contribution rule builds the derivative and the library.

    Parameters
    ----------
    name : str
        A name of :data:`PV_SYSTEMS`.
    seed : int
        Seed of the excitation and the noise (the knob ``seed``).
    noise : float
        Sensor noise std [A or V], in the range of the knob ``ident_noise_std``.
    interval : int
        Sample interval as a multiple of 1e-4 s, in [1, 100].
    length : float
        Record length as a multiple of 0.5 s, in [0.05, 10].
    trajectory : int
        0: the seed's record; k >= 1 (in [0, 100]): another record of the plant, its
        excitation and noise those of a seed drawn from the stream ``bench_trajectory`` of
        ``seed``, index k.

    Returns
    -------
    RegressionRecord
    """
    check("name", name, choices=PV_SYSTEMS)
    seed = SEED.check(seed)
    noise = IDENT_NOISE_STD.require(noise, name="noise")
    interval = check("interval", interval, low=1, high=100, integer=True)
    length = check("length", length, low=0.05, high=10)
    trajectory = check("trajectory", trajectory, low=0, high=100, integer=True)
    base = ESTIMATION_DEFAULTS[_pv_system(name)]
    # another trajectory's seed: a draw of its own stream, in the range of the knob seed
    draw = int(seeding.rng(seed, "bench_trajectory", trajectory).integers(SEED.high + 1)) if trajectory else seed
    key = (name, seed, trajectory)
    if key not in _PV_CACHE or _PV_CACHE[key][0] < length:
        if any(k[:2] != key[:2] for k in _PV_CACHE):
            _PV_CACHE.clear()        # one plant and seed at a time, as the sweep runs
        x0, run, truth, st = variant_record(name, draw, ident_noise_std=0.0,
                                            ident_window=max(length, 1.0) * base.ident_window)
        _PV_CACHE[key] = (max(length, 1.0), x0, run, truth, st)
    _, x0, run, truth, st = _PV_CACHE[key]
    n = int(round(length * base.ident_window / run.dt)) + 1
    x = st.with_(ident_noise_std=noise).add_noise(x0, draw)[:n:interval]
    u = run.u[:n:interval]
    win = max(5, int(base.savgol_window // interval) | 1)
    fit = base.with_(savgol_window=win, ident_noise_std=noise,
                     ident_window=length * base.ident_window).contribution() \
        .identify(x, u, run.dt * interval, truth.state_names, truth.input_names, compute_cond=False)
    names = tuple(fit.features.names)
    tm = np.array([[truth.coefficient(f, s) for f in names] for s in truth.state_names])
    if np.count_nonzero(tm) != np.count_nonzero(truth.xi):
        raise ParameterError(f"system {name!r}: the library {base.library!r} does not hold every "
                             "term of the plant")
    return RegressionRecord(fit.features.evaluate(fit.x, fit.u), fit.xdot, tm, names,
                  tuple(truth.state_names), run.dt * interval, fit.model.xi.T.copy(),
                  t=np.arange(len(x)) * (run.dt * interval), x_raw=x, u_raw=u,
                  library=fit.features.evaluate)


def record(name, seed=HELD_OUT_SEED, noise=0.0, interval=1, length=1.0, trajectory=0):
    """:func:`pv_record` or :func:`ode_record`, by the system's family, with its
    ``trajectory`` callable: the same condition on another trajectory."""
    _check_system(name)
    f = pv_record if name in PV_SYSTEMS else ode_record
    rec = f(name, seed=seed, noise=noise, interval=interval, length=length, trajectory=trajectory)
    return replace(rec, trajectory=partial(f, name, seed, noise, interval, length))


# ------------------------------------------------------------------------------- methods
def stlsq_cv_threshold(theta, xdot, n_splits=3, n_grid=12):
    """``STLSQ``'s threshold chosen by cross-validation.

    A grid search over ``n_grid`` thresholds spaced geometrically from the smallest to the
    largest magnitude of the least-squares coefficients, on forward-chaining time blocks
    (``TimeSeriesSplit``), scored by the held-out R^2 of the derivatives averaged over
    the equations (so no equation's units dominate).

    Returns
    -------
    float
    """
    n_splits = check("n_splits", n_splits, low=2, high=20, integer=True)
    n_grid = check("n_grid", n_grid, low=2, high=200, integer=True)
    lsq = np.abs(np.linalg.lstsq(theta, xdot, rcond=None)[0])
    lsq = lsq[lsq > 0]
    lo, hi = (float(lsq.min()), float(lsq.max())) if lsq.size else (1e-6, 1.0)
    grid = np.geomspace(max(lo, hi * 1e-12), hi, n_grid)
    # the folds and the score are scikit-learn's; the loop is written here because
    # GridSearchCV refuses pysindy 2.1's optimizers under scikit-learn >= 1.6 (they do
    # not implement __sklearn_tags__)
    folds = list(TimeSeriesSplit(n_splits).split(theta))
    scores = np.zeros(len(grid))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i, thr in enumerate(grid):
            for tr, te in folds:
                opt = ps.STLSQ(threshold=thr).fit(theta[tr], xdot[tr])
                pred = theta[te] @ np.asarray(opt.coef_).T
                scores[i] += r2_score(xdot[te], pred) / len(folds)
    return float(grid[int(np.argmax(scores))])


def _support_refit(theta, xdot, support):
    """Least squares of every equation on its support (the ensembles' coefficients; a
    re-fit of the chosen columns, which pysindy's ensemble does not offer)."""
    coef = np.zeros((xdot.shape[1], theta.shape[1]))
    for j in range(xdot.shape[1]):
        s = np.flatnonzero(support[j])
        if len(s):
            coef[j, s] = np.linalg.lstsq(theta[:, s], xdot[:, j], rcond=None)[0]
    return coef


def _bagged(opt, theta, xdot, seed):
    """``EnsembleOptimizer`` bagging ``opt``; support by inclusion probability."""
    np.random.seed(seed)           # EnsembleOptimizer draws its bags from numpy's global state
    ens = ps.EnsembleOptimizer(opt, bagging=True, n_models=N_MODELS)
    ens.fit(theta, xdot)
    inclusion = np.mean(np.asarray(ens.coef_list) != 0, axis=0)
    return _support_refit(theta, xdot, inclusion >= INCLUSION)


# ------------------------------------------------------------------------------- candidates
#: Savitzky-Golay windows [samples] (order 3, pysindy's ``SmoothedFiniteDifference``) the
#: cross-validated candidates choose from, per record, those of at most a tenth of the
#: record; 0 is no smoothing (the states as recorded, pysindy's ``FiniteDifference``).
#: Chosen here before any run: the two families' fixed windows (pysindy's default 11, the
#: plants' 51) and a few on each side.
CV_WINDOWS = (0, 7, 11, 21, 51, 101, 201)
#: Folds of the window's cross-validation (scikit-learn's ``TimeSeriesSplit``).
CV_SPLITS = 3
#: Records of the multiple-trajectory candidates: the record's own and two more of the
#: same system and condition (:attr:`RegressionRecord.trajectory`).
N_TRAJECTORIES = 3


def _raw(rec, method):
    """The record's raw samples and library, or an error naming what ``method`` needs."""
    if any(v is None for v in (rec.t, rec.x_raw, rec.u_raw, rec.library)):
        raise ParameterError(f"parameter 'rec' has no raw samples (t, x_raw, u_raw, library), which "
                             f"method {method!r} needs; build it with record()")
    return rec.t, rec.x_raw, rec.u_raw, rec.library


def _select(A, Y):
    """The contribution rule's coefficients, shape (n, L), on rows ``A``, targets ``Y``."""
    opt = ContributionSelection().fit(A, Y)
    return np.asarray(opt.coef_, dtype=float).reshape(Y.shape[1], A.shape[1])


def _smooth(x, t, window):
    """States smoothed by a Savitzky-Golay window of ``window`` samples (order 3; 0: as
    recorded) and their finite-difference derivative, by pysindy's differentiators."""
    if window == 0:
        return x, np.asarray(ps.FiniteDifference()(x, t))
    diff = ps.SmoothedFiniteDifference(smoother_kws=dict(window_length=window, polyorder=3),
                                       save_smooth=True)
    xdot = np.asarray(diff(x, t))
    return np.asarray(diff.smoothed_x_), xdot


def _fit_smoothed(xs, xdot, u, t, library, window, integral):
    """The contribution rule on a record smoothed with ``window``: on the derivative's rows
    inside the smoothing's edges, or on the integral regression of the smoothed states."""
    if integral:
        return _select(*integral_regression(xs, u, t, library))
    h = window // 2
    rows = slice(h, len(t) - h)
    return _select(np.asarray(library(xs[rows], u[rows]), dtype=float), xdot[rows])


def smoothing_cv(rec, integral=False, windows=CV_WINDOWS, n_splits=CV_SPLITS):
    """The contribution rule with its Savitzky-Golay window chosen per record by
    cross-validation on held-out time blocks.

    For every window of ``windows`` of at most a tenth of the record, the record's raw
    states are smoothed once (pysindy's ``SmoothedFiniteDifference``, order 3), the rule is
    fitted on each training block of scikit-learn's ``TimeSeriesSplit`` (on the
    derivative's rows, or with ``integral`` on the integral regression of the block's
    smoothed states), and scored on the next block by how well its model predicts the
    block's *raw* increments ``x(t_b) - x(t_a)`` over windows of
    :func:`~pvdse_helpers.identify.integral.default_window` samples from the library's
    integrals of the smoothed states: a target that no window changes, so no window is
    favoured by its own smoothing. The score is the held-out R^2 averaged over the
    equations (``r2_score``) and the folds; the best window's fit of the whole record is
    returned.

    Parameters
    ----------
    rec : RegressionRecord
        With its raw samples (:func:`record`).
    integral : bool
        The integral regression (True) or the derivative (False).
    windows : sequence of int
        Windows [samples], each 0 (no smoothing) or odd and at least 5.
    n_splits : int
        Folds, in [2, 10].

    Returns
    -------
    coef : ndarray, shape (n, L)
    window : int
        The chosen window [samples].
    score : float
        Its held-out score (the mean R^2 of the raw increments, at most 1), comparable
        between the two regressions of the same record.
    """
    t, x, u, library = _raw(rec, "cv_integral" if integral else "cv_contribution")
    windows = check_list("windows", windows, low=0, high=10_001, integer=True)
    bad = [w for w in windows if w != 0 and (w < 5 or w % 2 == 0)]
    if bad:
        raise ParameterError(f"parameter 'windows' must hold 0 or odd windows of at least 5 samples, got {bad}")
    n_splits = check("n_splits", n_splits, low=2, high=10, integer=True)
    N = len(t)
    usable = [w for w in windows if w <= N // 10]
    if not usable:
        raise ParameterError(f"parameter 'windows': none of {windows} is at most a tenth of the "
                             f"record's {N} samples")
    folds = list(TimeSeriesSplit(n_splits).split(t))
    scores, fits = [], {}
    for w in usable:
        xs, xdot = _smooth(x, t, w)
        h = w // 2
        score_w = 0.0
        for tr, te in folds:
            if integral:
                coef = _fit_smoothed(xs[tr], None, u[tr], t[tr], library, w, True)
            else:
                inside = tr[(tr >= h) & (tr < N - h)]
                coef = _select(np.asarray(library(xs[inside], u[inside]), dtype=float), xdot[inside])
            W = default_window(len(te))
            A, _ = integral_regression(xs[te], u[te], t[te], library, window=W)
            a = np.arange(len(A))
            Y = x[te][a + W] - x[te][a]              # the raw increments
            score_w += r2_score(Y, A @ coef.T) / len(folds)
        scores.append(score_w)
        fits[w] = (xs, xdot)
    i = int(np.argmax(scores))
    xs, xdot = fits[usable[i]]
    return _fit_smoothed(xs, xdot, u, t, library, usable[i], integral), int(usable[i]), float(scores[i])


def _trajectories(rec, method):
    """The record and its :data:`N_TRAJECTORIES` - 1 other trajectories."""
    if rec.trajectory is None:
        raise ParameterError(f"parameter 'rec' has no other trajectories, which method {method!r} "
                             "needs; build it with record()")
    _raw(rec, method)
    return [rec] + [rec.trajectory(k) for k in range(1, N_TRAJECTORIES)]


def _tls_refit(theta, xdot, coef):
    """Total least squares of every equation on the support of ``coef``: the columns and
    the target scaled to unit root mean square, the coefficients from the right singular
    vector of ``[theta_S, xdot_j]`` of the smallest singular value (numpy's SVD;
    scikit-learn offers no total least squares)."""
    out = np.zeros_like(coef)
    for j in range(xdot.shape[1]):
        s = np.flatnonzero(coef[j])
        if not len(s):
            continue
        Z = np.column_stack([theta[:, s], xdot[:, j]])
        scale = np.sqrt(np.mean(Z ** 2, axis=0))
        scale[scale == 0] = 1.0
        v = np.linalg.svd(Z / scale, full_matrices=False)[2][-1]
        if v[-1] == 0:                       # no TLS solution: keep least squares
            out[j, s] = coef[j, s]
            continue
        out[j, s] = -v[:-1] / v[-1] * scale[-1] / scale[:-1]
    return out


def _peer(name, threshold=None):
    return {"contribution": lambda: ContributionSelection(),
            "algorithm1": lambda: Algorithm1(gamma=15.0, method="stls"),
            "stlsq_0.1": lambda: ps.STLSQ(threshold=0.1),
            "stlsq_cv": lambda: ps.STLSQ(threshold=threshold),
            "sr3": lambda: ps.SR3(),
            "ssr": lambda: ps.SSR(alpha=0.05, criteria="model_residual", kappa=1e-3),
            "frols": lambda: ps.FROLS(alpha=0.05, kappa=1e-7)}[name]()


#: The methods, by name: what each is (for tables and legends).
BENCHMARK_METHOD_WORDS = {
    "contribution": "contribution rule (the book's default)",
    "algorithm1": "Algorithm 1, re-fitted, \u03b3 15",
    "stlsq_cv": "STLSQ, threshold by cross-validation",
    "stlsq_0.1": "STLSQ, threshold 0.1",
    "sr3": "SR3",
    "ssr": "SSR",
    "frols": "FROLS",
    "ensemble": "ensemble of STLSQ (CV threshold)",
    "ensemble_contribution": "ensemble of the contribution rule (candidate)",
    "integral_contribution": "contribution rule on the integral regression (candidate)",
    "ensemble_integral": "ensemble of the contribution rule on the integral regression (candidate)",
    "cv_contribution": "contribution rule, smoothing window by cross-validation (candidate)",
    "cv_integral": "contribution rule on the integral regression of states smoothed by a "
                   "cross-validated window (candidate)",
    "cv_either": "the better by held-out score of the two cross-validated candidates (candidate)",
    "multi_contribution": f"contribution rule on {N_TRAJECTORIES} trajectories (candidate)",
    "multi_integral": f"contribution rule on the integral regression of {N_TRAJECTORIES} trajectories (candidate)",
    "tls_contribution": "contribution rule's support, total least squares coefficients (candidate)",
}
#: The book's rules and pysindy's peers.
PEERS = ("contribution", "algorithm1", "stlsq_cv", "stlsq_0.1", "sr3", "ssr", "frols", "ensemble")
#: Candidate rules, measured but not the default.
CANDIDATES = ("ensemble_contribution", "integral_contribution", "ensemble_integral", "cv_contribution",
              "cv_integral", "cv_either", "multi_contribution", "multi_integral", "tls_contribution")
#: Methods that ``benchmarks/bench_beyond.py`` runs and chapter 12's ``bench_methods``
#: knob does not offer (a new choice of the knob rewrites the chapter's parameters cell).
SCRIPT_ONLY = CANDIDATES[1:]


def fit_method(method, rec: RegressionRecord, seed=0, cache=None):
    """Coefficients, shape (n, L), of one method on one record.

    ``cache`` (a dict, optional) keeps the cross-validated threshold between the two
    methods that use it, and for the contribution rule the number of equations its
    held-out check flagged (``"contribution unsupported"``), and for the cross-validated
    candidates the chosen window (``"<method> window"``; for ``"cv_either"`` negative,
    ``-1000 - window``, when the derivative's rule won). The candidates on the integral
    regression (``"integral_contribution"``, ``"ensemble_integral"``, at
    :func:`pvdse_helpers.identify.integral.integral_fit`'s default window) and those that
    smooth the record themselves (``"cv_contribution"``, ``"cv_integral"``,
    :func:`smoothing_cv`) read the record's raw samples (``t``, ``x_raw``, ``u_raw``,
    ``library``) instead of ``theta`` and ``xdot``; ``"multi_contribution"`` and
    ``"multi_integral"`` also its other trajectories (``trajectory``), their rows stacked
    under the record's as pysindy stacks a multiple-trajectory fit's (each trajectory
    smoothed, differentiated or integrated on its own).
    """
    check("method", method, choices=tuple(BENCHMARK_METHOD_WORDS))
    cache = {} if cache is None else cache
    theta, xdot = rec.theta, rec.xdot
    if method in ("integral_contribution", "ensemble_integral", "cv_contribution", "cv_integral",
                  "cv_either", "multi_contribution", "multi_integral"):
        t, x, u, library = _raw(rec, method)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if method == "integral_contribution":
                return integral_fit(x, u, t, library, names=rec.states)
            if method == "ensemble_integral":
                return _bagged(ContributionSelection(), *integral_regression(x, u, t, library), seed)
            if method in ("cv_contribution", "cv_integral"):
                coef, cache[f"{method} window"], _ = smoothing_cv(rec, integral=method == "cv_integral")
                return coef
            if method == "cv_either":
                fits = [smoothing_cv(rec, integral=i) for i in (False, True)]
                coef, window, _ = max(fits, key=lambda f: f[2])
                # the window, negative for the derivative's rule (-1000 - window: -1 is "none")
                cache[f"{method} window"] = window if coef is fits[1][0] else -1000 - window
                return coef
            recs = _trajectories(rec, method)
            if method == "multi_contribution":
                return _select(np.vstack([r.theta for r in recs]), np.vstack([r.xdot for r in recs]))
            regs = [integral_regression(r.x_raw, r.u_raw, r.t, r.library) for r in recs]
            return _select(np.vstack([A for A, _ in regs]), np.vstack([Y for _, Y in regs]))
    if method in ("stlsq_cv", "ensemble") and "threshold" not in cache:
        cache["threshold"] = stlsq_cv_threshold(theta, xdot)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if method == "ensemble":
            return _bagged(ps.STLSQ(threshold=cache["threshold"]), theta, xdot, seed)
        if method == "ensemble_contribution":
            return _bagged(ContributionSelection(), theta, xdot, seed)
        if method == "tls_contribution":
            return _tls_refit(theta, xdot, _select(theta, xdot))
        opt = _peer(method, cache.get("threshold"))
        opt.fit(theta, xdot)
        if isinstance(opt, ContributionSelection):      # its held-out check, for flag_summary
            cache[f"{method} unsupported"] = int(opt.unsupported_.sum())
        return np.asarray(opt.coef_, dtype=float).reshape(xdot.shape[1], theta.shape[1])


# ------------------------------------------------------------------------------- the sweep
def _check_finite(rec, system):
    for name in ("theta", "xdot"):
        if not np.all(np.isfinite(getattr(rec, name))):
            raise ParameterError(f"system {system!r}: its record's {name} has NaN or infinite "
                                 "entries; every fit needs a finite record")


def _conditions(noises, intervals, lengths, base_noise):
    out = [(n, 1, 1.0) for n in noises] + [(base_noise, 1, 1.0)]     # the other axes' base
    out += [(base_noise, k, 1.0) for k in intervals if k != 1]
    out += [(base_noise, 1, f) for f in lengths if f != 1.0]
    return list(dict.fromkeys(out))


def run_benchmark(systems=BENCHMARK_SYSTEMS, methods=PEERS + CANDIDATES, seeds=None, noises=NOISE_LEVELS,
                  intervals=INTERVALS, lengths=LENGTHS, base_noise_pv=0.1, base_noise_ode=0.01,
                  progress=True, lean=True):
    """Every method on every record of the sweep.

    Parameters
    ----------
    systems : sequence of str
        Names of :data:`BENCHMARK_SYSTEMS`.
    methods : sequence of str
        Names of :data:`BENCHMARK_METHOD_WORDS`.
    seeds : sequence of int, optional
        Seeds of the records, each >= 0 (default: three from :data:`HELD_OUT_SEED`).
    noises : sequence of float
        Noise levels, each in [0, 10] (std [A or V] for the plants, a fraction of each
        state's std for pysindy's systems).
    intervals : sequence of int
        Sample intervals, multiples of the base, each in [1, 100].
    lengths : sequence of float
        Record lengths, multiples of the base, each in [0.05, 10].
    base_noise_pv, base_noise_ode : float
        Noise of the interval and length sweeps, in [0, 10] (the plants: std [A or V],
        the book's 0.1; pysindy's systems: a fraction of the std).
    progress : bool
        tqdm bar over the records.
    lean : bool
        Fit under :func:`lean_checks` (the default; the same coefficients, faster) or with
        scikit-learn's checks on every call.

    Returns
    -------
    pandas.DataFrame
        One row per (system, seed, noise, interval, length, method): ``family`` ("pv" or
        "ode"), ``dt`` [s], ``samples``, the :func:`score` columns, ``seconds`` (the
        method's wall time on the record; the cross-validation counted in ``stlsq_cv``)
        ``flagged``: the equations the contribution rule's held-out check flagged
        (:class:`~pvdse_helpers.identify.UnsupportedModelWarning`), -1 for the other methods,
        and ``window``: the cross-validated candidates' chosen window [samples] (``cv_either``:
        ``-1000 - window`` when the derivative's rule won), -1 for the others.
    """
    for s in systems:
        _check_system(s)
    for m in methods:
        check("methods", m, choices=tuple(BENCHMARK_METHOD_WORDS))
    seeds = list(range(HELD_OUT_SEED, HELD_OUT_SEED + 3)) if seeds is None else seeds
    seeds = check_list("seeds", seeds, low=0, integer=True)
    noises = check_list("noises", noises, low=0, high=10)
    intervals = check_list("intervals", intervals, low=1, high=100, integer=True)
    lengths = check_list("lengths", lengths, low=0.05, high=10)
    base_noise_pv = check("base_noise_pv", base_noise_pv, low=0, high=10)
    base_noise_ode = check("base_noise_ode", base_noise_ode, low=0, high=10)
    jobs = []
    for s in systems:
        base = base_noise_pv if s in PV_SYSTEMS else base_noise_ode
        for seed in seeds:
            # the longest record first: the plants' shorter records are cut from it
            conds = sorted(_conditions(noises, intervals, lengths, base), key=lambda c: -c[2])
            jobs += [(s, seed, c) for c in conds]
    rows = []
    for s, seed, (noise, k, f) in tqdm(jobs, desc="identification benchmark", disable=not progress):
        with warnings.catch_warnings():
            # a failing record's SupportWarning: the scores count the failures
            warnings.simplefilter("ignore")
            rec = record(s, seed=seed, noise=noise, interval=k, length=f)
        _check_finite(rec, s)
        cache = {}
        for m in methods:
            t0 = time.perf_counter()
            with lean_checks() if lean else config_context():
                coef = fit_method(m, rec, seed=seed, cache=cache)
            sec = time.perf_counter() - t0
            rows.append(dict(system=s, family="pv" if s in PV_SYSTEMS else "ode", seed=seed, noise=noise,
                             interval=k, length=f, dt=rec.dt, samples=len(rec.xdot), method=m,
                             seconds=sec, flagged=cache.get(f"{m} unsupported", -1),
                             window=cache.get(f"{m} window", -1),
                             **score(coef, rec.truth)))
    return pd.DataFrame(rows)


def flag_summary(df, method="contribution"):
    """How the contribution rule's held-out check sorts its records, by family and noise.

    Per (family, noise) over every interval and length: ``records``, ``exact`` (records
    with the exact support within 5 %), ``exact flagged`` (of those, records with any
    equation flagged: false alarms), ``wrong`` and ``wrong flagged`` (of the others,
    records with an equation flagged: models the check catches).

    Returns
    -------
    pandas.DataFrame
    """
    check("method", method, choices=tuple(BENCHMARK_METHOD_WORDS))
    d = df[df.method == method]
    if d.empty or (d.flagged < 0).all():
        raise ParameterError(f"parameter 'df' holds no held-out flags of method {method!r}: "
                             "run_benchmark records them for the contribution rule")
    ok, flag = d.success.astype(bool), d.flagged > 0
    out = d.assign(exact=ok, **{"exact flagged": ok & flag, "wrong": ~ok, "wrong flagged": ~ok & flag})
    return (out.groupby(["family", "noise"])[["exact", "exact flagged", "wrong", "wrong flagged"]].sum()
            .astype(int).assign(records=out.groupby(["family", "noise"]).size())
            [["records", "exact", "exact flagged", "wrong", "wrong flagged"]])


def flag_facts(flags) -> dict:
    """:func:`flag_summary`'s totals by glue name, plain ints: ``n_exact``,
    ``n_exact_flagged``, ``n_wrong``, ``n_wrong_flagged``; and the check's set-up, the
    rule's defaults: ``fit_share_pct`` (the share of the record fitted, in %) and
    ``heldout_margin_pct`` (the margin, in % of the held-out variance)."""
    t = flags[["exact", "exact flagged", "wrong", "wrong flagged"]].sum()
    rule = ContributionSelection()
    return {"fit_share_pct": 100 * (1 - rule.holdout), "heldout_margin_pct": 100 * rule.heldout_margin,"n_exact": int(t["exact"]), "n_exact_flagged": int(t["exact flagged"]),
            "n_wrong": int(t["wrong"]), "n_wrong_flagged": int(t["wrong flagged"])}


def _axis_rows(df, axis, base_noise_pv, base_noise_ode):
    base = np.where(df.family == "pv", base_noise_pv, base_noise_ode)
    if axis == "noise":
        m = (df.interval == 1) & (df.length == 1.0)
    elif axis == "interval":
        m = np.isclose(df.noise, base) & (df.length == 1.0)
    else:
        m = np.isclose(df.noise, base) & (df.interval == 1)
    return df[m]


def summarise(df, axis="noise", base_noise_pv=0.1, base_noise_ode=0.01):
    """Rates over seeds along one axis of the sweep.

    Parameters
    ----------
    df : pandas.DataFrame
        :func:`run_benchmark`'s rows.
    axis : {"noise", "interval", "length"}
    base_noise_pv, base_noise_ode : float
        The noise of the interval and length sweeps (as given to :func:`run_benchmark`).

    Returns
    -------
    pandas.DataFrame
        One row per (system, level of the axis, method): ``records``, ``exact_rate``,
        ``success_rate`` (share of seeds), ``max_rel_error`` (the largest over seeds),
        ``median_rel_error``, ``spurious`` and ``missing`` (the largest over seeds),
        ``seconds`` (median).
    """
    check("axis", axis, choices=("noise", "interval", "length"))
    rows = _axis_rows(df, axis, base_noise_pv, base_noise_ode)
    order = {m: i for i, m in enumerate(dict.fromkeys(rows.system))}
    rows = rows.sort_values([axis], kind="stable").sort_values("system", key=lambda c: c.map(order),
                                                                kind="stable")
    g = rows.groupby(["system", "family", axis, "method"], sort=False)
    out = g.agg(records=("exact", "size"), exact_rate=("exact", "mean"), success_rate=("success", "mean"),
                max_rel_error=("max_rel_error", "max"), median_rel_error=("max_rel_error", "median"),
                spurious=("spurious", "max"), missing=("missing", "max"), seconds=("seconds", "median"))
    return out.reset_index()


def frontier(df, axis="noise", base_noise_pv=0.1, base_noise_ode=0.01, family=None):
    """Success rate per method and level of one axis, over every system (and seed) of a
    family: the frontier figures' data.

    Returns
    -------
    pandas.DataFrame
        Index: the axis's levels; columns: methods; values: share of records that are
        a success.
    """
    rows = _axis_rows(df, axis, base_noise_pv, base_noise_ode)
    if family is not None:
        check("family", family, choices=("pv", "ode"))
        rows = rows[rows.family == family]
    return rows.pivot_table(index=axis, columns="method", values="success", aggfunc="mean")


# ------------------------------------------------------------------------------- the page
def systems_table(systems=BENCHMARK_SYSTEMS):
    """One row per system, indexed by its name in words: family, base interval and length,
    library, noise unit, source.

    Returns
    -------
    pandas.DataFrame
    """
    rows = []
    for s in systems:
        _check_system(s)
        if s in PV_SYSTEMS:
            st = ESTIMATION_DEFAULTS[_pv_system(s)]
            rows.append(dict(system=system_words(s), family="the book's plants", dt=1e-4, length=st.ident_window,
                             library=st.library, noise="std [A or V]",
                             source="the book's plant and excitation (estimation set-up), seeds from "
                                    f"{HELD_OUT_SEED}"))
        else:
            o = ODE_SYSTEMS[s]
            rows.append(dict(system=system_words(s), family="pysindy's systems", dt=o.dt, length=o.t_end,
                             library=f"polynomial, degree {o.degree}", noise="fraction of each state's std",
                             source=o.source))
    return pd.DataFrame(rows).set_index("system")


def system_words(system) -> str:
    """A benchmark system's name as the page writes it (the systems table's index)."""
    _check_system(system)
    return ODE_SYSTEMS[system].title if system in ODE_SYSTEMS else system.replace("_", " ")


def summary_table(summary, axis, values):
    """One value of :func:`summarise` (``values``: ``success_rate``, ``max_rel_error``, ...)
    as the page shows it: a row per (system, level of ``axis``) in the summary's order (the
    systems as given, the levels rising), a column per method, systems and methods in
    words."""
    check("axis", axis, choices=("noise", "interval", "length"))
    t = summary.pivot_table(index=["system", axis], columns="method", values=values, sort=False)
    rows = list(dict.fromkeys(zip(summary["system"], summary[axis])))
    methods = list(dict.fromkeys(summary["method"]))
    t = t.reindex(index=pd.MultiIndex.from_tuples(rows, names=["system", axis]), columns=methods)
    t.index = t.index.set_levels(t.index.levels[0].map(system_words), level=0)
    t.columns = [BENCHMARK_METHOD_WORDS.get(m, m) for m in t.columns]
    t.columns.name = "method"
    return t


def frontier_level(rates, levels):
    """The largest level up to which (from the lowest) a method succeeds on every record.

    Parameters
    ----------
    rates : sequence of float
        Success rates in [0, 1], one per level, in the order of ``levels``.
    levels : sequence of float
        Increasing levels of the axis.

    Returns
    -------
    float or None
        None when the method fails some record at the lowest level.

    Examples
    --------
    >>> frontier_level([1.0, 1.0, 0.5, 1.0], [0, 0.1, 0.3, 1])
    0.1
    >>> frontier_level([0.5, 1.0], [0, 1]) is None
    True
    """
    rates, levels = list(rates), list(levels)
    if len(rates) != len(levels):
        raise ParameterError(f"parameters 'rates' and 'levels' must have the same length, got "
                             f"{len(rates)} and {len(levels)}")
    if any(b <= a for a, b in zip(levels, levels[1:])):
        raise ParameterError(f"parameter 'levels' must increase, got {levels}")
    last = None
    for r, lv in zip(rates, levels):
        if r < 1.0:
            break
        last = lv
    return None if last is None else float(last)


def headline(df, family, axis="noise", base_noise_pv=0.1, base_noise_ode=0.01):
    """The page's figures for one family and axis: per method, the success rate at every
    level, the frontier (:func:`frontier_level`), and the best of pysindy's peers.

    Returns
    -------
    dict
        ``levels`` (list of float), ``rates`` ({method: [rate per level]}), ``systems``
        (how many), ``frontier``
        ({method: level or None}), ``records`` (records per level), ``best_peer`` (the
        peer with the highest mean success rate over the levels, ties to the first of
        :data:`PEERS`) and ``best_peer_rate`` (that mean).
    """
    check("family", family, choices=("pv", "ode"))
    fr = frontier(df, axis, base_noise_pv, base_noise_ode, family=family)
    levels = [float(v) for v in fr.index]
    rates = {m: [float(v) for v in fr[m]] for m in fr.columns}
    rows = _axis_rows(df, axis, base_noise_pv, base_noise_ode)
    rows = rows[rows.family == family]
    n = rows.groupby(axis).size() / max(rows.method.nunique(), 1)
    peers = [m for m in PEERS if m in rates and m not in ("contribution", "algorithm1")]
    best = max(peers, key=lambda m: (np.mean(rates[m]), -peers.index(m))) if peers else None
    return dict(levels=levels, rates=rates, records=[int(n[lv]) for lv in fr.index],
                systems=int(rows.system.nunique()),
                frontier={m: frontier_level(r, levels) for m, r in rates.items()},
                best_peer=best, best_peer_rate=float(np.mean(rates[best])) if best else float("nan"))


def _level_words(axis, family, v):
    if axis == "noise":
        return f"noise std {v:g} A or V" if family == "pv" else f"a noise std of {v:g} \u00d7 each state's std"
    if axis == "interval":
        return f"a sample interval of {0.1 * v:g} ms" if family == "pv" else f"{v:g} \u00d7 the base interval"
    return f"a record of {0.5 * v:g} s" if family == "pv" else f"{v:g} \u00d7 the base length"


def frontier_words(head, method, axis, family):
    """Where a method's frontier lies, in words (for the page's prose, glued).

    >>> h = dict(levels=[0.0, 0.1, 0.3], frontier={"m": 0.1})
    >>> frontier_words(h, "m", "noise", "pv")
    'succeeds on every record up to noise std 0.1 A or V and fails some at noise std 0.3 A or V'
    """
    check("axis", axis, choices=("noise", "interval", "length"))
    check("family", family, choices=("pv", "ode"))
    levels, f = head["levels"], head["frontier"].get(method)
    if f is None:
        return f"fails some record already at {_level_words(axis, family, levels[0])}"
    if axis == "noise" and f == 0 and f != levels[-1]:        # "up to noise std 0" says it badly
        return (f"succeeds on every record only without noise and fails some at "
                f"{_level_words(axis, family, levels[levels.index(f) + 1])}")
    if f == levels[-1]:
        return f"succeeds on every record up to {_level_words(axis, family, f)}, the sweep's end"
    nxt = levels[levels.index(f) + 1]
    return (f"succeeds on every record up to {_level_words(axis, family, f)} and fails some at "
            f"{_level_words(axis, family, nxt)}")


def holds_everywhere(heads):
    """The methods that succeed on every record at every level of every axis and family
    of ``heads`` (``{axis: {family: headline}}``), in words:
    their names joined (``"none"`` for none).

    >>> h = {"noise": {"pv": dict(rates={"sr3": [1.0, 1.0], "frols": [1.0, 0.5]})}}
    >>> holds_everywhere(h)
    'SR3'
    """
    methods = None
    for by_family in heads.values():
        for h in by_family.values():
            ok = {m for m, r in h["rates"].items() if min(r) == 1.0}
            methods = ok if methods is None else methods & ok
    names = [words for m, words in BENCHMARK_METHOD_WORDS.items() if m in (methods or set())]
    return listed(names) if names else "none"
