"""Real-time figures of the data-driven estimator, measured on this machine.

- the filter's real-time factor: filter steps per second divided by ``1 / dt`` (1 means
  the filter keeps pace with the sampled plant), for one unit and for the seven local
  filters of the microgrid (``data/microgrid_feeder.yaml``: each unit runs its own UKF on
  its own measurements, one ``run_ukf`` call after another, as
  ``pvdse_helpers/microgrid/estimation.py``'s ``estimate_units`` does, so their load is the sum of
  seven single-unit runs of their kinds);
- the re-identification time on the paper's 0.5 s window, against that window;
- the largest number of units one core can estimate in real time, from the microgrid's
  mix of kinds.

Times are the CPU time of the calling thread (``time.thread_time``), the best of
``repeats`` runs of the existing single-filter engine (``pvdse_helpers/estimate/engine.py``,
compiled, warmed up before timing): what one dedicated core spends. On a shared machine
the wall-clock time also counts the neighbours (a process may get a quarter of a core),
so it is reported beside it but not used for the verdicts. The machine and its load are
part of the result (:func:`machine`).
"""
from __future__ import annotations

import math
import os
import platform
import time
from dataclasses import replace

import pandas as pd

from .. import streams as sm
from ..knobs.catalogue import IDENT_WINDOW, SYSTEM_NAMES
from ..identify.cache import disabled as cache_disabled
from ..microgrid import load_feeder
from ..numtext import best_of
from ..systems import get_system
from . import common as cs
from ..validation import check
from ..methods.sparse import fit_sparse

__all__ = ["machine", "machine_text", "filter_rate", "microgrid_load", "reidentification_seconds", "unit_kinds",
           "realtime_figures", "realtime_facts", "realtime_table", "timing_facts", "REID_SYSTEM"]


def machine() -> dict:
    """The machine the figures were measured on: platform, CPU model, cores, load."""
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"platform": platform.platform(), "cpu": cpu or "unknown", "cpu_count": os.cpu_count(),
            "usable_cores": usable, "load_1min": round(load, 2), "python": platform.python_version()}


def machine_text(m=None) -> str:
    """The machine in words, for a claim's note and the page."""
    m = machine() if m is None else m
    return (f"measured on one core ({m['cpu']}, {m['usable_cores']} of {m['cpu_count']} cores "
            f"usable, 1-min load {m['load_1min']}; {m['platform']}, Python {m['python']}), as the "
            f"CPU time of the filter's thread")


def _timed_filter(model, run, y, case):
    """(CPU seconds of this thread, wall seconds) of one filter run."""
    c0, w0 = time.thread_time(), time.perf_counter()
    cs.run_filter(model, run, y, case)
    return time.thread_time() - c0, time.perf_counter() - w0


def filter_rate(model, run, y, case: "cs.CaseSettings", repeats=3) -> dict:
    """Steps per second and real-time factor of one unit's filter on a record.

    Returns
    -------
    dict
        ``steps``, ``seconds`` (best CPU time of ``repeats`` runs after a warm-up),
        ``wall_seconds`` (best wall time), ``steps_per_s``, ``rtf`` (``steps_per_s * dt``).
    """
    repeats = check("repeats", repeats, low=1, high=100, integer=True)
    _timed_filter(model, run, y, case)                       # compile / cache load
    times = [_timed_filter(model, run, y, case) for _ in range(repeats)]
    sec, wall = min(t[0] for t in times), min(t[1] for t in times)
    steps = len(run.t) - 1
    return {"steps": steps, "seconds": sec, "wall_seconds": wall, "steps_per_s": steps / sec,
            "rtf": steps / sec * case.dt}


def unit_kinds(feeder=None) -> list:
    """The kinds of the microgrid's units, in feeder order."""
    feeder = load_feeder() if feeder is None else feeder
    return [u.kind for u in feeder.units]


