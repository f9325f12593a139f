"""Speed of chapter 09's methods: identification time per method and system on the
0.5 s window, and the UKF's real-time factor with each method's model.

Prints the figures; asserts nothing. Run with single-threaded BLAS:
``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_methods.py [repeats]``.
"""
import sys
import warnings

import numpy as np

from pvdse_helpers import studies as cs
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


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
