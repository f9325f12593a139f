"""A table for a reader: labels in words, numbers in one format, a dash where a value is
missing.

:func:`words` replaces the code names among a table's labels by words, :func:`styled`
also formats its values (a pandas Styler), :func:`round_off` sets a column's rounding
noise to 0. The figures' package re-exports them (``plots.words``, ``plots.styled``).
"""
from __future__ import annotations

import numpy as np

from ..numtext import MISSING, ROUND_OFF, table_number, unit_symbols

#: the systems' names in words, as a table's labels show them
SYSTEM_WORDS = {"single_stage": "single-stage", "two_stage": "two-stage"}


def table_cell(v) -> str:
    """A Styler cell: floats by :func:`table_number`, anything else as it prints."""
    if isinstance(v, (float, np.floating)) and not isinstance(v, bool):
        return table_number(v)
    return str(v)


def unit_labels(obj):
    """``obj`` with :func:`unit_symbols` on its column and index labels and, when it has
    one, on its ``unit`` column (left alone when nothing changes)."""
    def changes(labels):
        return any(unit_symbols(v) != v for v in labels.to_flat_index() if isinstance(v, str))

    out = obj.rename(index=unit_symbols) if changes(obj.index) else obj
    if hasattr(out, "columns"):
        if changes(out.columns):
            out = out.rename(columns=unit_symbols)
        if "unit" in out.columns and not isinstance(out["unit"], type(out)):
            units = out["unit"].map(unit_symbols)
            if not units.equals(out["unit"]):
                out = out.assign(unit=units)
    return out


def words(obj, names=None):
    """``obj`` (a DataFrame or Series) with the code names among its column and index
    labels replaced by the words a reader reads: the error definitions by
    :data:`pvdse_helpers.metrics.ERROR_LABELS`, the systems by :data:`SYSTEM_WORDS`,
    then ``names`` (``{code name: words}``); units in one spelling (:func:`unit_symbols`,
    labels and a ``unit`` column). Other values are left alone.

    >>> import pandas as pd
    >>> list(words(pd.DataFrame({"mean_relative_norm": [0.1], "n": [3]}), {"n": "terms"}).columns)
    ['mean \u2016e\u2016/\u2016x\u2016', 'terms']
    """
    # here, not at the top: metrics loads scipy.stats (about 2 s on a first import,
    # measured), and importing the figures' package (the build does) stays light
    from ..metrics import ERROR_LABELS

    mapping = {**ERROR_LABELS, **SYSTEM_WORDS, **(names or {})}
    out = unit_labels(obj).rename(index=lambda v: mapping.get(v, v) if isinstance(v, str) else v)
    if hasattr(out, "columns"):
        out = out.rename(columns=lambda v: mapping.get(v, v) if isinstance(v, str) else v)
    for axis in ("index", "columns"):
        labels = getattr(out, axis, None)
        if labels is not None and labels.names and any(n in mapping for n in labels.names):
            setattr(out, axis, labels.set_names([mapping.get(n, n) for n in labels.names]))
    return out


def round_off(df, rel=ROUND_OFF):
    """A copy of ``df`` with every number that is rounding noise of its column set to 0:
    ``|v| <= rel * max|column|`` (e.g. the ``1.3e-29`` A of a current that is zero at
    an operating point whose column reaches 1500 V). Columns that are not numeric, and
    columns whose largest magnitude is 0, are left as they are.

    >>> import pandas as pd
    >>> round_off(pd.DataFrame({"x": [1500.0, 1.314e-29, -2.0]}))["x"].tolist()
    [1500.0, 0.0, -2.0]
    """
    # here, not at the top: pandas takes about 0.7 s to import (measured), and importing
    # the figures' package (the build does) stays light
    import pandas as pd

    out = df.copy()
    for col in out.columns:
        v = out[col]
        if not pd.api.types.is_float_dtype(v) or not v.notna().any():
            continue
        scale = float(np.nanmax(np.abs(v.to_numpy(dtype=float))))
        if scale > 0:
            out[col] = v.mask(np.abs(v) <= rel * scale, 0.0)
    return out


def styled(df, fmt="{:.3g}", names=None, rounding_noise=False):
    """``df`` for a reader: :func:`words` on its labels, its values by ``fmt`` (a format
    string for the numbers, yes/no for booleans, text shown as it is; or a Styler
    formatter), its float index labels as :func:`table_number` writes
    them (``8``, not ``8.000000``) and a missing label as :data:`MISSING`. With
    ``rounding_noise``, values that are rounding noise of their column show as 0
    (:func:`round_off`); leave it off where tiny values are the result (singular values)."""
    if rounding_noise:
        df = round_off(df)
    if isinstance(fmt, str):                 # numbers by the format, text as it is
        spec = fmt

        def fmt(v):
            if isinstance(v, (bool, np.bool_)):
                return "yes" if v else "no"
            if isinstance(v, (int, float, np.integer, np.floating)):
                return spec.format(v)
            return str(v)
    return words(df, names).style.format(fmt, na_rep=MISSING).format_index(table_cell, axis=0)\
        .format_index(table_cell, axis=1)
