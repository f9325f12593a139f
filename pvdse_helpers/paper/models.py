"""Claim rules of chapter 01 (the models): the ``model.*`` claims and
``ext.model.q_power_term``.

The coefficients are computed by :func:`pvdse_helpers.studies.models.model_checks`, the
identification with and without the q-axis DC-link term by
:func:`pvdse_helpers.studies.models.q_term_study`; the rules here compare them with the
paper's Table 1 (read from the ledger) and record.
"""
from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd

#: Table 1's row labels (x1..x7, u1..u6, the rational feature) as the single-stage plant's
#: feature names
_STATES = ("I1d", "I1q", "Iod", "Ioq", "Vod", "Voq", "Vdc")
_INPUTS = ("Vcd", "Vcq", "Vgd", "Vgq", "w0", "Ipv")
ROW_FEATURES = {**{f"x{i + 1}": s for i, s in enumerate(_STATES)},
                **{f"u{i + 1}": s for i, s in enumerate(_INPUTS)}, "x3x5/x7": "Iod*Vod/Vdc"}

#: the independent ratios Table 1's entries are made of: R/L, 1/L, 1/Cf, 1/Cdc, w0
N_RATIOS = 5


def corrected(ok: bool) -> str:
    """The status of a printed typo whose correction is verified (``ok``) or not."""
    return "corrected" if ok else "differs"


def ac_signs_ok(checks) -> bool:
    """``model.ac_matrix_signs``: +w0 on Voq in dVod/dt and -w0 on Vod in dVoq/dt, in the
    ac matrix and in the exact Xi (Table 1's signs)."""
    A, w0 = checks["A"], checks["w0"]
    return bool(np.isclose(A[4, 5], w0) and np.isclose(A[5, 4], -w0)
                and np.isclose(checks["dVod_Voq"], w0) and np.isclose(checks["dVoq_Vod"], -w0))


def b_columns_ok(checks) -> bool:
    """``model.b_columns``: one column per input, the w0 and Ipv columns zero on the ac side."""
    B = checks["B"]
    return bool(B.shape == (6, 6) and np.all(B[:, 4] == 0) and np.all(B[:, 5] == 0))


def dc_link_ok(checks) -> bool:
    """``model.dc_link_term``: dVdc/dt has Iod*Vod/Vdc with -3/(2 Cdc), Table 1's
    x3*x5/x7 entry. The q-axis term is not part of it (``ext.model.q_power_term``)."""
    return bool(np.isclose(checks["dc_d"], -1.5 / checks["Cdc"]))


def idc_ok(checks, tol=1e-9) -> bool:
    """``model.idc_typo``: the two-stage dVdc/dt has Ioq*Voq/Vdc (not Voq^2/Vdc) and the
    power balance holds at the operating point to ``tol``."""
    return bool(np.isclose(checks["two_q"], -1.5 / checks["Cdc"]) and checks["two_VoqVoq"] == 0.0
                and checks["balance"] < tol)


def table_entries(ledger, model):
    """Every entry that Tables 1 and 2 keep, beside the coefficient of ``model`` (the
    exact single-stage Xi): table, entry (the paper's row and column, ``x1 in dx1``),
    feature, equation, paper, exact model, relative difference [1]."""
    rows = []
    for c in ledger:
        if c["id"].split(".")[0] in ("table1", "table2") and c.get("kept"):
            _, r, col = c["id"].split(".")
            state = _STATES[int(col[2:]) - 1]
            v = model.coefficient(ROW_FEATURES[r], state)
            rows.append((c["where"], f"{r} in d{col[1:]}", ROW_FEATURES[r], f"d{state}/dt",
                         c["paper_value"], v, abs(v - c["paper_value"]) / abs(c["paper_value"])))
    return pd.DataFrame(rows, columns=["table", "entry", "feature", "equation", "paper", "exact model",
                                       "relative difference [1]"])


def table1_consistent(entries, tol=0.02) -> bool:
    """``model.table1_parameters``: every kept entry within ``tol`` (the ledger's 2 %)."""
    return bool(len(entries) and entries["relative difference [1]"].max() < tol)


def q_term_ratio(study, method):
    """Mean wrong entries (spurious plus missing) over seeds with the q-axis term in the
    library, over those without it, for one Algorithm 1 variant; and the per-seed
    differences (with minus without)."""
    part = study[study.method == method]
    w = part[part.library.str.startswith("with ")].set_index("seed")["wrong"]
    wo = part[part.library.str.startswith("without ")].set_index("seed")["wrong"]
    ratio = float(w.mean() / wo.mean()) if wo.mean() > 0 else (0.0 if w.mean() == 0 else float("inf"))
    return ratio, [float(d) for d in (w - wo.reindex(w.index)).values]


def q_term_record_ratios(study, method):
    """Each record's own ratio of wrong entries with the term over without it (the
    claim's quantity per seed; records without a wrong entry either way are left out)."""
    part = study[study.method == method]
    w = part[part.library.str.startswith("with ")].set_index("seed")["wrong"]
    wo = part[part.library.str.startswith("without ")].set_index("seed")["wrong"].reindex(w.index)
    return [float(a / b) if b > 0 else float("inf") for a, b in zip(w, wo) if not (a == 0 and b == 0)]


