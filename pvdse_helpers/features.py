"""Models written as a feature library times a coefficient matrix, ``xdot = theta(x, u) @ Xi``.

This is the one representation shared by the physics model (its exact Xi), the
identified model (pysindy's Xi exported here) and the filters (which evaluate it for
many sigma points at once, in numpy or compiled with numba).

A feature is ``trig(z[k]) * prod_j z[j] ** p[j]`` over ``z = [x, u]``, with integer
powers ``p`` (negative powers give the paper's rational term ``Iod*Vod/Vdc``) and an
optional sine or cosine of one variable. pysindy's libraries describe their features
by names and callables, which a compiled filter cannot use; this integer encoding can
be evaluated by plain numpy or numba, which is why it is written here.

Examples
--------
>>> m = FeatureModel.from_terms(("x",), ("u",), {"x": {"x": -2.0, "u": 1.0}})
>>> float(m.rhs([1.0], [3.0])[0])
1.0
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

TRIG_NONE, TRIG_SIN, TRIG_COS = 0, 1, 2
_TRIG_CODES = {"sin": TRIG_SIN, "cos": TRIG_COS}
_TRIG_NAMES = {TRIG_SIN: "sin", TRIG_COS: "cos"}


@dataclass(frozen=True)
class FeatureSet:
    """An ordered set of features over ``z = [states, inputs]``.

    Attributes
    ----------
    state_names, input_names : tuple of str
        Names of the states ``x`` and inputs ``u``; ``z`` is their concatenation.
    powers : ndarray of int, shape (L, n + d)
        Exponent of each variable of ``z`` in each feature.
    trig : ndarray of int, shape (L,)
        0 for none, 1 for ``sin``, 2 for ``cos`` of ``z[trig_var]``.
    trig_var : ndarray of int, shape (L,)
        Index into ``z`` of the trigonometric argument, -1 where ``trig == 0``.
    """

    state_names: tuple
    input_names: tuple
    powers: np.ndarray
    trig: np.ndarray
    trig_var: np.ndarray
    names: tuple = field(default=())

    def __post_init__(self):
        nz = len(self.state_names) + len(self.input_names)
        powers = np.asarray(self.powers, dtype=np.int64).reshape(-1, nz)
        trig = np.asarray(self.trig, dtype=np.int64).reshape(-1)
        trig_var = np.asarray(self.trig_var, dtype=np.int64).reshape(-1)
        if not (len(powers) == len(trig) == len(trig_var)):
            raise ValueError("powers, trig and trig_var must have one row per feature")
        for a in (powers, trig, trig_var):
            a.setflags(write=False)
        object.__setattr__(self, "powers", powers)
        object.__setattr__(self, "trig", trig)
        object.__setattr__(self, "trig_var", trig_var)
        object.__setattr__(self, "state_names", tuple(self.state_names))
        object.__setattr__(self, "input_names", tuple(self.input_names))
        if not self.names:
            object.__setattr__(self, "names", tuple(self._name(i) for i in range(len(trig))))
        # what evaluate multiplies, worked out once: per variable of z, per power, the
        # features that carry it (evaluate took 19 s of a 32 s filterpy-engine test, its
        # np.unique and masks per call 6 s of them); the same products in the same order
        plan = []
        for j in range(nz):
            col = powers[:, j]
            plan += [(j, float(p), np.flatnonzero(col == p)) for p in np.unique(col[col != 0])]
        trig_plan = [(i, fn) for code, fn in ((TRIG_SIN, np.sin), (TRIG_COS, np.cos))
                     for i in np.flatnonzero(trig == code)]
        object.__setattr__(self, "_plan", tuple(plan))
        object.__setattr__(self, "_trig_plan", tuple(trig_plan))

    @property
    def variables(self) -> tuple:
        return self.state_names + self.input_names

    def __len__(self) -> int:
        return len(self.trig)

    def _name(self, i: int) -> str:
        num, den = [], []
        for j, p in enumerate(self.powers[i]):
            if p == 0:
                continue
            term = self.variables[j] + (f"^{abs(p)}" if abs(p) > 1 else "")
            (num if p > 0 else den).append(term)
        text = "*".join(num) if num else ""
        if self.trig[i] != TRIG_NONE:
            t = f"{_TRIG_NAMES[int(self.trig[i])]}({self.variables[self.trig_var[i]]})"
            text = f"{text}*{t}" if text else t
        if not text:
            text = "1"
        if den:
            text += "/" + "/".join(den)
        return text

    @classmethod
    def from_names(cls, state_names, input_names, names) -> "FeatureSet":
        """Parse names like ``"Iod*Vod/Vdc"``, ``"I1d^2"``, ``"sin(Vod)"``, ``"1"``."""
        variables = tuple(state_names) + tuple(input_names)
        index = {v: j for j, v in enumerate(variables)}
        powers = np.zeros((len(names), len(variables)), dtype=np.int64)
        trig = np.zeros(len(names), dtype=np.int64)
        trig_var = -np.ones(len(names), dtype=np.int64)
        for i, name in enumerate(names):
            parts = name.replace(" ", "").split("/")
            for k, part in enumerate(parts):
                sign = 1 if k == 0 else -1
                for factor in part.split("*"):
                    if factor in ("", "1"):
                        continue
                    m = re.fullmatch(r"(sin|cos)\((\w+)\)", factor)
                    if m:
                        if sign < 0 or trig[i] != TRIG_NONE:
                            raise ValueError(f"feature {name!r}: one trig factor, in the numerator only")
                        trig[i], trig_var[i] = _TRIG_CODES[m.group(1)], _lookup(index, m.group(2), name)
                        continue
                    base, _, exp = factor.partition("^")
                    powers[i, _lookup(index, base, name)] += sign * (int(exp) if exp else 1)
        return cls(state_names, input_names, powers, trig, trig_var, tuple(names))

    def evaluate(self, x, u) -> np.ndarray:
        """Feature values ``theta(x, u)``, shape ``(..., L)``, for any leading shape."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        z = np.concatenate([np.broadcast_to(x, lead + x.shape[-1:]),
                            np.broadcast_to(u, lead + u.shape[-1:])], axis=-1)
        if z.shape[-1] != len(self.variables):
            raise ValueError(f"x and u have {x.shape[-1]} + {u.shape[-1]} columns, expected "
                             f"{len(self.state_names)} + {len(self.input_names)}")
        out = np.ones(z.shape[:-1] + (len(self),))
        for j, p, idx in self._plan:
            out[..., idx] *= (z[..., j] ** p)[..., None]
        for i, fn in self._trig_plan:
            out[..., i] *= fn(z[..., self.trig_var[i]])
        return out


