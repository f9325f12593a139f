"""How well the local filters do: error tables, NEES consistency, the settling time.

Every table is computed from a :class:`~pvdse_helpers.microgrid.result.MicrogridRun` (the
truth) and the filters' results (:func:`pvdse_helpers.microgrid.estimation.estimate_units`),
with the named error definitions of :mod:`pvdse_helpers.metrics` and the windows of
:func:`pvdse_helpers.timeseries.window_mask` (half-open ``[t0, t1)``, ``t1=None`` to the
end of the run).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from .. import seeding
from ..identify import compare_models
from ..metrics import CHI2_LEVEL, chi2_bounds, mean_relative_norm
from ..systems import control, get_system
from ..timeseries import window_mask
from ..validation import ParameterError, check, check_list
from .dynamics import Microgrid
from .estimation import LocalIdentification, LocalModels, identify_units, identify_window
from .result import MicrogridRun

CURRENTS = ("I1d", "I1q", "Iod", "Ioq", "Ipv")


def _current_idx(state_names):
    return [state_names.index(s) for s in CURRENTS if s in state_names]


def error_table(run: MicrogridRun, estimates: dict, t_event, burn=0.1, min_current=1.0, skip=0.0):
    """Every unit's normalised error before and after an event.

    Two named definitions (pvdse_helpers.metrics): ``mean_relative_norm`` of the whole
    state vector (dominated by the voltages, ~1500 V on the DC link) and of the current
    states alone (``currents``: I1d, I1q, Iod, Ioq and, two-stage, Ipv), which is what the
    paper's figures show. Windows: ``[burn, t_event)`` and ``[t_event, t_end]``. The
    current error is NaN (undefined) where the unit's mean current norm is below
    ``min_current`` [A], i.e. after its own trip. ``skip`` [s] leaves the first part of
    the after-window out (the transient right after the event, e.g.
    :func:`settling_time`); it is then shown on its own, as the largest per-step
    relative error of the currents over ``[t_event, t_event + skip)``, at the steps
    whose current norm is at least ``min_current`` (``("transient", "currents, peak")``).
    """
    rows = []
    for name, est in estimates.items():
        i = run.feeder.unit_index(name)
        r = run.unit(i)
        x, ci = r.x, _current_idx(r.state_names)
        row = [name, run.feeder.units[i].kind.replace("_", "-")]
        for a, b in ((burn, t_event), (t_event + skip, None)):
            w = window_mask(run.t, a, b)
            xc = x[w][:, ci]
            # a tripped unit carries no current: a relative current error is undefined
            carries = np.mean(np.linalg.norm(xc, axis=1)) >= min_current
            row += [mean_relative_norm(x[w], est.x[w]),
                    mean_relative_norm(xc, est.x[w][:, ci]) if carries else float("nan")]
        if skip > 0:
            w = window_mask(run.t, t_event, t_event + skip)
            norm = np.linalg.norm(x[w][:, ci], axis=1)
            on = norm >= min_current          # steps where a relative error is defined
            rel = np.linalg.norm(x[w][:, ci] - est.x[w][:, ci], axis=1)[on] / norm[on]
            row.append(float(np.max(rel)) if len(rel) else float("nan"))
        rows.append(row)
    cols = [("", "kind")] + [(win, d) for win in ("before", "after") for d in ("all states", "currents")]
    cols = pd.MultiIndex.from_tuples(cols + ([("transient", "currents, peak")] if skip > 0 else []))
    df = pd.DataFrame([r[1:] for r in rows], index=[r[0] for r in rows], columns=cols)
    df.index.name = "unit"
    return df


def settling_time(microgrid: Microgrid, V_grids=None, band=0.02) -> float:
    """Settling time [s] of the slowest closed-loop mode of any unit, ``-ln(band) / |Re lambda|``.

    The events are steps; the plant has settled, up to ``band`` of the step, once its
    slowest closed-loop mode (plant plus controllers, linearised at each unit's
    operating point) has decayed to ``band``. This is the time the filters are given
    to be consistent again after an event (chapter 08): until then the states carry
    the transient whose second derivatives the Euler transition misses.

    Parameters
    ----------
    microgrid : Microgrid
    V_grids : sequence of float, optional
        Grid voltages [V] to linearise at (default: the feeder's, i.e. before any sag);
        the worst is taken.
    band : float
        Fraction of the step left, in (0, 1); 0.02 (the usual 2 % settling time).
    """
    check("band", band, low=0, high=1, low_open=True, high_open=True)
    V_grids = (microgrid.feeder.V_grid,) if V_grids is None else tuple(V_grids)
    slowest = -np.inf
    for i, u in enumerate(microgrid.units):
        op = microgrid.operating_points[i]
        for V in V_grids:
            f = check("V_grids", V, low=0, low_open=True) / microgrid.feeder.V_grid
            ev = control.closed_loop_eigenvalues(u.kind, microgrid.params[i],
                                                 op.with_(Vgd=f * op.Vgd, Vgq=f * op.Vgq),
                                                 microgrid.controllers[i])
            slowest = max(slowest, float(ev.real.max()))
    if not slowest < 0:
        raise ValueError(f"a unit's closed loop is not stable (largest real part {slowest:.3g} 1/s): "
                         "no settling time")
    return float(-np.log(band) / -slowest)


def nees_summary(run: MicrogridRun, estimates: dict, t_event, burn=0.1, avg=0.01, level=CHI2_LEVEL,
                 t_settle=None):
    """NEES consistency of every unit's filter before and after an event.

    For a consistent filter the NEES of each step is chi-square with ``n`` degrees of
    freedom. Reported per unit: the mean NEES before the event and after it, the
    fraction of steps above the upper ``level`` bound before and after, and the
    *recovery time*: how long after the event the NEES, averaged over ``avg`` seconds,
    stays above that upper bound for the last time (0 if it is never above it after the
    event; NaN, shown as a dash, if it is still above it at the end of the record: the
    filter did not recover within the record). With
    ``t_settle`` [s] (e.g. :func:`settling_time`), a column ``recovered in time`` says
    whether the recovery time is at most ``t_settle``: the filter is consistent again
    once the plant's own transient has settled.
    """
    dt = run.dt
    m = max(1, int(round(avg / dt)))
    rows = []
    for name, est in estimates.items():
        n = est.x.shape[1]
        lo, hi = chi2_bounds(n, level=level)
        wb, wa = window_mask(run.t, burn, t_event), window_mask(run.t, t_event)
        ma = np.convolve(est.nees, np.ones(m) / m, mode="same")
        over = np.flatnonzero(wa & (ma > hi))
        rec = (run.t[over[-1]] - t_event) if len(over) else 0.0
        if len(over) and over[-1] >= len(run.t) - m:       # above it to the record's end
            rec = float("nan")
        rows.append((name, n, hi, float(np.mean(est.nees[wb])), float(np.mean(est.nees[wa])),
                     float(np.mean(est.nees[wb] > hi)), float(np.mean(est.nees[wa] > hi)),
                     float(rec)))
    df = pd.DataFrame(rows, columns=["unit", "n", "upper bound", "mean NEES before",
                                     "mean NEES after", "above bound before",
                                     "above bound after", "recovery time [s]"]).set_index("unit")
    if t_settle is not None:
        df["recovered in time"] = df["recovery time [s]"] <= float(t_settle)
    return df


def sag_seen(run: MicrogridRun):
    """Source voltage before and after its step and the step's time, from the run itself."""
    vd = run.v_source[:, 0]
    k = int(np.flatnonzero(np.abs(np.diff(vd)) > 1e-6)[0]) + 1
    return float(vd[k - 1]), float(vd[k]), float(run.t[k])


def support_vs_noise(microgrid: Microgrid, models: LocalModels, levels, units=None, seed=0):
    """Identification outcome against the sensor noise on the identification window.

    Re-identifies the chosen units from the stored identification run with Gaussian noise
    of each standard deviation in ``levels`` [A, V] added to their states.
    """
    s = models.settings
    run = models.run
    w = window_mask(run.t, s.settle)          # the identification window, to the run's end
    rng = seeding.rng(seed, "ident_noise")
    rows = []
    for name in (units or models.names):
        i = run.feeder.unit_index(name)
        kind = run.feeder.units[i].kind
        r = run.unit(i)
        for lv in levels:
            xw = r.x[w] + (rng.normal(0.0, lv, r.x[w].shape) if lv > 0 else 0.0)
            im = identify_window(s, kind, xw, r.u[w], run.dt, r.state_names, r.input_names)
            c = compare_models(im.model, get_system(kind).true_model(microgrid.params[i])).status
            rows.append((name, kind.replace("_", "-"), lv, int((c == "match").sum()),
                         int((c != "spurious").sum()), int((c == "spurious").sum())))
    return pd.DataFrame(rows, columns=["unit", "kind", "noise std", "terms matched (2 %)",
                                       "true terms", "spurious terms"])


def identification_over_seeds(microgrid: Microgrid, settings: LocalIdentification, seeds,
                               progress=False):
    """Each unit's identification outcome over several draws of its record.

    One identification of the whole microgrid (:func:`identify_units`) per seed in
    ``seeds``: each seed draws its own excitation and its own sensor noise on the window,
    so the rows say how often a unit's model comes out right, not whether one draw did.

    Returns
    -------
    pandas.DataFrame
        Indexed by unit: ``kind``, ``draws``, ``complete`` (draws that keep every
        physical term within 2 %: no term off or missing), ``exact`` (complete and no
        spurious term), ``most missing``, ``most off``, ``most spurious`` (the largest
        count over the draws), and ``spurious not DC-link`` (draws with a spurious term
        other than a DC-link power term ``.../Vdc``). Its ``attrs["all units complete"]``
        counts the draws in which every unit is complete.
    """
    seeds = check_list("seeds", seeds, low=0, integer=True)
    if not seeds:
        raise ParameterError("parameter 'seeds' must name at least one seed >= 0, got none")
    names = microgrid.feeder.unit_names
    tally = {n: dict(draws=0, complete=0, exact=0, most_missing=0, most_off=0, most_spurious=0,
                     other_spurious=0) for n in names}
    all_complete = 0
    for seed in tqdm(seeds, desc="identification draws", disable=not progress):
        models = identify_units(microgrid, replace(settings, seed=int(seed)), progress=False)
        draw_complete = True
        for i, name in enumerate(names):
            kind = microgrid.feeder.units[i].kind
            c = compare_models(models.model(name), get_system(kind).true_model(microgrid.params[i]))
            n_off, n_miss = int((c.status == "off").sum()), int((c.status == "missing").sum())
            spur = c[c.status == "spurious"].feature
            t = tally[name]
            t["draws"] += 1
            t["complete"] += int(n_off == 0 and n_miss == 0)
            draw_complete &= n_off == 0 and n_miss == 0
            t["exact"] += int(n_off == 0 and n_miss == 0 and len(spur) == 0)
            t["most_missing"] = max(t["most_missing"], n_miss)
            t["most_off"] = max(t["most_off"], n_off)
            t["most_spurious"] = max(t["most_spurious"], len(spur))
            t["other_spurious"] += int(any(not f.endswith("/Vdc") for f in spur))
        all_complete += int(draw_complete)
    kinds = {u.name: u.kind.replace("_", "-") for u in microgrid.feeder.units}
    table = pd.DataFrame([dict(unit=n, kind=kinds[n], draws=t["draws"], complete=t["complete"],
                              exact=t["exact"], **{"most missing": t["most_missing"],
                                                   "most off": t["most_off"],
                                                   "most spurious": t["most_spurious"],
                                                   "spurious not DC-link": t["other_spurious"]})
                         for n, t in tally.items()]).set_index("unit")
    table.attrs["all units complete"] = all_complete
    return table


def stream_summary(run: MicrogridRun, by_stream: dict, t_event, t_settle, burn=0.1):
    """Every unit's errors and NEES before and after an event, on each measurement stream.

    Parameters
    ----------
    run : MicrogridRun
    by_stream : dict
        ``{stream: {unit: UKFResult}}`` (:func:`pvdse_helpers.microgrid.estimate_units_streams`).
    t_event, t_settle : float
        The event's time and the plant's settling time [s] (:func:`settling_time`): the
        after-windows start at ``t_event + t_settle``.

    Returns
    -------
    pandas.DataFrame
        Indexed ``(stream, unit)``: ``error before``, ``error after`` (all states),
        ``current error before``, ``current error after`` (mean ``||e|| / ||x||``, the
        windows of :func:`error_table`), the mean NEES over ``n``: ``NEES/n before``
        (``[burn, t_event)``), ``NEES/n from the event`` (``[t_event, end)``, the window
        of :func:`nees_summary`'s mean after), ``NEES/n in the transient``
        (``[t_event, t_event + t_settle)``) and ``NEES/n after`` (``[t_event + t_settle,
        end)``), and ``above bound after``, the share of steps above the upper bound
        after settling.
    """
    check("t_settle", t_settle, low=0)
    rows = []
    for st, estimates in by_stream.items():
        err = error_table(run, estimates, t_event, burn=burn, skip=t_settle)
        wb, wa = window_mask(run.t, burn, t_event), window_mask(run.t, t_event + t_settle)
        we, wt = window_mask(run.t, t_event), window_mask(run.t, t_event, t_event + t_settle)
        for name, est in estimates.items():
            n = est.x.shape[1]
            hi = chi2_bounds(n, level=CHI2_LEVEL)[1]
            rows.append({"stream": st, "unit": name,
                         "error before": err.loc[name, ("before", "all states")],
                         "error after": err.loc[name, ("after", "all states")],
                         "current error before": err.loc[name, ("before", "currents")],
                         "current error after": err.loc[name, ("after", "currents")],
                         "NEES/n before": float(np.mean(est.nees[wb])) / n,
                         "NEES/n from the event": float(np.mean(est.nees[we])) / n,
                         "NEES/n in the transient": float(np.mean(est.nees[wt])) / n,
                         "NEES/n after": float(np.mean(est.nees[wa])) / n,
                         "above bound after": float(np.mean(est.nees[wa] > hi))})
    return pd.DataFrame(rows).set_index(["stream", "unit"])
