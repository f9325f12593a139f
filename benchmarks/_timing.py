"""Timing shared by the benchmark scripts (imported from beside them)."""
import time


def best(fn, repeat):
    """The least wall time of ``repeat`` calls of ``fn`` [s], and the last call's result."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out
