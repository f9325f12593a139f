"""Time chapter 12's benchmark sweep (``studies.benchmark.run_benchmark``) with scikit-learn's
per-call checks and without them (``lean_checks``: its switches off and pysindy's optimizers
on ``identify.lean``'s ridge regression and least squares); print figures per method.

Usage: python benchmarks/bench_chapter12.py [--systems paper_two_stage lorenz] [--repeat 1]

Both runs sweep the chapter's conditions at the paper's settings (noise 0-3, intervals 1-10,
lengths 0.5 and 1) on one seed with the chapter's methods, BLAS on one thread. The script
prints each run's wall and CPU time, the methods' summed fit seconds, and whether the two
runs' results (every column but the times) are the same.

Measured on 2026-12-25 at commit f2aad74 (paper_two_stage and lorenz, 152 fits on 19
records), with other work on the machine, so the CPU times are the figures to compare:
with scikit-learn's checks 63.8 s wall, 61.8 CPU-s (stlsq_cv 20.7 s, ssr 19.5 s, ensemble
15.2 s, frols 5.1 s); with lean checks 49.2 s wall, 36.9 CPU-s (14.8, 14.3, 12.4, 5.4 s);
the same results.

Measured on 2026-12-25, one session, the machine otherwise idle: at 2910aa5 (lean checks:
scikit-learn's switches only) 45.5 CPU-s with the checks, 31.9 CPU-s lean (stlsq_cv 9.92 s,
ssr 9.39 s, ensemble 7.95 s, frols 3.02 s); with pysindy's optimizers also calling the lean
ridge regression (``pvdse_helpers.identify.lean``) 42.4 and 20.0 CPU-s (stlsq_cv 6.45 s,
ensemble 5.18 s, ssr 4.59 s, frols 2.41 s); with the unbiasing refits on
``LeanLinearRegression`` too 43.9 and 17.3 CPU-s (stlsq_cv 4.90 s, ssr 4.56 s, ensemble
4.14 s, frols 2.37 s); the same results each time.
"""
import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from pvdse_helpers.config.chapters import IDENTIFICATION_BENCHMARK  # noqa: E402
from pvdse_helpers.studies import benchmark as B  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--systems", nargs="*", default=["paper_two_stage", "lorenz"])
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args()
    knobs = {k.name: k.default for k in IDENTIFICATION_BENCHMARK.knobs}
    kw = dict(systems=a.systems, methods=knobs["bench_methods"], seeds=[B.HELD_OUT_SEED],
              noises=knobs["noise_levels"], intervals=knobs["intervals"], lengths=knobs["lengths"],
              progress=False)
    frames = {}
    for lean in (False, True):
        walls, cpus = [], []
        for _ in range(a.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            df = B.run_benchmark(lean=lean, **kw)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        frames[lean] = df
        label = "lean checks" if lean else "scikit-learn's checks"
        print(f"{label:<22} wall {min(walls):6.1f} s  CPU {min(cpus):6.1f} s  "
              f"({len(df)} fits on {df[['system', 'noise', 'interval', 'length']].drop_duplicates().shape[0]} records)")
        per = df.groupby("method").seconds.sum().sort_values(ascending=False)
        print("   " + ", ".join(f"{m} {v:.2f} s" for m, v in per.items()))
    same = frames[False].drop(columns="seconds").equals(frames[True].drop(columns="seconds"))
    print("same results:", "yes" if same else "NO")


if __name__ == "__main__":
    main()
