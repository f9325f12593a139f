"""The paper's Tables 1 and 2: their layout, and an identification compared with them.

The paper prints Xi with rows ``x1..x7``, ``u1..u6`` and the rational term ``x3x5/x7``
and columns ``dx1..dx7``; the ledger (``data/paper_claims.yaml``) holds every printed
entry as a claim ``table1.<row>.<col>`` / ``table2.<row>.<col>``. Whether an entry agrees
is decided by the ledger's own compare rule (:func:`.ledger.compare`): a kept entry within
its relative tolerance, a removed (grey) entry removed here too.
"""
from __future__ import annotations

import html
import numpy as np
import pandas as pd
import warnings
from tqdm import tqdm

from ..validation import ParameterError, check
from ..identify import RATIONAL_TERMS, IdentificationSettings
from .ledger import compare

def paper_label(feature, state_names, input_names):
    """The paper's row label of a feature: ``x1..x7``, ``u1..u6``, ``x3x5/x7``, or None.

    Only the features Table 1 prints have a label (linear terms and the rational term).
    """
    states, inputs = list(state_names), list(input_names)
    if feature in states:
        return f"x{states.index(feature) + 1}"
    if feature in inputs:
        return f"u{inputs.index(feature) + 1}"
    num, _, den = feature.partition("/")
    parts = num.split("*")
    if den and len(parts) == 2 and all(p in states for p in parts) and den in states:
        idx = sorted(states.index(p) + 1 for p in parts)
        return f"x{idx[0]}x{idx[1]}/x{states.index(den) + 1}"
    return None


def label_feature(label, state_names, input_names):
    """Inverse of :func:`paper_label`: ``"x3x5/x7"`` -> ``"Iod*Vod/Vdc"``, ``"u6"`` -> ``"Ipv"``."""
    states, inputs = list(state_names), list(input_names)
    num, _, den = label.partition("/")
    if den:
        i, j = (int(v) for v in num.lstrip("x").split("x"))
        return f"{states[i - 1]}*{states[j - 1]}/{states[int(den.lstrip('x')) - 1]}"
    kind, k = label[0], int(label[1:])
    return states[k - 1] if kind == "x" else inputs[k - 1]


def paper_entries(ledger, table):
    """The ledger's entries of ``table`` ("table1" or "table2") as (id, row, col, claim)."""
    out = []
    for c in ledger:
        parts = c["id"].split(".")
        if parts[0] == table and len(parts) == 3:
            out.append((c["id"], parts[1], parts[2], c))
    return out


def compare_with_paper(fit, ledger, table):
    """Every printed entry of the paper's Table 1 or 2 against an identification.

    Parameters
    ----------
    fit : IdentifiedModel
        The identification at the table's gamma.
    ledger : list of dict
        The claims ledger (:func:`pvdse_helpers.paper.load_ledger`).
    table : {"table1", "table2"}

    Returns
    -------
    pandas.DataFrame
        One row per ledger entry: id, feature, state, paper value, paper kept,
        this book's least-squares value (before the threshold), this book's final
        value, this book kept, and ``agree``: a kept entry within its tolerance, or a
        removed entry removed here too.
    """
    states, inputs = fit.model.state_names, fit.model.input_names
    names = list(fit.features.names)
    rows = []
    for cid, row, col, c in paper_entries(ledger, table):
        feat = label_feature(row, states, inputs)
        state = states[int(col.lstrip("dx")) - 1]
        h = states.index(state)
        pre = float(fit.xi_lstsq[names.index(feat), h]) if feat in names else 0.0
        final = fit.model.coefficient(feat, state)
        kept = final != 0
        # the ledger's rule: relative tolerance for a kept entry, equal to 0 for a grey one
        agree = compare(c, final)[0] == "reproduced" and kept == bool(c.get("kept", True))
        rows.append(dict(id=cid, feature=feat, state=state, paper=c["paper_value"],
                         paper_kept=bool(c.get("kept", True)), lstsq=pre, value=final,
                         kept=kept, agree=bool(agree)))
    return pd.DataFrame(rows)


