"""The paper's Table I judged from chapter 09's measurements, and the ledger records.

Two of Table I's three columns can be decided by a measurement on these plants; the
rules, fixed before looking at the results (the factor 2 is chosen here: well above the
seed-to-seed spread of the errors, well below the degradation of a wrong model, which is
ten times or more):

*Linearization-independent*
    The model identified at the nominal operating point keeps its estimation error when
    the operating point moves: over each grid-sag record, the method's ratio (error after
    the sag / error before) divided by the physics model's ratio on the same record; the
    mean over the records at most :data:`FACTOR`, on every system compared.
    (Normalising by the physics model removes what any model sees: the smaller
    ``||x||`` after the sag and the transient itself.)
*Adaptable for model variation*
    After the ``Rg`` step, the method re-identified on the ``ident_window`` seconds after
    the step (its filter switched to the new model at the window's end plus the fit's CPU
    time): over each ``Rg`` record, its ratio (error after the window / error before the
    step) divided by the same ratio of the physics model told the new ``Rg`` (the
    reference, as in the linearization rule: what the best model still shows after the
    step); the mean over the records at most :data:`FACTOR`, on every system, and the
    re-identification takes less CPU time than the window (``reid_cpu_seconds``:
    the work measured, which the machine's load does not change; the wall time is
    reported beside it).

Both rules read each event record's ratios (``Comparison.event_rows``), then average
them over the records; the per-record values are the records' ``samples``. A verdict is
judged on ``settings.stream`` (the paper's stream by default); the same rule on every
other stream the comparison ran, and on the method variants (the EDMDc variants, the
black-box linear model beside the least-squares parameter fit), are the records'
``alternatives``.

*Prior knowledge-independent* is a property of the method, not a measurement: a method
is judged independent when it needs nothing of the plant but its state and input names
(a generic dictionary), see :data:`PRIOR_KNOWLEDGE`.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..claimdata.ledger import compare, ledger_index
from ..numtext import best_of, listed, span
from ..streams import STREAM_WORDS
from ..methods.edmdc import EDMD_VARIANTS
from ..methods.names import METHODS
from ..studies.methods import variant_key

__all__ = ["FACTOR", "PRIOR_KNOWLEDGE", "CLAIM_ROWS", "ALTERNATIVE_METHODS", "seed_ratios", "judge",
           "linearization_independent", "adaptable", "table_one", "record_table_claims",
           "record_realtime_claims", "reid_switch_summary", "table_claim", "variant_table"]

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
    "physics_ls": "the model's structure (which parameter enters which equation); only the "
                  "values are fitted",
}

#: ledger row of each method whose columns the chapter decides: (row, columns)
CLAIM_ROWS = {"dmdc": ("dmd", ("linearization_independent", "adaptable")),
              "edmdc": ("koopman", ("linearization_independent", "adaptable")),
              "sparse": ("sparse_regression", ("linearization_independent", "adaptable")),
              "physics_ls": ("least_squares", ("linearization_independent", "adaptable"))}

#: methods shown as alternatives of another's row: ``row method -> {alternative method: words}``
#: (the EDMDc variants are added from the comparison, :func:`_alternative_methods`)
ALTERNATIVE_METHODS = {"physics_ls": {"linear_ls": "the black-box linear model (c)"}}

#: methods whose errors before the event all lie within this factor of each other cannot
#: be told apart on that stream (said in the note)
BLIND = 1.1

#: the error each rule reads after the event, per event
_AFTER = {"sag": "after", "Rg": "after_reid"}



#: rt.reidentification's other reading: the paper's sentence puts data collection,
#: re-training and the update inside the 0.5 s after the change, so its value is the time
#: after the change at which the new model is ready (the window plus the fit), judged by
#: the same rule (at most 0.5 s); the ledger's reading compares the fit alone
STRICT_REIDENTIFICATION = "collection and re-training both inside the window (the paper's sentence)"


def _system(name):
    """A system's name as a note writes it: ``"single-stage"``."""
    return name.replace("_", "-")


