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
intervals and two lengths (48 records; 757 s wall for all 17 methods on the shared
two-core machine, 2026-12-24). ``--noises``, ``--intervals`` and ``--lengths`` replace the
sweep's levels of one axis.

Candidates for a default rule (``CANDIDATES``; none adopted)
-------------------------------------------------------------
* ``ensemble_contribution``: pysindy's ``EnsembleOptimizer`` bagging rows around
  ``ContributionSelection`` (20 bags), support the terms kept in at least half the bags
  (``INCLUSION``), least squares on it; ``ensemble_integral`` the same on the integral
  regression's rows.
* ``integral_contribution``: the contribution rule on the integral (weak) regression of the
  raw samples (``identify/integral.py``).
* ``cv_contribution``, ``cv_integral``: the Savitzky-Golay window (order 3, pysindy's
  ``SmoothedFiniteDifference``; 0, 7, 11, 21, 51, 101, 201 samples, those up to a tenth of
  the record) chosen per record by scikit-learn's ``TimeSeriesSplit`` (3 folds), scored
  by the held-out raw increments (``benchmark.smoothing_cv``), for the derivative's rule
  and for the integral rule on the smoothed states; ``cv_either`` the one of the two with
  the higher held-out score.
* ``multi_contribution``, ``multi_integral``: three records of the same condition (the
  record and two more trajectories: the plants' other excitation and noise draws, pysindy's
  systems from other initial states), their rows stacked as a multiple-trajectory fit
  stacks them. Three times the data of the others.
* ``tls_contribution``: the contribution rule's support, total least squares coefficients.

Measured 2026-12-24 at commit 2f623c7 (the code of the candidates as first measured at
65541f9, with ``cv_either`` added), held-out seeds 9 and 10, every plant and every one of
pysindy's systems, one axis at a time::

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bench_beyond.py --seeds 2 \
        --systems <the 8 plants> --noises 1.0 3.0 --intervals 5 10 --lengths 1.0
    ... --systems <the 8 plants> --noises 0.3 --intervals 1 --lengths 1.0
    ... --systems <pysindy's 5> --noises 0.3 1.0 --intervals 5 10 --lengths 1.0
    ... --systems <pysindy's 5> --noises 0.1 --intervals 1 --lengths 1.0

Successes (exact support, every true coefficient within 5 %) and, in brackets, exact
supports, of 16 plant records (noise std [A or V] / interval, multiple of 1e-4 s) and of
10 records of pysindy's systems (noise as a fraction of each state's std / multiple of
the base interval; columns ``pv`` the plants, ``ode`` pysindy's systems). The best peer is
the pysindy peer with the most successes (ties: the first of ``PEERS``); the base noise is
0.1 for the plants and 0.01 for pysindy's systems:

=====================  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========
method                 pv 0.1/1    pv 0.3/1    pv 1/1      pv 3/1      pv 0.1/5    pv 0.1/10   ode .01/1   ode 0.1/1   ode 0.3/1   ode 1/1     ode .01/5   ode .01/10
=====================  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========
best peer              0 (0)       0 (0)       0 (0)       0 (0)       0 (0)       0 (0)       8 (8)       2 (2)       1 (2)       0 (0)       5 (6)       1 (2)
contribution           14 (14)     0 (0)       0 (0)       0 (0)       6 (7)       3 (4)       4 (4)       0 (0)       0 (0)       0 (0)       8 (10)      4 (6)
ensemble_contribution  15 (15)     0 (0)       0 (0)       0 (0)       7 (8)       3 (3)       4 (4)       0 (0)       0 (0)       0 (0)       8 (10)      4 (6)
integral_contribution  16 (16)     6 (7)       0 (0)       0 (0)       7 (8)       1 (3)       10 (10)     4 (4)       2 (2)       0 (0)       9 (10)      7 (10)
ensemble_integral      16 (16)     6 (7)       0 (0)       0 (0)       7 (8)       1 (3)       10 (10)     4 (4)       2 (2)       0 (0)       9 (10)      7 (10)
cv_contribution        15 (15)     3 (4)       0 (0)       0 (0)       11 (11)     4 (6)       10 (10)     4 (4)       1 (4)       0 (0)       9 (10)      6 (9)
cv_integral            15 (15)     8 (9)       0 (2)       0 (0)       6 (7)       1 (3)       10 (10)     7 (10)      3 (4)       0 (2)       9 (10)      6 (9)
cv_either              16 (16)     6 (7)       0 (1)       0 (0)       9 (10)      4 (6)       10 (10)     6 (9)       3 (4)       0 (2)       9 (10)      6 (9)
multi_contribution     16 (16)     2 (2)       0 (0)       0 (0)       11 (13)     5 (9)       4 (4)       0 (0)       0 (0)       0 (0)       8 (9)       4 (8)
multi_integral         16 (16)     9 (11)      0 (0)       0 (0)       12 (13)     4 (6)       10 (10)     4 (4)       2 (2)       0 (0)       10 (10)     9 (10)
tls_contribution       14 (14)     0 (0)       0 (0)       0 (0)       5 (7)       2 (4)       3 (4)       0 (0)       0 (0)       0 (0)       9 (10)      4 (6)
=====================  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========  ==========

