"""Steps per second of the UKF: filterpy's UnscentedKalmanFilter against the numba engine.

Both run the same filter (7-state single-stage model, y = [Vod, Voq, Vdc], R = 1e-2 I)
on the same record in one process. The numba engine is compiled (or loaded from
numba's cache) before timing. filterpy is timed with two transition functions: the
FeatureModel (what the data-driven filter uses) and the plant's own vectorised numpy
right-hand side (the cheapest Python fx); the ratio is taken against the faster one.
Each figure is the best of ``--repeat`` runs (as ``timeit`` reports), because the
machine is shared and a single run measures the neighbours as much as the filter.

Usage: ``python benchmarks/bench_ukf.py [--steps-filterpy 2000] [--steps-numba 200000]``
"""
from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pvdse_helpers.estimate import UKFSettings, make_filterpy_ukf, run_ukf, warm_up  # noqa: E402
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
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps-filterpy", type=int, default=2000)
    ap.add_argument("--steps-numba", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    load = warm_up()
    print(f"numba engine compile/load (excluded from timing): {load:.2f} s")
    m: FeatureModel = get_system("single_stage").true_model(PVParams())
    t, u, y, x0 = record(a.steps_numba)
    numba_rate = max(run_ukf(m, t, u, y, x0, np.eye(7), UKFSettings(Q=1e-4), engine="numba",
                             progress=False).steps_per_s for _ in range(a.repeat))
    fp_model = time_filterpy("model", a.steps_filterpy, a.repeat)
    fp_plant = time_filterpy("plant", a.steps_filterpy, a.repeat)
    fp = max(fp_model, fp_plant)
    print(f"filterpy, FeatureModel fx : {fp_model:12.0f} steps/s  ({1e6 / fp_model:8.1f} us/step, {a.steps_filterpy} steps)")
    print(f"filterpy, plant numpy fx  : {fp_plant:12.0f} steps/s  ({1e6 / fp_plant:8.1f} us/step, {a.steps_filterpy} steps)")
    print(f"best of {a.repeat} runs each")
    print(f"numba engine              : {numba_rate:12.0f} steps/s  ({1e6 / numba_rate:8.2f} us/step, {a.steps_numba} steps)")
    print(f"paper horizon 25 s at dt = 1e-4 s: numba {250_000 / numba_rate:.2f} s, filterpy {250_000 / fp:.0f} s")
    print(f"speed-up ratio: {numba_rate / fp:.0f}")


if __name__ == "__main__":
    main()