def microgrid_load(models: dict, records: dict, case: "cs.CaseSettings", repeats=3, feeder=None) -> dict:
    """The seven local filters, one after another on one core.

    Parameters
    ----------
    models : dict
        ``kind -> FeatureModel`` (``"single_stage"``, ``"two_stage"``).
    records : dict
        ``kind -> (SimResult, y)``, records of one length.

    Returns
    -------
    dict
        ``units``, ``sim_seconds`` (the record's length), ``seconds`` (best CPU time of
        the seven filters), ``wall_seconds`` (best wall time), ``rtf`` (simulated over wall time), ``max_units``
        (``floor(units * rtf)``: units of the same mix one core keeps in real time).
    """
    kinds = unit_kinds(feeder)
    for k in set(kinds):
        _timed_filter(models[k], *records[k], case)           # warm-up of each kind
    cpu, walls = [], []
    for _ in range(check("repeats", repeats, low=1, high=100, integer=True)):
        runs = [_timed_filter(models[k], *records[k], case) for k in kinds]
        cpu.append(sum(r[0] for r in runs))
        walls.append(sum(r[1] for r in runs))
    sec = float(min(cpu))
    span = float(records[kinds[0]][0].t[-1] - records[kinds[0]][0].t[0])
    rtf = span / sec
    return {"units": len(kinds), "single_stage": kinds.count("single_stage"),
            "two_stage": kinds.count("two_stage"), "sim_seconds": span, "seconds": sec,
            "wall_seconds": float(min(walls)), "rtf": rtf, "max_units": int(math.floor(len(kinds) * rtf))}


#: the system the paper re-identifies after its ``Rg`` change (Section V-D, the two-stage
#: system of its figure), the one the re-identification time is measured on
REID_SYSTEM = "two_stage"


def reidentification_seconds(system, settings: "cs.CaseSettings", seed=0, ident_window=0.5,
                             repeats=3) -> dict:
    """Time of the sparse regression on an ``ident_window``-second record (the paper's
    re-identification after the ``Rg`` change): the best CPU time of ``repeats`` fits after
    a warm-up fit (``seconds``) and the best wall time (``wall_seconds``), with the window
    (``ident_window``) and the record's ``samples``. Every fit runs: the build's
    identification cache is off for them (a stored result loads in milliseconds)."""
    ident_window = IDENT_WINDOW.require(ident_window, name="ident_window")
    repeats = check("repeats", repeats, low=1, high=100, integer=True)
    case = replace(settings, ident_window=ident_window)
    run, x_meas = cs.training_data(system, seed, case)
    S, ident = get_system(system), case.ident(system)
    cpu, walls = [], []
    with cache_disabled():
        fit_sparse(x_meas, run.u, run.dt, S.states, S.inputs, ident)
        for _ in range(repeats):
            c0 = time.thread_time()
            walls.append(fit_sparse(x_meas, run.u, run.dt, S.states, S.inputs, ident).fit_seconds)
            cpu.append(time.thread_time() - c0)
    return {"ident_window": ident_window, "samples": len(run.t), "seconds": float(min(cpu)),
            "wall_seconds": float(min(walls))}


def realtime_figures(comparison, repeats=3, streams=None) -> dict:
    """All four figures for the book's estimator (the sparse regression), reusing the
    comparison's models and estimation records where it has them.

    Parameters
    ----------
    comparison : Comparison
    repeats : int
    streams : sequence of str, optional
        The measurement streams the filter figures are measured on (default: the
        comparison's stream and the causal ``"pmu_causal"``, which updates at the PMU
        instants only and needs no look-ahead).

    Returns
    -------
    dict
        ``one_unit`` (:func:`filter_rate`, single-stage), ``grid`` (:func:`microgrid_load`),
        on the comparison's stream; ``reid`` (:func:`reidentification_seconds`,
        single-stage, 0.5 s), ``machine``; ``by_stream``: ``{stream: {"one_unit", "grid",
        "look_ahead"}}`` (the look-ahead [s] the stream needs,
        :func:`pvdse_helpers.streams.look_ahead`: an estimate at ``t`` waits for the
        sample at ``t + look_ahead``).
    """
    st = comparison.settings
    streams = [st.stream, "pmu_causal"] if streams is None else list(streams)
    streams = list(dict.fromkeys(sm.check_stream(s) for s in streams))
    case = st.case()
    models, raw = {}, {}
    for kind in SYSTEM_NAMES:
        if kind in comparison.measurements:
            run = comparison.records[kind][0]
            raw[kind] = (run, comparison.measurements[kind])
        else:
            run, y = cs.estimation_record(kind, st.seed, replace(case, stream="every_step"))
            raw[kind] = (run, {s: sm.measurement_stream(run.t, y, s, st.pmu_period) for s in streams})
        fit = comparison.fits.get((kind, "sparse"))
        if fit is None:
            run, x_meas = cs.training_data(kind, st.seed, case)
            S = get_system(kind)
            fit = fit_sparse(x_meas, run.u, run.dt, S.states, S.inputs, case.ident(kind))
        models[kind] = fit.model
    by_stream = {}
    for s in streams:
        recs = {k: (raw[k][0], raw[k][1][s]) for k in raw}
        by_stream[s] = {"one_unit": filter_rate(models["single_stage"], *recs["single_stage"], case, repeats),
                        "grid": microgrid_load(models, recs, case, repeats),
                        "look_ahead": sm.look_ahead(s, st.pmu_period)}
    info = machine()
    return {"one_unit": by_stream[st.stream]["one_unit"], "grid": by_stream[st.stream]["grid"],
            "reid": {**reidentification_seconds(REID_SYSTEM, case, st.seed, 0.5, repeats),
                     "system": REID_SYSTEM, "repeats": repeats},
            "machine": info, "by_stream": by_stream, "stream": st.stream}


