"""Chapter 08, the microgrid (the paper's Section V-E): the cases' horizons, the local
filters on every measurement stream, and what sets the filters' NEES after an event.

The science is in :mod:`pvdse_helpers.microgrid`; this module holds the chapter's
computations built from it, so that the page only narrates.
"""
from __future__ import annotations

import time
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pandas as pd

from .. import microgrid as mg
from ..identify import estimation_settings
from ..knobs.catalogue import SYSTEM_NAMES
from ..streams import STREAM_WORDS, STREAMS, check_stream
from ..systems import get_system
from ..validation import ParameterError, check

#: the chapter's two cases and the knob of each one's event time
CASES = {"failure": "t_fail", "sag": "t_sag"}


def case_horizons(t_end, t_fail, t_sag, t_after=None) -> dict:
    """The end of each case's record [s]: ``t_end``, or ``t_after`` seconds after its
    event when that is sooner (the fast build: 1 s)."""
    t_end = check("t_end", t_end, low=0, low_open=True)
    out = {}
    for case, name, te in (("failure", "t_fail", t_fail), ("sag", "t_sag", t_sag)):
        te = check(name, te, low=0, low_open=True, high=t_end, high_open=True)
        out[case] = t_end if t_after is None else min(t_end, te + check("t_after", t_after, low=0,
                                                                            low_open=True))
    return out


def check_settling(horizons: dict, events: dict, t_settle):
    """Refuse a case whose record ends before the plant has settled after its event (the
    error after the event could not be measured); a ParameterError naming the event's
    parameter. ``events``: ``{case: event time}``."""
    for case, te in events.items():
        if te + t_settle >= horizons[case]:
            name = CASES[case]
            raise ParameterError(
                f"parameter {name!r} ({te:g} s) must leave the settling time ({t_settle:.2f} s) "
                f"before the end of its case ({horizons[case]:g} s; 't_end' or 't_after'), so that "
                f"the error after the event can be measured")


def physics_models(microgrid, models):
    """``models`` (:class:`pvdse_helpers.microgrid.LocalModels`) with every unit's
    identified model replaced by its plant's exact model (its Q kept): the filters
    without any model error, to tell the model's share of an inconsistency from the
    rest."""
    identified = {}
    for i, name in enumerate(models.names):
        kind = microgrid.feeder.units[i].kind
        identified[name] = replace(models.identified[name],
                                   model=get_system(kind).true_model(microgrid.params[i]))
    return replace(models, identified=identified)


def scaled_Q(models, factor):
    """``models`` with every unit's process-noise covariance times ``factor``."""
    factor = check("factor", factor, low=0, low_open=True)
    return replace(models, Q={n: factor * np.asarray(q) for n, q in models.Q.items()})


def nees_variants(run, models, microgrid, settings, t_event, t_settle, streams=None,
                  Q_factors=(100.0,), burn=0.1, summary=None):
    """What sets the local filters' NEES after an event: the same record filtered with
    each measurement stream, each process noise (the identified Q times each of
    ``Q_factors``) and the exact plant model instead of the identified one, each change
    alone from the chapter's set-up (``settings``).

    ``summary``: the :func:`pvdse_helpers.microgrid.stream_summary` of ``models`` with
    ``settings`` already run on this record and these windows (:func:`filter_streams`),
    whose streams are then not filtered again.

    Returns
    -------
    pandas.DataFrame
        One row per variant (``stream``, ``model``, ``Q``): the smallest, median and
        largest over the units of the mean NEES / n before the event and after the
        plant has settled (:func:`pvdse_helpers.microgrid.stream_summary`'s windows), and
        the largest error after / before (all states).
    """
    streams = list(STREAMS if streams is None else streams)
    for st in streams:
        check_stream(st)
    exact = physics_models(microgrid, models)
    variants = [(st, "identified", 1.0, models) for st in streams]
    variants += [(settings.stream, "identified", float(f), scaled_Q(models, f)) for f in Q_factors]
    variants += [(st, "exact plant", 1.0, exact) for st in dict.fromkeys([settings.stream, "every_step"])]
    rows = []
    by_models = {}
    for st, label, f, mods in variants:            # one batched call per set of models
        by_models.setdefault((label, f), (mods, []))[1].append(st)
    for (label, f), (mods, sts) in by_models.items():
        done = (set(summary.index.get_level_values("stream")) & set(sts)
                if (label, f) == ("identified", 1.0) and summary is not None else set())
        todo = [st for st in sts if st not in done]
        summ = mg.stream_summary(run, mg.estimate_units_streams(run, mods, settings, todo), t_event, t_settle,
                                 burn=burn) if todo else None
        for st in sts:
            s = (summary if st in done else summ).xs(st, level="stream")
            ratio = s["error after"] / s["error before"]
            rows.append({"stream": st, "model": label, "Q": f"identified \u00d7 {f:g}",
                         "NEES/n before, min": s["NEES/n before"].min(),
                         "NEES/n before, median": s["NEES/n before"].median(),
                         "NEES/n before, max": s["NEES/n before"].max(),
                         "NEES/n in the transient, median": s["NEES/n in the transient"].median(),
                         "NEES/n in the transient, max": s["NEES/n in the transient"].max(),
                         "NEES/n after, min": s["NEES/n after"].min(),
                         "NEES/n after, median": s["NEES/n after"].median(),
                         "NEES/n after, max": s["NEES/n after"].max(),
                         "error after / before, max": ratio.max()})
    return pd.DataFrame(rows).set_index(["stream", "model", "Q"])


