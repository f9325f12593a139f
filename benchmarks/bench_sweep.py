"""Time a local sweep of a chapter (four runs on two processes); print the figure.

Usage: python benchmarks/bench_sweep.py [--chapter 01_models] [--repeat 2]

The sweep is ``Rg`` = 3.0, 3.5, 4.0, 4.5 ohm of ``01_models --fast`` into a temporary
folder, as ``python -m pvdse_helpers sweep 01_models -p Rg 3.0 3.5 4.0 4.5 --fast``
runs it; it prints each repeat's wall time and whether its runs were forked from a
preload server (the sweep's own, or one ``serve`` left running).

Measured on 2026-12-25 on a 2-core machine otherwise idle, numba's cache warm, two
repeats each, in one session: at 50e3a7e (every run started cold) 34.1 and 32.7 s; at
e84c02e (the runs forked from the sweep's own server) 21.5 and 27.3 s.
"""
import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pvdse_helpers import sweep  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--chapter", default="01_models")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    nb = ROOT / "notebooks" / f"{a.chapter}.ipynb"
    for i in range(a.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = sweep.sweep(nb, {"Rg": [3.0, 3.5, 4.0, 4.5]}, fast=True, out=Path(tmp) / "s",
                              progress=False)
            wall = time.perf_counter() - t0
        served = sum(bool(getattr(r, "served", False)) for r in res.runs)
        print(f"repeat {i + 1}: {len(res.runs)} runs of {a.chapter} --fast in {wall:.1f} s, "
              f"{sum(r.ok for r in res.runs)} ok, {served} forked from a preload server")


if __name__ == "__main__":
    main()
