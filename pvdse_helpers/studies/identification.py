"""Chapter 02, identification (the paper's Section III, Algorithm 1, Tables 1 and 2): the
identification record and the fits with the paper's full library.

The functions take the chapter's configuration ``cfg`` (``configure("02_identification",
...)`` of :mod:`pvdse_helpers.config`), validated once there and read here unchanged,
and the plant ``params`` (:class:`~pvdse_helpers.systems.PVParams`). The comparison with
the paper's tables is :mod:`pvdse_helpers.paper.tables` (studies never read the ledger).
"""
from __future__ import annotations

import warnings

import numpy as np

from ..identify import identify
from ..simulate import Excitation, identification_run
from ..systems import get_system


def excitation(cfg) -> Excitation:
    """The chapter's excitation of the single-stage record (seed ``cfg.seed``)."""
    return Excitation(vc_dither=cfg.vc_dither, grid=cfg.grid_perturbation,
                      pv_current=cfg.pv_current, pv_steps=cfg.pv_steps, seed=cfg.seed)


def identification_record(cfg, params):
    """The excited single-stage record and its sensor noise.

    Returns
    -------
    res : pvdse_helpers.simulate.SimResult
        The noise-free record over ``cfg.ident_window`` after ``cfg.settle``.
    unit_noise : ndarray
        A standard normal draw of the states' shape (seed ``cfg.noise_seed``); a noise
        level ``s`` adds ``s * unit_noise``.
    x_noisy : ndarray
        ``res.x + cfg.ident_noise_std * unit_noise`` [A, V].
    """
    res = identification_run("single_stage", params=params, window=cfg.ident_window,
                             settle=cfg.settle, dt=cfg.dt, excitation=excitation(cfg),
                             seed=cfg.seed)
    unit_noise = np.random.default_rng(cfg.noise_seed).standard_normal(res.x.shape)
    return res, unit_noise, res.x + cfg.ident_noise_std * unit_noise


def fit_paper_library(cfg, x, u, gamma, method, conditioned, derivative="savgol", xdot=None):
    """:func:`pvdse_helpers.identify.identify` with the paper's full library and the
    chapter's Savitzky-Golay settings (warnings, e.g. that ``w0`` never varies, silenced)."""
    S = get_system("single_stage")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return identify(x, u, cfg.dt, S.states, S.inputs, library="paper", gamma=gamma,
                        method=method, conditioned=conditioned, compute_cond=False,
                        derivative=derivative, xdot=xdot, savgol_window=cfg.savgol_window,
                        savgol_order=cfg.savgol_order)


def full_library_fits(cfg, res, x_noisy, gammas) -> dict:
    """The paper's full library, raw and conditioned, single pass and STLS, at each gamma,
    on exact derivatives of noise-free data, on smoothed noise-free data and on the noisy
    data: ``{(data, conditioned, method, gamma): IdentifiedModel}`` (in that nesting order).
    :func:`pvdse_helpers.paper.tables.agreement_table` compares them with the tables."""
    data = {"exact derivatives, no noise": (res.x, "exact", res.xdot),
            "Savitzky-Golay, no noise": (res.x, "savgol", None),
            f"Savitzky-Golay, noise std {cfg.ident_noise_std:g}": (x_noisy, "savgol", None)}
    fits = {}
    for name, (x, derivative, xdot) in data.items():
        for cond in (False, True):
            for m in ("single", "stls"):
                for g in gammas:
                    fits[name, cond, m, g] = fit_paper_library(cfg, x, res.u, g, m, cond,
                                                               derivative, xdot)
    return fits
