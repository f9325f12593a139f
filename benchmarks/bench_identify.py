"""Time identification at the paper's size (5000 samples, dt = 1e-4 s) per library.

Run with single-threaded BLAS, as the build does:

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_identify.py

Prints, per library and variant, the number of features, the best of ``--repeat`` wall
times of ``identify`` (Savitzky-Golay derivative, Algorithm 1 in both modes) with and
without the two condition-number SVDs, and the time of one pysindy ``predict`` call
against the exported evaluator on 15 sigma points. The data are smooth random
trajectories around the operating point (timing does not depend on their physics).
"""
from __future__ import annotations

import argparse
import os
import warnings

import numpy as np
from scipy.interpolate import CubicSpline


from pvdse_helpers.identify import identify  # noqa: E402
from pvdse_helpers.systems import PVParams, get_system  # noqa: E402
from _timing import best  # noqa: E402


def data(n, dt, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    tk = np.linspace(0, t[-1], 60)

    def sig(c, a):
        return np.column_stack([ci + ai * CubicSpline(tk, rng.standard_normal(60))(t)
                                for ci, ai in zip(c, a)])

    x = sig([20, 0, 20, 0, 325, 0, 1500], [5, 5, 5, 5, 20, 20, 30])
    u = sig([330, 10, 325, 0, 377, 20], [20, 20, 10, 10, 0, 3])
    s = get_system("single_stage")
    x = x + rng.normal(0, 0.1, x.shape)
    return x, u, s


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    dt = 1e-4
    x, u, s = data(args.samples, dt)
    print(f"identify: {args.samples} samples, OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, best of {args.repeat}")
    print(f"{'library':<18} {'cond.':<5} {'method':<7} {'L':>4} {'fit [s]':>8} "
          f"{'fit+cond [s]':>12} {'predict [ms]':>12} {'evaluator [ms]':>14}")
    warnings.simplefilter("ignore", UserWarning)
    for lib in ("linear+rational", "poly2+rational", "paper"):
        for conditioned in (False, True):
            for method in ("single", "stls"):
                kw = dict(library=lib, selection="gamma", gamma=8.0, method=method, conditioned=conditioned,
                          savgol_window=21, savgol_order=3)
                t_fit, fit = best(lambda: identify(x, u, dt, s.states, s.inputs,
                                                   compute_cond=False, **kw), args.repeat)
                t_all, _ = best(lambda: identify(x, u, dt, s.states, s.inputs, **kw), 1)
                xs, us = x[:15], u[:15]
                t_pred, _ = best(lambda: fit.predict_pysindy(xs[:1], us[:1]), args.repeat)
                t_eval, _ = best(lambda: fit.rhs(xs, us), args.repeat)
                print(f"{lib:<18} {str(conditioned):<5} {method:<7} {len(fit.features):>4} "
                      f"{t_fit:>8.3f} {t_all:>12.3f} {1e3 * t_pred:>12.2f} {1e3 * t_eval:>14.3f}")


if __name__ == "__main__":
    main()
