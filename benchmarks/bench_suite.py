"""Where the test suite's CPU goes: run it (as ``make test`` does) and print the CPU
seconds of each test file and of the 25 costliest tests, with the session's total, and
per xdist worker the time its tests took and when its last test ended.

Usage: python benchmarks/bench_suite.py [pytest arguments ...]
       (default: the README's test command's ``-n 2 --dist loadgroup``)

``--durations`` gives wall time, which on 2 busy cores says as much about the other
worker as about the test; the CPU a test costs is what the suite's wall time on 2 cores
is bounded by (their sum / 2). Each test's CPU is read in its worker around its setup,
call and teardown: the worker's own user + system time plus that of the processes it
started and waited for (a build's chapters, papermill and their kernels; a preload
server's forks are counted when the server ends). A session-scoped fixture is charged
to the test that first needs it.

Measured on 2026-12-25 on one 2-core machine, one session, nothing else running (wall s,
CPU-s of the whole run): at 50e3a7e 390.7, 668.8 (workers' last tests at 385.5 and
369.2 s); at e6888b0 458.4, 768.0; at 2d8edac 431.2, 726.4; at 8f207e4 471.9, 769.7.
``.ci/run`` from clean clones in the same session took 506.7 s at 50e3a7e, 454.7 s at
a2ad2c9, 484.2 s at e84c02e and 549.4 s at 9b761ff (pytest's own time). The same tree
ran 390.7 s here and 506.7 s there: the spread between runs is larger than what that
session's changes moved, so no figure above shows a gain. The fast build (test_baseline's fixture) was 223-249 CPU-s in each,
and the test files' order of cost the same: test_baseline, test_sweep, test_build, then
the filter engines' tests.

Measured on 2026-12-25 in another session, the same kind of machine, cold build and numba
caches: at 2910aa5 385.2 s wall, 655.9 CPU-s (test_baseline 230.8, test_sweep 73.6,
test_build 64.9). Tried and not kept: the session compiling the numba kernels into the fast
build's cache before the workers start (416.3 s, 694.1 CPU-s; the tests' own compiles are
10-20 CPU-s: without the fast build 459.6 CPU-s cold, 449.3 warm), and ``-n 3`` on that tree
(438.4 s, 741.7 CPU-s).
"""
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OUT_ENV = "PVDSE_BENCH_SUITE_OUT"


def _cpu():
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """(plugin side) the CPU of one test's setup, call and teardown, appended to the file
    named by :data:`OUT_ENV` as one JSON line."""
    t0, w0 = _cpu(), time.perf_counter()
    yield
    line = json.dumps({"test": item.nodeid, "cpu": _cpu() - t0,
                       "wall": time.perf_counter() - w0, "end": time.time(),
                       "worker": os.environ.get("PYTEST_XDIST_WORKER", "main")})
    with open(os.environ[OUT_ENV], "a", encoding="utf-8") as f:
        f.write(line + "\n")


def main(argv):
    args = argv or ["-n", "2", "--dist", "loadgroup"]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cpu.jsonl"
        env = {**os.environ, OUT_ENV: str(out),
               "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), str(ROOT)])}
        t0, started = time.perf_counter(), time.time()
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run([sys.executable, "-m", "pytest", "-p", "bench_suite", "-q",
                               "-p", "no:cacheprovider", *args], cwd=ROOT, env=env)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = time.perf_counter() - t0
        rows = [json.loads(line) for line in out.read_text().splitlines()] if out.exists() else []
    total = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    by_file = defaultdict(float)
    for r in rows:
        by_file[r["test"].split("::")[0]] += r["cpu"]
    print(f"\npytest exit {proc.returncode}; {len(rows)} tests; wall {wall:.1f} s; "
          f"CPU of the whole run {total:.1f} s (ideal on 2 cores {total / 2:.1f} s wall); "
          f"CPU read around the tests {sum(r['cpu'] for r in rows):.1f} s")
    for worker in sorted({r["worker"] for r in rows}):
        mine = [r for r in rows if r["worker"] == worker]
        print(f"worker {worker}: {len(mine)} tests, {sum(r['wall'] for r in mine):.1f} s in tests, "
              f"{sum(r['cpu'] for r in mine):.1f} CPU-s, its last test ended at "
              f"{max(r['end'] for r in mine) - started:.1f} s")
    print("\nCPU s by test file (25 costliest):")
    for name, cpu in sorted(by_file.items(), key=lambda kv: -kv[1])[:25]:
        print(f"  {cpu:7.1f}  {name}")
    print("\nCPU s / wall s of the 25 costliest tests:")
    for r in sorted(rows, key=lambda r: -r["cpu"])[:25]:
        print(f"  {r['cpu']:7.1f} / {r['wall']:6.1f}  {r['test']}")
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
