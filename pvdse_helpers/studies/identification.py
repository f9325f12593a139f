"""Chapter 02, identification (the paper's Section III, Algorithm 1, Tables 1 and 2): the
identification record, the chapter's identification settings, the fits of the tables and
of the contribution rule beside them, the derivative and mode comparisons, the gamma
sensitivity, the plant on which the relative threshold breaks, and the fits with the
paper's full library.

The functions take the chapter's configuration ``cfg`` (``configure("02_identification",
...)`` of :mod:`pvdse_helpers.config`), validated once there and read here unchanged,
and the plant ``params`` (:class:`~pvdse_helpers.systems.PVParams`). The comparison with
the paper's tables is :mod:`pvdse_helpers.claimdata.tables` (studies never read the ledger).
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd

from .. import identify as idf
from .. import seeding
from ..identify import IdentificationSettings, identify
from ..simulate import Excitation, identification_run
from ..systems import PVParams, get_system
from ..systems.variants import VARIANTS
from ..validation import check
from .identifiability import identifiability_study
from .identification_choices import WEAK_EXCITATION, decomposition_study


def excitation(cfg, seed=None) -> Excitation:
    """The chapter's excitation of the single-stage record (seed ``cfg.seed`` unless
    ``seed`` is given)."""
    return Excitation(vc_dither=cfg.vc_dither, grid=cfg.grid_perturbation,
                      pv_current=cfg.pv_current, pv_steps=cfg.pv_steps,
                      seed=seeding.derive(cfg.seed if seed is None else seed, "ident_excitation"))


def setup_facts(cfg, params) -> dict:
    """The set-up's values as the chapter's prose states them, by glue name: the noise
    std, library, Algorithm 1's mode and the dither in words, the noise sweep's levels
    (the chapter's own noise std added when it is not among them), and the threshold
    arithmetic of the plant ``params``: the L-C resonance [Hz], ``w0 / 8``, ``1 / (8 Cf)``,
    and the gammas at which ``w0`` falls below ``1/Cf`` and ``1/L`` below ``w0``."""
    P = params
    levels = ", ".join(f"{v:g}" for v in cfg.noise_levels)
    return {
        "ident_noise_std": f"{cfg.ident_noise_std:g}", "library": cfg.library,
        "method": "single pass (as printed)" if cfg.method == "single" else "re-fitted (STLS)",
        "vc_dither": f"{cfg.vc_dither:g}",
        "sweep_levels": levels if cfg.ident_noise_std in cfg.noise_levels
        else f"{levels} (plus the chapter's {cfg.ident_noise_std:g})",
        "f_lc": 1 / (2 * np.pi * np.sqrt(P.Lc * P.Cf)), "w0_over_8": P.w0 / 8,
        "inv_cf_over_8": 1 / (8 * P.Cf), "gamma_w0": 1 / (P.Cf * P.w0), "gamma_inv_l": P.w0 * P.Lc,
    }


def record_facts(res) -> dict:
    """The record's mean DC-link and ac output voltage [V], by glue name (``Vdc_mean``,
    ``Vod_mean``)."""
    return {f"{name}_mean": float(res.x[:, res.state_names.index(name)].mean()) for name in ("Vdc", "Vod")}


def record_moments(res):
    """Mean and standard deviation of every state and input of the record ``res``, one
    column per variable, rounded to three decimals."""
    return pd.DataFrame({"mean": np.r_[res.x.mean(0), res.u.mean(0)], "std": np.r_[res.x.std(0), res.u.std(0)]},
                        index=list(res.state_names) + list(res.input_names)).round(3).T


def chapter_settings(cfg, gamma, method=None) -> IdentificationSettings:
    """The chapter's identification settings with the paper's Algorithm 1 at ``gamma``
    (method ``cfg.method`` unless given): library ``cfg.library``, the chapter's
    Savitzky-Golay filter, noise, window and excitation."""
    exc = (("vc_dither", cfg.vc_dither), ("grid", cfg.grid_perturbation),
           ("pv_current", cfg.pv_current), ("pv_steps", cfg.pv_steps))
    return IdentificationSettings(library=cfg.library, selection="gamma", gamma=float(gamma),
                                  method=cfg.method if method is None else method,
                                  savgol_window=cfg.savgol_window, savgol_order=cfg.savgol_order,
                                  ident_noise_std=cfg.ident_noise_std, excitation=exc,
                                  ident_window=cfg.ident_window, settle=cfg.settle)


def compare_row(fit, reference, label=""):
    """Support size and :func:`pvdse_helpers.identify.compare_summary` of one fit."""
    return dict(case=label, support=int(fit.support.sum()), **idf.compare_summary(fit.model, reference))


def table_fits(cfg, res, x, gammas) -> dict:
    """The regenerated tables: Algorithm 1 (``cfg.method``) at each gamma, and the
    contribution rule (key ``"contribution"``), on the states ``x`` of the record ``res``."""
    S = get_system("single_stage")
    fits = {g: chapter_settings(cfg, g).identify(x, res.u, cfg.dt, S.states, S.inputs) for g in gammas}
    fits["contribution"] = chapter_settings(cfg, gammas[0]).contribution().identify(
        x, res.u, cfg.dt, S.states, S.inputs)
    return fits


def derivative_choices(cfg, res, reference, gamma=15.0):
    """The derivative and the inputs' treatment on noise-free data (Algorithm 1 re-fitted
    at ``gamma``): exact derivatives, Savitzky-Golay with the inputs smoothed too, with the
    inputs not smoothed, and with the inputs realigned as if held over each step."""
    S = get_system("single_stage")
    st = chapter_settings(cfg, gamma, method="stls")
    cases = [("exact derivatives", dict(derivative="exact", xdot=res.xdot)),
             ("Savitzky-Golay, inputs smoothed too", {}),
             ("Savitzky-Golay, inputs not smoothed", dict(smooth_inputs=False)),
             ("Savitzky-Golay, zoh realignment", dict(input_alignment="zoh"))]
    rows = []
    for label, opts in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            f = st.identify(res.x, res.u, cfg.dt, S.states, S.inputs,
                            derivative=opts.get("derivative", "savgol"), xdot=opts.get("xdot"),
                            smooth_inputs=opts.get("smooth_inputs", True),
                            input_alignment=opts.get("input_alignment", "none"))
        rows.append(compare_row(f, reference, label))
    return pd.DataFrame(rows).set_index("case")


def mode_noise_table(cfg, res, unit_noise, reference, gammas=(8, 15)):
    """Single pass against re-fit at each gamma and each level of ``cfg.noise_levels``
    (the same noise draw scaled). The reference at gamma 8 is the exact Xi thresholded at
    8 (Table 1 removes the ``1/L`` and capacitor ``w0`` terms); elsewhere the exact Xi."""
    S = get_system("single_stage")
    rows = []
    for sd in cfg.noise_levels:
        for m in ("single", "stls"):
            for g in gammas:
                f = chapter_settings(cfg, g, method=m).identify(res.x + sd * unit_noise, res.u, cfg.dt,
                                                                S.states, S.inputs)
                ref = (idf.FeatureModel(reference.features, idf.threshold_relative(reference.xi.T, g).T)
                       if g == 8 else reference)
                rows.append(dict(ident_noise_std=sd, method=m, gamma=g, **compare_row(f, ref)))
    return pd.DataFrame(rows).drop(columns="case")


def gamma_sensitivity(cfg, res, x_noisy, reference):
    """:func:`pvdse_helpers.identify.gamma_sweep` over ``cfg.gammas`` on the noise-free and
    the noisy states, one table with a ``data`` column."""
    S = get_system("single_stage")
    sweeps = []
    for data, xs in (("no noise", res.x), (f"noise std {cfg.ident_noise_std:g}", x_noisy)):
        tab, _ = idf.gamma_sweep(xs, res.u, cfg.dt, S.states, S.inputs, cfg.gammas,
                                 chapter_settings(cfg, cfg.gammas[0]), reference=reference)
        sweeps.append(tab.assign(data=data))
    return pd.concat(sweeps, ignore_index=True)


#: The parameter set of "Where the relative threshold breaks": 1/Cf above 15 w0.
BREAK_PARAMS = dict(Rc=2.0, Rg=2.0, Lc=15e-3, Lg=15e-3, Cf=150e-6, Cdc=4e-3)


def library_facts(cond_table) -> dict:
    """The library sizes the prose states, by glue name: the paper's full library's
    features (``n_paper_features``, from :func:`pvdse_helpers.identify.conditioning_table`'s
    ``cond_table``), the single-stage plant's varying variables (every state and input
    but ``w0``, ``n_varying``) and their monomials up to degree 3 (``n_monomials``)."""
    S = get_system("single_stage")
    n_varying = len(S.states) + len(S.inputs) - 1
    return {"n_paper_features": int(cond_table.set_index("library").loc["paper", "features"]),
            "n_monomials": math.comb(n_varying + 3, 3) - 1, "n_varying": n_varying}


def threshold_break_study(cfg, unit_noise, gammas=(8, 15, 20, 30)):
    """Algorithm 1 on the plant of :data:`BREAK_PARAMS` (same excitation and noise draw),
    on exact derivatives of noise-free data and on the noisy smoothed data, at each gamma,
    and the contribution rule beside it (``gamma`` NaN).

    Returns
    -------
    table : pandas.DataFrame
        data, gamma, rule, support and comparison counts, and the four coefficients
        the threshold decides.
    params : PVParams
    """
    S = get_system("single_stage")
    P2 = PVParams(**BREAK_PARAMS)
    truth = S.true_model(P2)
    res2 = identification_run("single_stage", params=P2, window=cfg.ident_window, settle=cfg.settle,
                              dt=cfg.dt, excitation=excitation(cfg), seed=cfg.seed)
    x2 = res2.x + cfg.ident_noise_std * unit_noise[: len(res2.x)]
    data = (("exact derivatives, no noise", res2.x, "exact", res2.xdot),
            (f"Savitzky-Golay, noise std {cfg.ident_noise_std:g}", x2, "savgol", None))
    rows = []
    for label, x, derivative, xdot in data:
        rules = [(g, chapter_settings(cfg, g)) for g in gammas]
        rules.append((float("nan"), chapter_settings(cfg, gammas[0]).contribution()))
        for g, st in rules:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                f = st.identify(x, res2.u, cfg.dt, S.states, S.inputs, derivative=derivative, xdot=xdot)
            rows.append(dict(data=label, gamma=g, rule=st.selection, **compare_row(f, truth),
                             w0_in_dVod=f.model.coefficient("Voq", "Vod"),
                             w0_in_dVoq=f.model.coefficient("Vod", "Voq"),
                             inv_Cf=f.model.coefficient("I1d", "Vod"),
                             inv_L=f.model.coefficient("Vcd", "I1d")))
    return pd.DataFrame(rows).drop(columns="case"), P2


def break_facts(params) -> dict:
    """The plant of :func:`threshold_break_study` (``params``) as the prose states it, by
    glue name: L [mH], Cf [µF], 1/Cf [1/F], 15 w0 [1/s], 1/L [1/H] and w0 L."""
    P2 = params
    return {"p2_L_mH": P2.Lc * 1e3, "p2_Cf_uF": P2.Cf * 1e6, "p2_inv_cf": 1 / P2.Cf,
            "p2_15w0": 15 * P2.w0, "p2_inv_l": 1 / P2.Lc, "p2_ratio": P2.w0 * P2.Lc}


def break_words(params) -> str:
    """The exact coefficients of the plant of :func:`threshold_break_study` (``params``)
    that the threshold weighs, in one line."""
    P2 = params
    return (f"this parameter set, exact: 1/Cf = {1 / P2.Cf:.1f}, ω0 = {P2.w0:.1f}, 1/L = {1 / P2.Lc:.2f}, "
            f"R/L = {P2.Rc / P2.Lc:.2f}, 1/Cdc = {1 / P2.Cdc:.1f}, 3/(2 Cdc) = {1.5 / P2.Cdc:.1f}")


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
    unit_noise = seeding.rng(cfg.noise_seed, "ident_noise").standard_normal(res.x.shape)
    return res, unit_noise, res.x + cfg.ident_noise_std * unit_noise


#: the resamples of :func:`coefficient_support`, and the inclusion below which it flags a
#: kept term (the record then supports the term in fewer than nine resamples in ten)
SUPPORT_MODELS = 100
SUPPORT_MIN_INCLUSION = 0.9
#: the quantiles of chapter 02's coefficient intervals
SUPPORT_QUANTILES = (0.05, 0.95)


def coefficient_support(cfg, params, settings=None, n_models=SUPPORT_MODELS,
                        min_inclusion=SUPPORT_MIN_INCLUSION, progress=False):
    """The estimation chapters' single-stage model and how well its record supports each
    kept term.

    The record and the fit: :func:`pvdse_helpers.identify.identify_system` of the
    single-stage plant ``params`` with ``settings`` (default
    ``ESTIMATION_DEFAULTS["single_stage"]``) and seed ``cfg.seed``. The uncertainty:
    :func:`pvdse_helpers.identify.coefficient_uncertainty` with ``n_models`` block
    resamples, the support chosen again on each (seed ``cfg.seed``).

    Parameters
    ----------
    min_inclusion : float
        A kept term that fewer than this share of the resamples keep is flagged
        (``weak``); in [0, 1].

    Returns
    -------
    pandas.DataFrame
        One row per kept term, equation by equation: ``state, feature, value, low, high``
        (the 5 % and 95 % quantiles over the resamples that keep the term),
        ``inclusion`` and ``weak``.
    """
    min_inclusion = check("min_inclusion", min_inclusion, low=0, high=1)
    n_models = check("n_models", n_models, low=idf.uncertainty.N_MODELS_MIN, integer=True)
    fit, _ = idf.identify_system("single_stage", settings=settings, seed=cfg.seed, params=params)
    cu = idf.coefficient_uncertainty(fit, n_models, quantiles=SUPPORT_QUANTILES, seed=cfg.seed,
                                     progress=progress)
    t = cu.table(kept_only=True)[["state", "feature", "value", "low", "high", "inclusion"]]
    return t.assign(weak=t["inclusion"] < min_inclusion)



def support_facts(support) -> dict:
    """The coefficient-support table (:func:`coefficient_support`) as the prose states it,
    by glue name: ``support_models`` (resamples), ``support_min_inclusion`` (the flag's
    level; ``support_min_inclusion_pct`` in %), ``n_support_terms`` (kept terms), ``n_weak_terms`` (flagged ones) and
    ``lowest_inclusion``, and the intervals' quantiles in percent (``support_low_pct``,
    ``support_high_pct``)."""
    return {"support_models": SUPPORT_MODELS, "support_min_inclusion": SUPPORT_MIN_INCLUSION,
            "support_min_inclusion_pct": 100 * SUPPORT_MIN_INCLUSION,
            "support_low_pct": 100 * SUPPORT_QUANTILES[0], "support_high_pct": 100 * SUPPORT_QUANTILES[1],
            "n_support_terms": int(len(support)), "n_weak_terms": int(support["weak"].sum()),
            "lowest_inclusion": float(support["inclusion"].min())}

def fit_paper_library(cfg, x, u, gamma, method, conditioned, derivative="savgol", xdot=None):
    """:func:`pvdse_helpers.identify.identify` with the paper's full library and the
    chapter's Savitzky-Golay settings (warnings, e.g. that ``w0`` never varies, silenced)."""
    S = get_system("single_stage")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return identify(x, u, cfg.dt, S.states, S.inputs, library="paper", selection="gamma", gamma=gamma,
                        method=method, conditioned=conditioned, compute_cond=False,
                        derivative=derivative, xdot=xdot, savgol_window=cfg.savgol_window,
                        savgol_order=cfg.savgol_order)