(The best peer is ``stlsq_cv`` but at pysindy's systems' noise 0.1, ``ssr``, and interval
10, ``stlsq_0.1``; on the plants no peer has the exact support on any of these records.)

No candidate meets issue 23's targets: at the plants' noise std 1.0 none succeeds on any
record (``cv_integral`` has 2 exact supports of 16, the largest relative errors 0.057 and
0.16), at noise std 3.0 none has an exact support, and at dt 5e-4 the best,
``multi_integral``, succeeds on 12 of 16 (both seeds of ``single_high_power`` and of
``single_stiff_ac`` fail). Where each first fails (success on every record up to):

* plants, noise: ``integral_contribution``, ``ensemble_integral``, ``cv_either``,
  ``multi_contribution``, ``multi_integral`` hold at 0.1 (the lowest level of these runs)
  and fail at 0.3; the contribution
  rule, its ensemble, ``cv_contribution``, ``cv_integral`` and ``tls_contribution`` fail
  some record already at 0.1;
* plants, interval: every candidate fails at 5x (dt 5e-4);
* pysindy's systems, noise: the integral rule, its ensemble, both cross-validated rules,
  ``cv_either`` and ``multi_integral`` hold at 0.01 and fail at 0.1 (best ``cv_integral``,
  7 of 10); the contribution rule, its ensemble, ``multi_contribution`` and
  ``tls_contribution`` fail at 0.01;
* pysindy's systems, interval: ``multi_integral`` holds at 5x and fails at 10x (9 of 10);
  every other candidate fails at 5x.

Against the peers, record by record: on no record of these runs does any pysindy peer
succeed where ``integral_contribution``, ``cv_contribution``, ``cv_integral``,
``cv_either`` or ``multi_integral`` fails (``multi_contribution`` fails on 10 such
records). ``cv_either`` is not the better of its two: its held-out score picks the
derivative's rule where the integral's was right and the reverse (plants at noise 0.3:
6 against ``cv_integral``'s 8; at interval 5: 9 against ``cv_contribution``'s 11). Total
least squares on the selected support keeps the rule's support and moves its successes by
one either way (the plants at the base 14 as the rule's, at interval 5 5 against 6;
pysindy's systems at the base 3 against 4, at interval 5 9 against 8). Median time per
plant record: the cross-validated rules 2.8-2.9 s (``cv_either`` 5.4 s), the ensembles
2.7-2.8 s, ``multi_*`` 0.6-0.7 s with the two extra records built, the contribution rule
0.13 s.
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
    """Exact-support rate / success rate over every system and seed of a family, largest
    relative error, per family and level (rows) and method (columns)."""
    g = summary.assign(n_exact=summary.exact_rate * summary.records,
                       n_success=summary.success_rate * summary.records).groupby(
        ["family", axis, "method"], sort=False)
    t = g.agg(records=("records", "sum"), n_exact=("n_exact", "sum"), n_success=("n_success", "sum"),
              err=("max_rel_error", "max"))
    cells = [f"{x / n:.2f}/{r / n:.2f} {e:6.2g}" for x, r, n, e in zip(t.n_exact, t.n_success, t.records, t.err)]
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
            print(f"\n--- {axis}, per family: exact-support rate / success rate over every system "
                  "and seed, largest relative error ---")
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
