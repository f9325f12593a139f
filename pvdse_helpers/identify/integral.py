"""The integral (weak) formulation of the regression: no derivative of noisy data.

Integrating ``xdot = Xi^T theta(x, u)`` over a window ``[t_a, t_b]`` gives

    x(t_b) - x(t_a) = Xi^T  int_{t_a}^{t_b} theta(x(t), u(t)) dt,

a regression whose target is a difference of samples and whose regressors are integrals
of the library, so neither side differentiates the noisy record. :func:`integral_regression`
forms it from sampled states and inputs: the library evaluated on the samples as they are
(noisy, unsmoothed), each column integrated by the trapezoid rule
(``scipy.integrate.cumulative_trapezoid``), one row per window of ``window`` samples
starting every ``stride`` samples. :func:`integral_fit` selects the support on that
regression with :class:`~pvdse_helpers.identify.selection.ContributionSelection`, the same
rule the derivative regression uses.

The library is any callable ``theta(x, u)`` (a :class:`~pvdse_helpers.features.FeatureSet`'s
``evaluate``, or a fitted pysindy library's ``transform`` of ``[x, u]``): pysindy 2.1's
``WeakPDELibrary`` takes no control input, so the integration is done here, on the same
library and feature order the derivative regression uses.

Windows overlap by default (``stride`` 1): the regression then keeps about as many rows as
the record has samples whatever the window, so a coarse or short record still has many
more rows than the library has columns (non-overlapping windows of 100 samples leave 10
rows of a 1000-sample record, fewer than the 18 columns of the two-stage library), and
every interior sample is the start of one window and the end of another, so each enters
the targets with the same weight. Neighbouring rows then share most of their samples, so
their errors are correlated; least squares stays unbiased by that, only its spread is not
the independent-rows formula's.

Known bias (errors in variables): the library is evaluated on noisy states. For a linear
column the noise enters the regressor as a zero-mean error that the window's integral
averages down (its share of the regressor's spread falls as one over the square root of
the window while the window is short against the dynamics), but a nonlinear column of noisy states is biased, ``E[(x + e)^2] = x^2 +
sigma^2`` and ``E[(x + e)^3] = x^3 + 3 sigma^2 x``, and a bias that is the same in every
sample is not removed by integrating: it moves into the constant and linear terms'
coefficients. The trapezoid rule is also exact only for a library that is linear in time
between samples: at a coarse sample interval its error is of order ``(omega dt)^2 / 12``
of a mode of angular frequency ``omega``.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 101)
>>> x = np.exp(-2.0 * t)[:, None]                  # xdot = -2 x
>>> A, Y = integral_regression(x, np.zeros((101, 0)), t, lambda x, u: x, window=10)
>>> A.shape, Y.shape
((91, 1), (91, 1))
>>> round(float(np.linalg.lstsq(A, Y, rcond=None)[0][0, 0]), 3)
-2.0
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_trapezoid

from ..validation import ParameterError, check
from .selection import ContributionSelection

__all__ = ["integral_regression", "integral_fit", "default_window", "WINDOW"]

#: The window in samples, the same for every system and record: the one tuning choice of
#: the formulation, chosen here once, before the benchmark's seeds were run. On chapter
#: 12's records of seeds 0 and 1 (the benchmark's seeds start at 9) of the paper's
#: single-stage plant, the stiff-grid and the two-stage 50 Hz variants and pysindy's five
#: systems, at noise 0, 0.1, 0.3 and 1.0 (the family's unit) and, at the family's base
#: noise, interval 5 and half the length (96 records), a window of 100 samples gave the
#: most exact supports of the windows 20, 50, 100, 200 and 400 samples and 1/200, 1/100,
#: 1/50, 1/20, 1/10 and 1/5 of the record: 59 of 96 (1/20 of the record 58, 50 samples
#: 56, 200 samples 51, 20 samples 37; the contribution rule on the derivative 29).
WINDOW = 100


def default_window(n_samples):
    """:data:`WINDOW` samples, at most a quarter of the record's ``n_samples`` (so that a
    short or coarse record keeps three quarters of its samples as window starts), at
    least 1."""
    n_samples = check("n_samples", n_samples, low=2, integer=True)
    return max(1, min(WINDOW, (n_samples - 1) // 4))


def _check_samples(x, u, t):
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    t = np.asarray(t, dtype=float)
    if x.ndim != 2:
        raise ParameterError(f"parameter 'x' must be a 2-D array (samples, states), got shape {x.shape}")
    if u.ndim != 2 or len(u) != len(x):
        raise ParameterError(f"parameter 'u' must be a 2-D array with as many samples as 'x' "
                             f"({len(x)}), got shape {u.shape}")
    if t.ndim != 1 or len(t) != len(x):
        raise ParameterError(f"parameter 't' must be a 1-D array with as many samples as 'x' "
                             f"({len(x)}), got shape {t.shape}")
    for name, a in (("x", x), ("u", u), ("t", t)):
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"parameter {name!r} has NaN or infinite entries; all must be finite")
    if np.any(np.diff(t) <= 0):
        raise ParameterError("parameter 't' must increase strictly")
    return x, u, t


def integral_regression(x, u, t, library, window=None, stride=1):
    """Targets ``x(t_b) - x(t_a)`` and regressors ``int_{t_a}^{t_b} theta dt`` over windows.

    Parameters
    ----------
    x : array_like, shape (N, n)
        State samples as recorded (noisy, not smoothed).
    u : array_like, shape (N, d)
        Input samples (``d`` may be 0).
    t : array_like, shape (N,)
        Sample times [s], strictly increasing.
    library : callable
        ``library(x, u)`` -> ``theta``, shape (N, L).
    window : int, optional
        Samples from a window's start to its end, ``t_b = t[a + window]``; in [1, N - 1]
        (default :func:`default_window` of N).
    stride : int
        Samples between the starts of consecutive windows; in [1, window] (``window``:
        windows that touch without overlapping).

    Returns
    -------
    A : ndarray, shape (M, L)
        The library's integrals over the M windows.
    Y : ndarray, shape (M, n)
        The states' increments over the same windows.
    """
    x, u, t = _check_samples(x, u, t)
    N = len(x)
    if N < 2:
        raise ParameterError(f"parameter 'x' must hold at least 2 samples, got {N}")
    window = default_window(N) if window is None else check("window", window, low=1, high=N - 1,
                                                            integer=True)
    stride = check("stride", stride, low=1, high=window, integer=True)
    # the library of the noisy samples: a nonlinear column is biased by the noise (errors
    # in variables, E[(x + e)^2] = x^2 + sigma^2), which the integral does not remove
    theta = np.asarray(library(x, u), dtype=float)
    if theta.ndim != 2 or len(theta) != N:
        raise ParameterError(f"parameter 'library' must return an array of shape ({N}, L), got "
                             f"shape {theta.shape}")
    # C[k] = int_{t_0}^{t_k} theta dt: every window's integral is a difference of two rows
    C = cumulative_trapezoid(theta, t, axis=0, initial=0.0)
    a = np.arange(0, N - window, stride)
    return C[a + window] - C[a], x[a + window] - x[a]


def integral_fit(x, u, t, library, window=None, stride=1, names=None):
    """Coefficients, shape (n, L), of the contribution rule on the integral regression.

    :class:`~pvdse_helpers.identify.selection.ContributionSelection` at its defaults on
    :func:`integral_regression`'s rows; its warnings (a support that explains little,
    a model the held-out rows do not support) pass through.

    Parameters
    ----------
    x, u, t, library, window, stride
        As for :func:`integral_regression`.
    names : sequence of str, optional
        State names for the rule's warnings.

    Returns
    -------
    ndarray, shape (n, L)
        Rows are equations, columns the library's features (the layout of pysindy's
        ``coef_``).

    Notes
    -----
    Measured on 2026-12-24 as chapter 12's method ``"integral_contribution"`` (the
    default window, seeds 9 and 10, which did not choose it) with::

        OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 nice -n 10 python benchmarks/bench_beyond.py \
            --seeds 2 --systems paper_single_stage single_stiff_ac two_50hz lorenz \
            forced_oscillator duffing van_der_pol lotka_volterra --methods contribution \
            integral_contribution algorithm1 stlsq_cv stlsq_0.1 sr3 ssr frols ensemble \
            --noises 0 0.1 0.3 1.0 --intervals 1 5 --lengths 1.0

    (90 records, 541 s wall for the nine methods). Exact-support rate over every system
    and seed of a family / largest relative coefficient error; the best of pysindy's
    peers by :func:`pvdse_helpers.studies.benchmark.headline`'s rule is ``stlsq_cv`` in
    both families and on both axes:

    ======  =====  ========  =======  ===============  ===============  ===============
    family  noise  interval  records  contribution     integral         stlsq_cv
    ======  =====  ========  =======  ===============  ===============  ===============
    plants  0      1         6        0.50 / 0.00097   0.67 / 0.00042   0.17 / 0.00091
    plants  0.1    1         6        0.83 / 1         1.00 / 0.016     0.00 / 4.2
    plants  0.3    1         6        0.00 / 7.2       0.33 / 1         0.00 / 6.3
    plants  1.0    1         6        0.00 / 7.1       0.00 / 7.1       0.00 / 6.3
    plants  0.1    5         6        0.33 / 4.7       0.33 / 6.8       0.00 / 6.1
    ODEs    0      1         10       0.20 / 0.0015    0.80 / 0.00039   0.60 / 0.0015
    ODEs    0.01   1         10       0.40 / 1         1.00 / 0.0097    0.80 / 1
    ODEs    0.1    1         10       0.00 / 1         0.40 / 1         0.10 / 1
    ODEs    0.3    1         10       0.00 / 1         0.20 / 1         0.20 / 4.9
    ODEs    1.0    1         10       0.00 / 1         0.00 / 1         0.00 / 1
    ODEs    0.01   5         10       1.00 / 0.069     1.00 / 0.061     0.60 / 1
    ======  =====  ========  =======  ===============  ===============  ===============

    (plants: noise std [A or V]; ODEs: pysindy's systems, noise as a fraction of each
    state's std; at ODE noise 0.1 the best peer there is ``ssr``, 0.20 / 1.)
    It wins or ties the contribution rule on the derivative at every condition of this
    sweep: the plants at noise 0.1 (all 6 records) and 0.3 (the paper's single-stage
    plant, both seeds, its largest error 0.017), pysindy's systems at noise 0.01 (all 10)
    and 0.1 (Van der Pol and Lotka-Volterra, both seeds) and 0.3 (Lotka-Volterra). It
    does not hold everywhere: at noise 1.0 no record of either family has its exact
    support; at 5x coarser sampling of the plants it fails the stiff-grid and the 50 Hz
    two-stage variants as the derivative's rule does, with a larger largest error (6.8
    against 4.7); at noise 0.1 Lorenz, the forced oscillator and Duffing each lose their
    smallest terms (Lorenz's ``-y`` in ``dy``, the oscillator's two dampings ``-0.1``,
    Duffing's ``-0.05 x``): the residual is then mostly the target's noise, two samples'
    worth that the window does not average, and removing such a term raises it by less
    than the rule's factor 2 (the oscillator's dampings carry 0.25 % of their
    increments' variance against the noise's 0.7 % to 0.8 %, Duffing's term 1.5 %
    against 5.6 %); and on clean records the trapezoid rule's error is fitted by spurious
    terms of tiny coefficients (Lotka-Volterra, both seeds; the paper's single-stage plant
    and the 50 Hz two-stage variant at seed 10). On those three records (the first seed
    of Lotka-Volterra) the exact model leaves 4e-5 to 6e-5 of the increments' std with
    the trapezoid rule and 3e-8 to 2.3e-7 with Simpson's rule
    (``scipy.integrate.cumulative_simpson``), which gives each its exact support; not
    adopted here, the measurement above is the trapezoid rule's.
    """
    A, Y = integral_regression(x, u, t, library, window=window, stride=stride)
    if len(A) <= A.shape[1]:
        raise ParameterError(f"parameter 'window': {len(A)} windows for {A.shape[1]} library columns; "
                             "a shorter window or stride, or a longer record, is needed")
    opt = ContributionSelection(names=None if names is None else list(names)).fit(A, Y)
    return np.asarray(opt.coef_, dtype=float).reshape(Y.shape[1], A.shape[1])
