"""A chapter's schema: its knobs, the rules between them, and what fast mode shortens.

:meth:`Chapter.configure` is the one validation of a chapter's parameters. It runs in the
cell after the ``parameters`` cell, before any value is used:

1. every knob of the schema must be given (papermill injects the changed ones);
2. each value is checked against its knob (:meth:`Knob.check`);
3. the rules between knobs run (``t_step < t_end``, a memory estimate, ...);
4. in fast mode the chapter's shortening is applied and checked again;
5. the result is a frozen, typed settings object (one dataclass per chapter).

Examples
--------
>>> from pvdse_helpers.config import chapter
>>> cfg = chapter("06_noise_sweep").configure({"n_seeds": 3})
>>> cfg.n_seeds, cfg.fast
(3, False)
>>> cfg.n_seeds = 4
Traceback (most recent call last):
...
dataclasses.FrozenInstanceError: cannot assign to field 'n_seeds'
"""
from __future__ import annotations

import html
import re

from dataclasses import dataclass, field, fields, make_dataclass, replace
from typing import Callable, Optional

from ..validation import ParameterError
from ..knobs.knob import KEEP, Knob, _fmt


@dataclass(frozen=True)
class Chapter:
    """The schema of one chapter notebook.

    Attributes
    ----------
    name : str
        The notebook's stem, e.g. ``"04_ukf"``.
    knobs : tuple of Knob
        Every parameter of the chapter, in the order of its ``parameters`` cell.
    rules : tuple of callable
        Checks between knobs: ``rule(values: dict) -> None``, raising ParameterError.
    fast : callable, optional
        ``fast(values: dict) -> dict`` of the values fast mode shortens.
    fast_text : str
        What fast mode does, in words (the ``fast`` knob's comment).
    """

    name: str
    knobs: tuple
    rules: tuple = ()
    fast: Optional[Callable] = None
    fast_text: str = ""
    _cls: type = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        names = [k.name for k in self.knobs]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"chapter {self.name!r} declares {sorted(dup)} twice")
        if "fast" not in names:
            raise ValueError(f"chapter {self.name!r} must declare the knob 'fast'")
        cls = make_dataclass(
            "".join(p.capitalize() for p in self.name.split("_")[1:]) + "Config",
            [(k.name, Optional[k.python_type()] if k.optional else k.python_type())
             for k in self.knobs] + [("chapter", str, field(default=self.name, repr=False))],
            frozen=True, namespace={"__doc__": f"The validated parameters of chapter {self.name}.",
                                    "schema": property(lambda s, c=self: c),
                                    "table": _table, "frame": _frame, "changed": _changed,
                                    "values": _values, "glue": _glue,
                                    "effective": effective_values})
        object.__setattr__(self, "_cls", cls)

    # ------------------------------------------------------------------ access
    @property
    def names(self) -> list:
        return [k.name for k in self.knobs]

    def knob(self, name) -> Knob:
        for k in self.knobs:
            if k.name == name:
                return k
        raise KeyError(f"chapter {self.name!r} has no parameter {name!r}; "
                       f"its parameters: {', '.join(self.names)}")

    @property
    def defaults(self) -> dict:
        return {k.name: k.default for k in self.knobs}

    # ------------------------------------------------------------------ the one validation
    def configure(self, values=None, **given):
        """Validated, fast-shortened, frozen settings from the notebook's values.

        Parameters
        ----------
        values : mapping, optional
            The notebook's namespace (``globals()``) or any mapping; only the schema's
            names are read from it. Names it lacks take their defaults.
        **given
            Values that override ``values``.
        """
        src = dict(values or {})
        src.update(given)
        unknown = sorted(set(given) - set(self.names))
        if unknown:
            raise ParameterError(f"chapter {self.name!r} has no parameter(s) {unknown}; "
                                 f"its parameters: {', '.join(self.names)}")
        vals = {k.name: k.check(src.get(k.name, k.default)) for k in self.knobs}
        for rule in self.rules:
            rule(vals)
        given = dict(vals)
        if vals["fast"] and self.fast is not None:
            short = self.fast(dict(vals))
            vals.update({n: self.knob(n).check(v) for n, v in short.items()})
            for rule in self.rules:
                rule(vals)
        cfg = self._cls(**vals)
        object.__setattr__(cfg, "_given", given)   # the values before fast mode (not a field)
        return cfg

    def effective(self, values=None, **given) -> dict:
        """What a run with these inputs runs with (:meth:`configure`, then
        :func:`effective_values`): ``{"values": ..., "adjusted": ...}``."""
        return effective_values(self.configure(values, **given))

    # ------------------------------------------------------------------ the parameters cell
    def parameters_cell(self) -> str:
        """The source of the notebook's ``parameters`` cell, written from the schema."""
        width = max(len(k.assignment()) for k in self.knobs) + 2
        lines = []
        for k in self.knobs:
            text = k.comment() if k.name != "fast" else (
                f"True: quick build ({self.fast_text}); True or False")
            lines.append(f"{k.assignment():<{width}}# {text}")
        return "\n".join(lines)

    def help_text(self) -> str:
        """The parameters as a plain-text table: name, type, unit, range, default, paper."""
        rows = [("name", "type", "unit", "allowed", "default", "paper", "meaning")]
        for k in self.knobs:
            rows.append((k.name, k.type_name, k.unit or "-", k.range_text(), _fmt(k.default),
                         "-" if k.paper is None else _fmt(k.paper),
                         k.meaning if k.name != "fast" else f"quick build: {self.fast_text}"))
        w = [max(len(r[i]) for r in rows[1:] + rows[:1]) for i in range(6)]
        return "\n".join("  ".join(c.ljust(w[i]) for i, c in enumerate(r[:6])) + "  " + r[6]
                         for r in rows)