def full_library_fits(cfg, res, x_noisy, gammas) -> dict:
    """The paper's full library, raw and conditioned, single pass and STLS, at each gamma,
    on exact derivatives of noise-free data, on smoothed noise-free data and on the noisy
    data: ``{(data, conditioned, method, gamma): IdentifiedModel}`` (in that nesting order).
    :func:`pvdse_helpers.claimdata.tables.agreement_table` compares them with the tables."""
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


def draws(cfg):
    """The chapter's draws of the identification data: every pair of an excitation seed
    (``cfg.seed`` and the next ``cfg.n_excitation_draws - 1``) and a noise seed
    (``cfg.noise_seed`` and the next ``cfg.n_noise_draws - 1``), the chapter's own draw
    ``(cfg.seed, cfg.noise_seed)`` first."""
    return [(e, n) for e in range(cfg.seed, cfg.seed + cfg.n_excitation_draws)
            for n in range(cfg.noise_seed, cfg.noise_seed + cfg.n_noise_draws)]


def table_draws(cfg, params, res, unit_noise, fits=None, gammas=(8, 15), methods=("single", "stls")):
    """Algorithm 1 (each of ``methods``, at each of ``gammas``) on every draw of
    :func:`draws` at noise std ``cfg.ident_noise_std``.

    The chapter's record ``res`` and its noise ``unit_noise`` are the first draw (not
    simulated again), and ``fits`` (``table_fits``) its fits with ``cfg.method``; another
    excitation seed is one more closed-loop record, another noise seed one more
    draw of its ``ident_noise`` stream (:mod:`pvdse_helpers.seeding`). Each draw's fits share one least-squares solve
    (:class:`~pvdse_helpers.identify.Algorithm1`'s cache).

    Returns
    -------
    dict
        ``{(excitation seed, noise seed, method, gamma): IdentifiedModel}``.
    """
    S = get_system("single_stage")
    records = {cfg.seed: res}
    out = {}
    for e, n in draws(cfg):
        if e not in records:
            records[e] = identification_run("single_stage", params=params, window=cfg.ident_window,
                                            settle=cfg.settle, dt=cfg.dt,
                                            excitation=excitation(cfg, e), seed=e)
        r = records[e]
        noise = (unit_noise if (e, n) == (cfg.seed, cfg.noise_seed)
                 else seeding.rng(n, "ident_noise").standard_normal(r.x.shape))
        x = r.x + cfg.ident_noise_std * noise
        for m in methods:
            for g in gammas:
                if fits is not None and (e, n) == (cfg.seed, cfg.noise_seed) and m == cfg.method and g in fits:
                    out[e, n, m, g] = fits[g]
                else:
                    out[e, n, m, g] = chapter_settings(cfg, g, method=m).identify(
                        x, r.u, cfg.dt, S.states, S.inputs, compute_cond=False)
    return out


