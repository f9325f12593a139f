"""The coefficient bootstrap of an identification: its cost, and which resampling gives
the right spread.

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_uncertainty.py [--n-models 100] [--draws 20]

The record: the paper's single-stage plant, identified with
``ESTIMATION_DEFAULTS["single_stage"]`` (``identify_system("single_stage", seed=0)``). Prints
the wall and CPU time of :func:`pvdse_helpers.identify.coefficient_uncertainty` at
``--n-models`` resamples for each resampling scheme, with the support re-selected and with
it fixed. Then the check of the spread: the same noise-free run with ``--draws`` other
sensor-noise draws (seeds 1, 2, ...) gives each coefficient's actual spread; the ratio of
each scheme's bootstrap std to it, over the terms every draw keeps, is printed (1 is right,
below 1 the bootstrap is too optimistic).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import best_cpu      # beside this script (its folder is on the path when run)

from pvdse_helpers import identify as idf
from pvdse_helpers.systems import get_system


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n-models", type=int, default=100)
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    s = idf.ESTIMATION_DEFAULTS["single_stage"]
    S = get_system("single_stage")
    t0 = time.perf_counter()
    fit, run = idf.identify_system("single_stage", settings=s, seed=0)
    print(f"record: {len(fit.x)} regression rows, {len(fit.features)} features, "
          f"{int(fit.support.sum())} kept terms (simulated and identified in "
          f"{time.perf_counter() - t0:.1f} s)")
    wall, cpu, _ = best_cpu(lambda: s.identify(s.add_noise(run.x, 0), run.u, run.dt, S.states, S.inputs),
                            a.repeat)
    print(f"identify once (for scale): {wall:.3f} s wall, {cpu:.3f} s CPU")

    out = {}
    for resampling in ("blocks", "rows"):
        for reselect in (True, False):
            wall, cpu, cu = best_cpu(lambda: idf.coefficient_uncertainty(
                fit, a.n_models, resampling=resampling, reselect=reselect, seed=0, progress=False),
                a.repeat)
            out[resampling, reselect] = cu
            print(f"coefficient_uncertainty n_models={a.n_models} resampling={resampling:6s} "
                  f"reselect={reselect!s:5s} (block {cu.block}): {wall:.3f} s wall, {cpu:.3f} s CPU")

    xis = []
    for k in range(1, a.draws + 1):
        f = s.identify(s.add_noise(run.x, k), run.u, run.dt, S.states, S.inputs, compute_cond=False)
        xis.append(f.model.xi)
    xis = np.array(xis)
    always = fit.support & (xis != 0).all(axis=0)
    actual = xis.std(axis=0, ddof=1)[always]
    print(f"actual spread: std over {a.draws} sensor-noise draws of the {int(always.sum())} terms "
          "kept in every draw")
    for (resampling, reselect), cu in out.items():
        ratio = cu.std[always] / actual
        low_incl = int((cu.inclusion[fit.support] < 0.9).sum())
        print(f"  {resampling:6s} reselect={reselect!s:5s}: bootstrap std / actual std median "
              f"{np.median(ratio):.2f} (range {ratio.min():.2f} to {ratio.max():.2f}); "
              f"kept terms with inclusion < 0.9: {low_incl}")


if __name__ == "__main__":
    main()
