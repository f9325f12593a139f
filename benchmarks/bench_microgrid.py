"""Speed of the microgrid chapter: compile, coupled simulation, identification, filters.

Prints the figures; asserts nothing. Run with single-threaded BLAS:
``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_microgrid.py [t_end]``.
"""
import os
import sys
import time


from pvdse_helpers import microgrid as mg  # noqa: E402


def main(t_end=12.0):
    grid = mg.Microgrid()
    t0 = time.perf_counter()
    grid.steady_state()
    print(f"coupled steady state:               {time.perf_counter() - t0:7.2f} s")
    t0 = time.perf_counter()
    grid.simulate(0.001, progress=False)
    print(f"compile of the coupled loop:        {time.perf_counter() - t0:7.2f} s")
    t0 = time.perf_counter()
    models = mg.identify_units(grid, progress=False)
    print(f"identification (0.7 s run, 7 fits): {time.perf_counter() - t0:7.2f} s")
    ev = mg.Events()
    for which in ("failure", "sag"):
        run = grid.simulate(t_end, events=mg.only(ev, which), progress=False)
        steps = len(run.t) - 1
        print(f"{which:8s} simulation, {t_end:g} s:      {run.seconds:7.2f} s  "
              f"({steps / run.seconds:,.0f} coupled steps/s, 7 units)")
        t0, c0 = time.perf_counter(), time.process_time()
        est = mg.estimate_units(run, models, progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        # the batched calls split their loops' wall time over their filters: the sum is
        # the loops' wall time
        loop = sum(e.elapsed_s for e in est.values())
        print(f"{which:8s} 7 local filters:         {wall:7.2f} s wall, {cpu:.2f} CPU-s  "
              f"(filter loops {loop:.2f} s, {7 * steps / loop:,.0f} unit-steps/s; load average "
              f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 12.0)