# ---------------------------------------------------------------------- config methods
def _values(self) -> dict:
    """The parameter values as a plain dict (name -> value)."""
    return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "chapter"}


def _changed(self) -> dict:
    """The parameters whose value differs from the chapter's default (fast-mode
    shortening included)."""
    d = self.schema.defaults
    return {n: v for n, v in self.values().items() if v != d[n]}


def _frame(self):
    """The parameters the chapter ran with, a pandas DataFrame indexed by name: value,
    unit, allowed range, default, and whether the value differs from the default."""
    # pandas takes about 0.5 s (python -X importtime); configure and --help load it not
    import pandas as pd

    def shown(knob, v):
        # None is a knob's "use the default of its kind": say which, as the knob does
        return f"None: {knob.none_means}" if v is None and knob.none_means else _fmt(v)

    rows = [{**row, "changed": "yes" if changed else ""} for row, changed in _rows(self, shown)]
    return pd.DataFrame(rows).set_index("parameter")


def _rows(self, shown):
    """One row per knob (parameter, value and default by ``shown(knob, value)``, unit,
    allowed values) and whether its value differs from the default."""
    for k in self.schema.knobs:
        v = getattr(self, k.name)
        yield ({"parameter": k.name, "value": shown(k, v), "unit": k.unit or "",
                "allowed": k.range_text(), "default": shown(k, k.default)}, v != k.default)


def _reading(knob, v) -> str:
    """A value as a reader reads it: ``stls`` (not ``'stls'``), ``5, 8, 10`` (not
    ``[5.0, 8.0, 10.0]``), and for None what it stands for (the estimation default (15));
    True and False stay as they are set. :meth:`frame` keeps the values as passed."""
    if v is None:
        return knob.none_means or "none"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_reading(knob, e) for e in v) or "none"
    return str(v)


def _table(self):
    """The parameters as a page shows them: a captioned table with each parameter's
    name, what it sets, its value, unit (Ω and V² as the book writes them), allowed values
    and default, values in words (:func:`_reading`) but the names a reader types (the
    parameter's, a choice's) as code, the changed values in bold."""
    # pandas takes about 0.5 s (python -X importtime); configure and --help load it not
    import pandas as pd

    knobs = {k.name: k for k in self.schema.knobs}

    def reading(knob, v):
        # a name the reader types (a knob's choice: a system, a stream, a method) is code,
        # set as code; numbers and what None stands for are words
        if knob.choices is not None and v is not None:
            return ", ".join(f"<code>{html.escape(str(e))}</code>"
                             for e in (v if isinstance(v, (list, tuple)) else [v])) or "none"
        return html.escape(_reading(knob, v))

    rows, changed = [], []
    for row, diff in _rows(self, reading):
        rows.append({"sets": html.escape(knobs[row["parameter"]].meaning),
                     **row, "parameter": f"<code>{html.escape(row['parameter'])}</code>",
                     "allowed": html.escape(row["allowed"]),
                     "unit": re.sub(r"\bohm\b", "\u03a9", row["unit"].replace("^2", "\u00b2"))})
        changed.append(diff)
    frame = pd.DataFrame(rows)[["parameter", "sets", "value", "unit", "allowed", "default"]]
    n = sum(changed)
    caption = (f"Parameters of this run ({n} changed from the chapter's defaults, in bold)" if n
               else "Parameters of this run (the chapter's defaults)")
    return (frame.style.set_caption(caption).hide(axis="index")
            .apply(lambda col: ["font-weight: bold" if c else "" for c in changed], subset=["value"]))


