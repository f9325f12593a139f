"""Single-stage PV system: PV array, three-phase VSC, LCL filter, grid (paper, Section II-A).

States ``x = [I1d, I1q, Iod, Ioq, Vod, Voq, Vdc]`` (the paper's x1..x7), inputs
``u = [Vcd, Vcq, Vgd, Vgq, w0, Ipv]`` (u1..u6). The equations are the paper's
(3)-(4) with its typos corrected (see ``CORRECTIONS``):

    dI1d = -Rc/Lc I1d + w0 I1q - Vod/Lc + Vcd/Lc
    dI1q = -w0 I1d - Rc/Lc I1q - Voq/Lc + Vcq/Lc
    dIod = -Rg/Lg Iod + w0 Ioq + Vod/Lg - Vgd/Lg
    dIoq = -w0 Iod - Rg/Lg Ioq + Voq/Lg - Vgq/Lg
    dVod = (I1d - Iod)/Cf + w0 Voq
    dVoq = (I1q - Ioq)/Cf - w0 Vod
    dVdc = -3/(2 Cdc) (Vod Iod + Voq Ioq)/Vdc + Ipv/Cdc
"""
from __future__ import annotations

import numpy as np

from ..features import FeatureModel
from .parameters import PVParams

STATES = ("I1d", "I1q", "Iod", "Ioq", "Vod", "Voq", "Vdc")
INPUTS = ("Vcd", "Vcq", "Vgd", "Vgq", "w0", "Ipv")
MEASURED = ("Vod", "Voq", "Vdc")
UNITS = {"I1d": "A", "I1q": "A", "Iod": "A", "Ioq": "A", "Vod": "V", "Voq": "V", "Vdc": "V",
         "Vcd": "V", "Vcq": "V", "Vgd": "V", "Vgq": "V", "w0": "rad/s", "Ipv": "A"}

CORRECTIONS = (
    ("A matrix, row 6 (dVoq), column 5", "+w0 (printed)", "-w0: the dq transform of the "
     "capacitor gives dVoq = (I1q - Ioq)/Cf - w0 Vod, as Table 1 (x5 -> dx6 = -377) shows"),
    ("B matrix", "5 columns for 6 inputs", "6 columns; u5 = w0 enters through the "
     "A matrix (w0 times states), and Ipv (u6) only the DC link"),
    ("DC-link equation (4)", "Vgd*Iod/Vdc", "Vod*Iod/Vdc, as Table 1 (x3*x5/x7 = Iod*Vod/Vdc): "
     "the d-axis part of the grid-side power at the PCC. The book adds the q-axis part "
     "Voq*Ioq/Vdc, which neither (4) nor Table 1 has, so that the DC link carries the whole "
     "grid-side power as the power balance (12) of the two-stage system does"),
    ("Idc formula (13)", "Voq*Voq", "Voq*Ioq, as the power balance (12) above it says"),
)


