"""The paper's Table I judged from chapter 09's measurements, and the ledger records.

Two of Table I's three columns can be decided by a measurement on these plants; the
rules, fixed before looking at the results (the factor 2 is chosen here: well above the
seed-to-seed spread of the errors, well below the degradation of a wrong model, which is
ten times or more):

*Linearization-independent*
    The model identified at the nominal operating point keeps its estimation error when
    the operating point moves: over the grid-sag record, the method's ratio (error after
    the sag / error before) is at most :data:`FACTOR` times the physics model's ratio,
    on every system compared. (Normalising by the physics model removes what any model
    sees: the smaller ``||x||`` after the sag and the transient itself.)
*Adaptable for model variation*
    After the ``Rg`` step, the method re-identified on the ``ident_window`` seconds after
    the step brings the filter's error back to at most :data:`FACTOR` times its error
    before the step, on every system, and the re-identification takes less CPU time
    than the window (``reid_cpu_seconds``: the work measured, which the machine's load
    does not change; the wall time is reported beside it).

Both rules read the errors averaged over the comparison's event records
(``Comparison.event_means``) before taking the ratios.

*Prior knowledge-independent* is a property of the method, not a measurement: a method
is judged independent when it needs nothing of the plant but its state and input names
(a generic dictionary), see :data:`PRIOR_KNOWLEDGE`.
"""
from __future__ import annotations

import numpy as np

from ..paper.ledger import compare
from .names import METHODS

__all__ = ["FACTOR", "PRIOR_KNOWLEDGE", "CLAIM_ROWS", "linearization_independent", "adaptable",
           "table_one", "record_table_claims", "record_realtime_claims"]

#: The degradation factor of both rules (chosen here, see the module docstring).
FACTOR = 2.0

#: How each method's prior-knowledge column is judged (a property, not measured).
PRIOR_KNOWLEDGE = {
    "sparse": "needs the library: the book's holds the DC-link power terms Iod*Vod/Vdc and, "
              "for the two-stage plant, d*Vdc and d*Ipv, taken from the physics; a generic "
              "polynomial library is numerically singular on these data (chapter 02)",
    "dmdc": "independent: states, inputs and an affine term only",
    "linear_ls": "independent: states, inputs and an affine term only",
    "edmdc": "independent: a generic polynomial dictionary of the states",
    "physics": "the whole model and its parameters",
}

#: ledger row of each method whose columns the chapter decides: (row, columns)
CLAIM_ROWS = {"dmdc": ("dmd", ("linearization_independent", "adaptable")),
              "edmdc": ("koopman", ("linearization_independent", "adaptable")),
              "sparse": ("sparse_regression", ("linearization_independent", "adaptable")),
              "linear_ls": ("least_squares", ("adaptable",))}


def _system(name):
    """A system's name as a note writes it: ``"single-stage"``."""
    return name.replace("_", "-")


def _ev(comparison, kind):
    # errors averaged over the event seeds, then the ratios
    return comparison.event_means().xs(kind, level="event")


def linearization_independent(comparison, method):
    """(verdict, per-system text) of the linearization rule."""
    ev = _ev(comparison, "sag")
    ok, parts = True, []
    for system in comparison.settings.systems:
        r = ev.loc[(system, method)]
        p = ev.loc[(system, "physics")]
        ratio = (r.after / r.before) / (p.after / p.before)
        ok &= bool(np.isfinite(ratio) and ratio <= FACTOR)
        parts.append(f"{_system(system)}: error after / before the sag {r.after / r.before:.2f}, "
                     f"the physics model's {p.after / p.before:.2f}, so {ratio:.2f} times the "
                     f"physics model's growth (at most {FACTOR:g} allowed)")
    return ok, "; ".join(parts)


def adaptable(comparison, method):
    """(verdict, per-system text) of the adaptation rule."""
    ev = _ev(comparison, "Rg")
    win = comparison.settings.ident_window
    ok, parts = True, []
    for system in comparison.settings.systems:
        r = ev.loc[(system, method)]
        ratio = r.after_reid / r.before
        # CPU time of the re-identification, not wall time: a loaded machine must not
        # change the verdict (the wall time is reported beside it)
        fast = r.reid_cpu_seconds < win
        ok &= bool(np.isfinite(ratio) and ratio <= FACTOR and fast)
        parts.append(f"{_system(system)}: error re-identified / before the step {ratio:.2f} "
                     f"(at most {FACTOR:g} allowed; with the model kept {r.after / r.before:.3g}), "
                     f"re-identified in {1e3 * r.reid_cpu_seconds:.3g} ms of CPU time "
                     f"({1e3 * r.reid_seconds:.3g} ms wall) of the {win:g} s window")
    return ok, "; ".join(parts)


