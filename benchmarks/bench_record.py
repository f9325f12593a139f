"""A user's record at scale: 10^6 rows (100 s at 1e-4 s) through chapter 11's phases.

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_record.py [--seconds 100]

Simulates the sample plant (``studies.own_record.sample_plant``) for ``--seconds`` with the
estimation excitation, writes it as a record CSV with sensor noise (not timed), then
prints the wall time, the CPU time and the peak memory of each phase: loading and
checking the file (``record.read_record``), identification of the first 62.5 %
(Algorithm 1 re-fitted at gamma 15), and the UKF on the held-out part (compiled engine,
compiled once beforehand, as in a build).
"""
from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
import tracemalloc
import warnings

import numpy as np

from pvdse_helpers import estimate as est
from pvdse_helpers import identify as idf
from pvdse_helpers import simulate as sim
from pvdse_helpers.record import read_record, write_record
from pvdse_helpers.studies import own_record as study
from pvdse_helpers.systems import get_system


def phase(name, fn):
    tracemalloc.start()
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    w, c = time.perf_counter() - w0, time.process_time() - c0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"{name:<34s} {w:8.2f} s wall {c:8.2f} s CPU   peak {peak / 2 ** 20:8.1f} MiB (Python heap)")
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=100.0)
    a = ap.parse_args()
    system, params, op, ctrl = study.sample_plant()
    S = get_system(system)
    s = idf.ESTIMATION_DEFAULTS[system]
    run = sim.identification_run(system, params=params, window=a.seconds, settle=s.settle, seed=1,
                                 excitation=s.excitation_for(1), operating_point=op, controller=ctrl)
    x = run.x + np.random.default_rng(1).normal(0, 0.1, run.x.shape)
    path = os.path.join(tempfile.mkdtemp(), "big.csv")
    write_record(path, run.t - run.t[0], {**{n: x[:, j] for j, n in enumerate(S.states)},
                                          **{n: run.u[:, j] for j, n in enumerate(S.inputs)}}, S.units)
    print(f"record: {len(run.t)} rows, {os.path.getsize(path) / 2 ** 20:.0f} MiB of CSV")
    rec = phase("load and check", lambda: read_record(path, S.states, S.inputs, S.measured))
    fit_part, held = rec.split(0.625)
    cfg = type("Cfg", (), dict(library="linear+rational", selection="gamma", gamma=15.0, savgol_window=51))
    fit = phase(f"identify ({len(fit_part)} rows)", lambda: study.fit_record(fit_part, study.ident_settings(cfg)))
    est.warm_up()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res, _ = phase(f"UKF ({len(held)} steps)", lambda: study.filter_record(fit.model, fit_part, held, 1e-2))
    print(f"UKF rate: {(len(held) - 1) / res.elapsed_s:,.0f} steps/s;  process peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 10:.0f} MiB")


if __name__ == "__main__":
    main()
