"""Speed of the microgrid chapter: compile, coupled simulation, identification, filters.

Prints the figures; asserts nothing. Run with single-threaded BLAS:
``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_microgrid.py [t_end] [repeat]``.

The seven local filters are timed ``repeat`` times (default 5) after one untimed call
(which loads the compiled kernels); the best and the median are printed, because on a
shared machine one run measures the neighbours as much as the filters.
"""
import os
import sys
import time


from pvdse_helpers import microgrid as mg  # noqa: E402


def main(t_end=12.0, repeat=5):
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
        mg.estimate_units(run, models, progress=False)          # loads the kernels
        walls, cpus, loops = [], [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            est = mg.estimate_units(run, models, progress=False)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            # the batched calls split their loops' wall time over their filters: the
            # sum is the loops' wall time
            loops.append(sum(e.elapsed_s for e in est.values()))
        i = min(range(repeat), key=walls.__getitem__)
        print(f"{which:8s} 7 local filters:         {walls[i]:7.2f} s wall (best of {repeat}; "
              f"median {sorted(walls)[repeat // 2]:.2f} s), {cpus[i]:.2f} CPU-s  (filter loops "
              f"{loops[i]:.2f} s, {7 * steps / loops[i]:,.0f} unit-steps/s; load average "
              f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 12.0,
         int(sys.argv[2]) if len(sys.argv) > 2 else 5)