def seed_ratios(comparison, method, kind, stream=None, after=None):
    """Per system, the per-record ratios of a rule: ``{system: ndarray}``, each the
    method's (error after / before the event) over the physics model's on the same
    record (``kind`` ``"sag"``: models kept; ``"Rg"``: re-identified, the physics model
    told the new ``Rg``). ``after`` overrides the column read after the event. A record
    the method's or the reference's filter diverged on gives inf."""
    ev = comparison.event_rows(stream)
    ev = ev[ev.event == kind]
    col = after or _AFTER[kind]
    out = {}
    for system in comparison.settings.systems:
        e = ev[ev.system == system]
        m = e[e.method == method].set_index("seed")
        p = e[e.method == "physics"].set_index("seed").reindex(m.index)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = (m[col] / m.before).to_numpy(float) / (p[col] / p.before).to_numpy(float)
        out[system] = np.where(np.isfinite(r), r, np.inf)
    return out


def judge(comparison, method, column, stream=None, after=None) -> dict:
    """One rule on one stream: ``verdict``, ``means`` and ``ratios`` per system,
    ``decisive`` (the system with the largest mean), ``text`` (per system, in words)."""
    kind = "sag" if column == "linearization_independent" else "Rg"
    ratios = seed_ratios(comparison, method, kind, stream, after)
    means = {s: (float(np.mean(r)) if len(r) else np.inf) for s, r in ratios.items()}
    ok, parts = True, []
    win = comparison.settings.ident_window
    ev = comparison.event_means(stream).xs(kind, level="event")
    for system, mean in means.items():
        r = ratios[system]
        spread = (f"per record {span(np.min(r), np.max(r), '{:.2f}')}" if len(r) > 1 else "one record")
        if kind == "sag":
            ok &= bool(np.isfinite(mean) and mean <= FACTOR)
            parts.append(f"{_system(system)} {mean:.2f} ({spread})")
        else:
            r_row = ev.loc[(system, method)]
            # CPU time of the re-identification, not wall time: a loaded machine must not
            # change the verdict (the wall time is reported beside it)
            fast = r_row.reid_cpu_seconds < win
            ok &= bool(np.isfinite(mean) and mean <= FACTOR and fast)
            parts.append(f"{_system(system)} {mean:.2f} ({spread}; re-identified in "
                         f"{1e3 * r_row.reid_cpu_seconds:.3g} ms of CPU time "
                         f"({1e3 * r_row.reid_seconds:.3g} ms wall) of the {win:g} s window)")
    decisive = max(means, key=lambda s: means[s])
    return {"verdict": bool(ok), "means": means, "ratios": ratios, "decisive": decisive,
            "text": "; ".join(parts)}


def linearization_independent(comparison, method, stream=None):
    """(verdict, per-system text) of the linearization rule on ``stream`` (default the
    comparison's)."""
    j = judge(comparison, method, "linearization_independent", stream)
    return j["verdict"], j["text"]


def adaptable(comparison, method, stream=None, after=None):
    """(verdict, per-system text) of the adaptation rule on ``stream`` (default the
    comparison's); ``after="after_reid_at_end"`` reads the filter switched at the window's
    end, as if the fit took no time."""
    j = judge(comparison, method, "adaptable", stream, after)
    return j["verdict"], j["text"]


def _mark(v):
    return "✓" if v else "✗"


def _paper_mark(idx, key, col):
    """The paper's mark of the row ``key`` stands for (or None)."""
    row = CLAIM_ROWS.get(key) or next((CLAIM_ROWS[k] for k, alts in ALTERNATIVE_METHODS.items()
                                       if key in alts), None)
    if row is None or col not in row[1]:
        return None
    lid = f"table_methods.{row[0]}.{col}"
    return idx[lid]["paper_value"] if lid in idx else None