def single_changes(variants, stream, column="NEES/n in the transient, median"):
    """How much each change alone (another stream, the exact plant model, another Q) moves
    ``column`` of :func:`nees_variants` from the chapter's set-up (``stream``, the
    identified model and Q): ``{change in words: set-up's value / changed value}``, a
    factor above 1 where the change lowers it; the variants that change two things at
    once (the exact model on another stream) are left out."""
    base_key = (stream, "identified", "identified \u00d7 1")
    if base_key not in variants.index:
        raise ParameterError(f"parameter 'variants' holds no row of the set-up {base_key}")
    base = float(variants.loc[base_key, column])
    out = {}
    for (st, model, q), row in variants.iterrows():
        changed = [st != stream, model != "identified", q != "identified \u00d7 1"]
        if sum(changed) != 1:
            continue
        words = (f"{STREAM_WORDS[st]} instead of {STREAM_WORDS[stream]}" if changed[0] else
                 f"the {model} model" if changed[1] else f"Q = {q}")
        out[words] = base / float(row[column])
    return out


def setup(cfg):
    """The chapter's set-up from its configuration (``cfg`` of ``configure("08_microgrid")``):
    the feeder and its microgrid, the events, each case's horizon, the plant's settling
    time (every case checked to leave it before its end, :func:`check_settling`), the
    identification settings of each kind and the local filters' settings.

    Returns
    -------
    types.SimpleNamespace
        ``feeder, grid, events, horizon, t_settle, ident_set, ident, filt``.
    """
    feeder = mg.load_feeder()
    grid = mg.Microgrid(feeder)
    horizon = case_horizons(cfg.t_end, cfg.t_fail, cfg.t_sag, cfg.t_after)
    # 2 % settling time of the slowest closed-loop mode of any unit, before and after the sag
    t_settle = mg.settling_time(grid, (feeder.V_grid, cfg.V_sag))
    check_settling(horizon, {"failure": cfg.t_fail, "sag": cfg.t_sag}, t_settle)
    ident_set = {k: estimation_settings(k, gamma=cfg.gamma, ident_window=cfg.ident_window,
                                        ident_noise_std=cfg.ident_noise_std) for k in SYSTEM_NAMES}
    return SimpleNamespace(
        feeder=feeder, grid=grid, horizon=horizon, t_settle=t_settle, ident_set=ident_set,
        events=mg.Events(t_fail=cfg.t_fail, failed_unit=cfg.failed_unit, t_sag=cfg.t_sag, V_sag=cfg.V_sag),
        ident=mg.LocalIdentification.from_settings(ident_set, seed=cfg.seed),   # checks they agree
        filt=mg.LocalFilter(R_var=cfg.R_var, stream=cfg.stream, pmu_period=cfg.pmu_period, seed=cfg.seed))


def steady_state_check(grid):
    """The coupled steady state and its checks: the bus voltages (a table), the power
    balance by Tellegen's theorem [kW, W] and the largest ``|dz/dt|`` there (SI units)."""
    Z0 = grid.steady_state()
    pb = grid.network().power_balance(np.array([grid.feeder.V_grid, 0.0]), Z0[:, 4:6], Z0[:, 2:4])
    vb = pb["bus_voltages"]
    table = pd.DataFrame({"Vd [V]": vb[:, 0], "Vq [V]": vb[:, 1], "|V| [V]": np.hypot(vb[:, 0], vb[:, 1])},
                         index=pd.Index(grid.feeder.bus_names, name="bus"))
    values = {"pb_injected_kW": pb["injected"] / 1e3, "pb_losses_kW": pb["losses"] / 1e3,
              "pb_to_grid_kW": pb["to_grid"] / 1e3,
              "pb_mismatch_W": abs(pb["injected"] - pb["losses"] - pb["stored_rate"] - pb["to_grid"]),
              "ss_residual": float(np.abs(grid.rhs(Z0)).max())}
    return table, {k: float(v) for k, v in values.items()}