def paper_summary(fit, ledger, table, reference=None):
    """Counts of agreement between an identification and the paper's Table 1 or 2.

    Parameters
    ----------
    fit : IdentifiedModel
        The identification at the table's gamma.
    ledger : list of dict
    table : {"table1", "table2"}
    reference : FeatureModel, optional
        The exact plant; terms kept here that neither the paper prints nor the plant
        has are counted as ``spurious``. Without it, every kept term the paper does not
        print counts as spurious.

    Returns
    -------
    dict
        ``kept_match`` (printed kept entries within their tolerance), ``kept_off``
        (kept here too but outside the tolerance), ``missing`` (kept by the paper,
        removed here), ``grey_removed`` (grey entries removed here too), ``grey_kept``
        (grey entries kept here), ``spurious`` (terms kept here where the paper prints
        0 and the plant has none), ``agree`` and ``entries`` (printed entries in
        agreement, and in all).
    """
    c = compare_with_paper(fit, ledger, table)
    kept, grey = c[c.paper_kept], c[~c.paper_kept]
    printed = {(r.feature, r.state) for r in c.itertuples()}
    states = fit.model.state_names
    names = fit.features.names
    spurious = 0
    for i, j in zip(*np.nonzero(fit.model.xi)):
        key = (names[i], states[j])
        if key in printed:
            continue
        if reference is None or reference.coefficient(*key) == 0:
            spurious += 1
    return dict(kept_match=int(kept.agree.sum()), kept_off=int((kept.kept & ~kept.agree).sum()),
                missing=int((~kept.kept).sum()), grey_removed=int(grey.agree.sum()),
                grey_kept=int((~grey.agree).sum()), spurious=spurious,
                agree=int(c.agree.sum()), entries=len(c))


def paper_noise_sweep(x, u, dt, state_names, input_names, unit_noise, noise_levels, ledger,
                      settings, tables=(("table1", 8.0), ("table2", 15.0)), reference=None,
                      derivative="savgol", xdot=None, progress=True):
    """How the agreement with Tables 1 and 2 depends on the identification noise level.

    The same noise draw is scaled to each level, so the levels differ only in size.

    Parameters
    ----------
    x : ndarray, shape (m, n)
        Noise-free states [A, V].
    u : ndarray, shape (m, d)
        Inputs.
    dt : float
        Sample time [s].
    state_names, input_names : sequence of str
    unit_noise : ndarray, shape (m, n)
        Standard normal draw; level ``s`` adds ``s * unit_noise`` [A or V].
    noise_levels : sequence of float
        Standard deviations [A or V], each >= 0.
    ledger : list of dict
    settings : IdentificationSettings
        Library, Algorithm 1's variant and the smoothing (``selection="gamma"``; its
        gamma is replaced by each table's).
    tables : sequence of (table, gamma)
        Which tables, each at its gamma.
    reference : FeatureModel, optional
        Passed to :func:`paper_summary`.
    derivative, xdot
        As for :func:`pvdse_helpers.identify.identify` (``"exact"``: ``xdot`` given).
    progress : bool
        Show a tqdm bar.

    Returns
    -------
    summary : pandas.DataFrame
        One row per (noise level, table) with the counts of :func:`paper_summary`.
    agree : pandas.DataFrame of bool
        Rows: claim ids of every printed entry; columns: noise levels; True where the
        entry agrees with the paper at that level.
    """
    if not isinstance(settings, IdentificationSettings) or settings.selection != "gamma":
        raise ParameterError("parameter 'settings' must be an IdentificationSettings with "
                             f"selection='gamma' (the paper's tables are Algorithm 1's), got {settings!r}")
    x = np.asarray(x, dtype=float)
    unit_noise = np.asarray(unit_noise, dtype=float)
    if unit_noise.shape != x.shape:
        raise ParameterError(f"parameter 'unit_noise' must have the shape of x {x.shape}, "
                             f"got {unit_noise.shape}")
    levels = [check(f"noise_levels[{i}]", v, low=0) for i, v in enumerate(noise_levels)]
    rows, agree = [], {}
    for sd in tqdm(levels, desc="noise sweep", disable=not progress):
        col = {}
        for table, gamma in tables:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                fit = settings.with_(gamma=gamma).identify(
                    x + sd * unit_noise, u, dt, state_names, input_names, derivative=derivative, xdot=xdot)
            rows.append(dict(ident_noise_std=sd, table=table, gamma=gamma,
                             **paper_summary(fit, ledger, table, reference)))
            c = compare_with_paper(fit, ledger, table)
            col.update(zip(c.id, c.agree))
        agree[sd] = pd.Series(col)
    return pd.DataFrame(rows), pd.DataFrame(agree)