def table_one(comparison, ledger=None):
    """Table I's rows side by side with the measured verdicts (on the comparison's
    stream).

    Returns
    -------
    pandas.DataFrame
        One row per method compared: the paper's row, its marks (from the ledger, where it
        holds a claim), the measured verdicts and the prior-knowledge judgement.
    """

    idx = ledger_index(ledger)
    rows = []
    for key in comparison.settings.methods:
        m = METHODS[key]
        row = {"method": f"({m.letter}) {m.label}", "paper's row": m.paper_row or "(the bound)"}
        for col in ("linearization_independent", "adaptable"):
            verdict = judge(comparison, key, col)["verdict"]
            paper = _paper_mark(idx, key, col)
            row[f"{col}: paper"] = _mark(paper) if paper is not None else "-"
            row[f"{col}: measured"] = _mark(verdict)
        row["prior knowledge (judged)"] = PRIOR_KNOWLEDGE[key]
        rows.append(row)
    return pd.DataFrame(rows).set_index("method")


def _alternative_methods(comparison, key) -> dict:
    """``{method: words}`` of the variants judged beside ``key``'s row (run ones only)."""

    alts = dict(ALTERNATIVE_METHODS.get(key, {}))
    if key == "edmdc":
        alts.update({variant_key(v): EDMD_VARIANTS[v][1] for v in comparison.settings.edmd_variants
                     if v != "plain"})
    methods = set(comparison.events.method) if len(comparison.events) else set()
    return {k: w for k, w in alts.items() if k in methods}


def _streams_run(comparison) -> list:
    ev = comparison.events
    st = comparison.settings
    if "stream" not in ev:
        return [st.stream]
    return [s for s in st.streams if s in set(ev.stream)]


def _before_span(comparison, stream, kind):
    """(lowest, highest) over the methods of the error before the event on ``stream``
    (the seeds' mean): how far the stream lets the methods differ at all."""
    ev = comparison.event_means(stream).xs(kind, level="event")
    vals = ev.loc[[i for i in ev.index if i[1] in comparison.settings.methods], "before"]
    vals = vals[np.isfinite(vals)]
    return (float(vals.min()), float(vals.max())) if len(vals) else (np.nan, np.nan)


def table_claim(comparison, key, col) -> dict:
    """Everything one Table I record says: ``verdict`` (on the comparison's stream),
    ``samples`` (the deciding system's per-record ratios), ``alternatives``
    (``{words: verdict}``: the other streams, the method's variants, the switch at the
    window's end), ``quantity`` and ``note`` (in words)."""
    st = comparison.settings
    main = judge(comparison, key, col)
    kind = "sag" if col == "linearization_independent" else "Rg"
    what = ("(error after / before the sag) over the physics model's, models kept"
            if kind == "sag" else
            "(error after the window / before the step), re-identified on the window and switched "
            "at its end plus the fit's CPU time, over the physics model's told the new Rg")
    n_rec = len(next(iter(main["ratios"].values()), []))
    alts, alt_text, values = {}, [], {}
    for stream in _streams_run(comparison):
        if stream == st.stream:
            continue
        j = judge(comparison, key, col, stream)
        alts[STREAM_WORDS[stream]] = j["verdict"]
        values[STREAM_WORDS[stream]] = j
    for k, words in _alternative_methods(comparison, key).items():
        j = judge(comparison, k, col)
        alts[words] = j["verdict"]
        values[words] = j
    if kind == "Rg" and "after_reid_at_end" in comparison.events:
        for stream in _streams_run(comparison):
            rows = comparison.event_rows(stream)
            if rows[rows.event == "Rg"].get("after_reid_at_end", rows.before * np.nan).notna().any():
                j = judge(comparison, key, col, stream, after="after_reid_at_end")
                words = ("switched at the window's end (fit time ignored)" if stream == st.stream
                         else f"{STREAM_WORDS[stream]}, switched at the window's end")
                alts[words] = j["verdict"]
                values[words] = j
    for words, j in values.items():
        means = ", ".join(f"{v:.2f}" for v in j["means"].values())
        alt_text.append(f"{words} {_mark(j['verdict'])} ({means})")
    lo, hi = _before_span(comparison, st.stream, kind)
    quantity = (f"mean over {n_rec} records of {what}, per system: "
                + ", ".join(f"{_system(s)} {v:.2f}" for s, v in main["means"].items())
                + f" (at most {FACTOR:g}); stream: {STREAM_WORDS[st.stream]}")
    method = f"({METHODS[key].letter}) {METHODS[key].label}"
    if key == "edmdc":
        method += f" of degree {st.edmd_degree} (inputs linear, no regularisation)"
    note = (f"measured with {method} on the stream "
            f"{STREAM_WORDS[st.stream]}, {n_rec} records per system: {what}: {main['text']}; "
            f"before the event the methods' errors span {lo:.3g} to {hi:.3g} on this stream")
    if np.isfinite(hi) and hi <= BLIND * lo:
        note += (f" (within {100 * (hi / lo - 1):.2g} %: the stream's own error sets every filter's "
                 "error, so on it the rule cannot tell the methods apart)")
    if alt_text:
        note += "; the same rule elsewhere: " + "; ".join(alt_text)
    return {"verdict": main["verdict"], "samples": main["ratios"][main["decisive"]], "alternatives": alts,
            "alternative_values": values, "quantity": quantity, "note": note}


