"""What every identification method of chapter 09 returns, and the pieces they share.

Each method (:mod:`.sparse`, :mod:`.dmdc`, :mod:`.linear_ls`, :mod:`.edmdc`,
:mod:`.physics`) returns a :class:`MethodFit` whose ``model`` is a
:class:`pvdse_helpers.features.FeatureModel`, the one model type the UKF of
:mod:`pvdse_helpers.estimate` takes.

Discrete-time maps and the filter
---------------------------------
DMD with control and EDMD identify a *discrete-time* map ``x[k+1] = G(x[k], u[k])``,
while the filter advances a continuous right-hand side with one Euler step,
``x[k+1] = x[k] + dt f(x[k], u[k])`` (``pvdse_helpers/estimate/kernels.py``). The adapter is
exact, not an approximation: ``f = (G(x, u) - x) / dt`` makes the filter's Euler step
reproduce ``G`` to rounding, as long as the filter runs at the data's ``dt``
(:func:`discrete_to_rhs`; :attr:`MethodFit.dt` records it, and
:func:`pvdse_helpers.studies.methods.check_dt` refuses another). This route keeps one
filter engine and one model type for every method; a separate discrete-map filter
would duplicate the compiled UKF for no gain.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import savgol_filter

from ..features import FeatureModel, FeatureSet
from ..knobs import catalogue as C
from ..validation import ParameterError, check

__all__ = ["MethodFit", "check_record", "smooth", "discrete_to_rhs", "varying_inputs"]


@dataclass(frozen=True)
class MethodFit:
    """One identified model.

    Attributes
    ----------
    method : str
        The method's key (``"sparse"``, ``"dmdc"``, ``"linear_ls"``, ``"edmdc"``,
        ``"physics"``).
    model : FeatureModel
        ``dx/dt = f(x, u)`` for the UKF (for a discrete map, ``(G - x) / dt``).
    fit_seconds : float
        Wall time of the identification itself [s] (data given, simulation excluded);
        on a shared machine it also counts the neighbours, so no verdict reads it.
    dt : float
        Sample time the model is valid at [s] (a discrete map holds at this ``dt`` only).
    discrete : bool
        Whether ``model`` encodes a discrete-time map (see the module docstring).
    info : dict
        Method-specific diagnostics (rank, number of features, ...).
    cpu_seconds : float or None
        CPU time of the identification in the calling thread [s] (``time.thread_time``,
        set by :func:`.registry.fit_method`): the work itself, what the verdicts read.
    """

    method: str
    model: FeatureModel
    fit_seconds: float
    dt: float
    discrete: bool = False
    info: dict = field(default_factory=dict)
    cpu_seconds: float | None = None

    @property
    def n_terms(self) -> int:
        """Nonzero coefficients of the model."""
        return int(np.count_nonzero(self.model.xi))


def check_record(x, u, dt, state_names, input_names, min_samples=10):
    """Validated float arrays ``x (N, n)``, ``u (N, d)`` and ``dt``; ParameterError names
    the parameter and what it must be."""
    dt = check("dt", dt, low=0, low_open=True, high=1e-2)
    state_names, input_names = tuple(state_names), tuple(input_names)
    out = []
    for name, a, names in (("x", x, state_names), ("u", u, input_names)):
        a = np.asarray(a, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(names):
            raise ParameterError(f"parameter {name!r} must have shape (N, {len(names)}) for "
                                 f"{list(names)}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"parameter {name!r} must be finite (it holds NaN or inf)")
        out.append(a)
    x, u = out
    if len(x) != len(u):
        raise ParameterError(f"parameters 'x' and 'u' must have as many samples, got {len(x)} and {len(u)}")
    if len(x) < min_samples:
        raise ParameterError(f"parameter 'x' must hold at least {min_samples} samples, got {len(x)}")
    return x, u, dt, state_names, input_names


def smooth(a, window, order):
    """Savitzky-Golay smoothing along time (scipy), the book's pre-processing
    (``pvdse_helpers/identify/`` smooths the same way before differentiating)."""
    window, order = C.check_savgol(window, order, samples=len(a))
    return savgol_filter(np.asarray(a, dtype=float), window, order, axis=0)


def varying_inputs(u, input_names, rtol=1e-12):
    """Indices of the inputs that vary in the record (a constant input, ``w0``, is
    collinear with the affine term and is left to it)."""
    u = np.asarray(u, dtype=float)
    span = np.ptp(u, axis=0)
    scale = np.maximum(np.abs(u).max(axis=0), 1e-300)
    return [j for j in range(u.shape[1]) if span[j] > rtol * scale[j]]


def discrete_to_rhs(features: FeatureSet, W, dt) -> FeatureModel:
    """The FeatureModel ``f = (theta(x, u) @ W - x) / dt`` of a discrete map
    ``x[k+1] = theta(x[k], u[k]) @ W``; ``features`` must hold every state as a linear
    feature (it is where ``- x`` goes)."""
    W = np.array(W, dtype=float)
    n = len(features.state_names)
    if W.shape != (len(features), n):
        raise ParameterError(f"parameter 'W' must have shape {(len(features), n)}, got {W.shape}")
    E = np.zeros_like(W)
    for h in range(n):
        unit = np.zeros(features.powers.shape[1], dtype=np.int64)
        unit[h] = 1
        rows = np.flatnonzero(np.all(features.powers == unit, axis=1) & (features.trig == 0))
        if rows.size == 0:
            raise ParameterError(f"the features must include the state {features.state_names[h]!r} "
                                 "as a linear term")
        E[rows[0], h] = 1.0
    return FeatureModel(features, (W - E) / dt)
