"""Identification from sampled data: arrays in, an :class:`IdentifiedModel` out.

:func:`identify` fits the identified :class:`~pvdse_helpers.features.FeatureModel` (a
plain-numpy evaluator for many states at once), its labelled table, the support, the
condition number of the library matrix and the fitted ``pysindy.SINDy`` object for
reference. Derivatives come from pysindy's ``SmoothedFiniteDifference`` with scipy's
Savitzky-Golay filter (the paper's smoothing), or are passed in exactly
(``derivative="exact"``, a diagnostic). :func:`~.runs.identify_system` simulates an excited
record with one :class:`~.settings.IdentificationSettings` (:mod:`.runs`, with
:func:`gamma_sweep` and :func:`conditioning_table`, which repeat :func:`identify` over
gammas and libraries).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pysindy as ps
from scipy.signal import savgol_filter

from ..features import FeatureModel, FeatureSet
from ..knobs import catalogue as C
from ..validation import ParameterError, check, check_bool
from .algorithm1 import Algorithm1
from .cache import cached
from .selection import ContributionSelection
from .libraries import LIBRARIES, Library, build_library, constant_columns

#: the selection rules :func:`identify` takes (``selection``)
SELECTIONS = ("contribution", "gamma")


def condition_number(theta, scaled=False):
    """2-norm condition number of a library matrix (optionally with unit-norm columns)."""
    A = np.asarray(theta, dtype=float)
    if scaled:
        nrm = np.linalg.norm(A, axis=0)
        nrm[nrm == 0] = 1.0
        A = A / nrm
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


@dataclass(frozen=True)
class FitSettings:
    """What one :func:`identify` call ran with, as its result records it
    (:attr:`IdentifiedModel.settings`).

    Attributes
    ----------
    library : str
        The library's name (a :class:`~.libraries.LibrarySpec` as text).
    selection : {"contribution", "gamma"}
        The support rule.
    gamma : float or None
        Algorithm 1's sparsity factor (the knob ``gamma``); None with "contribution".
    method : {"single", "stls"} or None
        Algorithm 1's variant (the knob ``method``); None with "contribution".
    derivative : {"savgol", "exact"}
        How the derivatives were obtained.
    savgol_window, savgol_order : int or None
        The Savitzky-Golay smoothing [samples], [1]; None with exact derivatives.
    conditioned : bool
        The centred, scaled library.
    smooth_inputs : bool
        The inputs smoothed by the same filter.
    input_alignment : {"none", "zoh"}
        How held inputs were aligned with the central difference.
    trim : int
        Samples dropped at each end of the record.
    dt : float
        Sample interval [s].
    n_samples : int
        Rows of the regression (after the trim).
    n_features : int
        Features of the library.
    constant_inputs : tuple of str
        The inputs that never vary in the record.
    passes : int
        Threshold passes (Algorithm 1) or re-fits (the contribution rule) of the optimizer.
    """

    library: str
    selection: str
    gamma: float | None
    method: str | None
    derivative: str
    savgol_window: int | None
    savgol_order: int | None
    conditioned: bool
    smooth_inputs: bool
    input_alignment: str
    trim: int
    dt: float
    n_samples: int
    n_features: int
    constant_inputs: tuple
    passes: int


@dataclass(frozen=True)
class IdentifiedModel:
    """Result of :func:`identify`.

    Attributes
    ----------
    model : FeatureModel
        The identified right-hand side in physical units: ``model.rhs(x, u)`` is a plain
        numpy evaluator over any leading shape (sigma points), ``model.xi`` is Xi.
    xi_lstsq : ndarray, shape (L, n)
        Least-squares coefficients before the threshold (physical units).
    cond : float
        Condition number of the library matrix the least squares solved (the centred
        one when ``conditioned``).
    cond_raw : float
        Condition number of the library matrix in raw variables (the paper's).
    settings : FitSettings
        What the fit ran with (library, selection, gamma, method, derivative, window, ...).
    sindy : pysindy.SINDy
        The fitted pysindy model (reference only: far too slow for a filter).
    library : Library
    x, u, xdot : ndarray
        The (smoothed, trimmed) samples the regression used.
    warnings : tuple of str
    """

    model: FeatureModel
    xi_lstsq: np.ndarray
    cond: float
    cond_raw: float
    settings: FitSettings
    sindy: object
    library: Library
    x: np.ndarray
    u: np.ndarray
    xdot: np.ndarray
    warnings: tuple = field(default=())

    @property
    def support(self) -> np.ndarray:
        """Boolean (L, n): which features each equation keeps."""
        return self.model.support

    @property
    def features(self) -> FeatureSet:
        return self.model.features

    def rhs(self, x, u):
        """The identified ``f(x, u)`` (plain numpy, vectorised)."""
        return self.model.rhs(x, u)

    def table(self, nonzero_only=True):
        """Xi as a DataFrame: FeatureSet names as rows, ``d<state>/dt`` as columns."""
        return self.model.table(nonzero_only=nonzero_only)

    def predict_pysindy(self, x, u):
        """pysindy's own ``predict`` of the same model (slow; for checks)."""
        return self.sindy.predict(np.asarray(x, float), u=self.library.augment(x, u))

    def residual_rms(self):
        """RMS of ``xdot - f(x, u)`` over the data, per state."""
        r = self.xdot - self.model.rhs(self.x, self.u)
        return dict(zip(self.model.state_names, np.sqrt(np.mean(r ** 2, axis=0))))


def _check_array(name, a, ncols, names_label):
    a = np.asarray(a, dtype=float)
    if a.ndim != 2:
        raise ParameterError(f"parameter {name!r} must be a 2-D array (samples, {names_label}), "
                             f"got shape {a.shape}")
    if a.shape[1] != ncols:
        raise ParameterError(f"parameter {name!r} has {a.shape[1]} columns, but {ncols} "
                             f"{names_label} are named")
    bad = ~np.isfinite(a)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ParameterError(f"parameter {name!r} has {int(bad.sum())} NaN or infinite "
                             f"value(s), the first at sample {r}, column {c}; all must be finite")
    return a


def check_degenerate_data(x, u, state_names, input_names, rtol=1e-12, rank_tol=1e-10):
    """ParameterError for data that no least squares can identify from, naming the variables.

    * a state column that never varies (constant, or all zero): its derivative is zero
      and every feature built from it is collinear with another;
    * variables that are linearly dependent in the data (a state or a varying input that
      is an exact linear combination of others, e.g. a duplicated column): the linear
      part of every library is then rank-deficient. Tested on the centred, unit-variance
      columns of ``[x, u]``: smallest singular value below ``rank_tol`` times the largest.

    Inputs that never vary are not an error: :func:`identify` handles them
    (:func:`pvdse_helpers.identify.libraries.constant_columns`). A dependence that only
    appears among nonlinear features is not caught here.
    """
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    const = [n for j, n in enumerate(state_names)
             if np.ptp(x[:, j]) <= rtol * max(np.max(np.abs(x[:, j])), np.finfo(float).tiny)]
    if const:
        raise ParameterError(f"parameter 'x': state(s) {const} never vary in the data (constant or "
                             "all zero); every state must vary to be identified")
    names = list(state_names) + [n for n in input_names if n not in constant_columns(u, input_names, rtol)]
    z = np.column_stack([x] + [u[:, [j]] for j, n in enumerate(input_names) if n in names])
    z = (z - z.mean(axis=0)) / z.std(axis=0)
    _, sv, vt = np.linalg.svd(z, full_matrices=False)
    if sv[-1] < rank_tol * sv[0]:
        v = np.abs(vt[-1])
        dep = [names[j] for j in np.flatnonzero(v > 0.1 * v.max())]
        rank = int(np.sum(sv >= rank_tol * sv[0]))
        raise ParameterError(f"parameters 'x', 'u': the variables {dep} are linearly dependent in the "
                             f"data (rank {rank} of {len(names)} varying columns), so the library is "
                             "rank-deficient; remove or excite one of them")


@cached
def identify(x, u, dt, state_names, input_names, library="linear+rational",
             selection="contribution", gamma=None, method=None, derivative="savgol", xdot=None,
             savgol_window=21, savgol_order=3, conditioned=False, smooth_inputs=True,
             input_alignment="none", trim=None, compute_cond=True):
    """Identify ``xdot = theta(x, u) @ Xi`` from sampled data.

    The support is chosen by the contribution rule
    (:class:`pvdse_helpers.identify.selection.ContributionSelection`, no gamma) unless
    ``selection="gamma"`` asks for the paper's Algorithm 1 at ``gamma``.

    Parameters
    ----------
    x : array_like, shape (N, n)
        State samples (SI units: A, V), one row per sample, evenly spaced by ``dt``.
    u : array_like, shape (N, d)
        Input samples (V, rad/s, A, duty cycle).
    dt : float
        Sampling interval [s], > 0 (the paper: 1e-4).
    state_names, input_names : sequence of str
        Names of the columns of ``x`` and ``u``.
    library : str or LibrarySpec
        A name of :data:`LIBRARIES` (its keys: the linear library, with the rational
        DC-link term, with the duty cycle, with the duty cycle only in ``d*Vdc`` and
        ``d*Ipv``, the degree-2 library and the paper's full library) or a spec.
    selection : {"contribution", "gamma"}
        "contribution" (the default):
        :class:`pvdse_helpers.identify.selection.ContributionSelection`, the same rule on
        every plant; "gamma": the paper's Algorithm 1 with ``gamma`` and ``method``.
    gamma : float, optional
        Sparsity tuning factor of Algorithm 1, in the range of the knob ``gamma``
        (:data:`pvdse_helpers.knobs.catalogue.GAMMA`; the paper: 8 and 15); required by
        ``selection="gamma"``, refused by "contribution".
    method : {"single", "stls"}, optional
        Algorithm 1 as printed (the default with ``selection="gamma"``), or with re-fits
        until the support is stable (the knob ``method``); refused by "contribution".
    derivative : {"savgol", "exact"}
        Savitzky-Golay smoothing then central differences (pysindy's
        ``SmoothedFiniteDifference``), or the given ``xdot`` (diagnostic).
    xdot : array_like, shape (N, n), optional
        Exact derivatives [unit/s]; required when ``derivative="exact"``.
    savgol_window : int
        Savitzky-Golay window length in samples: in the range of the knob
        ``savgol_window``, and at most N.
    savgol_order : int
        Savitzky-Golay polynomial order: in the range of the knob ``savgol_order``, and
        below ``savgol_window`` (:func:`pvdse_helpers.knobs.catalogue.check_savgol`).
    conditioned : bool
        Centre and scale the variables of the polynomial features (coefficients are
        mapped back to physical units exactly).
    smooth_inputs : bool
        Apply the same Savitzky-Golay filter to the inputs (for a linear plant the
        filtered signals then obey the same equations exactly).
    input_alignment : {"none", "zoh"}
        "zoh": inputs held over each step (a discrete controller) are replaced by the
        mean of adjacent samples, which is what the central difference at a sample sees.
    trim : int, optional
        Samples dropped at each end (edge effects of the filter); default half a window
        for "savgol", 0 for "exact".
    compute_cond : bool
        Compute the condition numbers (two SVDs of the library matrix).

    Returns
    -------
    IdentifiedModel

    Raises
    ------
    ParameterError
        For a bad parameter or bad data, before any fitting.
    """
    # ---- validation, before anything long
    state_names, input_names = tuple(state_names), tuple(input_names)
    selection = check("selection", selection, choices=SELECTIONS)
    if selection == "gamma":
        if gamma is None:
            raise ParameterError("parameter 'gamma' is required by selection='gamma' "
                                 f"(Algorithm 1): {C.GAMMA.range_text()} (the paper: 8 and 15)")
        gamma = C.GAMMA.require(gamma)
        method = C.METHOD.require("single" if method is None else method)
    else:
        for name, v in (("gamma", gamma), ("method", method)):
            if v is not None:
                raise ParameterError(f"parameter {name!r} belongs to selection='gamma' (Algorithm 1); "
                                     f"with selection='contribution' it must be None, got {v!r}")
    derivative = check("derivative", derivative, choices=("savgol", "exact"))
    input_alignment = check("input_alignment", input_alignment, choices=("none", "zoh"))
    conditioned = check_bool("conditioned", conditioned)
    smooth_inputs = check_bool("smooth_inputs", smooth_inputs)
    dt = check("dt", dt, low=0, low_open=True, high=np.inf, high_open=True)
    if isinstance(library, str):
        check("library", library, choices=tuple(LIBRARIES))
    x = _check_array("x", x, len(state_names), "states")
    u = _check_array("u", u, len(input_names), "inputs")
    N = len(x)
    if len(u) != N:
        raise ParameterError(f"parameters 'x' and 'u' must have the same number of samples, "
                             f"got {N} and {len(u)}")
    check_degenerate_data(x, u, state_names, input_names)
    if derivative == "exact":
        if xdot is None:
            raise ParameterError("parameter 'xdot' is required when derivative='exact'")
        xdot = _check_array("xdot", xdot, len(state_names), "states")
        if len(xdot) != N:
            raise ParameterError(f"parameter 'xdot' must have as many samples as 'x' ({N}), got {len(xdot)}")
    else:
        savgol_window, savgol_order = C.check_savgol(savgol_window, savgol_order, samples=N)
    if trim is None:
        trim = savgol_window // 2 if derivative == "savgol" else 0
    trim = check("trim", trim, low=0, high=max(0, (N - 3) // 2), integer=True)
    msgs = []
    const = constant_columns(u, input_names)
    for name in const:
        msg = (f"input {name!r} never varies in the data: it is collinear with a constant and "
               f"enters the library as a linear term only"
               + (" (replaced by the constant feature '1' in the conditioned library)" if conditioned else ""))
        warnings.warn(msg, UserWarning, stacklevel=2)
        msgs.append(msg)

    # ---- derivatives and smoothing (pysindy's differentiation, scipy's filter)
    if input_alignment == "zoh":
        # u[k] is held on [t_k, t_k+1); the central difference at t_k spans u[k-1], u[k]
        u = np.concatenate([u[:1], 0.5 * (u[1:] + u[:-1])])
    t = np.arange(N) * dt
    if derivative == "savgol":
        diff = ps.SmoothedFiniteDifference(
            smoother_kws={"window_length": savgol_window, "polyorder": savgol_order})
        xd = np.asarray(diff(x, t))
        xs = np.asarray(diff.smoothed_x_)
        us = savgol_filter(u, savgol_window, savgol_order, axis=0) if smooth_inputs else u
        # a constant column must stay exactly constant (the filter leaves rounding noise)
        for name in const:
            j = input_names.index(name)
            us[:, j] = u[:, j]
    else:
        diff = None
        xd, xs, us = xdot, x, u
    sl = slice(trim, N - trim)
    xs, us, xd, t = xs[sl], us[sl], xd[sl], t[sl]

    # ---- library, optimizer, fit
    lib = build_library(library, state_names, input_names, constant_inputs=const,
                        conditioned=conditioned, data=(xs, us))
    if len(xs) < len(lib.features):
        msg = (f"{len(xs)} samples for {len(lib.features)} features: the least squares is "
               "underdetermined")
        warnings.warn(msg, UserWarning, stacklevel=2)
        msgs.append(msg)
    if selection == "contribution":
        opt = ContributionSelection(coef_map=lib.coef_map, names=state_names)
    else:
        opt = Algorithm1(gamma=gamma, method=method, coef_map=lib.coef_map)
    model = ps.SINDy(optimizer=opt, feature_library=lib.pysindy, differentiation_method=diff)
    uaug = lib.augment(xs, us)
    variables = state_names + input_names
    aug_names = list(input_names)
    if lib.centre is not None:
        aug_names += [f"{variables[j]}~" for j in lib.varying]   # centred copies
    model.fit(xs, t=dt, x_dot=xd, u=uaug, feature_names=list(state_names) + aug_names)
    xi = opt.coef_physical_.T
    fm = FeatureModel(lib.features, xi)
    cond = cond_raw = float("nan")
    if compute_cond:
        theta_fit = lib.fit_matrix(xs, us, uaug)
        cond = condition_number(theta_fit)
        cond_raw = cond if lib.coef_map is None else condition_number(lib.features.evaluate(xs, us))
    settings = FitSettings(library=library if isinstance(library, str) else str(library),
                           selection=selection, gamma=gamma, method=method, derivative=derivative,
                           savgol_window=savgol_window if derivative == "savgol" else None,
                           savgol_order=savgol_order if derivative == "savgol" else None,
                           conditioned=conditioned, smooth_inputs=smooth_inputs,
                           input_alignment=input_alignment, trim=trim, dt=dt, n_samples=len(xs),
                           n_features=len(lib.features), constant_inputs=tuple(const),
                           passes=opt.n_passes_)
    return IdentifiedModel(fm, opt.coef_lstsq_physical_.T.copy(), cond, cond_raw, settings,
                           model, lib, xs, us, xd, tuple(msgs))