def draw_physics(draw_fits, reference, gamma=15):
    """Each draw's fit at ``gamma`` against the exact plant: one row per (excitation
    seed, noise seed, method) with :func:`compare_row`'s counts."""
    rows = [dict(excitation_seed=e, noise_seed=n, method=m, **compare_row(f, reference))
            for (e, n, m, g), f in draw_fits.items() if g == gamma]
    return pd.DataFrame(rows).drop(columns="case")


def two_stage_excitations(cfg) -> dict:
    """The two-stage study's excitations by name: this chapter's (its parameters), four
    changes of a few channels, and the estimation chapters' set-up."""
    base = (("vc_dither", cfg.vc_dither), ("grid", cfg.grid_perturbation), ("pv_current", cfg.pv_current),
            ("pv_steps", cfg.pv_steps), ("pv_voltage", cfg.pv_voltage), ("duty", cfg.duty_dither))

    def changed(**kw):
        return tuple((k, kw.get(k, v)) for k, v in base)

    return {
        "this chapter's": base,
        "duty dither x5": changed(duty=5 * cfg.duty_dither),
        "Vpv x3": changed(pv_voltage=3 * cfg.pv_voltage),
        "Vcd/Vcq x3, grid x3": changed(vc_dither=3 * cfg.vc_dither, grid=3 * cfg.grid_perturbation),
        "estimation set-up": changed(**dict(idf.ESTIMATION_EXCITATION)),
    }