def record_table_claims(rec, comparison):
    """Record every Table I claim the comparison can decide (methods it ran)."""
    out = []
    for key, (row, cols) in CLAIM_ROWS.items():
        if key not in comparison.settings.methods:
            continue
        for col in cols:
            c = table_claim(comparison, key, col)
            verdict = c["verdict"]
            cid = f"table_methods.{row}.{col}"
            note = c["note"]
            # the status by the ledger's own rule, given explicitly so that the note can say
            # in words what differs (the rule's own reason reads "expected True")
            claim = rec.claim(cid)
            status, _ = compare(claim, bool(verdict))
            agree = [w for w, v in c["alternatives"].items() if v == claim["paper_value"]]
            if status == "differs":
                note += (f"; the paper's Table I marks it {_mark(claim['paper_value'])}, "
                         f"the measurement {_mark(verdict)}")
            if c["alternatives"]:
                note += ("; the paper's mark agrees with: " + ", ".join(agree) if agree
                         else "; no alternative run here gives the paper's mark")
            # a diverged filter's record has an infinite ratio: it fails the rule and is
            # named in the note; the spread is that of the finite records
            finite = [float(v) for v in c["samples"] if np.isfinite(v)]
            n_bad = len(c["samples"]) - len(finite)
            if n_bad:
                note += f"; {n_bad} of {len(c['samples'])} records diverged (an infinite ratio)"
            samples = finite or None
            out.append(rec.record(cid, bool(verdict), status=status, note=note, samples=samples,
                                  alternatives=c["alternatives"], quantity=c["quantity"]))
    return out


def table_facts(records, stream) -> dict:
    """``table_text``: of the Table I records :func:`record_table_claims` wrote
    (``records``, judged on ``stream``), how many agree with the paper and how many are
    fragile (flip under another stream or method variant)."""
    agree = [r for r in records if r["status"] == "reproduced"]
    fragile = [r for r in records if str(r.get("robustness", "")).startswith("fragile")]
    return {"table_text": (
        f"On the stream “{STREAM_WORDS[stream]}”, {len(agree)} of the {len(records)} Table I marks this chapter "
        f"decides agree with the paper; {len(fragile)} of the {len(records)} verdicts flip under another stream "
        "or method variant the chapter runs (each record's note names them and says which alternative the "
        "paper's mark agrees with)")}


def _stream_line(by_stream, stream, what):
    """``"PMU, interpolated (non-causal) (look-ahead 10 ms): 21.5"``-like words of one figure
    on each stream."""
    parts = []
    for s, f in by_stream.items():
        la = f["look_ahead"]
        parts.append(f"{STREAM_WORDS[s]} {f[what]['rtf']:.3g}"
                     + (f" (an estimate at t waits for the sample at t + {1e3 * la:g} ms)" if la else
                        " (causal, no look-ahead)"))
    return "; ".join(parts)


