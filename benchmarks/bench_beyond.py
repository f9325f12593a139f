"""Identification beyond the paper: the book's rules beside pysindy's on the book's 8 plants
and pysindy's standard systems, over noise, sample interval and record length.

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_beyond.py [--quick]

The science is in :mod:`pvdse_helpers.studies.benchmark` (systems, sweep, scoring). For
each system and held-out seed the sweep moves one axis at a time around the base record:
noise std (the plants: in A or V; pysindy's systems: as a fraction of each state's std),
sample interval (multiples of the base) and record length (multiples of the base), the
interval and length at the family's base noise. Every method is fitted on the same library
matrix and derivative of each record, but the integral candidate
(``integral_contribution``), which integrates the same library of the record's raw samples.

Prints, per axis, the exact-support rate and the success rate (exact support and every
true coefficient within 5 %) of each method on each system, over seeds, and the largest
relative coefficient error, the same per family (the exact-support rate over every system
and seed of the family and the largest relative error), then the frontier (success rate
over every system of a family), and writes every record's row to
``build/benchmarks/beyond.csv`` and the tables to ``build/benchmarks/beyond.json``.

``--quick``: three plants, pysindy's five systems, one seed, three noise levels, two
intervals and two lengths (about two minutes on one core). ``--noises``, ``--intervals``
and ``--lengths`` replace the sweep's levels of one axis.
"""
from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import pandas as pd

from pvdse_helpers.studies import benchmark as B

OUT = Path(__file__).resolve().parents[1] / "build" / "benchmarks"
FAMILIES = {"pv": "the book's plants", "ode": "pysindy's systems"}


def _table(summary, axis):
    """Exact-support rate / success rate / largest relative error per system (rows) and
    method (columns) at each level."""
    s = summary.assign(cell=[f"{x:.2f}/{r:.2f} {e:6.2g}" for x, r, e in
                             zip(summary.exact_rate, summary.success_rate, summary.max_rel_error)])
    return s.pivot_table(index=["system", axis], columns="method", values="cell", aggfunc="first",
                         sort=False)


def _family_table(summary, axis):
    """Exact-support rate over every system and seed of a family / largest relative error,
    per family and level (rows) and method (columns)."""
    g = summary.assign(n_exact=summary.exact_rate * summary.records).groupby(
        ["family", axis, "method"], sort=False)
    t = g.agg(records=("records", "sum"), n_exact=("n_exact", "sum"), err=("max_rel_error", "max"))
    cells = [f"{x / n:.2f} {e:6.2g}" for x, n, e in zip(t.n_exact, t.records, t.err)]
    return t.assign(cell=cells).reset_index().pivot_table(index=["family", axis], columns="method",
                                                          values="cell", aggfunc="first", sort=False)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a small sweep (about two minutes)")
    ap.add_argument("--seeds", type=int, default=2, help="held-out seeds per system (from 9)")
    ap.add_argument("--systems", nargs="*", default=None, help=f"names of {list(B.BENCHMARK_SYSTEMS)}")
    ap.add_argument("--methods", nargs="*", default=None, help=f"names of {list(B.BENCHMARK_METHOD_WORDS)}")
    ap.add_argument("--noises", nargs="*", type=float, default=None, help="noise levels (default: the sweep's)")
    ap.add_argument("--intervals", nargs="*", type=int, default=None, help="sample intervals (default: the sweep's)")
    ap.add_argument("--lengths", nargs="*", type=float, default=None, help="record lengths (default: the sweep's)")
    ap.add_argument("--out", default=str(OUT), help="folder of the CSV and JSON results")
    args = ap.parse_args()
    if args.quick:
        systems = ["paper_single_stage", "single_stiff_ac", "two_50hz", *B.ODE_SYSTEMS]
        kw = dict(seeds=[B.HELD_OUT_SEED], noises=(0.0, 0.3, 1.0), intervals=(1, 5), lengths=(0.5, 1.0))
    else:
        systems = list(B.BENCHMARK_SYSTEMS)
        kw = dict(seeds=list(range(B.HELD_OUT_SEED, B.HELD_OUT_SEED + args.seeds)))
    for axis in ("noises", "intervals", "lengths"):
        if getattr(args, axis) is not None:
            kw[axis] = tuple(getattr(args, axis))
    systems = args.systems or systems
    methods = args.methods or list(B.PEERS + B.CANDIDATES)
    print(f"systems {systems}\nmethods {methods}\nseeds {kw['seeds']}; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    warnings.simplefilter("ignore")      # SupportWarnings of failing records: the tables count them
    t0 = time.perf_counter()
    df = B.run_benchmark(systems=systems, methods=methods, **kw)
    wall = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "beyond.csv", index=False)
    tables = {}
    with pd.option_context("display.width", 250, "display.max_columns", 20, "display.max_rows", 500):
        for axis, unit in (("noise", "std [A or V] for the plants, fraction of each state's std otherwise"),
                           ("interval", "multiple of the base interval"), ("length", "multiple of the base length")):
            summ = B.summarise(df, axis)
            tables[axis] = summ.to_dict(orient="records")
            print(f"\n=== {axis} ({unit}): exact-support rate / success rate over seeds, "
                  "largest relative error ===")
            print(_table(summ, axis).to_string())
            print(f"\n--- {axis}, per family: exact-support rate over every system and seed, "
                  "largest relative error ---")
            print(_family_table(summ, axis).to_string())
            for fam in ("pv", "ode"):
                fr = B.frontier(df, axis, family=fam)
                if len(fr):
                    print(f"\n--- frontier, {FAMILIES[fam]}: success rate over every system and seed ---")
                    print(fr.round(2).to_string())
                    tables[f"frontier_{axis}_{fam}"] = fr.reset_index().to_dict(orient="records")
        times = df.groupby(["family", "method"]).seconds.median().unstack(0)
        print("\n=== median wall time per record and method [s] ===")
        print(times.round(3).to_string())
    (out / "beyond.json").write_text(json.dumps(dict(systems=systems, methods=methods, wall_seconds=wall,
                                                     records=int(len(df) / max(len(methods), 1)),
                                                     tables=tables), indent=1, default=float))
    print(f"\n{len(df) // max(len(methods), 1)} records in {wall:.0f} s wall; results in {out}")


if __name__ == "__main__":
    main()
