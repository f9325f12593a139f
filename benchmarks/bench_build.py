"""Time a fast build of the real book from clean, then a cached rebuild; print figures.

Usage: python benchmarks/bench_build.py [--full] [--jobs N]

It builds into a temporary folder, so build/ is left alone. --full uses the paper's
settings instead of fast mode.
"""
import argparse
import shutil
import tempfile
import time
from pathlib import Path


from pvdse_helpers.build import Paths, build  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--full", action="store_true", help="paper settings instead of --fast")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="pvdse-bench-"))
    try:
        paths = Paths(build=tmp / "build")
        t0 = time.perf_counter()
        first = build(paths, fast=not a.full, jobs=a.jobs, progress=False)
        clean = time.perf_counter() - t0
        t0 = time.perf_counter()
        second = build(paths, fast=not a.full, jobs=a.jobs, progress=False)
        cached = time.perf_counter() - t0
        mode = "paper settings" if a.full else "fast"
        print(f"build ({mode}, {a.jobs} jobs) from clean: {clean:7.1f} s")
        for r in first.runs:
            print(f"  {r.name:<24} {'ok' if r.ok else 'FAILED':<7} {r.seconds:7.1f} s")
        print(f"cached rebuild (HTML only):   {cached:7.1f} s "
              f"({sum(r.cached for r in second.runs)}/{len(second.runs)} notebooks cached)")
        if first.failed:
            print("failed: " + "; ".join(r.error for r in first.failed))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
