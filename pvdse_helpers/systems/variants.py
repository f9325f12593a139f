"""Plants the book's chapters do not show: other filters, DC links, boosts, operating
points and a 50 Hz grid, each with its controllers retuned.

An identification rule that is right only for the paper's plant has been tuned to it.
The parameter sets here differ from :class:`~pvdse_helpers.systems.parameters.PVParams`
in the ratios that decide whether a threshold keeps a term: the spread of one equation's
coefficients (``1/Cf`` against ``w0``, ``R/L`` against ``1/L``), the DC-link time
constant, the boost inductance, the grid frequency and the operating point.

Every controller gain is rescaled from the nominal design of :mod:`.control` by the
rule that gain came from:

* current PI: internal-model tuning ``kp = L wc``, ``ki = R wc`` (``wc`` = 2 pi 100 Hz),
  with the plant's own ``Lc``, ``Rc``, ``w0`` as ``L_hat``, ``R_hat``, ``w0_hat``;
* reactive-current loop: the plant's ``Cf`` as ``Cf_hat`` (same integral gain);
* DC-voltage PI: the loop gain ``3 Vgd / (2 Cdc Vdc)`` of ``I1d`` on ``Vdc`` is kept
  equal to the nominal one, so ``kp``, ``ki`` scale with ``Cdc Vdc / Vgd``;
* boost current PI: the duty cycle acts on ``Ipv`` with gain ``Vdc / Lb``, so ``kp``,
  ``ki`` scale with ``Lb / Vdc``.

:func:`check_variant` computes the steady state and the closed-loop eigenvalues with
:func:`~pvdse_helpers.systems.control.steady_state` and
:func:`~pvdse_helpers.systems.control.closed_loop_eigenvalues`.

Examples
--------
>>> sorted(VARIANTS)[:2]
['single_50hz', 'single_high_power']
>>> VARIANTS["single_50hz"].params.w0
314.159...
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from ..validation import check
from . import get_system
from .control import (BoostCurrentPI, Controller, CurrentPI, DCVoltagePI, OperatingPoint,
                      ReactiveCurrentPI, closed_loop_eigenvalues, steady_state)
from .parameters import PVParams

_NOMINAL_P = PVParams()
_NOMINAL_CTRL = Controller()
_WC = 2 * np.pi * 100.0          # current-loop bandwidth of control.CurrentPI [rad/s]


def retuned_controller(system, params: PVParams, op: OperatingPoint) -> Controller:
    """The nominal controller of :mod:`.control` rescaled to another plant and operating point.

    Parameters
    ----------
    system : {"single_stage", "two_stage"}
    params : PVParams
    op : OperatingPoint

    Returns
    -------
    Controller
    """
    nom_op = OperatingPoint.default(system)
    dc = _NOMINAL_CTRL.dc_voltage
    k_dc = (params.Cdc * op.Vdc_ref / op.Vgd) / (_NOMINAL_P.Cdc * nom_op.Vdc_ref / nom_op.Vgd)
    b = _NOMINAL_CTRL.boost
    k_b = (params.Lb / op.Vdc_ref) / (_NOMINAL_P.Lb / nom_op.Vdc_ref)
    src = "retuned to this plant (pvdse_helpers/systems/variants.py)"
    return Controller(
        dc_voltage=DCVoltagePI(kp=dc.kp * k_dc, ki=dc.ki * k_dc, source=src),
        current=CurrentPI(kp=params.Lc * _WC, ki=params.Rc * _WC, L_hat=params.Lc,
                          w0_hat=params.w0, source=src),
        reactive=ReactiveCurrentPI(kp=_NOMINAL_CTRL.reactive.kp, ki=_NOMINAL_CTRL.reactive.ki,
                                   Cf_hat=params.Cf, source=src),
        boost=BoostCurrentPI(kp=b.kp * k_b, ki=b.ki * k_b, source=src))


@dataclass(frozen=True)
class Variant:
    """One plant with its operating point and retuned controllers.

    Attributes
    ----------
    name : str
    system : {"single_stage", "two_stage"}
    params : PVParams
    operating_point : OperatingPoint
    why : str
        What this set changes against the paper's plant, and which ratio that moves.
    """

    name: str
    system: str
    params: PVParams
    operating_point: OperatingPoint
    why: str

    @property
    def controller(self) -> Controller:
        return retuned_controller(self.system, self.params, self.operating_point)

    def true_model(self):
        """The exact Xi of this plant (:func:`pvdse_helpers.systems.get_system`)."""
        return get_system(self.system).true_model(self.params)


def _v(name, system, why, op=None, **p):
    op = OperatingPoint.default(system) if op is None else op
    return Variant(name, system, PVParams(**p), op, why)


_W50 = 2 * np.pi * 50.0

#: The parameter sets (SI units), four single-stage and two two-stage. Values chosen
#: here: each one moves a ratio that decides a threshold (stated in ``why``).
VARIANTS = {v.name: v for v in (
    _v("single_stiff_ac", "single_stage",
       "Cf 120 uF, Lg 12 mH: 1/Cf = 8333 is 22 times w0 in the capacitor rows",
       Rc=2.0, Lc=15e-3, Rg=1.2, Lg=12e-3, Cf=120e-6, Cdc=6e-3),
    _v("single_50hz", "single_stage",
       "50 Hz grid (w0 = 314.16), R 1.5 ohm, L 20 mH, Cf 200 uF, Cdc 8 mF",
       Rc=1.5, Lc=20e-3, Rg=1.5, Lg=20e-3, Cf=200e-6, Cdc=8e-3, w0=_W50),
    _v("single_low_loss", "single_stage",
       "R 0.6 ohm (R/L = 17, far below w0 and 1/L), Cdc 12 mF, Vdc 1200 V, 15 A",
       op=OperatingPoint(Vgd=800.0, Vdc_ref=1200.0, Ipv=15.0),
       Rc=0.6, Lc=35e-3, Rg=0.6, Lg=35e-3, Cf=300e-6, Cdc=12e-3),
    _v("single_high_power", "single_stage",
       "60 kW (40 A at 1500 V) on a 690 V grid, L 10 mH, Cf 80 uF, Cdc 3 mF",
       op=OperatingPoint(Vgd=690.0, Vdc_ref=1500.0, Ipv=40.0),
       Rc=1.0, Lc=10e-3, Rg=1.0, Lg=10e-3, Cf=80e-6, Cdc=3e-3),
    _v("two_small_boost", "two_stage",
       "Lb 2 mH, Cdc 3 mF, Vpv 600 V, 30 A (18 kW)",
       op=OperatingPoint(Vgd=800.0, Vdc_ref=1500.0, Ipv=30.0, Vpv=600.0),
       Rc=2.5, Lc=20e-3, Rg=2.5, Lg=20e-3, Cf=150e-6, Cdc=3e-3, Lb=2e-3),
    _v("two_50hz", "two_stage",
       "50 Hz grid, Lb 10 mH, L 15 mH, Cf 100 uF, Vpv 850 V, Vdc 1400 V",
       op=OperatingPoint(Vgd=800.0, Vdc_ref=1400.0, Ipv=35.0, Vpv=850.0),
       Rc=1.0, Lc=15e-3, Rg=1.0, Lg=15e-3, Cf=100e-6, Cdc=5e-3, Lb=10e-3, w0=_W50),
)}


@dataclass(frozen=True)
class VariantCheck:
    """The steady state and closed-loop eigenvalues of a variant.

    Attributes
    ----------
    name : str
    residual : float
        max |dz/dt| at the steady state.
    max_real : float
        Largest real part of the closed-loop eigenvalues [1/s] (negative: stable).
    min_damping : float
        Smallest ``-Re/|lambda|`` over the eigenvalues.
    power_error : float
        Largest relative mismatch at the steady state of the two power balances of the
        model: PV power = the DC link's ``1.5 (Vod Iod + Voq Ioq)`` (its power term), and
        that = the grid's ``1.5 (Vgd Iod + Vgq Ioq)`` plus the loss ``1.5 Rg |Io|^2``.
    """

    name: str
    residual: float
    max_real: float
    min_damping: float
    power_error: float


def check_variant(v: Variant | str, grid_factor=1.0) -> VariantCheck:
    """Steady state, power balance and closed-loop eigenvalues of one variant.

    Parameters
    ----------
    v : Variant or str
        A variant or a name of :data:`VARIANTS`.
    grid_factor : float
        The grid voltage as a fraction of the operating point's (0.8: a 20 % sag).
    """
    if isinstance(v, str):
        check("variant", v, choices=tuple(VARIANTS))
        v = VARIANTS[v]
    grid_factor = check("grid_factor", grid_factor, low=0.5, high=1.2)
    op = v.operating_point
    op = replace(op, Vgd=grid_factor * op.Vgd, Vgq=grid_factor * op.Vgq)
    ctrl = v.controller
    ss = steady_state(v.system, v.params, op, ctrl)
    ev = closed_loop_eigenvalues(v.system, v.params, op, ctrl, ss=ss)
    x, p = ss.as_dict(), v.params
    p_pv = op.power(v.system)
    p_pcc = 1.5 * (x["Vod"] * x["Iod"] + x["Voq"] * x["Ioq"])
    p_grid = 1.5 * (x["Vgd"] * x["Iod"] + x["Vgq"] * x["Ioq"])
    loss = 1.5 * p.Rg * (x["Iod"] ** 2 + x["Ioq"] ** 2)
    err = max(abs(p_pv - p_pcc), abs(p_pcc - p_grid - loss)) / p_pv
    return VariantCheck(v.name, ss.residual, float(ev.real.max()),
                        float(np.min(-ev.real / np.abs(ev))), float(err))


def variants_table(grid_factors=(1.0, 0.8)):
    """One row per variant and grid voltage: what it changes and its stability figures.

    Returns
    -------
    pandas.DataFrame
    """
    rows = []
    for v in VARIANTS.values():
        for f in grid_factors:
            c = check_variant(v, f)
            rows.append(dict(variant=v.name, system=v.system, grid_factor=f,
                             max_real=c.max_real, min_damping=c.min_damping,
                             power_error=c.power_error, residual=c.residual, why=v.why))
    return pd.DataFrame(rows)


__all__ = ["Variant", "VARIANTS", "VariantCheck", "check_variant", "retuned_controller",
           "variants_table"]