def bus_drop(run, t_event):
    """Every bus's voltage magnitude just before the event and at the end of the run [V],
    and its drop [%]."""
    kb = int(np.searchsorted(run.t, t_event)) - 1
    vmag = np.hypot(run.v_bus[..., 0], run.v_bus[..., 1])
    return pd.DataFrame({"|V| before [V]": vmag[kb], "|V| at the end [V]": vmag[-1],
                         "drop [%]": 100 * (1 - vmag[-1] / vmag[kb])},
                        index=pd.Index(run.feeder.bus_names, name="bus"))


def failed_unit_power(run, t_event, unit):
    """The failed unit's injected power just before its trip and at the end [kW]."""
    P = run.injected_power()
    k = int(np.searchsorted(run.t, t_event))
    j = run.feeder.unit_index(unit)
    return float(P[k - 1, j] / 1e3), float(P[-1, j] / 1e3)


class timed:
    """``with timed(timings, label): ...`` stores the block's wall time [s] as
    ``timings[label]`` (the chapter's cost table)."""

    def __init__(self, timings: dict, label: str):
        self.timings, self.label = timings, str(label)

    def __enter__(self):
        self._t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.timings[self.label] = time.perf_counter() - self._t0
        return False


def filter_streams(run, models, settings, t_event, t_settle, streams=None, burn=0.1):
    """The local filters of every unit on every measurement stream of one record (one
    batched call, :func:`pvdse_helpers.microgrid.estimate_units_streams`), reduced to
    what the chapter shows: the estimates of the chapter's stream (``settings.stream``),
    each stream's error table (:func:`pvdse_helpers.microgrid.error_table`, the
    after-window from ``t_settle`` after the event) and the stream summary
    (:func:`pvdse_helpers.microgrid.stream_summary`); the other streams' filter results
    are dropped, which keeps the memory of four streams near that of one.

    Returns
    -------
    types.SimpleNamespace
        ``estimates`` ({unit: UKFResult}), ``errors`` ({stream: DataFrame}), ``summary``.
    """
    streams = list(STREAMS if streams is None else streams)
    if settings.stream not in streams:
        streams = [settings.stream] + streams
    by = mg.estimate_units_streams(run, models, settings, streams)
    errors = {st: mg.error_table(run, by[st], t_event, burn=burn, skip=t_settle) for st in streams}
    summary = mg.stream_summary(run, by, t_event, t_settle, burn=burn)
    return SimpleNamespace(estimates=by[settings.stream], errors=errors, summary=summary)


def deciding_change(changes: dict):
    """The change of :func:`single_changes` that moves the value most (either way, by the
    size of its log factor), and its factor."""
    if not changes:
        raise ParameterError("parameter 'changes' must hold at least one change")
    best = max(changes, key=lambda k: abs(np.log(changes[k])))
    return best, float(changes[best])


def draw_summary(draws, first_seed) -> dict:
    """The numbers chapter 08's prose reads from
    :func:`pvdse_helpers.microgrid.identification_over_seeds`'s table ``draws`` (seeds
    from ``first_seed`` on), as plain Python numbers for ``glue``: ``n_ident_draws``,
    ``ident_first_seed``, ``ident_last_seed``, ``n_draws_all_complete`` (draws in which
    every unit keeps every physical term within 2 %, the table's attribute
    ``all units complete``: misses of two units may share a draw, so the per-unit
    counts do not give it), ``worst_complete`` (the fewest complete draws of any unit)
    and ``n_units_always_complete``.
    """
    n = int(draws["draws"].max())
    return {"n_ident_draws": n, "ident_first_seed": int(first_seed),
            "ident_last_seed": int(first_seed) + n - 1,
            "n_draws_all_complete": int(draws.attrs["all units complete"]),
            "worst_complete": int(draws["complete"].min()),
            "n_units_always_complete": int((draws["complete"] == draws["draws"]).sum())}