def rhs(x, u, p: PVParams = PVParams()) -> np.ndarray:
    """``f(x, u)`` of the plant, vectorised over leading axes (w0 taken from ``u``)."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    I1d, I1q, Iod, Ioq, Vod, Voq, Vdc = np.moveaxis(x, -1, 0)
    Vcd, Vcq, Vgd, Vgq, w0, Ipv = np.moveaxis(u, -1, 0)
    out = np.stack(np.broadcast_arrays(
        (-p.Rc * I1d - Vod + Vcd) / p.Lc + w0 * I1q,
        (-p.Rc * I1q - Voq + Vcq) / p.Lc - w0 * I1d,
        (-p.Rg * Iod + Vod - Vgd) / p.Lg + w0 * Ioq,
        (-p.Rg * Ioq + Voq - Vgq) / p.Lg - w0 * Iod,
        (I1d - Iod) / p.Cf + w0 * Voq,
        (I1q - Ioq) / p.Cf - w0 * Vod,
        -1.5 * (Vod * Iod + Voq * Ioq) / (p.Cdc * Vdc) + Ipv / p.Cdc,
    ), axis=-1)
    return out


def ac_terms(p: PVParams) -> dict:
    """Exact terms of the six ac-side equations, w0 folded into the coefficients."""
    return {
        "I1d": {"I1d": -p.Rc / p.Lc, "I1q": p.w0, "Vod": -1 / p.Lc, "Vcd": 1 / p.Lc},
        "I1q": {"I1d": -p.w0, "I1q": -p.Rc / p.Lc, "Voq": -1 / p.Lc, "Vcq": 1 / p.Lc},
        "Iod": {"Iod": -p.Rg / p.Lg, "Ioq": p.w0, "Vod": 1 / p.Lg, "Vgd": -1 / p.Lg},
        "Ioq": {"Iod": -p.w0, "Ioq": -p.Rg / p.Lg, "Voq": 1 / p.Lg, "Vgq": -1 / p.Lg},
        "Vod": {"I1d": 1 / p.Cf, "Iod": -1 / p.Cf, "Voq": p.w0},
        "Voq": {"I1q": 1 / p.Cf, "Ioq": -1 / p.Cf, "Vod": -p.w0},
    }


def true_model(p: PVParams = PVParams()) -> FeatureModel:
    """The plant as a :class:`FeatureModel`: the exact Xi the identification should find.

    w0 is folded into the coefficients (377 on I1q in dI1d, as in Table 1), which is
    exact while the w0 input equals ``p.w0``.
    """
    terms = ac_terms(p)
    terms["Vdc"] = {"Iod*Vod/Vdc": -1.5 / p.Cdc, "Ioq*Voq/Vdc": -1.5 / p.Cdc, "Ipv": 1 / p.Cdc}
    return FeatureModel.from_terms(STATES, INPUTS, terms)


def linear_ac(p: PVParams = PVParams()):
    """The ac subsystem as ``dx_A = A x_A + B u`` with the corrected A and B (6 x 6)."""
    m = FeatureModel.from_terms(STATES[:6], INPUTS, ac_terms(p))
    A = np.zeros((6, 6))
    B = np.zeros((6, len(INPUTS)))
    for i, name in enumerate(m.features.names):
        if name in STATES[:6]:
            A[:, STATES.index(name)] = m.xi[i]
        else:
            B[:, INPUTS.index(name)] = m.xi[i]
    return A, B


def jacobian(x, u, p: PVParams = PVParams()):
    """Analytic Jacobians ``(df/dx, df/du)`` of :func:`rhs` at one point.

    Returns
    -------
    A : ndarray, shape (7, 7)
        ``df/dx`` [1/s and the units of the ratios].
    B : ndarray, shape (7, 6)
        ``df/du``.
    """
    I1d, I1q, Iod, Ioq, Vod, Voq, Vdc = np.asarray(x, dtype=float)
    Vcd, Vcq, Vgd, Vgq, w0, Ipv = np.asarray(u, dtype=float)
    A = np.zeros((7, 7))
    A[0, [0, 1, 4]] = -p.Rc / p.Lc, w0, -1 / p.Lc
    A[1, [0, 1, 5]] = -w0, -p.Rc / p.Lc, -1 / p.Lc
    A[2, [2, 3, 4]] = -p.Rg / p.Lg, w0, 1 / p.Lg
    A[3, [2, 3, 5]] = -w0, -p.Rg / p.Lg, 1 / p.Lg
    A[4, [0, 2, 5]] = 1 / p.Cf, -1 / p.Cf, w0
    A[5, [1, 3, 4]] = 1 / p.Cf, -1 / p.Cf, -w0
    k = -1.5 / (p.Cdc * Vdc)
    A[6, [2, 3, 4, 5]] = k * Vod, k * Voq, k * Iod, k * Ioq
    A[6, 6] = 1.5 * (Vod * Iod + Voq * Ioq) / (p.Cdc * Vdc ** 2)
    B = np.zeros((7, 6))
    B[0, 0] = B[1, 1] = 1 / p.Lc
    B[2, 2] = B[3, 3] = -1 / p.Lg
    B[:6, 4] = I1q, -I1d, Ioq, -Iod, Voq, -Vod
    B[6, 5] = 1 / p.Cdc
    return A, B