def reid_switch_summary(comparison, method="sparse") -> dict | None:
    """What the fit's CPU time costs the re-identified filter (the comparison's stream and
    every step, where both switches ran): per stream, the mean delay from the window's
    end to the switch [s] and the mean error after the window switched then and at the
    window's end, over the systems and records. None when not run."""
    ev = comparison.events
    if "after_reid_at_end" not in ev or method not in set(ev.method):
        return None
    out = {}
    for stream in dict.fromkeys([comparison.settings.stream, "every_step"]):
        r = comparison.event_rows(stream)
        r = r[(r.event == "Rg") & (r.method == method)]
        if not len(r) or r.after_reid_at_end.isna().all():
            continue
        out[stream] = {"delay": float(r.switch_delay.mean()), "after_reid": float(r.after_reid.mean()),
                       "after_reid_at_end": float(r.after_reid_at_end.mean())}
    return out or None


def record_realtime_claims(rec, one_unit: dict, grid: dict, reid: dict, machine_line: str,
                           by_stream: dict | None = None, stream: str | None = None, switch=None):
    """Record the four real-time claims (values from :mod:`.realtime`); the machine they
    were measured on (``machine_line``, :func:`.realtime.machine_text`) is stated in the
    first, which the other three refer to.

    ``by_stream`` (``realtime_figures(...)["by_stream"]``) and ``stream`` (the stream of
    ``one_unit`` and ``grid``) add each stream's figure as an alternative and its
    look-ahead to the notes; ``switch`` (:func:`reid_switch_summary`) what the fit's time
    costs the re-identified filter."""
    same = "on the same machine as rt.filter_one_unit"
    alt_one = alt_grid = None
    head_one = head_grid = ""
    if by_stream:
        alt_one = {STREAM_WORDS[s]: round(f["one_unit"]["rtf"], 3) for s, f in by_stream.items() if s != stream}
        alt_grid = {STREAM_WORDS[s]: round(f["grid"]["rtf"], 3) for s, f in by_stream.items() if s != stream}
        head_one = f"real-time factor per stream: {_stream_line(by_stream, stream, 'one_unit')}; "
        head_grid = f"real-time factor per stream: {_stream_line(by_stream, stream, 'grid')}; "
    on = f" on the stream {STREAM_WORDS[stream]}" if stream else ""
    system = reid.get("system", "single_stage").replace("_", "-")
    reid_note = (f"sparse regression of the {system} model on {reid['samples']} samples "
                 f"({reid['ident_window']:g} s): {reid['seconds']:.3f} s of CPU time "
                 f"({reid['wall_seconds']:.3f} s wall), {best_of(reid.get('repeats', 1), 'fit')} after "
                 f"a warm-up fit, each fit computed (none read from the build's identification "
                 f"cache), {same}; the ledger's reading compares the re-training alone with the "
                 f"window, while the paper's sentence puts data collection, re-training and the "
                 f"update all inside the {reid['ident_window']:g} s after the change: the data "
                 f"fill the window, so the new model is ready {reid['seconds']:.3f} s after it "
                 f"closes, i.e. {reid['ident_window'] + reid['seconds']:.3f} s after the change")
    if switch:
        reid_note += ("; chapter 09's re-identified filters switch at the window's end plus the fit's "
                      "CPU time: " + "; ".join(
                          f"{STREAM_WORDS[s]}: {1e3 * v['delay']:.3g} ms later on average, error after "
                          f"the window {v['after_reid']:.3g} against {v['after_reid_at_end']:.3g} "
                          f"switched at the window's end" for s, v in switch.items()))
    return [
        rec.record("rt.filter_one_unit", round(one_unit["rtf"], 3),
                   note=f"{head_one}{one_unit['steps_per_s']:,.0f} filter steps/s at dt = 1e-4 s{on} "
                        f"({one_unit['steps']} steps in {one_unit['seconds']:.3f} s of CPU time, "
                        f"{one_unit['wall_seconds']:.3f} s wall); {machine_line}",
                   alternatives=alt_one,
                   quantity=f"filter steps per second times dt, CPU time{on}: {one_unit['rtf']:.3g}"),
        rec.record("rt.filter_microgrid", round(grid["rtf"], 3),
                   note=f"{head_grid}{grid['units']} local filters ({grid['single_stage']} single-stage, "
                        f"{grid['two_stage']} two-stage), {grid['sim_seconds']:.2f} s of record in "
                        f"{grid['seconds']:.3f} s of CPU time ({grid['wall_seconds']:.3f} s wall){on}, "
                        f"{same}",
                   alternatives=alt_grid,
                   quantity=f"simulated seconds per CPU second of the seven filters{on}: {grid['rtf']:.3g}"),
        rec.record("rt.reidentification", round(reid["seconds"], 4), note=reid_note,
                   alternatives={STRICT_REIDENTIFICATION: round(reid["ident_window"] + reid["seconds"], 4)},
                   quantity=f"CPU time of the sparse regression on the {reid['ident_window']:g} s window: "
                            f"{reid['seconds']:.3g} s"),
        rec.record("rt.units_per_core", grid["max_units"],
                   note=f"{grid['units']} units times the real-time factor {grid['rtf']:.3f} of their "
                        f"filters{on}, rounded down: the units of the microgrid's mix one core keeps in "
                        f"real time, {same}",
                   alternatives=({STREAM_WORDS[s]: int(f["grid"]["max_units"]) for s, f in by_stream.items()
                                  if s != stream} if by_stream else None),
                   quantity=f"units of the microgrid's mix one core keeps in real time{on}: {grid['max_units']}"),
    ]