def _lookup(index, name, feature):
    try:
        return index[name]
    except KeyError:
        raise ValueError(f"feature {feature!r}: unknown variable {name!r}; known: {sorted(index)}") from None


@dataclass(frozen=True)
class FeatureModel:
    """``xdot = features(x, u) @ xi``: a labelled, vectorised right-hand side.

    Attributes
    ----------
    features : FeatureSet
    xi : ndarray, shape (L, n)
        Coefficients; column ``h`` is the equation of state ``h`` (the paper's Xi).
    """

    features: FeatureSet
    xi: np.ndarray

    def __post_init__(self):
        xi = np.array(self.xi, dtype=float)
        if xi.shape != (len(self.features), len(self.features.state_names)):
            raise ValueError(f"xi has shape {xi.shape}, expected "
                             f"{(len(self.features), len(self.features.state_names))}")
        xi.setflags(write=False)
        object.__setattr__(self, "xi", xi)

    @property
    def state_names(self) -> tuple:
        return self.features.state_names

    @property
    def input_names(self) -> tuple:
        return self.features.input_names

    @property
    def support(self) -> np.ndarray:
        return self.xi != 0

    @classmethod
    def from_terms(cls, state_names, input_names, terms: dict) -> "FeatureModel":
        """Build from ``{state: {feature name: coefficient}}`` (features in first-seen order)."""
        names: list = []
        for eq in terms.values():
            for f in eq:
                if f not in names:
                    names.append(f)
        fs = FeatureSet.from_names(state_names, input_names, names)
        xi = np.zeros((len(names), len(state_names)))
        for s, eq in terms.items():
            if s not in state_names:
                raise ValueError(f"unknown state {s!r}; known: {list(state_names)}")
            h = list(state_names).index(s)
            for f, c in eq.items():
                xi[names.index(f), h] = c
        return cls(fs, xi)

    def rhs(self, x, u) -> np.ndarray:
        """``f(x, u)`` for states ``(..., n)`` and inputs ``(..., d)``."""
        return self.features.evaluate(x, u) @ self.xi

    def table(self, nonzero_only: bool = True):
        """Xi as a pandas DataFrame: features as rows, ``d<state>/dt`` as columns."""
        # pandas takes about 0.5 s (python -X importtime), which configure and --help need not
        import pandas as pd

        df = pd.DataFrame(self.xi, index=list(self.features.names),
                          columns=[f"d{s}/dt" for s in self.state_names])
        return df.loc[(df != 0).any(axis=1)] if nonzero_only else df

    def coefficient(self, feature: str, state: str) -> float:
        """The coefficient of ``feature`` in the equation of ``state`` (0 if absent)."""
        try:
            i = self.features.names.index(feature)
        except ValueError:
            return 0.0
        return float(self.xi[i, self.state_names.index(state)])
