"""Settings of the unscented Kalman filter, its sigma-point weights and its divergence error."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from ..knobs.catalogue import ENGINES, UKF_VARIANTS
from ..validation import ParameterError, check

#: the measurement updates: plain, Huber-weighted, or gated
ROBUST_UPDATES = ("none", "huber", "gate")
ADAPT = ("none", "sage_husa", "matching")
ADAPT_NOISE = ("both", "Q", "R")
#: the per-sample statistic an adapted R averages (:mod:`.adaptive`)
ADAPT_R_STATISTICS = ("residual", "innovation")

SOURCE_PAPER = "the paper, Section V-A"


class FilterDivergedError(RuntimeError):
    """The filter's estimate or covariance left the finite, bounded region.

    Attributes
    ----------
    step : int
        Index of the time step at which it happened.
    time : float
        Its time [s].
    state : str
        The state (or covariance entry) that failed.
    """

    def __init__(self, message, step, time, state):
        super().__init__(message)
        self.step, self.time, self.state = step, time, state



def _as_cov(name, value, size, *, definite):
    """A covariance given as a scalar (times I), a vector (diagonal) or a matrix."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = float(a) * np.eye(size)
    elif a.ndim == 1:
        if a.shape != (size,):
            raise ParameterError(f"parameter {name!r} as a diagonal must have {size} entries, "
                                 f"got shape {a.shape}")
        a = np.diag(a)
    if a.shape != (size, size):
        raise ParameterError(f"parameter {name!r} must be a {size} x {size} matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"parameter {name!r} must be finite")
    if not np.allclose(a, a.T, rtol=1e-12, atol=0.0):
        raise ParameterError(f"parameter {name!r} must be symmetric")
    w = np.linalg.eigvalsh(a)
    scale = max(float(np.max(np.abs(w))), np.finfo(float).tiny)
    if definite and not w.min() > 0:
        raise ParameterError(f"parameter {name!r} must be positive definite, "
                             f"its smallest eigenvalue is {w.min():.3g}")
    if not definite and w.min() < -1e-12 * scale:
        raise ParameterError(f"parameter {name!r} must be positive semi-definite, "
                             f"its smallest eigenvalue is {w.min():.3g}")
    a = 0.5 * (a + a.T)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class UKFSettings:
    """Settings of the unscented Kalman filter (SI units).

    Attributes
    ----------
    dt : float
        Filter time step [s]; must equal the spacing of the time grid. 1e-4 s: the
        paper's sample time (Section V-A).
    measured : tuple of str
        Measured states: ``("Vod", "Voq", "Vdc")``, the paper's ``y = [x5, x6, x7]``
        (Section IV-B).
    R : float or array, shape (m, m)
        Measurement-noise covariance [V^2]; a scalar means ``R * I``. ``1e-2 I``: the
        paper (Section V-A).
    Q : float or array, shape (n, n)
        Process-noise covariance per step, in the states' units squared; a scalar means
        ``Q * I``. The paper gives the truth's process noise (sigma I, Section V-C) but
        not the filter's: 1e-6 I chosen here, because a filter needs some process noise
        to keep its gain and 1e-6 is small against every state's variation.
    kappa : float
        Julier's spread parameter [1]; 0.5 gives the paper's equal weights 1/(2n+1)
        (Section IV-C.2).
    variant : str
        ``"julier"`` (filterpy's unscented transform) or ``"paper"`` (the paper's
        formulas literally, see the module docstring).
    jitter : float
        Relative jitter added to the diagonal when a Cholesky factorisation fails:
        ``jitter * mean(diag) * 10**k`` at the k-th retry. 1e-12 chosen here, because
        it is far below any covariance the filter reports yet lifts rounding-level
        indefiniteness.
    max_jitter_tries : int
        Retries before the filter gives up with :class:`FilterDivergedError`. 8 chosen
        here (up to a relative 1e-5 of the diagonal).
    divergence_bound : float
        A state estimate larger in magnitude than this [V or A] counts as diverged. 1e6
        chosen here: a thousand times the largest voltage of the systems.
    robust : str
        The update under outliers: ``"none"`` (the paper's), ``"huber"`` (a Huber-type
        update: when the NIS ``d^2`` exceeds ``c^2``, the update uses ``R / w`` with
        ``w = c / d``, so an outlier's pull grows like ``d`` instead of ``d^2``) or
        ``"gate"`` (a chi-square gate: no update when ``d^2 > c^2``).
    robust_alpha : float
        ``c^2`` is the chi-square quantile ``1 - robust_alpha`` with ``m`` degrees of
        freedom: the share of good samples that a consistent filter down-weights. 0.01
        chosen here (c^2 = 11.3 for m = 3).
    adapt : str
        Adaptive noise statistics (:mod:`pvdse_helpers.estimate.adaptive`): ``"none"``
        (Q and R fixed, the paper's), ``"sage_husa"`` (exponentially weighted, forgetting
        factor ``adapt_forgetting``) or ``"matching"`` (covariance matching over a window
        of ``adapt_window`` updates). An adapted Q or R starts from the diagonal of the
        one given and stays diagonal.
    adapt_noise : str
        What is adapted: ``"both"``, ``"Q"`` or ``"R"``.
    adapt_forgetting : float
        Sage-Husa's forgetting factor ``b`` in (0, 1): the estimate's memory is about
        ``1 / (1 - b)`` updates. 0.999 chosen here (1000 updates, 0.1 s at every step).
    adapt_window : int
        Updates averaged by covariance matching, in [2, 10^6]. 1000 chosen here (the same
        memory as ``adapt_forgetting``).
    adapt_floor : float
        Every adapted variance stays at or above this fraction of its initial value, in
        (0, 1]: the diagonal Q and R stay positive definite. 1e-4 chosen here.
    adapt_R_statistic : str
        The sample an adapted R averages: ``"residual"`` (``eps^2 + P_mm``, the posterior
        residual; the default) or ``"innovation"`` (``nu^2 - Pm_mm``, the innovation
        minus the predicted variance, Mehra's innovation-based estimate).
    """

    dt: float = 1e-4
    measured: tuple = ("Vod", "Voq", "Vdc")
    R: object = 1e-2
    Q: object = 1e-6
    kappa: float = 0.5
    variant: str = "julier"
    jitter: float = 1e-12
    max_jitter_tries: int = 8
    divergence_bound: float = 1e6
    robust: str = "none"
    robust_alpha: float = 0.01
    adapt: str = "none"
    adapt_noise: str = "both"
    adapt_forgetting: float = 0.999
    adapt_window: int = 1000
    adapt_floor: float = 1e-4
    adapt_R_statistic: str = "residual"

    SOURCES = {
        "dt": SOURCE_PAPER, "measured": "the paper, Section IV-B", "R": SOURCE_PAPER,
        "Q": "chosen here, because the paper gives the filter's Q nowhere",
        "kappa": "gives the paper's equal weights 1/(2n+1), Section IV-C.2",
        "variant": "chosen here: a consistent unscented transform (the paper's is not)",
        "jitter": "chosen here", "max_jitter_tries": "chosen here",
        "divergence_bound": "chosen here",
        "robust": "the paper's plain update by default; Huber-type or gated: chosen here",
        "robust_alpha": "chosen here: 1 % of good samples down-weighted",
        "adapt": "the paper's fixed Q and R by default; adaptive: chosen here (chapter 10)",
    }

    def __post_init__(self):
        check("dt", self.dt, low=0, low_open=True)
        if isinstance(self.measured, str) or len(self.measured) == 0:
            raise ParameterError(f"parameter 'measured' must be a non-empty tuple of state names, "
                                 f"got {self.measured!r}")
        object.__setattr__(self, "measured", tuple(self.measured))
        if len(set(self.measured)) != len(self.measured):
            raise ParameterError(f"parameter 'measured' names a state twice: {self.measured!r}")
        object.__setattr__(self, "R", _as_cov("R", self.R, len(self.measured), definite=True))
        check("kappa", self.kappa, low=0, high=100)
        check("variant", self.variant, choices=UKF_VARIANTS)
        check("jitter", self.jitter, low=0, low_open=True, high=1e-3)
        check("max_jitter_tries", self.max_jitter_tries, low=0, high=30, integer=True)
        check("divergence_bound", self.divergence_bound, low=0, low_open=True)
        check("robust", self.robust, choices=ROBUST_UPDATES)
        check("robust_alpha", self.robust_alpha, low=0, low_open=True, high=0.5)
        check("adapt", self.adapt, choices=ADAPT)
        check("adapt_noise", self.adapt_noise, choices=ADAPT_NOISE)
        check("adapt_forgetting", self.adapt_forgetting, low=0, low_open=True, high=1, high_open=True)
        check("adapt_window", self.adapt_window, low=2, high=10 ** 6, integer=True)
        check("adapt_floor", self.adapt_floor, low=0, low_open=True, high=1)
        check("adapt_R_statistic", self.adapt_R_statistic, choices=ADAPT_R_STATISTICS)
        if self.adapt != "none" and np.ndim(self.Q) == 0 and not float(self.Q) > 0:
            raise ParameterError(f"parameter 'Q' must be positive when adapt = {self.adapt!r} "
                                 f"(the floor is a fraction of it), got {self.Q!r}")

    def robust_threshold(self):
        """(mode, c^2): mode 0 plain, 1 Huber-type, 2 gate; c^2 the NIS threshold."""
        return ROBUST_UPDATES.index(self.robust), float(chi2.ppf(1 - self.robust_alpha, len(self.measured)))

    def q_matrix(self, n):
        """Q as an ``n x n`` matrix (validated; positive definite when adapted)."""
        return _as_cov("Q", self.Q, n, definite=self.adapt != "none")

    def as_rows(self, n=None):
        """(setting, value, source) rows for the chapter's settings table."""
        q = self.Q if np.ndim(self.Q) == 0 else "matrix"
        r = self.R
        r_text = f"{r[0, 0]:g} I" if np.allclose(r, r[0, 0] * np.eye(len(r))) else "matrix"
        return [("time step [s]", f"{self.dt:g}", self.SOURCES["dt"]),
                ("measured states", ", ".join(self.measured), self.SOURCES["measured"]),
                ("measurement-noise covariance R [V\u00b2]", r_text, self.SOURCES["R"]),
                ("process-noise covariance Q [A\u00b2 or V\u00b2 per step]",
                 f"{q:g} I" if not isinstance(q, str) else q, self.SOURCES["Q"]),
                ("\u03ba of the sigma points [1]", f"{self.kappa:g}", self.SOURCES["kappa"]),
                ("unscented-transform variant", self.variant, self.SOURCES["variant"]),
                ("relative jitter when a Cholesky factorisation fails [1]",
                 f"{self.jitter:g}", self.SOURCES["jitter"]),
                ("update", "plain" if self.robust == "none" else
                 f"{ROBUST_WORDS.get(self.robust, self.robust)} (\u03b1 = {self.robust_alpha:g})",
                 self.SOURCES["robust"]),
                ("noise adaptation", self.adapt_text(), self.SOURCES["adapt"])]

    def adapt_text(self):
        """The adaptation in words, with its parameters."""
        if self.adapt == "none":
            return "none"
        par = (f"b = {self.adapt_forgetting:g}" if self.adapt == "sage_husa"
               else f"window {self.adapt_window} updates")
        stat = "" if self.adapt_R_statistic == "residual" else f", R from the {self.adapt_R_statistic}"
        return f"{self.adapt} ({self.adapt_noise}, {par}, floor {self.adapt_floor:g}{stat})"


#: the robust updates in words
ROBUST_WORDS = {"none": "plain", "huber": "Huber-type", "gate": "chi-square gate"}


def sigma_weights(n, kappa=0.5, variant="julier"):
    """Spread factor and weights of the 2n+1 sigma points.

    Parameters
    ----------
    n : int
        State dimension.
    kappa : float
        Julier's parameter (``variant="julier"``).
    variant : str
        ``"julier"`` or ``"paper"``.

    Returns
    -------
    c : float
        Sigma points are ``x`` and ``x +- columns of chol(c P)``.
    Wm, Wc_x, Wc_y : ndarray, shape (2n+1,)
        Weights of the mean, the state covariance and the output (cross-)covariances.
    redraw : bool
        Whether the update redraws sigma points from the predicted ``(x, P)`` (filterpy
        2.0.0) or uses the propagated ones (the paper).
    """
    check("variant", variant, choices=UKF_VARIANTS)
    if variant == "julier":
        w = np.full(2 * n + 1, 0.5 / (n + kappa))
        w[0] = kappa / (n + kappa)
        return float(n + kappa), w, w.copy(), w.copy(), True
    wm = np.full(2 * n + 1, 1.0 / (2 * n + 1))       # eq. (25): mean over 2n+1 points
    wcx = np.full(2 * n + 1, 1.0 / (2 * n))          # eq. (26): covariance over i = 1..2n
    wcx[0] = 0.0
    return float(n), wm, wcx, wm.copy(), False       # eqs. (27)-(28): over 2n+1 points