def record_model_claims(rec, checks, entries, study, method="single", method_words=None):
    """Record the ``model.*`` claims and ``ext.model.q_power_term``; returns the records.

    ``checks`` is :func:`pvdse_helpers.studies.models.model_checks`, ``entries``
    :func:`table_entries`, ``study`` :func:`pvdse_helpers.studies.models.q_term_study`;
    ``method`` the Algorithm 1 variant of chapter 02's Table 2 (the verdict's), the
    others in ``study`` its alternatives (``method_words`` names each variant).
    """
    words = {"single": "single pass", "stls": "re-fitted"} if method_words is None else method_words
    A = checks["A"]
    out = []
    ok = ac_signs_ok(checks)
    out.append(rec.record("model.ac_matrix_signs", ok, status=corrected(ok),
                          note=f"A[Vod, Voq] = {A[4, 5]:+.0f}, A[Voq, Vod] = {A[5, 4]:+.0f} "
                               "(Table 1: x6 -> dx5 = +377, x5 -> dx6 = -377)",
                          quantity=f"the capacitor coupling of the book's A: {A[4, 5]:+.0f} and {A[5, 4]:+.0f} rad/s"))
    ok = b_columns_ok(checks)
    out.append(rec.record("model.b_columns", ok, status=corrected(ok),
                          note=f"B has shape {checks['B'].shape}: one column per input; w0 enters through A, "
                               "Ipv only the DC link",
                          quantity=f"the shape of the book's B: {checks['B'].shape}"))
    ok = dc_link_ok(checks)
    out.append(rec.record(
        "model.dc_link_term", ok, status=corrected(ok),
        note=f"dVdc/dt coefficient of Iod*Vod/Vdc = {checks['dc_d']:.2f} 1/F (Table 1: x3*x5/x7 -> dx7 = -250): "
             "the printed Vgd becomes Vod, the d-axis part of the grid-side power at the point of common "
             "coupling; that much Table 1 backs. The book's plant also has Ioq*Voq/Vdc "
             f"({checks['dc_q']:.2f} 1/F, the q-axis part), which neither eq. (4) nor Table 1 has: a modelling "
             "choice of the book, recorded on its own as ext.model.q_power_term, not part of this correction",
        quantity=f"the Iod*Vod/Vdc coefficient of the book's dVdc/dt: {checks['dc_d']:.2f} 1/F"))
    ok = idc_ok(checks)
    out.append(rec.record("model.idc_typo", ok, status=corrected(ok),
                          note=f"two-stage dVdc/dt uses Ioq*Voq/Vdc; Vdc*Idc = Vpv*Ipv at the operating point "
                               f"to {checks['balance']:.1e}",
                          quantity=f"the power balance's relative mismatch at the operating point: {checks['balance']:.1e}"))
    worst = float(entries["relative difference [1]"].max()) if len(entries) else float("nan")
    ok = table1_consistent(entries)
    out.append(rec.record(
        "model.table1_parameters", ok,
        note=f"{len(entries)} kept entries of Tables 1-2 from {N_RATIOS} ratios (R/L, 1/L, 1/Cf, 1/Cdc, w0), "
             f"largest relative difference {100 * worst:.3f} %. The book's parameters are read off these same "
             "entries, so this is a consistency check (one set of five values explains every kept entry; a "
             "misprint in any of them would fail it), not an independent reproduction of Table 1: the "
             "identification of chapter 02 is that",
        samples=[float(v) for v in entries["relative difference [1]"]],
        quantity=f"largest relative difference between the exact Xi and the {len(entries)} kept entries: "
                 f"{100 * worst:.3f} %"))
    ratios = {m: q_term_ratio(study, m) for m in dict.fromkeys(study.method)}
    ratio, diffs = ratios[method]
    part = study[(study.method == method) & study.library.str.startswith("with ")]
    n_sp, n_q = int(part.spurious.sum()), int(part.spurious_q.sum())
    without = study[(study.method == method) & study.library.str.startswith("without ")]
    moved = Counter(t for terms in without.spurious_terms for t in terms.split(", ") if t)
    moved_txt = ", ".join(f"{t} ({n} of {without.seed.nunique()})" for t, n in moved.most_common(4)) or "none"
    alt_txt = "; ".join(f"{words.get(m, m)}: ratio {r:.3g}" for m, (r, _) in ratios.items() if m != method)
    out.append(rec.record(
        "ext.model.q_power_term", ratio,
        note=f"chapter 02's Table 2 set-up ({words.get(method, method)}, γ = 15, noise 0.1) on "
             f"{part.seed.nunique()} records: wrong entries (spurious plus missing) "
             f"{part.wrong.mean():.3g} on average with Ioq*Voq/Vdc in the library, "
             f"{study[(study.method == method) & study.library.str.startswith('without ')].wrong.mean():.3g} "
             f"without it (the plant keeps the term; the most frequent spurious entries without it, in how many "
             f"records: {moved_txt}). With it, {n_q} of the {n_sp} spurious entries are the feature itself "
             f"(per record: {', '.join(f'{q} of {s}' for q, s in zip(part.spurious_q, part.spurious))}): on "
             "noisy data the term, nearly a multiple of Ioq since Voq/Vdc barely moves, lands in the current "
             f"rows. Other variant: {alt_txt}. A plant without the term (eq. (4) with Vod for Vgd alone) is "
             "not simulated here; per-record differences (with minus without): "
             + ", ".join(f"{d:+g}" for d in diffs),
        samples=[r for r in q_term_record_ratios(study, method) if np.isfinite(r)] or None, alternatives={words.get(m, m): r for m, (r, _) in ratios.items() if m != method},
        quantity=f"mean wrong entries with the term over without it ({words.get(method, method)}): {ratio:.3g}"))
    return out
