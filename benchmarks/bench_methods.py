"""Speed of chapter 09's methods: identification time per method and system on the
0.5 s window, the UKF's real-time factor with each method's model, and the whole
comparison of the chapter's fast build (wall and CPU time, filter calls and filter-steps).

Prints the figures; asserts nothing. Run with single-threaded BLAS:
``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_methods.py [repeats]``.

The comparison's filters run in batches (``run_ukf_batch``): a diverged filter stops
without rerunning the others one by one (``on_divergence="return"``), and a re-identified
filter starts from the state its first model's filter kept at the switch (``keep=``)
instead of a second run from t = 0. Measured on 2026-12-24 (fast build's settings, two
cores with other work beside, three runs after the numba cache was warm): CPU 28.2-33.1 s
(median 31.3) before those two changes (335b5cf), 23.9-25.3 s (median 25.0) after; the
filters, 348 single runs and 228 in batches over 5.76 M filter-steps before, 602 in batches
over 4.26 M after (the steps of their spans; a diverged filter's whole span counted).
"""
import sys
import time
import warnings

import numpy as np

from pvdse_helpers import estimate as est
from pvdse_helpers import studies as cs
from pvdse_helpers.config import configure
from pvdse_helpers.studies import methods as mc
from pvdse_helpers.methods import METHODS, fit_method
from pvdse_helpers.studies.realtime import filter_rate, machine_text
from pvdse_helpers.systems import get_system
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES


def main(repeats=3):
    warnings.filterwarnings("ignore", category=UserWarning)
    case = cs.CaseSettings(t_estimate=1.0)
    print(machine_text())
    for system in SYSTEM_NAMES:
        S, ident = get_system(system), case.ident(system)
        train, x_meas = cs.training_data(system, 0, case)
        run, y = cs.estimation_record(system, 0, case)
        for key in METHODS:
            fits = [fit_method(key, system, x_meas, train.u, train.dt, S.states, S.inputs, ident)
                    for _ in range(repeats + 1)]
            t_fit = float(np.median([f.fit_seconds for f in fits[1:]]))
            r = filter_rate(fits[0].model, run, y, case, repeats)
            print(f"{system:12s} {key:9s}: identification {t_fit * 1e3:7.1f} ms on "
                  f"{len(train.t)} samples, {fits[0].n_terms:4d} terms, UKF {r['steps_per_s']:9,.0f} "
                  f"steps/s (real-time factor {r['rtf']:.2f})")



def comparison():
    """The fast build's whole comparison: wall and CPU seconds (every thread of this
    process), and the filters it ran and the filter-steps of their spans (counted around
    the engine's two entry points)."""
    counts = {"run_ukf": [0, 0], "run_ukf_batch": [0, 0]}
    wrapped = {name: getattr(est, name) for name in counts}

    def counting(name):
        def call(*args, **kwargs):
            res = wrapped[name](*args, **kwargs)
            for r in (res if isinstance(res, list) else [res]):
                counts[name][0] += 1
                counts[name][1] += len(r.x) - 1
            return res
        return call

    for name in counts:
        setattr(est, name, counting(name))
    try:
        settings = mc.chapter_settings(configure("09_methods", {"fast": True}))
        t0, c0 = time.perf_counter(), time.process_time()
        mc.compare_methods(settings, progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        for name, fn in wrapped.items():
            setattr(est, name, fn)
    print(f"chapter 09's comparison (fast build): {wall:.1f} s wall, {cpu:.1f} CPU-s; "
          + ", ".join(f"{name}: {n} filters, {steps:,} filter-steps" for name, (n, steps) in counts.items()))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
    comparison()
