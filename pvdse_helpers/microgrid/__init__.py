"""The seven-unit PV microgrid of the paper's Section V-E: network, scenario, local DSE.

One concern per module:

- :mod:`.feeder`: the feeder as data (``data/microgrid_feeder.yaml``): :class:`Bus`,
  :class:`UnitSpec`, :class:`Feeder`, :func:`load_feeder`;
- :mod:`.network`: the network algebra, terminal and bus voltages as linear maps
  (:class:`Network`);
- :mod:`.kernels`: the compiled coupled integrator;
- :mod:`.events`: the scenario's :class:`Events` (failure, sag);
- :mod:`.excitation`: the excitation of units and source (:class:`FeederExcitation`);
- :mod:`.dynamics`: :class:`Microgrid` and its simulation;
- :mod:`.result`: what a simulation returns (:class:`MicrogridRun`, :class:`UnitRun`);
- :mod:`.estimation`: every unit's own identification and filter
  (:class:`LocalIdentification`, :func:`identify_units`, :class:`LocalFilter`,
  :func:`estimate_units`);
- :mod:`.diagnostics`: error tables, NEES consistency, the settling time.

The chapter's figures are in :mod:`pvdse_helpers.plots.ch08_microgrid`.

Every public name is re-exported here, so ``from pvdse_helpers import microgrid as mg``
and ``mg.Microgrid``, ``mg.load_feeder``, ... work as before. A name's module is imported
when the name is first used (below), so that reading the feeder does not import the
identification (pysindy), the filters and matplotlib.

Examples
--------
>>> feeder = load_feeder()
>>> [u.name for u in feeder.units][:3], len(feeder.buses)
(['PV1', 'PV2', 'PV3'], 5)
"""
import importlib

#: where each public name lives
_HOME = {
    "feeder": ("FEEDER_FILE", "Bus", "UnitSpec", "Feeder", "load_feeder",
               "per_unit_params"),
    "network": ("Network",),
    "kernels": ("NZ", "NU", "MG_CACHE"),
    "events": ("Events", "NO_EVENTS", "only"),
    "excitation": ("FeederExcitation",),
    "dynamics": ("Microgrid",),
    "result": ("MicrogridRun", "UnitRun"),
    "estimation": ("MEASURED", "SHARED_SETTINGS", "LocalIdentification", "LocalModels",
                   "euler_residual_cov", "identify_window", "identify_units", "LocalFilter",
                   "estimate_units", "estimate_units_streams"),
    "diagnostics": ("CURRENTS", "error_table", "settling_time", "nees_summary", "sag_seen",
                    "support_vs_noise", "identification_over_seeds", "stream_summary"),
}
_MODULE_OF = {name: module for module, names in _HOME.items() for name in names}
__all__ = list(_MODULE_OF)


# Lazy re-exports through the module's __getattr__ (PEP 562), written here because the
# import cost is real: the estimation modules pull in pysindy and filterpy, several times the cost of the feeder alone (tests/test_microgrid_package.py
# checks that reading the feeder imports none of them). The scientific-python
# lazy_loader package does the same but is not in environment.txt; this is its core.
def __getattr__(name):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value           # later look-ups skip this hook
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