def realtime_facts(figures) -> dict:
    """The real-time figures (:func:`realtime_figures`) as the prose states them, by glue
    name: the real-time factor of one unit and of the seven units on the comparison's
    stream, one unit's on the causal stream, the re-identification's CPU time [s], the
    units one core keeps in real time, and the machine in words (:func:`machine_text`)."""
    return {"rtf_one_unit": float(figures["one_unit"]["rtf"]), "rtf_grid": float(figures["grid"]["rtf"]),
            "reid_seconds": float(figures["reid"]["seconds"]), "max_units": int(figures["grid"]["max_units"]),
            "reid_best_of": best_of(figures["reid"].get("repeats", 1), "fit"),
            "rtf_one_unit_causal": float(figures["by_stream"]["pmu_causal"]["one_unit"]["rtf"]),
            "machine_text": machine_text(figures["machine"])}


def timing_facts(comparison, figures, system=REID_SYSTEM, method="sparse") -> dict:
    """The three times the chapter gives the sparse regression of ``system`` on one record,
    by glue name, each a different measure [ms]: ``fit_wall_ms``, the wall time of its one
    fit in the main comparison (the identification table); ``event_wall_ms`` and
    ``event_cpu_ms``, the wall and CPU time of its fit on the window after the ``Rg`` step,
    mean over the event records (the event table; the CPU time sets the switch delay);
    ``reid_ms`` and ``reid_wall_ms``, the best CPU and wall time of the real-time figure's
    timed fits after a warm-up fit (:func:`reidentification_seconds`); and ``wall_over_cpu``,
    the real-time figure's wall over CPU time. ``reid_system`` is the system in words. A
    table time the run has not (the system or the method not compared) is NaN."""
    main = comparison.main()
    ev = comparison.event_means()
    reid = figures["reid"]
    out = {"reid_system": system.replace("_", "-"),
           "reid_ms": 1e3 * float(reid["seconds"]), "reid_wall_ms": 1e3 * float(reid["wall_seconds"]),
           "wall_over_cpu": float(reid["wall_seconds"]) / float(reid["seconds"]),
           "fit_wall_ms": float("nan"), "event_wall_ms": float("nan"), "event_cpu_ms": float("nan")}
    if (system, method) in main.index:          # a run without that system or method has no table times
        out["fit_wall_ms"] = 1e3 * float(main.loc[(system, method), "fit_seconds"])
    if (system, "Rg", method) in ev.index:
        row = ev.loc[(system, "Rg", method)]
        out.update(event_wall_ms=1e3 * float(row["reid_seconds"]), event_cpu_ms=1e3 * float(row["reid_cpu_seconds"]))
    return out


def realtime_table(figures):
    """The real-time figures of every stream (:func:`realtime_figures`), one column per
    stream in words, as the page shows them (text: the look-ahead, one unit's steps per
    CPU second, wall over CPU time and real-time factor, the seven units' CPU time per
    simulated second and real-time factor, the units one core keeps in real time); the
    re-identification's CPU time in the index's name."""
    rows = {}
    for s, f in figures["by_stream"].items():
        one, grid = f["one_unit"], f["grid"]
        rows[sm.STREAM_WORDS[s]] = {
            "look-ahead [ms]": f"{1e3 * f['look_ahead']:g}",
            "one unit: filter steps/s (CPU time)": f"{one['steps_per_s']:,.0f}",
            "one unit: wall time / CPU time": f"{one['wall_seconds'] / one['seconds']:.2f}",
            "one unit: real-time factor": f"{one['rtf']:.2f}",
            "seven units: CPU time per simulated second [s]": f"{grid['seconds'] / grid['sim_seconds']:.3f}",
            "seven units: real-time factor": f"{grid['rtf']:.2f}",
            "units one core keeps in real time": f"{grid['max_units']}"}
    table = pd.DataFrame(rows)
    table.columns.name = "stream"
    table.index.name = (f"figure (re-identification of the {figures['reid'].get('system', REID_SYSTEM).replace('_', '-')} "
                        f"model on 0.5 s: {1e3 * figures['reid']['seconds']:.3g} ms CPU)")
    return table
