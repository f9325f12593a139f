"""Steps per second of the UKF: filterpy's UnscentedKalmanFilter, the numba engine, and the batched engine.

Both run the same filter (7-state single-stage model, y = [Vod, Voq, Vdc], R = 1e-2 I)
on the same record in one process. The numba engine is compiled (or loaded from
numba's cache) before timing. filterpy is timed with two transition functions: the
FeatureModel (what the data-driven filter uses) and the plant's own vectorised numpy
right-hand side (the cheapest Python fx); the ratio is taken against the faster one.
Each figure is the best of ``--repeat`` runs (as ``timeit`` reports), because the
machine is shared and a single run measures the neighbours as much as the filter.

The batched engine (``run_ukf_batch``) runs ``--batch`` independent filters (one noise
seed each) in one call, in parallel threads (``NUMBA_NUM_THREADS``);
its figure is the filter-steps of all filters per second of the compiled loop's wall
time (validation, output allocation and health verdicts excluded, as for the single
engine's figure).

Usage: ``python benchmarks/bench_ukf.py [--steps-filterpy 2000] [--steps-numba 200000]
[--batch 8] [--steps-batch 50000]``
"""
from __future__ import annotations

import argparse
import os
import time
import warnings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pvdse_helpers.estimate import (UKFSettings, make_filterpy_ukf, run_ukf,  # noqa: E402
                                    run_ukf_batch, warm_up)
from pvdse_helpers.features import FeatureModel  # noqa: E402
from pvdse_helpers.systems import PVParams, get_system, single_stage  # noqa: E402


def record(N, seed=0):
    p = PVParams()
    A, B = single_stage.linear_ac(p)
    u0 = np.array([830.0, 300.0, 800.0, 0.0, p.w0, 0.0])
    xa = -np.linalg.solve(A, B @ u0)
    u0[5] = 1.5 * (xa[4] * xa[2] + xa[5] * xa[3]) / 1500.0
    x0 = np.r_[xa, 1500.0]
    t = np.arange(N) * 1e-4
    u = np.tile(u0, (N, 1))
    u[:, 0] += 5 * np.sin(2 * np.pi * 50 * t)
    rng = np.random.default_rng(seed)
    y = np.tile(x0[4:7], (N, 1)) + rng.normal(0, 0.1, (N, 3))
    return t, u, y, x0


def time_filterpy(fx_kind, N, repeat=3):
    sysm = get_system("single_stage")
    m = sysm.true_model(PVParams())
    t, u, y, x0 = record(N)
    s = UKFSettings(Q=1e-4)
    ukf = make_filterpy_ukf(m, x0, np.eye(7), s)
    if fx_kind == "plant":
        def fx(x, dt, u):
            return x + dt * sysm.rhs(x, u)
    else:
        fx = ukf._pvdse_fx
    best = 0.0
    for _ in range(repeat):
        ukf.x, ukf.P = x0.copy(), np.eye(7)
        t0 = time.perf_counter()
        for k in range(1, N):
            ukf.predict(fx=fx, u=u[k - 1])
            ukf.update(y[k])
            ukf.P = 0.5 * (ukf.P + ukf.P.T)
        best = max(best, (N - 1) / (time.perf_counter() - t0))
    return best


def main(argv=None):
    # the benchmark's record is noise around an operating point, not the model's truth:
    # its health verdicts (FilterHealthWarning) say so and are not what is measured here
    warnings.simplefilter("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps-filterpy", type=int, default=2000)
    ap.add_argument("--steps-numba", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--steps-batch", type=int, default=50_000)
    ap.add_argument("--skip-filterpy", action="store_true")
    a = ap.parse_args(argv)
    load = warm_up()
    print(f"numba engine compile/load (excluded from timing): {load:.2f} s")
    m: FeatureModel = get_system("single_stage").true_model(PVParams())
    t, u, y, x0 = record(a.steps_numba)
    numba_rate = max(run_ukf(m, t, u, y, x0, np.eye(7), UKFSettings(Q=1e-4), engine="numba",
                             progress=False).steps_per_s for _ in range(a.repeat))
    print(f"numba engine              : {numba_rate:12.0f} steps/s  ({1e6 / numba_rate:8.2f} us/step, {a.steps_numba} steps)")
    batch_rate, cpu_rate, threads = time_batch(m, a.batch, a.steps_batch, a.repeat)
    print(f"batched: {batch_rate:.0f} filter-steps/s  ({a.batch} filters x {a.steps_batch} steps, "
          f"{threads} threads, {batch_rate / numba_rate:.2f} x the single engine)")
    # on a shared machine the wall-clock figure measures the neighbours too: the CPU time
    # the batch got, and the load while it ran, say how much
    print(f"batched per CPU-second: {cpu_rate:.0f} filter-steps (whole calls, all threads); "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if a.skip_filterpy:
        return
    fp_model = time_filterpy("model", a.steps_filterpy, a.repeat)
    fp_plant = time_filterpy("plant", a.steps_filterpy, a.repeat)
    fp = max(fp_model, fp_plant)
    print(f"filterpy, FeatureModel fx : {fp_model:12.0f} steps/s  ({1e6 / fp_model:8.1f} us/step, {a.steps_filterpy} steps)")
    print(f"filterpy, plant numpy fx  : {fp_plant:12.0f} steps/s  ({1e6 / fp_plant:8.1f} us/step, {a.steps_filterpy} steps)")
    print(f"best of {a.repeat} runs each")
    print(f"paper horizon 25 s at dt = 1e-4 s: numba {250_000 / numba_rate:.2f} s, filterpy {250_000 / fp:.0f} s")
    print(f"speed-up ratio: {numba_rate / fp:.0f}")


def time_batch(model, B, N, repeat=3):
    """Best filter-steps/s of ``B`` filters over ``N`` steps in one batched call (wall
    time of the compiled loops), best filter-steps per CPU-second of the whole calls,
    and the number of threads."""
    import numba

    t, u, _, x0 = record(N)
    y = np.stack([record(N, seed=s)[2] for s in range(B)])
    x0s = np.tile(x0, (B, 1))
    s = UKFSettings(Q=1e-4)
    run_ukf_batch(model, t[:3], u[:3], y[:, :3], x0s, np.eye(7), s, progress=False)  # compile/load
    best = best_cpu = 0.0
    for _ in range(repeat):
        c0 = time.process_time()
        res = run_ukf_batch(model, t, u, y, x0s, np.eye(7), s, progress=False)
        best_cpu = max(best_cpu, B * (N - 1) / (time.process_time() - c0))
        # the compiled loop's wall time (as the single engine's figure), split over the filters
        best = max(best, B * (N - 1) / sum(r.elapsed_s for r in res))
    return best, best_cpu, min(B, numba.config.NUMBA_NUM_THREADS)


if __name__ == "__main__":
    main()