def two_stage_study(cfg, gamma_table, method_words):
    """The two-stage plant on noisy data: :func:`pvdse_helpers.studies.identifiability_study`
    over :func:`two_stage_excitations`, ``cfg.n_seeds`` records each, the chapter's
    two-stage library and ``linear+rational+d``, STLS at gamma 15 and 30.

    Parameters
    ----------
    gamma_table : pandas.DataFrame
        :func:`gamma_sensitivity` of the single-stage data (its noisy rows are compared
        with the two-stage study's gamma 15 against 30).
    method_words : dict
        Algorithm 1's modes in words, for the facts' sentences.

    Returns
    -------
    dict
        ``results`` (one row per record, library and gamma), ``summary`` (grouped by
        excitation, library, gamma), ``excitations``, and ``facts``: the values and
        sentences the chapter's prose states, by glue name.
    """
    excitations = two_stage_excitations(cfg)
    lin_d = "linear+rational+d"
    res = identifiability_study("two_stage", excitations, seeds=range(cfg.seed, cfg.seed + cfg.n_seeds),
                                gammas=[15, 30], libraries=list(dict.fromkeys([cfg.two_stage_library, lin_d])),
                                ident_noise_std=cfg.ident_noise_std)
    summary = (res.groupby(["excitation", "library", "gamma"], sort=False)
               .agg(recovered=("recovered", "sum"), records=("seed", "count"), d_std=("d_std", "mean"),
                    Vod_std=("Vod_std", "mean"), spurious=("spurious", "mean"), missing=("missing", "mean"),
                    median_max_rel_error=("max_rel_error", "median")))
    est_row = summary.xs("estimation set-up", level="excitation").iloc[0]
    own_row = summary.xs("this chapter's", level="excitation").iloc[0]

    def rows_of(lib, g=None):
        r = res[res.library == lib]
        return r if g is None else r[r.gamma == g]

    own = rows_of(cfg.two_stage_library)
    n_fit, n_rec = len(own), int(own.recovered.sum())
    facts = {
        "Vod_std_est": float(est_row["Vod_std"]),
        "est_vs_tables": ("this chapter's tables were identified with the same excitation, so its rows repeat "
                          "the first ones" if excitations["estimation set-up"] == excitations["this chapter's"]
                          else f"it moves the states {'more' if est_row['Vod_std'] > own_row['Vod_std'] else 'less'}"
                               " than the tables' data do"),
        "two_lib": cfg.two_stage_library, "n_fits_two": n_fit, "n_rec_lib": n_rec,
        "n_rec_lin_d": int(rows_of(lin_d).recovered.sum()),
        "rec_verdict": ("every excitation tried gives the exact support on every record, so at this noise level "
                        "the excitation changes only how close the coefficients come" if n_rec == n_fit else
                        f"{n_fit - n_rec} of its identifications miss; the figure shows with which excitations "
                        "and in which equations"),
    }
    d_by = own.groupby("excitation", sort=False).d_std.mean()
    vod_by = own.groupby("excitation", sort=False).Vod_std.mean()
    err15 = rows_of(cfg.two_stage_library, 15).groupby("excitation", sort=False).max_rel_error.median()
    for name, exc_name in (("own", "this chapter's"), ("duty", "duty dither x5"), ("vpv", "Vpv x3"),
                           ("ac", "Vcd/Vcq x3, grid x3")):
        facts[f"d_std_{name}"] = float(d_by[exc_name])
        facts[f"vod_std_{name}"] = float(vod_by[exc_name])
        facts[f"err_{name}"] = float(err15[exc_name])
    spur = res.groupby(["library", "gamma"]).spurious.mean()
    for lib, tag in ((cfg.two_stage_library, "lib"), (lin_d, "lin_d")):
        for g in (15, 30):
            facts[f"spur{g}_{tag}"] = float(spur.get((lib, g), np.nan))
    r15, r30 = (int(rows_of(cfg.two_stage_library, g).recovered.sum()) for g in (15, 30))
    s15, s30 = spur.get((cfg.two_stage_library, 15)), spur.get((cfg.two_stage_library, 30))
    facts["gamma_verdict"] = (
        "γ = 15 and γ = 30 give the same result on these records, so this study does not decide between them"
        if (r15, s15) == (r30, s30) else
        "γ = 30 does worse than γ = 15 on these records" if r30 < r15 or s30 > s15 else
        "γ = 30 does at least as well as γ = 15 on these records")
    noisy = gamma_table[gamma_table.data == f"noise std {cfg.ident_noise_std:g}"].set_index("gamma")
    facts["gamma_single_stage"] = (
        f"on the noisy single-stage data of the γ sweep above (Algorithm 1, {method_words[cfg.method]}), "
        f"γ = 30 keeps {int(noisy.loc[30, 'spurious'])} spurious terms and γ = 15 keeps "
        f"{int(noisy.loc[15, 'spurious'])}" if {15, 30} <= set(noisy.index) else
        "the γ sweep above does not include both values")
    return dict(results=res, summary=summary, excitations=excitations, facts=facts)


