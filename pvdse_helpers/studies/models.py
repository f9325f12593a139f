"""Chapter 01, the models (the paper's Section II): the checks of the corrected plants,
the ac steady state under a frozen reactive current, the eigenvalue tables, the step
responses and their end states, and the identification with and without the q-axis
DC-link term that the book's plant adds to the paper's eq. (4).

The functions return plain results; the claim rules that read them are in
:mod:`pvdse_helpers.paper.models`.
"""
from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pandas as pd

from .. import identify as idf
from ..config import configure
from ..knobs.catalogue import GAMMA, N_SEEDS
from ..simulate import Event, Scenario, simulate
from ..systems import PVParams, control as C, get_system, single_stage
from ..validation import check, check_list
from . import identification as ch02


def model_checks(params: PVParams = PVParams()) -> dict:
    """The coefficients of the corrected plants that the ``model.*`` claims read.

    Returns
    -------
    dict
        ``A``, ``B`` (the single-stage ac matrices), ``w0``, ``Cdc``,
        ``dVod_Voq`` and ``dVoq_Vod`` (the capacitor coupling of the exact Xi),
        ``dc_d`` and ``dc_q`` (single-stage dVdc/dt coefficients of ``Iod*Vod/Vdc`` and
        ``Ioq*Voq/Vdc``), ``two_q`` and ``two_VoqVoq`` (two-stage dVdc/dt coefficients of
        ``Ioq*Voq/Vdc`` and of the printed ``Voq^2/Vdc``), ``balance`` (relative mismatch
        of ``Vdc Idc = Vpv Ipv`` at the two-stage operating point) and ``q_share`` (the
        q-axis part of the grid-side power at the single-stage operating point, relative
        to the d-axis part).
    """
    A, B = single_stage.linear_ac(params)
    tm = get_system("single_stage").true_model(params)
    tm2 = get_system("two_stage").true_model(params)
    s1 = C.steady_state("single_stage", params).as_dict()
    s2 = C.steady_state("two_stage", params).as_dict()
    idc = 1.5 * (s2["Vod"] * s2["Iod"] + s2["Voq"] * s2["Ioq"]) / s2["Vdc"]
    balance = abs(s2["Vdc"] * idc - s2["Vpv"] * s2["Ipv"]) / (s2["Vpv"] * s2["Ipv"])
    return dict(A=A, B=B, w0=params.w0, Cdc=params.Cdc,
                dVod_Voq=tm.coefficient("Voq", "Vod"), dVoq_Vod=tm.coefficient("Vod", "Voq"),
                dc_d=tm.coefficient("Iod*Vod/Vdc", "Vdc"), dc_q=tm.coefficient("Ioq*Voq/Vdc", "Vdc"),
                two_q=tm2.coefficient("Ioq*Voq/Vdc", "Vdc"), two_VoqVoq=tm2.coefficient("Voq^2/Vdc", "Vdc"),
                balance=float(balance),
                q_share=float(abs(s1["Voq"] * s1["Ioq"]) / abs(s1["Vod"] * s1["Iod"])))


def pcc_power(I1d, I1q, Vgd, params: PVParams = PVParams()) -> float:
    """Active power delivered at the PCC [W] in the ac steady state (rows ``Iod..Voq`` of
    ``A x + B u = 0``) with the converter currents ``I1d``, ``I1q`` given."""
    A, B = single_stage.linear_ac(params)
    u = np.array([0.0, 0.0, Vgd, 0.0, params.w0, 0.0])
    rhs = -(A[2:, :2] @ np.array([I1d, I1q]) + B[2:] @ u)
    Iod, Ioq, Vod, Voq = np.linalg.solve(A[2:, 2:], rhs)
    return float(1.5 * (Vod * Iod + Voq * Ioq))


def least_pcc_power(I1q, grid_voltages, params: PVParams = PVParams(), span=60.0, n=241):
    """The least PCC power [W] over ``I1d`` in ``[-span, span]`` A (``n`` points) with
    ``I1q`` frozen, for each grid voltage: ``{Vgd: power}``."""
    grid = np.linspace(-span, span, int(check("n", n, low=2, integer=True)))
    return {float(vg): min(pcc_power(i, I1q, vg, params) for i in grid)
            for vg in check_list("grid_voltages", grid_voltages, low=0, low_open=True)}


def eigen_table(ev):
    """One row per eigenvalue, the least stable first: real part [1/s], imaginary part
    [rad/s], frequency [Hz] and damping ratio [1]."""
    ev = np.asarray(ev)
    ev = ev[np.argsort(-ev.real)]
    return pd.DataFrame({"Re [1/s]": ev.real, "Im [rad/s]": ev.imag,
                         "f [Hz]": np.abs(ev.imag) / (2 * np.pi),
                         "damping [1]": -ev.real / np.abs(ev)})


