"""Time the contribution rule (pvdse_helpers/identify/selection.py) at the paper's size.

Run with single-threaded BLAS, as the build does:

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_selection.py

Builds the paper's full library (degree 3, sinusoids, the DC-link terms) on 5,000
samples of an excited closed-loop single-stage record with sensor noise std 0.1, and
prints the best of ``--repeat`` wall times of

* ``ContributionSelection.fit`` (pysindy's initial least squares plus the selection),
* the selection alone (``_reduce`` on the same matrix), with and without its exchange
  step (``swaps``),
* Algorithm 1's re-fit at gamma 15 (``identify.Algorithm1``), for comparison,

with the number of features and of re-fits. Target: the selection <= 1 s on one core.
"""
from __future__ import annotations

import argparse
import os
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from pvdse_helpers.identify import Algorithm1, identify  # noqa: E402
from pvdse_helpers.identify.selection import ContributionSelection  # noqa: E402
from pvdse_helpers.studies.identification_choices import variant_record  # noqa: E402
from _timing import best  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--library", default="paper")
    args = ap.parse_args()
    x, run, truth, st = variant_record("paper_single_stage", 0, ident_noise_std=0.1,
                                       window=(args.samples + 50) * 1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = identify(x, run.u, run.dt, truth.state_names, truth.input_names,
                       library=args.library, selection="gamma", gamma=1e15, method="single",
                       compute_cond=False)
    theta = fit.features.evaluate(fit.x, fit.u)[: args.samples]
    xdot = fit.xdot[: args.samples]
    print(f"library {args.library}: {theta.shape[0]} samples x {theta.shape[1]} features, "
          f"{xdot.shape[1]} equations; OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")

    def run_fit():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return ContributionSelection().fit(theta, xdot)

    t_fit, opt = best(run_fit, args.repeat)

    def run_reduce(swaps):
        o = ContributionSelection(swaps=swaps)
        o.coef_ = np.zeros((xdot.shape[1], theta.shape[1]))
        o.history_ = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            o._reduce(theta, xdot)
        return o

    t_red, _ = best(lambda: run_reduce(True), args.repeat)
    t_red0, _ = best(lambda: run_reduce(False), args.repeat)
    t_alg, _ = best(lambda: Algorithm1(gamma=15.0, mode="stls").fit(theta, xdot), args.repeat)
    print(f"ContributionSelection.fit      {t_fit:8.3f} s  ({opt.n_passes_} re-fits, "
          f"{int((opt.coef_ != 0).sum())} terms kept)")
    print(f"  selection alone (_reduce)    {t_red:8.3f} s   target <= 1 s")
    print(f"  without the exchange step    {t_red0:8.3f} s")
    print(f"Algorithm1 stls, gamma 15      {t_alg:8.3f} s")


if __name__ == "__main__":
    main()
