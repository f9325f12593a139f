"""The computations of the case-study chapters, one file per chapter.

* :mod:`.common`: :class:`CaseSettings`, the simulated records, identification and
  filter runs shared by the chapters, and the error tables (:data:`ERROR_USED`);
* :mod:`.identification` (chapter 02): the identification record, the fits with the
  paper's full library;
* :mod:`.identifiability` (chapter 02): :func:`identifiability_study`;
* :mod:`.estimation` (chapter 04): the truth runs, the filters on them, the NEES/NIS
  consistency runs and the chapter's comparisons;
* :mod:`.sparsity` (chapter 05): :func:`sparsity_sweep`;
* :mod:`.noise` (chapter 06): :func:`noise_sweep`;
* :mod:`.grid_resistance` (chapter 07): :func:`grid_resistance_case`,
  :func:`reidentification_study`.

The pieces are the project's modules: :mod:`pvdse_helpers.simulate` (closed-loop truth),
:mod:`pvdse_helpers.identify` (Algorithm 1 on pysindy), :mod:`pvdse_helpers.estimate`
(the UKF, compiled engine), :mod:`pvdse_helpers.metrics` (the named error definitions);
the functions here only arrange the runs, reuse each simulated record across filter
runs, and tabulate. The claim rules that read their results are in
:mod:`pvdse_helpers.paper`.
"""
from ..systems import PVParams, get_system
from . import estimation, identification
from .common import (DEFAULT_LIBRARY, ERROR_USED, CaseSettings, StudySweep,
                     check_systems, error_row, estimation_record, identify_record,
                     missing_true_terms, run_filter, summarise, training_data)
from .grid_resistance import (FILTERS, RgCase, grid_resistance_case, reidentification_study,
                              reidentify, rg_from_model, window_errors)
from .identifiability import identifiability_study
from .noise import noise_sweep
from .sparsity import below_threshold, sparsity_sweep

__all__ = [
    "ERROR_USED", "DEFAULT_LIBRARY", "CaseSettings", "identifiability_study",
    "StudySweep", "RgCase", "training_data", "estimation_record", "identify_record",
    "run_filter", "error_row", "sparsity_sweep", "noise_sweep", "summarise",
    "grid_resistance_case", "reidentify", "rg_from_model", "reidentification_study",
    "window_errors", "missing_true_terms",
    "below_threshold", "FILTERS", "check_systems", "PVParams", "get_system", "estimation",
    "identification",
]
