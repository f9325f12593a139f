"""Claim rules of chapter 11 (a record of one's own): the ``ext.record.*`` claims, made
for the sample record only (a user's record has no plant to compare with)."""
from __future__ import annotations


def record_own_record_claims(rec, summary, alternative_summary, alternative_label, filter_table,
                             is_sample):
    """Record the sample record's claims; returns the records (none for another record).

    Parameters
    ----------
    summary, alternative_summary : dict
        :func:`pvdse_helpers.identify.compare.compare_summary` of the chapter's model and of
        the other selection rule's model against the sample plant (5 %).
    alternative_label : str
        The other selection rule, in words.
    filter_table : pandas.DataFrame
        :func:`pvdse_helpers.studies.own_record.filter_record`'s table (``measured``,
        ``RMSE / range`` per state).
    is_sample : bool
        Whether the chapter ran on the sample record.
    """
    if not is_sample:
        return []

    def exact(s):
        return s["missing"] == 0 and s["spurious"] == 0 and s["off"] == 0

    def words(s):
        return (f"{s['match']} entries within 5 %, {s['off']} off, {s['missing']} missing, "
                f"{s['spurious']} spurious, largest relative error {s['max_rel_error']:.2g}")

    unmeasured = filter_table[~filter_table["measured"]]
    worst = unmeasured.loc[unmeasured["RMSE / range"].idxmax()]
    return [
        rec.record("ext.record.sample_support", exact(summary),
                   alternatives={alternative_label: exact(alternative_summary)},
                   quantity=words(summary),
                   note=f"the chapter's rule: {words(summary)}; {alternative_label}: "
                        f"{words(alternative_summary)}"),
        rec.record("ext.record.unmeasured_tracked", float(worst["RMSE / range"]),
                   samples=[float(v) for v in unmeasured["RMSE / range"]],
                   note=f"worst unmeasured state {worst['state']}; the samples are the "
                        f"{len(unmeasured)} unmeasured states' RMSE / range; the reference is the "
                        "record itself, which carries its sensor noise"),
    ]
