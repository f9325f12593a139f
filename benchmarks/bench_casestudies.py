"""Execution time of the case-study chapters 05, 06 and 07, and of their main steps.

Runs each notebook with papermill, in full mode (the paper's settings) and/or fast mode,
one after the other on one core's worth of BLAS threads, and prints the wall time of
each; then times the building blocks (one identification, one filter run per record
length, one 25 s grid-resistance case). The claim records go to a temporary folder.

Usage::

    python benchmarks/bench_casestudies.py            # fast and full mode
    python benchmarks/bench_casestudies.py --mode fast
    python benchmarks/bench_casestudies.py --no-notebooks   # building blocks only
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]

CHAPTERS = ("05_sparsity_sweep", "06_noise_sweep", "07_parameter_change")


def time_notebooks(modes):
    import papermill as pm

    out = tempfile.mkdtemp(prefix="bench_casestudies_")
    os.environ["PVDSE_CLAIMS_DIR"] = os.path.join(out, "claims")
    totals = {}
    for mode in modes:
        total = 0.0
        for name in CHAPTERS:
            t0 = time.perf_counter()
            pm.execute_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"),
                                os.path.join(out, f"{name}_{mode}.ipynb"),
                                parameters=dict(fast=(mode == "fast")),
                                cwd=str(ROOT / "notebooks"), progress_bar=False)
            dt = time.perf_counter() - t0
            total += dt
            print(f"{name:22s} {mode:4s} mode: {dt:7.1f} s (including kernel start-up)")
        totals[mode] = total
        print(f"{'three chapters':22s} {mode:4s} mode: {total:7.1f} s")
    return totals


def time_blocks():
    from pvdse_helpers import studies
    from pvdse_helpers import estimate as est

    print(f"numba engine warm-up (compile or cache load): {est.warm_up():.2f} s")
    cfg = studies.CaseSettings()
    for system in SYSTEM_NAMES:
        t0 = time.perf_counter()
        train, x_meas = studies.training_data(system, 0, cfg)
        t1 = time.perf_counter()
        fit = studies.identify_record(train, x_meas, 15.0, cfg)
        t2 = time.perf_counter()
        run, y = studies.estimation_record(system, 0, cfg)
        t3 = time.perf_counter()
        res = studies.run_filter(fit.model, run, y, cfg)
        t4 = time.perf_counter()
        print(f"{system}: training record {t1 - t0:.2f} s, identification {t2 - t1:.3f} s, "
              f"2 s estimation record {t3 - t2:.2f} s, UKF {t4 - t3:.3f} s "
              f"({res.steps_per_s:,.0f} steps/s)")
        t0 = time.perf_counter()
        studies.grid_resistance_case(system, settings=cfg, progress=False)
        print(f"{system}: 25 s grid-resistance case (simulation, three filters, two "
              f"identifications): {time.perf_counter() - t0:.1f} s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("fast", "full", "both"), default="both")
    ap.add_argument("--no-notebooks", action="store_true", help="time the building blocks only")
    args = ap.parse_args(argv)
    time_blocks()
    if not args.no_notebooks:
        modes = ("fast", "full") if args.mode == "both" else (args.mode,)
        time_notebooks(modes)


if __name__ == "__main__":
    main()
