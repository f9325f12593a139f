"""The seven-unit PV microgrid of the paper's Section V-E: network, scenario, local DSE.

One concern per module:

- :mod:`.feeder`: the feeder as data (``data/microgrid_feeder.yaml``): :class:`Bus`,
  :class:`UnitSpec`, :class:`Feeder`, :func:`load_feeder`;
- :mod:`.network`: the network algebra, terminal and bus voltages as linear maps
  (:class:`Network`);
- :mod:`.dynamics`: the compiled coupled integrator, the scenario's :class:`Events`,
  the excitation of units and source (:class:`FeederExcitation`), :class:`Microgrid`
  and its simulation;
- :mod:`.result`: what a simulation returns (:class:`MicrogridRun`, :class:`UnitRun`);
- :mod:`.estimation`: every unit's own identification and filter
  (:class:`LocalIdentification`, :func:`identify_units`, :class:`LocalFilter`,
  :func:`estimate_units`);
- :mod:`.diagnostics`: error tables, NEES consistency, the settling time;
- :mod:`.figures`: the chapter's figures.

Every public name is re-exported here, so ``from pvdse_helpers import microgrid as mg``
and ``mg.Microgrid``, ``mg.load_feeder``, ... work as before.

Examples
--------
>>> feeder = load_feeder()
>>> [u.name for u in feeder.units][:3], len(feeder.buses)
(['PV1', 'PV2', 'PV3'], 5)
"""
from .diagnostics import (CURRENTS, error_table, nees_summary, sag_seen, settling_time,
                          support_vs_noise)
from .dynamics import (MG_CACHE, NO_EVENTS, NU, NZ, Events, FeederExcitation, Microgrid,
                       only)
from .estimation import (MEASURED, SHARED_SETTINGS, LocalFilter, LocalIdentification,
                         LocalModels, estimate_units, euler_residual_cov, identify_units,
                         identify_window)
from .feeder import FEEDER_FILE, KINDS, Bus, Feeder, UnitSpec, load_feeder, per_unit_params
from .figures import plot_bus_voltages, plot_estimates, plot_feeder, plot_nees, window_title
from .network import Network
from .result import MicrogridRun, UnitRun

__all__ = [
    # feeder
    "FEEDER_FILE", "KINDS", "Bus", "UnitSpec", "Feeder", "load_feeder", "per_unit_params",
    # network
    "Network",
    # dynamics
    "NZ", "NU", "MG_CACHE", "Events", "NO_EVENTS", "only", "FeederExcitation", "Microgrid",
    # result
    "MicrogridRun", "UnitRun",
    # estimation
    "MEASURED", "SHARED_SETTINGS", "LocalIdentification", "LocalModels", "euler_residual_cov",
    "identify_window", "identify_units", "LocalFilter", "estimate_units",
    # diagnostics
    "CURRENTS", "error_table", "settling_time", "nees_summary", "sag_seen", "support_vs_noise",
    # figures
    "plot_feeder", "plot_estimates", "plot_bus_voltages", "plot_nees", "window_title",
]