def paper_layout(fit, ledger=None, table=None, digits=5, with_paper=False):
    """Xi in the paper's layout: rows x1..x7, u1..u6, x3x5/x7 (and x4x6/x7), cols dx1..dx7.

    A kept entry shows its value; an entry removed by the threshold shows its
    least-squares value and an arrow, ``(2.31) -> 0``, like the paper's grey cells (only
    where the paper prints an entry or the physical model has one, when ``ledger`` is
    given; elsewhere where ``|lstsq| >= max/(10 gamma)``). Features outside the
    paper's rows that the identification keeps are listed in extra rows (the constant
    feature as ``1 (constant)``); a paper row whose feature the library does not have is
    left out, unless the paper prints an entry in it (its cells then read ``not in the
    library``).

    Parameters
    ----------
    fit : IdentifiedModel
    ledger : list of dict, optional
        The claims ledger; with ``table``, marks the paper's printed entries.
    table : {"table1", "table2"}, optional
    digits : int
        Significant digits of the values.
    with_paper : bool
        Put the paper's entry beside each value, ``value [paper]`` (``[0]`` where the
        paper prints 0, ``[–]`` in the row of ``Ioq*Voq/Vdc``, a plant term the paper's
        table has no row for), and end every cell that disagrees with the paper with
        ``✗`` (a kept entry outside its tolerance or removed here, a grey entry kept
        here, a term kept where the paper prints 0). Needs ``ledger`` and ``table``.

    Returns
    -------
    pandas.DataFrame of str
    """
    states, inputs = fit.model.state_names, fit.model.input_names
    names = list(fit.features.names)
    gamma = fit.settings.gamma
    printed = set()
    paper = {}
    if ledger is not None and table is not None:
        for _, r, c, claim in paper_entries(ledger, table):
            key = (label_feature(r, states, inputs), states[int(c.lstrip('dx')) - 1])
            printed.add(key)
            paper[key] = claim
    elif with_paper:
        raise ParameterError("paper_layout: with_paper=True needs the ledger and the table")
    rat = [f"{a}*{b}/{c}" for a, b, c in RATIONAL_TERMS if all(v in states for v in (a, b, c))]
    paper_rows = {f for f, _ in printed}
    # a paper row whose feature the library lacks (a conditioned library has no w0: it never
    # varies, and the constant feature replaces it) is dropped unless the paper prints an
    # entry in it
    rows = [f for f in list(states) + list(inputs) + rat if f in names or f in paper_rows]
    extra = [f for f in names if f not in rows and fit.model.support[names.index(f)].any()]
    mu = np.max(np.abs(fit.xi_lstsq), axis=0)
    cells = []
    for f in rows + extra:
        line = []
        for h, s in enumerate(states):
            if f not in names:
                claim = paper.get((f, s))
                cell = "not in the library"
                if claim is not None and with_paper:     # absent: agrees only with a grey cell
                    pv = claim["paper_value"]
                    cell += f" [{pv:g}] ✗" if claim.get("kept", True) else f" [({pv:g}) → 0]"
                line.append(cell)
                continue
            i = names.index(f)
            v, pre = fit.model.xi[i, h], fit.xi_lstsq[i, h]
            if v != 0:
                cell = f"{v:.{digits}g}"
            elif (f, s) in printed or (not printed and abs(pre) >= mu[h] / (10 * gamma)):
                cell = f"({pre:.{digits - 1}g}) → 0"
            else:
                cell = "0"
            if with_paper:
                claim = paper.get((f, s))
                if claim is None and f in rat and f not in paper_rows:
                    cell += " [–]"          # a plant term the paper's table has no row for
                elif claim is None:
                    cell += " [0]" + (" ✗" if v != 0 else "")
                else:
                    pv, kept = claim["paper_value"], claim.get("kept", True)
                    ok = compare(claim, float(v))[0] == "reproduced" and (v != 0) == kept
                    cell += f" [{pv:g}]" if kept else f" [({pv:g}) → 0]"
                    cell += "" if ok else " ✗"
            line.append(cell)
        cells.append(line)
    index = [f"{paper_label(f, states, inputs) or ''}  {_row_name(f)}".lstrip() for f in rows + extra]
    return pd.DataFrame(cells, index=index, columns=[f"dx{h + 1}" for h in range(len(states))])


