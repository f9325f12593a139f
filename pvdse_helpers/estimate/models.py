"""The filter's models: schedules of models switching at known times, the augmented
input ``u_a = [u, d]`` of the adaptive form (Section IV-C.4), and the arrays the compiled
engines evaluate."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..features import FeatureModel, FeatureSet
from ..systems import get_system
from ..validation import ParameterError

@dataclass(frozen=True)
class ModelSchedule:
    """Models that take over at given times (a re-identified model, new parameters, ...).

    Attributes
    ----------
    times : tuple of float
        Start time [s] of each model, increasing; the first model runs before
        ``times[1]`` whatever ``times[0]`` is.
    models : tuple of FeatureModel
        One per time, all with the same state and input names.
    """

    times: tuple
    models: tuple

    def __post_init__(self):
        times = tuple(float(t) for t in self.times)
        models = tuple(self.models)
        if len(times) != len(models) or not models:
            raise ParameterError("ModelSchedule needs one model per start time, at least one")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ParameterError(f"ModelSchedule times must increase, got {times}")
        for m in models:
            if not isinstance(m, FeatureModel):
                raise ParameterError(f"ModelSchedule models must be FeatureModel, got {type(m).__name__}")
            if m.state_names != models[0].state_names or m.input_names != models[0].input_names:
                raise ParameterError("all models of a ModelSchedule must share state and input names")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "models", models)

    @classmethod
    def of(cls, model) -> "ModelSchedule":
        """A schedule from a FeatureModel, a schedule, or a list of (time, model) pairs."""
        if isinstance(model, ModelSchedule):
            return model
        if isinstance(model, FeatureModel):
            return cls((0.0,), (model,))
        try:
            pairs = list(model)
            return cls(tuple(p[0] for p in pairs), tuple(p[1] for p in pairs))
        except (TypeError, IndexError):
            raise ParameterError(f"model must be a FeatureModel, a ModelSchedule or (time, model) "
                                 f"pairs, got {type(model).__name__}") from None

    @property
    def state_names(self):
        return self.models[0].state_names

    @property
    def input_names(self):
        return self.models[0].input_names

    def switch_steps(self, t):
        """Index of the first transition each model makes on the grid ``t``.

        The transition from step ``k - 1`` to ``k`` uses the model active at ``t[k-1]``.
        """
        t = np.asarray(t, dtype=float)
        starts = [1] + [int(np.searchsorted(t, s - 1e-9 * (t[1] - t[0]), side="left")) + 1
                        for s in self.times[1:]]
        return [min(max(s, 1), len(t)) for s in starts]


def schedule_from_parameters(change_times, values, model_for, initial) -> ModelSchedule:
    """The adaptive filter's models for parameters ``d`` known when they change.

    Parameters
    ----------
    change_times : sequence of float
        Times [s] at which ``d`` changes (Assumption 1 of the paper: changes are known).
    values : sequence of dict
        The new ``d`` at each change, e.g. ``[{"Rg": 2.90}]``.
    model_for : callable
        ``model_for(d)`` -> FeatureModel for the parameters ``d`` (e.g. the physics model
        rebuilt, :func:`physics_model_for`, or a re-identified model).
    initial : dict
        ``d`` before the first change.
    """
    if len(change_times) != len(values):
        raise ParameterError("schedule_from_parameters: one value dict per change time")
    models = [model_for(dict(initial))]
    d = dict(initial)
    for v in values:
        d.update(v)
        models.append(model_for(dict(d)))
    return ModelSchedule((0.0,) + tuple(float(c) for c in change_times), tuple(models))


def physics_model_for(system, params):
    """``d -> system.true_model(params.with_(**d))``: the physics filter's model for ``d``."""
    sysm = get_system(system)
    return lambda d: sysm.true_model(params.with_(**d))