def glue_values(values: dict):
    """Glue each value of ``values`` (``{glue name: value}``, a chapter's facts for its
    prose) under its name, nothing displayed (myst-nb's ``glue(name, value,
    display=False)``)."""
    # here, not at the top: myst-nb (Sphinx, docutils) is needed on a page only
    from myst_nb import glue

    for name, value in values.items():
        glue(name, value, display=False)


def _glue(self, prefix="p_"):
    """Glue every parameter's value for the page's prose (:func:`glue_values`), as
    ``<prefix><name>``: numbers and text as they are, a list as its values joined by
    commas. The prose then shows the value the chapter ran with (``{glue:text}`p_n_seeds```)
    instead of the parameter's name."""
    knobs = {k.name: k for k in self.schema.knobs}
    out = {}
    for name, v in self.values().items():
        if isinstance(v, (list, tuple)):
            v = ", ".join(f"{e:g}" if isinstance(e, float) else str(e) for e in v)
        elif v is None:                     # what None stands for ("the estimation default (15)")
            v = knobs[name].none_means if name in knobs and knobs[name].none_means else "none"
        out[f"{prefix}{name}"] = v
    glue_values(out)


def _plain(v):
    """A knob value as JSON holds it (tuples as lists)."""
    return [_plain(e) for e in v] if isinstance(v, (list, tuple)) else v


def resolved_default(field: str):
    """The value of ``field`` in the estimation default
    (:data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS`): one value when every system has
    the same, else ``{system: value}``."""
    # here, not at the top: the identification package imports pysindy and scikit-learn
    # (seconds), which configuring a chapter does not need
    from ..identify.settings import ESTIMATION_DEFAULTS

    per = {name: _plain(getattr(s, field)) for name, s in ESTIMATION_DEFAULTS.items()}
    first = next(iter(per.values()))
    return first if all(v == first for v in per.values()) else per


def effective_values(cfg) -> dict:
    """The values a configured chapter runs with, and which differ from its inputs.

    Returns
    -------
    dict
        ``values``: ``{name: value}`` after fast mode and with every ``None`` of a knob
        that resolves (:attr:`Knob.resolves`) replaced by the estimation default's value;
        ``adjusted``: ``{name: {"given": input value, "why": "fast mode" or what None
        stands for}}`` for the values that differ from the inputs.

    Examples
    --------
    >>> from pvdse_helpers.config import chapter
    >>> eff = chapter("01_models").configure({"fast": True}).effective()
    >>> eff["adjusted"]["t_end"]["why"], eff["adjusted"]["t_end"]["given"]
    ('fast mode', 1.5)
    """
    given = getattr(cfg, "_given", None) or cfg.values()
    values, adjusted = {}, {}
    for k in cfg.schema.knobs:
        v, g = getattr(cfg, k.name), given.get(k.name)
        why = ["fast mode"] if v != g else []
        if v is None and k.resolves:
            v = resolved_default(k.resolves)
            why.append(k.none_means or "the estimation default")
        values[k.name] = _plain(v)
        if why:
            adjusted[k.name] = {"given": _plain(g), "why": "; ".join(why)}
    return {"values": values, "adjusted": adjusted}


def with_default(knob: Knob, default, *, name=KEEP, optional=KEEP, paper=KEEP, meaning=KEEP) -> Knob:
    """``knob`` with a chapter's own ``default``, checked against the knob's range, and
    the fields given changed (:class:`Knob`'s: ``name``, ``optional``, ``paper``,
    ``meaning``); a keyword left out keeps the shared knob's value, and a name that is not
    one of these raises TypeError naming it."""
    given = (("name", name), ("optional", optional), ("paper", paper), ("meaning", meaning))
    return replace(knob, default=default, **{field_: value for field_, value in given if value is not KEEP})