def variant_table(comparison, streams=None):
    """The chapter's EDMDc and its variants side by side: per rule, stream and system the
    mean over the records of the rule's normalised ratio (at most :data:`FACTOR` passes),
    and the variant's nonzero coefficients per system.

    Parameters
    ----------
    streams : sequence of str, optional
        Default: the comparison's stream and ``"every_step"`` (where the comparison ran it).

    Returns
    -------
    pandas.DataFrame
        Index: (the variant in words, the system in words); columns: (rule, stream in
        words), and ("nonzero coefficients", "").
    """

    st = comparison.settings
    run = _streams_run(comparison)
    streams = [s for s in (streams or dict.fromkeys([st.stream, "every_step"])) if s in run]
    names = ["plain"] + [v for v in st.edmd_variants if v != "plain"]
    rules = (("linearization_independent", "growth over the sag / physics [1]"),
             ("adaptable", "after re-identification / physics [1]"))
    rows = {}
    for v in names:
        key = variant_key(v)
        per = {system: {} for system in st.systems}
        for col, words in rules:
            for s in streams:
                j = judge(comparison, key, col, s)
                for system, m in j["means"].items():
                    per[system][(words, STREAM_WORDS[s])] = m
        for system in st.systems:
            fit = comparison.fits.get((system, key))
            per[system][("nonzero coefficients", "")] = fit.n_terms if fit is not None else np.nan
            rows[(EDMD_VARIANTS[v][1], _system(system))] = per[system]
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.columns = pd.MultiIndex.from_tuples(out.columns)
    out.index = pd.MultiIndex.from_tuples(out.index, names=["EDMDc variant", "system"])
    return out


def koopman_facts(variants) -> dict:
    """``koopman_text``: the EDMDc variants (:func:`variant_table`, None when EDMDc did not
    run) whose worst system passes the linearization rule (at most :data:`FACTOR`), on
    each stream the variants ran on."""
    if variants is None:
        return {"koopman_text": "EDMDc is not among the methods of this run."}
    lin_rule = variants.columns.get_level_values(0)[0]
    passing = {}
    for words in variants[lin_rule].columns:        # each stream the variants ran on
        worst = variants[(lin_rule, words)].groupby(level=0, sort=False).max()
        passing[words] = listed([name for name, v in worst.items() if v <= FACTOR]) or "no variant"
    return {"koopman_text": (
        "The linearization rule passes on both systems for: "
        + "; ".join(f"{words}: {names}" for words, names in passing.items())
        + ". The Koopman records below are judged on the chapter's EDMDc and list every variant's verdict "
        "as an alternative.")}