def chapter_decomposition(cfg, res, unit_noise, ledger):
    """:func:`pvdse_helpers.studies.identification_choices.decomposition_study` of the
    chapter: the weak excitation and the chapter's own (its record ``res`` and noise draw
    ``unit_noise``), at the chapter's noise std and Savitzky-Golay window and, outside
    fast mode, at noise std 0.01 and window 21 beside them."""
    return decomposition_study(
        excitations={"weak": WEAK_EXCITATION, "this chapter's": chapter_settings(cfg, 8).excitation},
        noise_stds=(cfg.ident_noise_std,) if cfg.fast else sorted({0.01, cfg.ident_noise_std}),
        savgol_windows=(cfg.savgol_window,) if cfg.fast else sorted({21, cfg.savgol_window}),
        seed=cfg.seed, ledger=ledger, records={"this chapter's": res}, unit_noise=unit_noise)


def exact_support(selection):
    """The selection study's plants with the exact support (``sum``) of the plants
    studied (``count``), one row per rule (:func:`.identification_choices.selection_study`)."""
    return selection.groupby("rule")["exact"].agg(["sum", "count"])


def selection_facts(selection) -> dict:
    """The selection study as the prose states it, by glue name: the 50 Hz variant's grid
    frequency [Hz] (``f_variant``), the plants (``n_plants``), and the plants with the
    exact support under the contribution rule and under the re-fit at gamma 15."""
    exact = exact_support(selection)
    return {"f_variant": VARIANTS["single_50hz"].params.w0 / (2 * np.pi),
            "n_plants": int(exact.loc["contribution", "count"]),
            "n_exact_contribution": int(exact.loc["contribution", "sum"]),
            "n_exact_stls15": int(exact.loc["stls_gamma15", "sum"])}
