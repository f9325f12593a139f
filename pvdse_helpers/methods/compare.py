"""Every method on the same records: prediction, estimation, noise, events, time.

For each system:

1. one excited closed-loop identification record (``studies.training_data``, the
   estimation chapters' excitation) and, for the prediction errors, a held-out one of
   another seed (its true states);
2. at every identification noise std: each method identified on the same noisy record,
   its one-step and free-run errors on the held-out record
   (:mod:`.prediction`), and its UKF on one estimation record
   (``studies.estimation_record``), the error of all states and of the unmeasured
   currents on their own;
3. two event records, excited as the identification records: ``Rg`` steps at
   ``t_event`` (each method's filter keeps its model; then each method is re-identified on
   the ``ident_window`` seconds after the step and its filter switches to the new model,
   the physics model being told the new ``Rg``, the paper's Assumption 1), and the grid
   voltage sags at ``t_event`` (models kept: the operating point moves away from the one
   the model was identified at).

Errors are the book's ``mean_relative_norm`` (``pvdse_helpers/metrics.py``): the time
mean of ``||x - x_hat|| / ||x||`` over the states compared.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import studies as cs
from .. import estimate as est
from .. import metrics
from .. import simulate as sim
from ..systems import PVParams, get_system
from ..validation import ParameterError, check, check_list
from .prediction import free_run_error, one_step_error
from .names import METHODS
from .registry import fit_method

__all__ = ["ComparisonSettings", "Comparison", "compare_methods", "check_dt", "current_columns"]


@dataclass(frozen=True)
class ComparisonSettings:
    """The study's settings (SI units); chapter 09's parameters fill it.

    Attributes
    ----------
    systems : tuple of str
    methods : tuple of str
        Keys of :data:`.registry.METHODS`.
    noise_levels : tuple of float
        Identification noise stds of the degradation study [A or V].
    ident_noise_std : float
        The noise std of the main comparison [A or V] (added to the levels).
    t_estimate : float
        Length of the estimation record [s].
    ident_window : float
        Identification window, before and after the ``Rg`` step [s].
    t_event : float
        Time of the ``Rg`` step and of the sag in the event records [s].
    t_after : float
        Record length after ``t_event + ident_window`` [s].
    Rg_after : float
        Grid resistance after the step [ohm] (before: the paper's 3.5).
    sag : float
        Grid voltage after the sag, a fraction of the nominal.
    edmd_degree : int
        Degree of the EDMD dictionary.
    burn_in : float
        Initial time left out of every error [s].
    n_event_seeds : int
        Event records per event (their own excitation and noise draws); the verdicts of
        :mod:`.verdicts` use the errors averaged over them.
    seed : int
    """

    systems: tuple = ("single_stage", "two_stage")
    methods: tuple = tuple(METHODS)
    noise_levels: tuple = (0.01, 0.1, 1.0)
    ident_noise_std: float = 0.1
    t_estimate: float = 1.0
    ident_window: float = 0.5
    t_event: float = 0.5
    t_after: float = 0.5
    Rg_after: float = 2.9
    sag: float = 0.8
    edmd_degree: int = 2
    burn_in: float = 0.05
    n_event_seeds: int = 1
    seed: int = 0

    def __post_init__(self):
        object.__setattr__(self, "systems", tuple(cs.check_systems("systems", list(self.systems))))
        object.__setattr__(self, "methods", tuple(check_list("methods", list(self.methods),
                                                             choices=tuple(METHODS))))
        object.__setattr__(self, "noise_levels", tuple(check_list("noise_levels", list(self.noise_levels),
                                                                  low=0, high=10)))
        check("ident_noise_std", self.ident_noise_std, low=0, high=10)
        check("t_estimate", self.t_estimate, low=0.01, high=100)
        check("ident_window", self.ident_window, low=0.01, high=5)
        check("t_after", self.t_after, low=0.01, high=100)
        check("Rg_after", self.Rg_after, low=0, low_open=True, high=100)
        check("sag", self.sag, low=0, low_open=True, high=1.5)
        check("edmd_degree", self.edmd_degree, low=1, high=3, integer=True)
        check("burn_in", self.burn_in, low=0, high=self.t_estimate, high_open=True)
        check("t_event", self.t_event, low=self.burn_in, low_open=True, high=100)
        check("n_event_seeds", self.n_event_seeds, low=1, high=100, integer=True)
        check("seed", self.seed, low=0, high=2 ** 31 - 1, integer=True)

    @property
    def levels(self) -> list:
        return sorted(set(self.noise_levels) | {self.ident_noise_std})

    def case(self, ident_noise_std=None) -> "cs.CaseSettings":
        return cs.CaseSettings(t_train=self.ident_window, t_estimate=self.t_estimate,
                               ident_noise_std=self.ident_noise_std if ident_noise_std is None else ident_noise_std)


@dataclass
class Comparison:
    """What :func:`compare_methods` returns.

    Attributes
    ----------
    settings : ComparisonSettings
    runs : pandas.DataFrame
        One row per (system, method, ident_noise_std): ``fit_seconds``, ``n_terms``,
        ``one_step``, ``free_run``, ``ukf_all``, ``ukf_currents``, ``diverged``.
    events : pandas.DataFrame
        One row per (system, method, event, seed): ``before``, ``after`` (model kept),
        ``after_reid`` (re-identified, ``Rg`` only), ``reid_seconds`` (wall time),
        ``reid_cpu_seconds`` (CPU time of the re-identification) and the same for
        the currents (``*_currents``).
    fits : dict
        ``(system, method) -> MethodFit`` at the main noise std.
    records : dict
        ``system -> (SimResult, y)``: the estimation record, for the real-time figures.
    examples : dict
        ``(system, event) -> (t, x, {method: x_hat})`` of the first event record.
    """

    settings: ComparisonSettings
    runs: object
    events: object
    fits: dict = field(default_factory=dict)
    records: dict = field(default_factory=dict)
    examples: dict = field(default_factory=dict)

    def main(self):
        """The rows at the main noise std, indexed by (system, method)."""
        r = self.runs[self.runs.ident_noise_std == self.settings.ident_noise_std]
        return r.set_index(["system", "method"]).drop(columns="ident_noise_std")

    def event_means(self):
        """The event errors averaged over the event seeds, indexed by (system, event, method)."""
        return self.events.drop(columns="seed").groupby(["system", "event", "method"], sort=False).mean()


def current_columns(state_names) -> list:
    """Indices of the currents (the states the filter does not measure)."""
    return [j for j, s in enumerate(state_names) if s.startswith("I")]


def check_dt(fit, dt):
    """Refuse a discrete-time model used at another step than its data's."""
    if fit.discrete and not np.isclose(fit.dt, dt, rtol=1e-9):
        raise ParameterError(f"the {fit.method} model is a discrete map at dt = {fit.dt:g} s; "
                             f"the filter runs at dt = {dt:g} s")


def _errors(x, xh, start, stop=None):
    sl = slice(start, stop)
    cur = current_columns(get_system("two_stage").states[:x.shape[1]])
    return (metrics.mean_relative_norm(x[sl], xh[sl]),
            metrics.mean_relative_norm(x[sl][:, cur], xh[sl][:, cur]))


def _filter(fit, model, run, y, case):
    check_dt(fit, run.dt)
    try:
        return cs.run_filter(model, run, y, case).x
    except est.FilterDivergedError:
        return None


def _event_record(system, kind, st: ComparisonSettings, case, seed):
    ident = case.ident(system)
    t_end = st.t_event + st.ident_window + st.t_after
    ev = (sim.Event(st.t_event, "param", "Rg", st.Rg_after) if kind == "Rg"
          else sim.Event(st.t_event, "grid_voltage", value=st.sag))
    run = sim.simulate(system, t_end=t_end, dt=case.dt, excitation=ident.excitation_for(seed),
                       scenario=sim.Scenario((ev,)), seed=seed, progress=False)
    y = sim.measure(run, names=get_system(system).measured, R=case.R_var, seed=seed + 1)
    return run, y


def compare_methods(settings: ComparisonSettings = ComparisonSettings(), progress=True) -> Comparison:
    """Run the whole comparison (see the module docstring)."""
    import pandas as pd
    from tqdm.auto import tqdm

    st = settings
    rows, ev_rows, fits, records, examples = [], [], {}, {}, {}
    n_total = len(st.systems) * len(st.methods) * (len(st.levels) + 2 * st.n_event_seeds)
    bar = tqdm(total=n_total, desc="methods", disable=not progress)
    burn = int(round(st.burn_in / 1e-4))
    for system in st.systems:
        S = get_system(system)
        case = st.case()
        train, _ = cs.training_data(system, st.seed, case)
        held, _ = cs.training_data(system, st.seed + 1000, case)
        run, y = cs.estimation_record(system, st.seed, case)
        records[system] = (run, y)
        for level in st.levels:
            ident = case.ident(system).with_(ident_noise_std=level)
            x_meas = ident.add_noise(train.x, st.seed)
            for key in st.methods:
                fit = fit_method(key, system, x_meas, train.u, train.dt, S.states, S.inputs, ident,
                                 edmd_degree=st.edmd_degree)
                if level == st.ident_noise_std:
                    fits[(system, key)] = fit
                xh = _filter(fit, fit.model, run, y, case)
                e_all, e_cur = _errors(run.x, xh, burn) if xh is not None else (np.inf, np.inf)
                rows.append(dict(system=system, method=key, ident_noise_std=level, fit_seconds=fit.fit_seconds,
                                 n_terms=fit.n_terms,
                                 one_step=one_step_error(fit.model, held.x, held.u, held.dt),
                                 free_run=free_run_error(fit.model, held.x, held.u, held.dt),
                                 ukf_all=e_all, ukf_currents=e_cur, diverged=xh is None))
                bar.update()
        for kind, i in [(k, i) for k in ("Rg", "sag") for i in range(st.n_event_seeds)]:
            eseed = st.seed + 2000 + 100 * i
            erun, ey = _event_record(system, kind, st, case, eseed)
            k_ev = int(np.searchsorted(erun.t, st.t_event - 0.5 * erun.dt))
            k_re = int(np.searchsorted(erun.t, st.t_event + st.ident_window - 0.5 * erun.dt))
            k_after = k_re if kind == "Rg" else k_ev
            shown = {}
            ident = case.ident(system)
            x_meas = ident.add_noise(erun.x, eseed)
            for key in st.methods:
                fit = fits[(system, key)]
                xh = _filter(fit, fit.model, erun, ey, case)
                row = dict(system=system, method=key, event=kind, seed=eseed)
                if xh is None:
                    row.update(before=np.inf, after=np.inf, before_currents=np.inf, after_currents=np.inf)
                else:
                    row["before"], row["before_currents"] = _errors(erun.x, xh, burn, k_ev)
                    row["after"], row["after_currents"] = _errors(erun.x, xh, k_after)
                    shown[key] = xh
                if kind == "Rg":
                    sel = slice(k_ev, k_re)
                    params = PVParams().with_(Rg=st.Rg_after)
                    new = fit_method(key, system, x_meas[sel], erun.u[sel], erun.dt, S.states, S.inputs,
                                     ident, params=params, edmd_degree=st.edmd_degree)
                    sched = est.ModelSchedule((0.0, float(erun.t[k_re])), (fit.model, new.model))
                    xr = _filter(new, sched, erun, ey, case)
                    row["reid_seconds"] = new.fit_seconds          # wall time, reported
                    row["reid_cpu_seconds"] = new.cpu_seconds      # CPU time, judged
                    if xr is None:
                        row.update(after_reid=np.inf, after_reid_currents=np.inf)
                    else:
                        row["after_reid"], row["after_reid_currents"] = _errors(erun.x, xr, k_re)
                        shown[key + " (re-identified)"] = xr
                ev_rows.append(row)
                bar.update()
            if i == 0:
                examples[(system, kind)] = (erun.t, erun.x, shown)
    bar.close()
    return Comparison(st, pd.DataFrame(rows), pd.DataFrame(ev_rows), fits, records, examples)