def step_events(system, t_step, pv_step, sag, Rg, Rg_after):
    """The three events of the step responses, ``{label: Event}``: the PV current scaled by
    ``pv_step`` [1], the grid voltage by ``sag`` (the knob ``sag``, a fraction of the
    nominal grid voltage [1]) and ``Rg`` [ohm] changed to ``Rg_after`` [ohm] (the knob
    ``Rg_after``) at ``t_step`` [s]."""
    op = C.OperatingPoint.default(system)
    return {f"PV current ×{pv_step:g}": Event(t_step, "pv_current", value=pv_step * op.Ipv),
            f"grid voltage ×{sag:g}": Event(t_step, "grid_voltage", value=sag),
            f"Rg {Rg:g} → {Rg_after:g} Ω": Event(t_step, "param", name="Rg", value=Rg_after)}


def step_runs(system, events, t_end, dt, params: PVParams = PVParams()):
    """One noise-free closed-loop run from the operating point per event: ``{label: SimResult}``."""
    op = C.OperatingPoint.default(system)
    return {label: simulate(system, t_end=t_end, dt=dt, params=params, operating_point=op,
                            scenario=Scenario(events=[ev]), progress=False)
            for label, ev in events.items()}


def step_end_check(system, runs, params: PVParams = PVParams()):
    """For each step run: its largest ``|Vdc - Vdc_ref|`` [V] and the largest relative
    distance of its last state to the steady state of the new conditions [1]
    (``steady_state`` of the plant after the event): ``[(label, deviation, distance)]``."""
    op0 = C.OperatingPoint.default(system)
    out = []
    for label, res in runs.items():
        ev = res.scenario.events[0]
        op, p = op0, params
        if ev.kind == "pv_current":
            op = op.with_(Ipv=ev.value)
        elif ev.kind == "grid_voltage":
            op = op.with_(Vgd=ev.value * op.Vgd, Vgq=ev.value * op.Vgq)
        else:
            p = params.with_(Rg=ev.value)
        target = C.steady_state(system, p, op).x
        vdc = res.x[:, list(res.state_names).index("Vdc")]
        out.append((label, float(np.max(np.abs(vdc - op0.Vdc_ref))),
                    float(np.max(np.abs(res.x[-1] - target) / np.maximum(np.abs(target), 1.0)))))
    return out


#: the DC-link terms of the identification library: both axes (the book's plant), and
#: Table 1's d-axis term alone
Q_TERM_LIBRARIES = {"with Ioq*Voq/Vdc": None, "without Ioq*Voq/Vdc": (("Iod", "Vod", "Vdc"),)}


def q_term_study(n_seeds=5, gamma=15.0, methods=("single", "stls"), first_seed=0):
    """Chapter 02's Table 2 set-up (its default excitation, noise and smoothing, library
    ``linear+rational``, Algorithm 1 at ``gamma``) on ``n_seeds`` records, identified with
    the q-axis DC-link term ``Ioq*Voq/Vdc`` in the library and without it, for each
    Algorithm 1 variant in ``methods``. The plant keeps the term in both.

    Returns
    -------
    pandas.DataFrame
        One row per (method, library, seed): ``spurious`` and ``missing`` (entries kept
        that the plant lacks, and plant entries not kept), ``wrong`` (their sum),
        ``spurious_q`` (the spurious entries that are the ``Ioq*Voq/Vdc`` feature) and
        ``spurious_terms`` (each spurious entry as ``feature -> dstate/dt``).
    """
    n_seeds = N_SEEDS.check(n_seeds)
    gamma = GAMMA.require(gamma)
    S = get_system("single_stage")
    truth = S.true_model(PVParams())
    base = idf.LIBRARIES["linear+rational"]
    rows = []
    for seed in range(first_seed, first_seed + n_seeds):
        cfg = configure("02_identification", {"fast": False, "seed": seed, "noise_seed": seed})
        res, _, x_noisy = ch02.identification_record(cfg, PVParams())
        for method in methods:
            st = ch02.chapter_settings(cfg, gamma, method=method)
            for label, terms in Q_TERM_LIBRARIES.items():
                lib = dataclasses.replace(base, rational_terms=terms)
                with warnings.catch_warnings():      # w0 never varies: expected, as in chapter 02
                    warnings.filterwarnings("ignore", message=r"input .* never varies", category=UserWarning)
                    fit = idf.identify(x_noisy, res.u, cfg.dt, S.states, S.inputs, library=lib,
                                       selection="gamma", gamma=gamma, method=method,
                                       savgol_window=st.savgol_window, savgol_order=st.savgol_order,
                                       compute_cond=False)
                cmp = idf.compare_models(fit.model, truth)
                sp = cmp[cmp.status == "spurious"]
                rows.append(dict(method=method, library=label, seed=seed, spurious=len(sp),
                                 missing=int((cmp.status == "missing").sum()),
                                 wrong=len(sp) + int((cmp.status == "missing").sum()),
                                 spurious_q=int((sp.feature == "Ioq*Voq/Vdc").sum()),
                                 spurious_terms=", ".join(f"{f} -> d{s}/dt" for f, s in zip(sp.feature, sp.state))))
    return pd.DataFrame(rows)
