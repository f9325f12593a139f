"""The paper's claims as the chapters judge them: each chapter's claim rules and the report.

* :mod:`.report`: the ledger merged with the records, and its markdown.
* :mod:`.identification`, :mod:`.estimation`, :mod:`.sparsity`, :mod:`.noise`,
  :mod:`.grid_resistance`, :mod:`.microgrid`, :mod:`.methods`, :mod:`.noise_statistics`,
  :mod:`.own_record`: the claim rules of chapters 02 to 11.

The ledger, the records, the evidence of a verdict and the paper's tables' layouts sit a
layer below the studies, in :mod:`pvdse_helpers.claimdata` (so that a study can set its
result beside the paper's without importing the rules); their names are gathered here too.

The paper's numbers live only in the ledger; the rules here read the chapters' results
and record, they compute no science.
"""
import importlib

from ..claimdata import evidence, ledger, recorder
from ..claimdata.evidence import criterion_text, is_fragile
from ..claimdata.ledger import (COMPARE_KINDS, LEDGER_PATH, NOT_YET_NOTE, NOTEBOOKS, STATUSES,
                                LedgerError, UnknownClaimError, compare, ledger_index, load_ledger,
                                to_plain, validate_ledger)
from ..claimdata.recorder import ClaimRecord, Recorder, anchor_id, anchor_rows, claims_dir, load_records
# eager: its function ``report`` shares the module's name, which a later import of the
# module would otherwise put in its place (it costs pandas, which the recorder's table needs)
from .report import (EXTENSION, STATUS_ORDER, SYMBOLS, is_extension, render_markdown, report,
                     robustness_counts, row_id, section_id, status_counts)

#: module (relative to this package) -> the names taken from it when first used; None: the
#: module itself, by its last name
_HOME = {
    "..claimdata.tables": ("agreement_table", "compare_with_paper", "draw_comparison", "draw_counts",
                           "draw_spread", "entry_view", "label_feature", "ledger_layout",
                           "paper_entries", "paper_label", "paper_layout", "paper_noise_sweep",
                           "paper_summary", None),
    ".identification": (None,),
    ".microgrid": (None,),
    ".estimation": ("record_estimation_claims",),
    ".grid_resistance": ("PAPER_SCALE_FACTOR", "PAPER_SCALE_READINGS", "error_readings",
                         "paper_scale_table", "record_rg_claims", "rg_stream_summary"),
    ".noise": ("record_noise_claims",),
    ".own_record": ("record_own_record_claims",),
    ".sparsity": ("record_sparsity_claims",),
}
_MODULE_OF = {name or module.rsplit(".", 1)[-1]: (module, name)
              for module, names in _HOME.items() for name in names}


# Lazy re-exports through the module's __getattr__ (PEP 562), as in pvdse_helpers.microgrid,
# because the import cost is real: the paper's tables and the claim rules pull in the
# identification (pysindy, scikit-learn), 9.4 s under load (python -X importtime) against
# 0.9 s for the recorder a chapter needs to record (tests/test_packages.py checks that
# recording imports neither). The build's preload server imports them all before it forks
# the chapters (pvdse_helpers.preload.MODULES), so a chapter of the build pays nothing.
def __getattr__(name):
    home = _MODULE_OF.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(home[0], __name__)
    value = module if home[1] is None else getattr(module, home[1])
    globals()[name] = value           # later look-ups skip this hook
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "evidence", "ledger", "recorder", "tables", "microgrid",
    "anchor_id",
    "anchor_rows",
    "Recorder", "ClaimRecord", "load_ledger", "validate_ledger", "ledger_index", "compare",
    "load_records", "report", "render_markdown", "status_counts", "claims_dir", "to_plain",
    "LedgerError", "UnknownClaimError", "STATUSES", "COMPARE_KINDS", "NOTEBOOKS",
    "NOT_YET_NOTE", "LEDGER_PATH", "SYMBOLS", "EXTENSION", "STATUS_ORDER", "section_id", "row_id",
    "is_extension",
    "paper_label", "label_feature", "paper_entries", "compare_with_paper", "paper_summary",
    "paper_noise_sweep", "paper_layout", "ledger_layout", "agreement_table", "entry_view",
    "draw_comparison", "draw_counts", "draw_spread",
    "record_sparsity_claims", "record_noise_claims", "record_own_record_claims", "record_rg_claims",
    "rg_stream_summary", "record_estimation_claims",
    "identification", "criterion_text", "is_fragile", "robustness_counts",
    "PAPER_SCALE_READINGS", "PAPER_SCALE_FACTOR", "error_readings", "paper_scale_table",
]