def augmented_physics_model(system, params, d_names=("Rg",)) -> FeatureModel:
    """The physics model with the parameters ``d`` as extra inputs: ``f(x, [u, d])``.

    Each feature whose coefficient depends on a parameter of ``d_names`` gets a copy
    multiplied by that parameter (e.g. ``Iod`` with ``-Rg/Lg`` becomes ``Iod*Rg`` with
    ``-1/Lg``), so that one fixed Xi is exact for every value of ``d``: the paper's
    augmented input ``u_a = [u, d]``. Works for parameters that enter Xi affinely
    (the resistances); others raise.
    """
    sysm = get_system(system)
    base = sysm.true_model(params)
    fs = base.features
    names = list(fs.names)
    xi = base.xi.copy()
    extra_names, extra_rows = [], []
    for dn in d_names:
        if not hasattr(params, dn):
            raise ParameterError(f"d_names: {dn!r} is not a parameter of {type(params).__name__}")
        v0 = getattr(params, dn)
        xs = [sysm.true_model(params.with_(**{dn: v0 * s})).xi for s in (1.0, 1.5, 2.0)]
        if any(x.shape != base.xi.shape for x in xs):
            raise ParameterError(f"d_names: changing {dn!r} changes the model's features")
        slope = (xs[1] - xs[0]) / (0.5 * v0)
        if not np.allclose(xs[2], xs[0] + slope * v0, rtol=1e-9, atol=1e-9 * np.abs(xs[0]).max()):
            raise ParameterError(f"d_names: {dn!r} does not enter the model affinely; "
                                 "use schedule_from_parameters instead")
        xi -= slope * v0          # the part of Xi that does not depend on dn
        for i in np.flatnonzero(np.any(slope != 0, axis=1)):
            extra_names.append(_times(names[i], dn))
            extra_rows.append(slope[i])
    new_inputs = fs.input_names + tuple(d_names)
    fs2 = FeatureSet.from_names(fs.state_names, new_inputs, names + extra_names)
    return FeatureModel(fs2, np.vstack([xi] + [r[None] for r in extra_rows]))


def _times(feature, var):
    """The name of ``feature * var`` (``var`` into the numerator)."""
    num, slash, den = feature.partition("/")
    num = var if num in ("", "1") else f"{num}*{var}"
    return num + slash + den


def augment_inputs(t, u, initial, change_times=(), values=()):
    """Append the parameter columns ``d`` to the inputs: ``u_a = [u, d]``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time grid [s].
    u : ndarray, shape (N, d)
        Inputs.
    initial : dict
        ``d`` before the first change, e.g. ``{"Rg": 3.5}`` (column order = key order).
    change_times, values :
        As in :func:`schedule_from_parameters`: ``d`` holds its new value from each time on.
    """
    t = np.asarray(t, dtype=float)
    cols = {k: np.full(len(t), float(v)) for k, v in initial.items()}
    for tc, v in zip(change_times, values):
        for k, val in v.items():
            if k not in cols:
                raise ParameterError(f"augment_inputs: {k!r} is not in the initial parameters {list(cols)}")
            cols[k][t >= tc] = float(val)
    return np.column_stack([np.asarray(u, dtype=float)] + list(cols.values()))


def _compile_model(model: FeatureModel):
    """The arrays the numba engine evaluates: features with a nonzero coefficient only."""
    fs = model.features
    keep = np.flatnonzero(np.any(model.xi != 0, axis=1))
    if keep.size == 0:
        keep = np.array([0])
    powers = fs.powers[keep]
    nnz = np.count_nonzero(powers, axis=1).astype(np.int64)
    width = max(int(nnz.max()), 1)
    nzj = np.zeros((len(keep), width), dtype=np.int64)
    nzp = np.zeros((len(keep), width), dtype=np.int64)
    for r, row in enumerate(powers):
        js = np.flatnonzero(row)
        nzj[r, :len(js)] = js
        nzp[r, :len(js)] = row[js]
    xi = model.xi[keep]
    # Xi is sparse (each feature enters one to three equations): keep its nonzeros per row
    cnt = np.count_nonzero(xi, axis=1).astype(np.int64)
    xh = np.zeros((len(keep), max(int(cnt.max()), 1)), dtype=np.int64)
    xv = np.zeros(xh.shape)
    for r, row in enumerate(xi):
        hs = np.flatnonzero(row)
        xh[r, :len(hs)] = hs
        xv[r, :len(hs)] = row[hs]
    return (nzj, nzp, nnz, np.ascontiguousarray(fs.trig[keep], dtype=np.int64),
            np.ascontiguousarray(fs.trig_var[keep], dtype=np.int64), xh, xv, cnt)