def _row_name(feature):
    """A feature as a row of :func:`paper_layout` names it: the constant ``"1"`` as
    ``"1 (constant)"``, any other by its name."""
    return "1 (constant)" if feature == "1" else feature


def ledger_layout(ledger, table, state_names, input_names):
    """The paper's own Table 1 or 2 in the layout of :func:`paper_layout` (from the ledger).

    Kept entries show the printed value, removed (grey) entries ``(value) → 0``, all
    others ``0``.
    """
    states, inputs = tuple(state_names), tuple(input_names)
    rat = [f"{a}*{b}/{c}" for a, b, c in RATIONAL_TERMS if all(v in states for v in (a, b, c))]
    rows = list(states) + list(inputs) + rat
    cells = {f: ["0"] * len(states) for f in rows}
    for _, r, c, claim in paper_entries(ledger, table):
        f = label_feature(r, states, inputs)
        h = int(c.lstrip("dx")) - 1
        v = claim["paper_value"]
        cells[f][h] = f"{v:g}" if claim.get("kept", True) else f"({v:g}) → 0"
    index = [(paper_label(f, states, inputs) or "") + f"  {f}" for f in rows]
    return pd.DataFrame([cells[f] for f in rows], index=index,
                        columns=[f"dx{h + 1}" for h in range(len(states))])


def agreement_table(fits, ledger, tables, reference=None):
    """:func:`paper_summary` of many identifications, one row per fit.

    Parameters
    ----------
    fits : dict
        ``{(data, conditioned, method, gamma): IdentifiedModel}``
        (:func:`pvdse_helpers.studies.identification.full_library_fits`).
    ledger : list of dict
    tables : sequence of (table, gamma)
        Each fit is compared with the table of its gamma.
    reference : FeatureModel, optional
        Passed to :func:`paper_summary`.

    Returns
    -------
    pandas.DataFrame
        data, conditioned, method, table, gamma, ``agree`` (``"n/m"``), support, missing,
        kept_off, spurious, and ``recovers`` (every printed entry agrees, nothing spurious).
    """
    by_gamma = {g: t for t, g in tables}
    rows = []
    for (data, cond, m, g), f in fits.items():
        table = by_gamma[g]
        s = paper_summary(f, ledger, table, reference=reference)
        rows.append(dict(data=data, conditioned=cond, method=m, table=table, gamma=g,
                         agree=f"{s['agree']}/{s['entries']}", support=int(f.support.sum()),
                         missing=s["missing"], kept_off=s["kept_off"], spurious=s["spurious"],
                         recovers=s["agree"] == s["entries"] and s["spurious"] == 0))
    return pd.DataFrame(rows)


def draw_comparison(draw_fits, ledger, tables=(("table1", 8), ("table2", 15))):
    """:func:`compare_with_paper` of every draw's fit, one long table.

    Parameters
    ----------
    draw_fits : dict
        ``{(excitation seed, noise seed, method, gamma): IdentifiedModel}``
        (:func:`pvdse_helpers.studies.identification.table_draws`).
    ledger : list of dict
    tables : sequence of (table, gamma)
        Each fit at a table's gamma is compared with that table (fits at other gammas
        are left out).

    Returns
    -------
    pandas.DataFrame
        One row per (draw, method, printed entry): excitation_seed, noise_seed, method,
        table, and :func:`compare_with_paper`'s columns (id, value, kept, agree, ...).
    """
    by_gamma = {float(g): t for t, g in tables}
    parts = []
    for (e, n, m, g), f in draw_fits.items():
        table = by_gamma.get(float(g))
        if table is not None:
            parts.append(compare_with_paper(f, ledger, table).assign(
                excitation_seed=e, noise_seed=n, method=m, table=table))
    return pd.concat(parts, ignore_index=True)


