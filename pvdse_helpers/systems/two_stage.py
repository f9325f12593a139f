"""Two-stage PV system: PV array, boost converter, DC link, VSC, LCL filter, grid.

States ``x = [I1d, I1q, Iod, Ioq, Vod, Voq, Vdc, Ipv]``: the single-stage states plus
the boost inductor current ``Ipv``. Vdc is kept as x7 in both systems so that the
paper's measurement ``y = [x5, x6, x7] = [Vod, Voq, Vdc]`` means the same in both; the
paper lists the Ipv equation (10) before the Vdc equation (11) (the numbers of its LaTeX source's
equations, as it compiles).
Inputs ``u = [Vcd, Vcq, Vgd, Vgq, w0, Vpv, d]``, ``d`` the boost duty cycle:

    ac side: as the single-stage system
    dVdc = (1 - d) Ipv/Cdc - 3/(2 Cdc) (Vod Iod + Voq Ioq)/Vdc        (11)-(13)
    dIpv = Vpv/Lb - (1 - d) Vdc/Lb                                     (10)
"""
from __future__ import annotations

import numpy as np

from ..features import FeatureModel
from . import single_stage
from .parameters import PVParams

STATES = single_stage.STATES + ("Ipv",)
INPUTS = ("Vcd", "Vcq", "Vgd", "Vgq", "w0", "Vpv", "d")
MEASURED = ("Vod", "Voq", "Vdc")
UNITS = {**single_stage.UNITS, "Ipv": "A", "Vpv": "V", "d": "1"}
CORRECTIONS = single_stage.CORRECTIONS[:2] + (
    ("Idc formula (13)", "Voq*Voq", "Voq*Ioq, as the power balance (12) above it says"),
)


def rhs(x, u, p: PVParams = PVParams()) -> np.ndarray:
    """``f(x, u)`` of the plant, vectorised over leading axes."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    ac = single_stage.rhs(x[..., :7], np.concatenate(
        [u[..., :5], np.zeros(u.shape[:-1] + (1,))], axis=-1), p)[..., :6]
    Iod, Ioq, Vod, Voq, Vdc, Ipv = (x[..., i] for i in (2, 3, 4, 5, 6, 7))
    Vpv, d = u[..., 5], u[..., 6]
    dVdc = (1 - d) * Ipv / p.Cdc - 1.5 * (Vod * Iod + Voq * Ioq) / (p.Cdc * Vdc)
    dIpv = (Vpv - (1 - d) * Vdc) / p.Lb
    dc = np.stack(np.broadcast_arrays(dVdc, dIpv), axis=-1)
    return np.concatenate([np.broadcast_to(ac, dc.shape[:-1] + (6,)), dc], axis=-1)


def true_model(p: PVParams = PVParams()) -> FeatureModel:
    """The plant as a :class:`FeatureModel` (w0 folded into the coefficients)."""
    terms = single_stage.ac_terms(p)
    terms["Vdc"] = {"Ipv": 1 / p.Cdc, "Ipv*d": -1 / p.Cdc,
                    "Iod*Vod/Vdc": -1.5 / p.Cdc, "Ioq*Voq/Vdc": -1.5 / p.Cdc}
    terms["Ipv"] = {"Vpv": 1 / p.Lb, "Vdc": -1 / p.Lb, "Vdc*d": 1 / p.Lb}
    return FeatureModel.from_terms(STATES, INPUTS, terms)


def jacobian(x, u, p: PVParams = PVParams()):
    """Analytic Jacobians ``(df/dx, df/du)`` of :func:`rhs` at one point.

    Returns
    -------
    A : ndarray, shape (8, 8)
    B : ndarray, shape (8, 7)
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    A7, B6 = single_stage.jacobian(x[:7], np.concatenate([u[:5], [0.0]]), p)
    Vdc, Ipv = x[6], x[7]
    Vpv, d = u[5], u[6]
    A = np.zeros((8, 8))
    A[:7, :7] = A7
    A[6, 7] = (1 - d) / p.Cdc
    A[7, 6] = -(1 - d) / p.Lb
    B = np.zeros((8, 7))
    B[:7, :5] = B6[:, :5]
    B[6, 6] = -Ipv / p.Cdc
    B[7, 5] = 1 / p.Lb
    B[7, 6] = Vdc / p.Lb
    return A, B
