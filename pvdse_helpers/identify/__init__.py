"""Data-driven identification of the PV plants: the paper's Section III and Algorithm 1.

One concept per file, each on pysindy:

* :mod:`.libraries`: the feature libraries (:data:`LIBRARIES`, :func:`build_library`),
  pysindy libraries with the matching :class:`~pvdse_helpers.features.FeatureSet`;
* :mod:`.algorithm1`: :class:`Algorithm1`, the paper's relative threshold as a pysindy
  ``BaseOptimizer`` (:func:`threshold_relative`);
* :mod:`.fit`: :func:`identify` (arrays in, :class:`IdentifiedModel` out, with the
  :class:`FitSettings` it ran with),
  :func:`identify_system`, :func:`gamma_sweep`, :func:`conditioning_table`;
* :mod:`.compare`: an identified Xi against a reference (:func:`compare_models`);
* :mod:`.integral`: the integral (weak) regression, increments of the raw states on the
  library's trapezoid integrals over windows (:func:`integral_regression`), and the
  contribution rule on it (:func:`integral_fit`), a candidate of chapter 12's benchmark;
* :mod:`.uncertainty`: :func:`coefficient_uncertainty`, a bootstrap of an identification
  (each term's inclusion and its coefficient's spread, :class:`CoefficientUncertainty`);
* :mod:`.settings`: the estimation chapters' set-up (:data:`ESTIMATION_DEFAULTS`).

The comparison with the paper's Tables 1 and 2 lives in :mod:`pvdse_helpers.claimdata.tables`.

Examples
--------
>>> threshold_relative([[-133.58, 377.0, 2.31, -38.17]], gamma=8).tolist()
[[-133.58, 377.0, 0.0, 0.0]]
"""
from ..features import FeatureModel, FeatureSet
from .algorithm1 import Algorithm1, threshold_relative
from .selection import ContributionSelection, SupportWarning, UnsupportedModelWarning
from .compare import compare_models, compare_summary
from .fit import FitSettings, IdentifiedModel, check_degenerate_data, condition_number, identify
from .runs import conditioning_table, gamma_sweep, identify_system
from .libraries import (LIBRARIES, RATIONAL_TERMS, Library, LibrarySpec, build_library,
                        constant_columns)
from .uncertainty import CoefficientUncertainty, coefficient_uncertainty
from .integral import integral_fit, integral_regression
from .settings import (ESTIMATION_DEFAULTS, ESTIMATION_EXCITATION, IdentificationSettings,
                       estimation_settings, settings_table)

__all__ = [
    "LIBRARIES", "LibrarySpec", "Library", "Algorithm1", "ContributionSelection", "SupportWarning", "UnsupportedModelWarning",
    "IdentifiedModel", "FitSettings", "build_library", "identify", "check_degenerate_data", "threshold_relative",
    "constant_columns",
    "compare_models", "compare_summary", "gamma_sweep", "condition_number",
    "conditioning_table", "RATIONAL_TERMS",
    "IdentificationSettings", "ESTIMATION_DEFAULTS", "ESTIMATION_EXCITATION", "estimation_settings",
    "settings_table", "identify_system", "FeatureModel", "FeatureSet",
    "CoefficientUncertainty", "coefficient_uncertainty", "integral_regression", "integral_fit",
]
