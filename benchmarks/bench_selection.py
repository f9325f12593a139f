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

with the number of features and of re-fits; then the same rule on ``--large`` samples
(default 10^6: a 100 s record) of the linear+rational library. Targets (issue 23, item 5):
the selection <= 1 s for 5,000 samples x 471 features, <= 10 s for 10^6 samples of
linear+rational, on one core (the BLAS thread variables default to 1 here).
"""
from __future__ import annotations

import argparse
import os
import sys
import warnings

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")          # one core, as the build runs the chapters

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from pvdse_helpers.identify import Algorithm1, identify  # noqa: E402
from pvdse_helpers.identify.selection import ContributionSelection  # noqa: E402
from pvdse_helpers.studies.identification_choices import variant_record  # noqa: E402
from _timing import best, best_cpu  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--library", default="paper")
    ap.add_argument("--large", type=int, default=1_000_000,
                    help="samples of the linear+rational record (0: skip it)")
    args = ap.parse_args()
    x, run, truth, st = variant_record("paper_single_stage", 0, ident_noise_std=0.1,
                                       ident_window=(args.samples + 50) * 1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # the smoothed record and the library are read, not the support: any gamma does
        fit = identify(x, run.u, run.dt, truth.state_names, truth.input_names,
                       library=args.library, selection="gamma", gamma=1e4, method="single",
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

    t_fit, c_fit, opt = best_cpu(run_fit, args.repeat)

    def run_reduce(swaps, holdout=0.3):
        o = ContributionSelection(swaps=swaps, holdout=holdout)
        o.coef_ = np.zeros((xdot.shape[1], theta.shape[1]))
        o.history_ = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            o._reduce(theta, xdot)
        return o

    t_red, c_red, _ = best_cpu(lambda: run_reduce(True), args.repeat)
    t_red0, _ = best(lambda: run_reduce(False), args.repeat)
    t_red_h, c_red_h, _ = best_cpu(lambda: run_reduce(True, holdout=0.0), args.repeat)
    t_alg, _ = best(lambda: Algorithm1(gamma=15.0, method="stls").fit(theta, xdot), args.repeat)
    print("wall time, and CPU time of this thread (the figure a loaded machine does not move)")
    print(f"ContributionSelection.fit      {t_fit:8.3f} s wall {c_fit:8.3f} s CPU  ({opt.n_passes_} re-fits, "
          f"{int((opt.coef_ != 0).sum())} terms kept)")
    print(f"  selection alone (_reduce)    {t_red:8.3f} s wall {c_red:8.3f} s CPU   target <= 1 s")
    print(f"  without the exchange step    {t_red0:8.3f} s")
    print(f"  without the held-out check   {t_red_h:8.3f} s wall {c_red_h:8.3f} s CPU")
    print(f"Algorithm1 stls, gamma 15      {t_alg:8.3f} s")
    if args.large:
        large(args.large, args.repeat)


def large(n, repeat):
    """The default rule on ``n`` samples of the linear+rational library (a record of
    ``n * 1e-4`` s of the paper's single-stage plant, sensor noise std 0.1)."""
    import time

    from pvdse_helpers import simulate as sim
    from pvdse_helpers.identify import ESTIMATION_DEFAULTS
    from pvdse_helpers.systems import PVParams, get_system

    t0 = time.perf_counter()
    st = ESTIMATION_DEFAULTS["single_stage"]
    truth = get_system("single_stage").true_model(PVParams())
    # simulate directly: the identification settings cap their window at 5 s
    run = sim.identification_run("single_stage", window=min((n + 60) * 1e-4, 100.0), settle=st.settle,
                                 seed=0, excitation=st.excitation_for(0))
    x = st.add_noise(run.x, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = identify(x, run.u, run.dt, truth.state_names, truth.input_names,
                       library="linear+rational", selection="gamma", gamma=1e4, method="single",
                       compute_cond=False)
    theta = fit.features.evaluate(fit.x, fit.u)[:n]      # at most 10^6 - 19: a 100 s record, trimmed
    xdot = fit.xdot[:n]
    print(f"\nlibrary linear+rational: {theta.shape[0]} samples x {theta.shape[1]} features "
          f"(record built in {time.perf_counter() - t0:.1f} s, not timed)")

    def run_fit():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return ContributionSelection().fit(theta, xdot)

    t_fit, c_fit, opt = best_cpu(run_fit, repeat)
    print(f"ContributionSelection.fit      {t_fit:8.3f} s wall {c_fit:8.3f} s CPU  ({opt.n_passes_} re-fits, "
          f"{int((opt.coef_ != 0).sum())} terms kept)   target <= 10 s")


if __name__ == "__main__":
    main()