def draw_counts(long):
    """The agreeing printed entries of each draw (:func:`draw_comparison`'s table): one row
    per (table, method, excitation seed, noise seed) with ``agree`` and ``entries``."""
    return (long.groupby(["table", "method", "excitation_seed", "noise_seed"], sort=False)
            .agree.agg(agree="sum", entries="count").reset_index())


def draw_spread(counts):
    """:func:`draw_counts` summarised per (table, method): draws, min, median, max of the
    agreeing entries, and the printed entries."""
    return (counts.groupby(["table", "method"], sort=False)
            .agg(draws=("agree", "count"), low=("agree", "min"), median=("agree", "median"),
                 high=("agree", "max"), entries=("entries", "first")).reset_index())


# Background colours of agreeing and differing entries (light, so the text stays legible
# in the book's light and dark themes' tables).
AGREE_COLOURS = {True: "#dff0d8", False: "#f8d7da"}


def _fold(summary: str, text: str) -> str:
    """``text`` folded behind ``summary`` (an HTML ``details`` element: the table stays
    narrow and the reason opens on a click)."""
    if not text:
        return html.escape(summary)
    return f"<details><summary>{html.escape(summary)}</summary>{html.escape(text)}</details>"


def entry_view(cmp, records=None):
    """One table's entries at a glance: the paper's value, this book's on the chapter's
    draw, the median over the draws and the verdict, coloured by the verdict, with the
    reason folded behind a short label.

    Parameters
    ----------
    cmp : pandas.DataFrame
        :func:`compare_with_paper` of one table (the chapter's draw).
    records : sequence of dict, optional
        The claim records of these entries (``Recorder.record``'s return values): their
        value (the median over the draws), status, robustness and note make the verdict;
        without them the verdict is the chapter's draw's agreement.

    Returns
    -------
    pandas.io.formats.style.Styler
        Columns: term, equation, paper (its value, and "removed" for a grey cell), this
        book on the chapter's draw (its value, or "removed"), median over the draws,
        verdict (the status, the draws in agreement, "fragile" where they disagree; the
        note behind it). Rows the verdict gives as agreeing are green, the others red;
        the index (the claims' ids) is kept for code and hidden on the page.
    """
    by_id = {r["id"]: r for r in (records or ())}
    rows, good = [], {}
    for r in cmp.itertuples():
        rec = by_id.get(r.id)
        if rec is not None:
            median = float(rec["value"])
            verdict = _fold(entry_label(rec), rec.get("note", ""))
            good[r.id] = rec["status"] in ("reproduced", "corrected")
        else:
            median, verdict = float("nan"), "agrees" if r.agree else "differs"
            good[r.id] = bool(r.agree)
        rows.append({
            "term": r.feature, "equation": f"d{r.state}/dt",
            "paper": (f"{r.paper:.5g}" if r.paper_kept else f"{r.paper:.5g} → removed"),
            "this book, chapter's draw": f"{r.value:.5g}" if r.kept else f"{r.lstsq:.5g} → removed",
            "median over the draws": ("" if median != median else
                                      f"{median:.5g}" if median != 0 else "removed"),
            "verdict": verdict,
        })
    frame = pd.DataFrame(rows, index=pd.Index(list(cmp["id"]), name="claim"))
    return (frame.style
            .apply(lambda row: [f"background-color: {AGREE_COLOURS[good[row.name]]}"] * len(row), axis=1)
            .set_properties(subset=["verdict"], **{"text-align": "left", "max-width": "16em"})
            .hide(axis="index"))


def entry_label(record) -> str:
    """A record's verdict in a few words, for a narrow table: its status and how many of
    its draws agree (``quantity``) and whether it is fragile."""
    status = record["status"]
    rob = record.get("robustness", "")
    q = record.get("quantity") or {}
    q = (q.get("name", "") if isinstance(q, dict) else str(q)).removeprefix("draws in agreement: ")
    return f"{status}, {q} draws" + (", fragile" if rob.startswith("fragile") else "")
