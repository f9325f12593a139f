"""One declared setting (a *knob*): its name, type, unit, allowed range, default, the
paper's value where it gives one, and a one-line meaning.

A knob validates a value through :func:`pvdse_helpers.validation.check`, so every error
names the parameter and its range, and it writes its own comment for a notebook's
``parameters`` cell (:meth:`Knob.comment`), so the range is written once.

Examples
--------
>>> k = Knob("dt", "float", 1e-4, unit="s", low=1e-6, high=1e-3, paper=1e-4,
...          meaning="integration step and sample time")
>>> k.check(2e-4)
0.0002
>>> k.comment()
'integration step and sample time [s], in [1e-06, 0.001]; the paper: 0.0001'
"""
from __future__ import annotations

from dataclasses import dataclass

from ..validation import ParameterError, check, check_bool, check_list, range_text

#: The kinds of value a knob holds: a scalar, or a list of scalars ("floats", "strs").
KINDS = ("float", "int", "bool", "str", "floats", "strs")

_PY_TYPE = {"float": float, "int": int, "bool": bool, "str": str, "floats": list, "strs": list}


class _Keep:
    """The type of :data:`KEEP`."""

    def __repr__(self):
        return "KEEP"


#: The default of a keyword of a copy-with-changes (``IdentificationSettings.with_``,
#: ``config.with_default``): the value stays as it is. ``None`` cannot say it where
#: ``None`` is itself a value (``gamma=None``, ``paper=None``).
KEEP = _Keep()


def keep_if_none(value):
    """:data:`KEEP` for ``None``, else ``value``: where a caller's ``None`` means "as it is"."""
    return KEEP if value is None else value


def _fmt(v) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        text = f"{v:g}"      # 1e-4 -> 0.0001, 5.0 -> 5: keep it a float in the source
        return text if any(c in text for c in ".ein") else text + ".0"
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


@dataclass(frozen=True)
class Knob:
    """One setting of a chapter.

    Attributes
    ----------
    name : str
        The one name of this quantity everywhere (notebook, command line, settings).
    kind : str
        One of :data:`KINDS`.
    default : object
        The value a chapter runs with when nobody changes it.
    unit : str
        SI unit ("" for a pure number or a name).
    low, high : float, optional
        Bounds of a number (of each element of a list); ``low_open``/``high_open``
        exclude them.
    choices : tuple, optional
        Allowed values of a name (of each element of a list of names).
    odd : bool
        An odd whole number (a Savitzky-Golay window).
    optional : bool
        ``None`` is allowed and means ``none_means``.
    none_means : str
        What ``None`` stands for (e.g. "the estimation default (15)").
    resolves : str
        The field of the estimation default (``ESTIMATION_DEFAULTS``' settings) a
        ``None`` resolves to, so that the provenance shows the value that ran.
    paper : object, optional
        The paper's value, where it states one (shown beside the default).
    meaning : str
        One line: what the knob sets.
    min_len : int
        The least number of elements of a list.
    """

    name: str
    kind: str
    default: object
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    odd: bool = False
    optional: bool = False
    none_means: str = ""
    resolves: str = ""
    paper: object = None
    meaning: str = ""
    min_len: int = 1

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"knob {self.name!r}: kind must be one of {KINDS}, got {self.kind!r}")
        if self.default is not None or not self.optional:
            self.check(self.default)          # a declared default is always valid

    # ------------------------------------------------------------------ checking
    def _rules(self) -> dict:
        if self.choices is not None:
            return dict(choices=self.choices)
        return dict(low=self.low, high=self.high, low_open=self.low_open,
                    high_open=self.high_open, integer=self.kind == "int", odd=self.odd)

    def check(self, value):
        """The value, validated (ints and floats normalised); raises ParameterError."""
        if value is None and self.optional:
            return None
        if self.kind == "bool":
            return check_bool(self.name, value)
        if self.kind in ("floats", "strs"):
            if self.kind == "strs" and isinstance(value, str):
                value = [value]
            if self.kind == "strs" and self.choices is None:      # free names (no range)
                if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
                    raise ParameterError(f"parameter {self.name!r} must be a list of names, got {value!r}")
                out = list(value)
                if len(out) < self.min_len:
                    raise ParameterError(f"parameter {self.name!r} must have at least {self.min_len} "
                                         f"element(s), got {out!r}")
            else:
                out = check_list(self.name, value, min_len=self.min_len, **self._rules())
            if self.kind == "strs" and not all(isinstance(v, str) for v in out):
                raise ParameterError(f"parameter {self.name!r} must be a list of names, got {value!r}")
            return out
        if self.kind == "str" and self.choices is None:
            if not isinstance(value, str):
                raise ParameterError(f"parameter {self.name!r} must be text, got {value!r}")
            return value
        return check(self.name, value, **self._rules())

    def require(self, value, name=None):
        """:meth:`check`, with ``None`` refused even for an optional knob (a settings
        object's field that must hold a value); ``name`` reports another field name."""
        label = name or self.name
        if value is None:
            raise ParameterError(f"parameter {label!r} must be set ({self.range_text()}), got None")
        if name is None:
            return self.check(value)
        try:
            return self.check(value)
        except ParameterError as err:
            raise ParameterError(str(err).replace(f"'{self.name}'", f"'{label}'", 1)) from None

    # ------------------------------------------------------------------ text
    @property
    def type_name(self) -> str:
        base = {"floats": "list of float", "strs": "list of str"}.get(self.kind, self.kind)
        return base + (" or None" if self.optional else "")

    def range_text(self) -> str:
        """The allowed values in words: ``in (0, 0.001]``, ``one of 'a', 'b'``, ..."""
        if self.kind == "bool":
            return "True or False"
        if self.choices is not None:
            each = "each " if self.kind in ("floats", "strs") else ""
            return each + "one of " + ", ".join(_fmt(c) for c in self.choices)
        if self.kind == "str":
            return "text"
        if self.kind == "strs":
            return "a list of names"
        rng = range_text(self.low, self.high, self.low_open, self.high_open)
        words = ("odd whole number " if self.odd else "whole number " if self.kind == "int" else "")
        each = "each " if self.kind == "floats" else ""
        return f"{each}{words}in {rng}"

    def comment(self) -> str:
        """The comment of this knob's line in a notebook's ``parameters`` cell."""
        unit = f" [{self.unit}]" if self.unit else ""
        text = f"{self.meaning}{unit}, {self.range_text()}"
        if self.paper is not None:
            text += f"; the paper: {_fmt(self.paper) if not isinstance(self.paper, str) else self.paper}"
        if self.optional:
            text += f"; None: {self.none_means}"
        return text

    def assignment(self) -> str:
        """``name = default`` as Python source."""
        return f"{self.name} = {_fmt(self.default) if self.kind != 'str' else repr(self.default)}"

    def python_type(self):
        return _PY_TYPE[self.kind]
