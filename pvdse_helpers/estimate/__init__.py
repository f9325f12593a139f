"""The paper's unscented Kalman filter (Section IV-C), on filterpy and as a compiled engine.

The filter estimates the states of a model written as a feature library times Xi
(:class:`pvdse_helpers.features.FeatureModel`): the identified model for the
data-driven filter, ``true_model(params)`` for the physics-based one. As in the paper:

* transition ``F(x, u) = x + dt * f(x, u)`` (Euler, eq. 22), with the inputs ``u``
  known at every step; the transition into step ``k`` uses ``u[k-1]``;
* measurement ``y = x[measured]`` (default ``[Vod, Voq, Vdc]``), ``R = 1e-2 I``;
* 2n+1 sigma points with equal weights: filterpy's ``JulierSigmaPoints(n, kappa=0.5)``
  gives ``Wm = Wc = 1/(2n+1)`` and the spread ``sqrt((n + 1/2) P)``.

Two engines run the same filter: ``"filterpy"`` (filterpy's ``UnscentedKalmanFilter``,
a Python loop over sigma points, the reference) and ``"numba"`` (the whole loop as one
compiled function, about two orders of magnitude faster, equal to the reference to
1e-9: ``tests/test_estimate.py``). filterpy 2.0.0 redraws the sigma points from the
predicted ``(x, P + Q)`` before the update; for the linear measurement ``y = x[measured]``
that unscented transform is exact, and the numba engine uses its closed form.

The paper's own formulas (eqs. 27-36) are not one consistent unscented transform: they
spread the points by ``sqrt(n P)``, average the mean over 2n+1 points, the state
covariance over the 2n outer points, and the output covariances over 2n+1 points,
with the outputs of the propagated (not redrawn) points. ``variant="paper"`` runs them
literally (numba engine only); the chapter shows what it changes.

The adaptive form (Section IV-C.4) with the augmented input ``u_a = [u, d]``: ``d``
are parameters that may change and are known when they change (the paper's
Assumption 1). The filter takes them either as a :class:`ModelSchedule` (the model
rebuilt, or re-identified, for each new ``d``: :func:`schedule_from_parameters`) or
literally as extra input columns of a model whose Xi is affine in ``d``
(:func:`augmented_physics_model`, :func:`augment_inputs`).

Bad measurements: a row of ``y`` with a NaN is a dropout, through which the filter
predicts without an update; ``UKFSettings(robust="huber" | "gate")`` down-weights or
rejects samples whose NIS exceeds a chi-square quantile (both engines, equal to 1e-9:
``tests/test_estimate_robust.py``). Unknown Q and R: ``UKFSettings(adapt="sage_husa" |
"matching")`` estimates them from the filter's innovations (``adaptive``; both engines,
equal to 1e-9: ``tests/test_estimate_adaptive.py``). Every result carries a health verdict computed from
its NIS alone (``health``): windows whose mean NIS leaves its chi-square band, and
measurement gaps longer than a limit, are named in a warning.

The package holds one concern per file: ``settings`` (:class:`UKFSettings`, the sigma-point
weights), ``models`` (schedules, the augmented input, the arrays the compiled engines
read), ``kernels`` (the compiled filter step), ``engine`` (the compiled single filter),
``reference`` (filterpy), ``run`` (:func:`run_ukf`), ``result`` (:class:`UKFResult`),
``batched`` (:func:`run_ukf_batch`, many filters in one parallel call; :func:`run_ukf_batches`, several such calls sharing the threads), ``health`` (the
verdict from the NIS), ``adaptive`` (adaptive noise statistics).

Examples
--------
>>> import numpy as np
>>> from pvdse_helpers.features import FeatureModel
>>> m = FeatureModel.from_terms(("x", "v"), ("a",), {"x": {"v": 1.0}, "v": {"a": 1.0}})
>>> t = np.arange(50) * 1e-2
>>> s = UKFSettings(dt=1e-2, measured=("x",), R=[[1e-2]], Q=1e-6)
>>> res = run_ukf(m, t, np.zeros((50, 1)), np.zeros((50, 1)), [0.0, 0.0], np.eye(2),
...               s, engine="filterpy", progress=False)
>>> res.x.shape
(50, 2)

"""
from .batched import run_ukf_batch, run_ukf_batches
from .engine import _diverged, _run_numba
from .kernels import _chol_lower, _ipow, _propagate, _spd_inverse, _sqrt_jitter, _STATUS, _ukf_steps
from .health import FilterHealthWarning, Health, health_of, nis_health
from .models import (ModelSchedule, _compile_model, _times, augment_inputs, augmented_physics_model,
                     physics_model_for, schedule_from_parameters)
from .reference import _run_filterpy, make_filterpy_ukf
from .result import UKFResult
from .precompile import warm_up
from .run import _validate, run_ukf
from .settings import (ADAPT, ADAPT_NOISE, ENGINES, ROBUST_UPDATES, SOURCE_PAPER, UKF_VARIANTS, FilterDivergedError, UKFSettings, _as_cov,
                       sigma_weights)

__all__ = ["ENGINES", "UKF_VARIANTS", "ROBUST_UPDATES", "ADAPT", "ADAPT_NOISE", "SOURCE_PAPER", "FilterDivergedError", "UKFSettings", "sigma_weights",
           "ModelSchedule", "schedule_from_parameters", "physics_model_for", "augmented_physics_model",
           "augment_inputs", "UKFResult", "run_ukf", "make_filterpy_ukf", "warm_up",
           "run_ukf_batch", "run_ukf_batches", "Health", "FilterHealthWarning", "health_of", "nis_health"]
