"""Claim rules of chapter 03 (observability): the ``obs.*`` claims.

The rank tests are computed by :mod:`pvdse_helpers.observability` (the ac subsystem,
:func:`~pvdse_helpers.observability.subsystem_tests` per system, the trajectory tests of
the physics and the identified models); the rules here read them and record. Each claim
is judged at the paper's own set-up (Table 1's parameters, the linearisation at the
operating point) and, by the same criterion, under the alternatives the chapter runs (the
other grid resistances, the identified model along a trajectory).
"""
from __future__ import annotations

import numpy as np


def _row(tests, subsystem, measured):
    return tests.set_index(["subsystem", "measured"]).loc[(subsystem, measured)]


def trajectory_full_rank(traj, system, measured, model="physics") -> bool | None:
    """Whether every window of the trajectory test of ``(system, model, measured)`` has
    full rank; None when the chapter did not run it."""
    r = traj.get((system, model, tuple(measured)))
    return None if r is None else bool(r.fraction_full_rank == 1.0)


def needs_vdc(tests, traj, measured, model=None) -> bool:
    """``obs.single_stage_needs_vdc`` on one evidence: observable with ``measured`` and not
    with ``[Vod, Voq]``; ``model`` None reads the linearisation (``tests``), otherwise the
    trajectory test of that model (``"identified"``, ``"physics"``)."""
    if model is None:
        return bool(_row(tests, "whole", ", ".join(measured))["observable"]) and \
            not bool(_row(tests, "whole", "Vod, Voq")["observable"])
    full, ac_only = (trajectory_full_rank(traj, "single_stage", measured, model),
                     trajectory_full_rank(traj, "single_stage", ("Vod", "Voq"), model))
    return bool(full) and ac_only is not None and not ac_only


def record_observability_claims(rec, ac, rg_tests, tests, traj, meas, rtol, seed=0, more_seeds=None):
    """Record the ``obs.*`` claims; returns the records.

    Parameters
    ----------
    ac : RankTest
        The ac subsystem with ``y = [Vod, Voq]`` at Table 1's parameters.
    rg_tests : dict
        ``{Rg: RankTest}`` of the same test at the chapter's other grid resistances.
    tests : dict
        ``{system: DataFrame}`` of :func:`pvdse_helpers.observability.subsystem_tests`.
    traj : dict
        ``{(system, model, measured): TrajectoryObservability}``.
    meas : dict
        ``{system: measured states}`` of the filter.
    rtol : float
        The relative singular-value tolerance of every rank.
    seed : int
        The identification seed of the models in ``traj``.
    more_seeds : dict, optional
        :func:`pvdse_helpers.studies.observability.identified_seeds` of the single-stage
        system on further seeds: the identified-model half of
        ``obs.single_stage_needs_vdc`` must hold on every seed.
    """
    out = []
    modes = ", ".join(f"{m:.4g}" for m in ac.unobservable_modes)
    alt = {f"Rg = {rg:g} ohm": bool(r.observable) for rg, r in rg_tests.items()}
    out.append(rec.record(
        "obs.ac_full_rank", bool(ac.observable),
        note=f"rank {ac.rank} of {ac.n} (rtol {rtol:g}) at Table 1's parameters: with Rc = Rg and Lc = Lg the "
             "current sums I1 + Io evolve on their own and never reach Vod, Voq; unobservable modes "
             f"{modes or 'none'} 1/s (−R/L ± j w0, stable). At the other grid resistances the chapter tests: "
             + ", ".join(f"{k}: rank {r.rank} of {r.n}" for k, r in
                         zip(alt, rg_tests.values())),
        alternatives=alt,
        quantity=f"rank of the ac observability matrix from Vod, Voq: {ac.rank} of {ac.n}, smallest singular "
                 f"value / largest {ac.smallest:.2g}"))
    y1 = ", ".join(meas["single_stage"])
    lin = needs_vdc(tests["single_stage"], traj, meas["single_stage"])
    phys = needs_vdc(tests["single_stage"], traj, meas["single_stage"], model="physics")
    r_ac = traj.get(("single_stage", "identified", ("Vod", "Voq")))
    per_seed = {int(seed): dict(ok=needs_vdc(tests["single_stage"], traj, meas["single_stage"], model="identified"),
                                sv=float(np.median(r_ac.smallest)) if r_ac is not None else float("nan"))}
    for s_, r in (more_seeds or {}).items():
        per_seed[int(s_)] = dict(ok=bool(r["full"] and not r["ac_only"]), sv=r["sv_ac_only"])
    ident = all(r["ok"] for r in per_seed.values())
    fails = [s_ for s_, r in per_seed.items() if not r["ok"]]
    sv = max(r["sv"] for r in per_seed.values())
    ok = bool(lin and ident)
    out.append(rec.record(
        "obs.single_stage_needs_vdc", ok,
        note=("linearised plant: observable with Vdc, not without" if lin else
              "linearised plant: the criterion fails")
             + ("; physics model along the trajectory: the same" if phys else
                "; physics model along the trajectory: the criterion fails")
             + (f"; identified model along the trajectory: the same on every one of {len(per_seed)} "
                "identification records" if ident else
                f"; identified model along the trajectory: formally observable without Vdc too on records "
                f"{', '.join(str(x) for x in fails)} of {len(per_seed)} (seeds), its fit errors making Vdc and "
                f"the current sum weakly visible in Vod, Voq (median smallest sv up to {sv:.2g})"),
        samples=[float(r["ok"]) for r in per_seed.values()],
        alternatives={"linearised plant alone": lin, "physics model along the trajectory": phys,
                      "identified model along the trajectory": ident},
        quantity=f"single-stage whole-system rank with [{y1}]: "
                 f"{int(_row(tests['single_stage'], 'whole', y1)['rank'])}, with [Vod, Voq]: "
                 f"{int(_row(tests['single_stage'], 'whole', 'Vod, Voq')['rank'])} of 7"))
    w2 = tests["two_stage"]
    r_vdc, r_ipv = _row(w2, "dc", "Vdc"), _row(w2, "dc", "Ipv")
    out.append(rec.record(
        "obs.two_stage_dc_one_of_two", bool(r_vdc["observable"]) and bool(r_ipv["observable"]),
        note=f"dc block rank {int(r_vdc['rank'])} from Vdc, {int(r_ipv['rank'])} from Ipv "
             "(the two states are coupled through (1 - d), not decoupled as the paper says)",
        quantity=f"rank of the two-stage dc block: {int(r_vdc['rank'])} from Vdc, {int(r_ipv['rank'])} from Ipv, of 2"))
    for cid, system, n in (("obs.single_stage_y567", "single_stage", 7), ("obs.two_stage_y567", "two_stage", 8)):
        ys = ", ".join(meas[system])
        r = _row(tests[system], "whole", ys)
        along = {f"{m} model along the trajectory": trajectory_full_rank(traj, system, meas[system], m)
                 for m in ("physics", "identified")}
        out.append(rec.record(
            cid, bool(r["observable"]),
            note=f"rank {int(r['rank'])} of {n}, smallest sv {r['smallest sv']:.2g} (linearisation at the "
                 "operating point); along the trajectory: "
                 + ", ".join(f"{k}: {'full rank in every window' if v else 'not full rank everywhere'}"
                             for k, v in along.items() if v is not None),
            alternatives={k: v for k, v in along.items() if v is not None},
            quantity=f"rank of the {system.replace('_', '-')} linearisation with [{ys}]: {int(r['rank'])} of {n}"))
    return out