def _mark(v):
    return "✓" if v else "✗"


def table_one(comparison, ledger=None):
    """Table I's rows side by side with the measured verdicts.

    Returns
    -------
    pandas.DataFrame
        One row per method compared: the paper's row, its marks (from the ledger, where it
        holds a claim), the measured verdicts and the prior-knowledge judgement.
    """
    import pandas as pd

    from ..paper import ledger_index

    idx = ledger_index(ledger)
    rows = []
    for key in comparison.settings.methods:
        m = METHODS[key]
        row = {"method": f"({m.letter}) {m.label}", "paper's row": m.paper_row or "(the bound)"}
        for col, rule in (("linearization_independent", linearization_independent),
                          ("adaptable", adaptable)):
            verdict, _ = rule(comparison, key)
            lid = f"table_methods.{CLAIM_ROWS[key][0]}.{col}" if key in CLAIM_ROWS else None
            paper = idx[lid]["paper_value"] if lid in idx and col in CLAIM_ROWS[key][1] else None
            row[f"{col}: paper"] = _mark(paper) if paper is not None else "-"
            row[f"{col}: measured"] = _mark(verdict)
        row["prior knowledge (judged)"] = PRIOR_KNOWLEDGE[key]
        rows.append(row)
    return pd.DataFrame(rows).set_index("method")


def record_table_claims(rec, comparison):
    """Record every Table I claim the comparison can decide (methods it ran)."""
    out = []
    for key, (row, cols) in CLAIM_ROWS.items():
        if key not in comparison.settings.methods:
            continue
        for col in cols:
            rule = linearization_independent if col == "linearization_independent" else adaptable
            verdict, text = rule(comparison, key)
            cid = f"table_methods.{row}.{col}"
            note = f"measured with ({METHODS[key].letter}) {METHODS[key].label}: {text}"
            # the status by the ledger's own rule, given explicitly so that the note can say
            # in words what differs (the rule's own reason reads "expected True")
            claim = rec.claim(cid)
            status, _ = compare(claim, bool(verdict))
            if status == "differs":
                note += (f"; the paper's Table I marks it {_mark(claim['paper_value'])}, "
                         f"the measurement {_mark(verdict)}")
            out.append(rec.record(cid, bool(verdict), status=status, note=note))
    return out


def record_realtime_claims(rec, one_unit: dict, grid: dict, reid: dict, machine_line: str):
    """Record the four real-time claims (values from :mod:`.realtime`); the machine they
    were measured on (``machine_line``, :func:`.realtime.machine_text`) is stated in the
    first, which the other three refer to."""
    same = "on the same machine as rt.filter_one_unit"
    return [
        rec.record("rt.filter_one_unit", round(one_unit["rtf"], 3),
                   note=f"{one_unit['steps_per_s']:,.0f} filter steps/s at dt = 1e-4 s "
                        f"({one_unit['steps']} steps in {one_unit['seconds']:.3f} s of CPU time, "
                        f"{one_unit['wall_seconds']:.3f} s wall); {machine_line}"),
        rec.record("rt.filter_microgrid", round(grid["rtf"], 3),
                   note=f"{grid['units']} local filters ({grid['single_stage']} single-stage, "
                        f"{grid['two_stage']} two-stage), {grid['sim_seconds']:.2f} s of record in "
                        f"{grid['seconds']:.3f} s of CPU time ({grid['wall_seconds']:.3f} s wall), "
                        f"{same}"),
        rec.record("rt.reidentification", round(reid["seconds"], 4),
                   note=f"sparse regression on {reid['samples']} samples ({reid['window']:g} s): "
                        f"{reid['seconds']:.3f} s of CPU time ({reid['wall_seconds']:.3f} s wall), "
                        f"{same}; the new model is ready {reid['seconds']:.3f} s after the window "
                        f"closes, i.e. {reid['window'] + reid['seconds']:.3f} s after the change"),
        rec.record("rt.units_per_core", grid["max_units"],
                   note=f"{grid['units']} units times the real-time factor {grid['rtf']:.3f} of their "
                        f"filters, rounded down: the units of the microgrid's mix one core keeps in "
                        f"real time, {same}"),
    ]
