"""Time a build of the real book from clean, then a cached rebuild; print figures.

Usage: python benchmarks/bench_build.py [--full] [--jobs N]

It builds into a temporary folder, so build/ is left alone; the numba cache of the
build (``build/numba-cache``) is then empty too, so the figures are those of a clean
clone (cold compiles). --full uses the paper's settings instead of fast mode.

Besides the totals it prints where the time went: the build's phases (numba warm-up per
group, the chapters, jupyter-book, the HTML check), the CPU seconds of the build's whole
process tree by phase (``BuildResult.cpu``: the chapters with their warm-up and preload
server, staging, jupyter-book, the check and install of the HTML) and, per chapter (from papermill's
timings in the executed notebook), the kernel's start-up (until the first cell runs),
the import cell, and the longest cell.

Measured on 2026-12-24 at commit 89d596d, ``--full``, from clean, the 2-core machine
otherwise idle: 490.6 s wall, 685.2 CPU-s (chapters 673.9, jupyter-book 9.2); numba
compiles plants 11.9 s, ukf 14.6 s, microgrid 8.2 s; the chapters' summed wall 639.4 s
(ideal on 2 jobs 319.7 s), of which 12_identification_benchmark 276.5 s (one cell
273.1 s), 10_noise_statistics 76.8 s, 08_microgrid 54.8 s, 07_parameter_change 53.7 s,
04_ukf 39.4 s; a cached rebuild 14.1 s.

Measured on 2026-12-25 at commit ee4a8bb (chapter 12 without scikit-learn's per-call
checks, the longest chapter started first), ``--full``, from clean, on another 2-core
machine of the same kind that runs the test suite slower (778 s against 628 s), so its
CPU figures do not compare with the ones above: 419.8 s wall, 772.9 CPU-s (chapters
753.6, jupyter-book 17.1); numba compiles plants 14.0 s, ukf 15.1 s, microgrid 9.7 s;
the chapters' summed wall 749.8 s (ideal on 2 jobs 374.9 s), of which
12_identification_benchmark 253.4 s (one cell 249.7 s), 10_noise_statistics 92.9 s,
08_microgrid 74.0 s, 07_parameter_change 65.0 s, 09_methods 55.7 s, 04_ukf 55.0 s,
06_noise_sweep 53.4 s, 02_identification 43.0 s, 05_sparsity_sweep 27.7 s, 01_models
15.0 s, 03_observability 9.5 s, 11_own_record 5.0 s (build/scheduling.py's expected
shares); a cached rebuild 15.8 s.

Measured on 2026-12-25, ``--full``, from clean, one session on a quiet 2-core machine,
before and after pysindy's optimizers moved to the lean ridge regression
(``pvdse_helpers.identify.lean``): at 2910aa5 273.3 s wall, 521.0 CPU-s (chapters 511.3,
jupyter-book 8.4), 12_identification_benchmark 185.3 s; at 4f82cc9 246.1 s wall,
464.1 CPU-s (chapters 454.7, jupyter-book 8.1), 12_identification_benchmark 126.5 s, then
10_noise_statistics 67.1 s, 08_microgrid 45.9 s, 07_parameter_change 45.8 s, 04_ukf 34.5 s,
09_methods 33.0 s, 06_noise_sweep and 02_identification 27.1 s each; numba compiles plants
9.9 s, ukf 11.5 s, microgrid 7.0 s; the chapters' summed wall 438.9 s (ideal on 2 jobs
219.5 s); a cached rebuild 9.7 s. The fast build right after (at 4cb1c7b): 116.5 s wall,
208.2 CPU-s (chapters 197.9), 12_identification_benchmark 10.3 s. At b315f23 (pysindy's
unbiasing refits lean too), ``--full``: 245.3 s wall, 463.6 CPU-s (chapters 453.3),
12_identification_benchmark 109.9 s, the other chapters within 6 s of the run before
(08_microgrid 51.3, 09_methods 36.7 s: the spread between runs).
"""
import argparse
import json
import shutil
import tempfile
import time
from datetime import datetime
from pathlib import Path


from pvdse_helpers.build import Paths, build  # noqa: E402


def _stamp(text):
    return datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()


def chapter_breakdown(path):
    """(start-up, import cell, longest cell and its number, all cells) in s of one
    executed notebook, from papermill's metadata."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    meta = [c.get("metadata", {}).get("papermill", {}) for c in cells]
    durations = [m.get("duration") or 0.0 for m in meta]
    start = nb["metadata"].get("papermill", {}).get("start_time")
    first = next((m.get("start_time") for m in meta if m.get("start_time")), None)
    startup = _stamp(first) - _stamp(start) if start and first else float("nan")
    # the chapter's import cell: its first code cell that imports (after the parameters
    # and the configure cell, by the chapters' convention)
    imports = next((d for c, d in zip(cells[2:], durations[2:])
                    if any(line.lstrip().startswith(("import ", "from ")) for line in
                           "".join(c["source"]).splitlines())), float("nan"))
    longest = max(range(len(durations)), key=durations.__getitem__)
    return startup, imports, durations[longest], longest + 1, sum(durations)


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
        # the breakdown reads the executed copies before the rebuild
        rows = {r.name: chapter_breakdown(r.output) for r in first.runs if r.ok and r.output}
        t0 = time.perf_counter()
        second = build(paths, fast=not a.full, jobs=a.jobs, progress=False)
        cached = time.perf_counter() - t0
        mode = "paper settings" if a.full else "fast"
        print(f"build ({mode}, {a.jobs} jobs) from clean: {clean:7.1f} s")
        ph = first.phases
        for group, secs in ph.get("numba", {}).items():
            print(f"  numba compile, {group:<10}       {secs:7.1f} s")
        if "numba warm-up" in ph:
            print(f"  numba warm-up, until its last group  {ph['numba warm-up']:7.1f} s "
                  "(the chapters start meanwhile)")
        if "preload" in ph:
            print(f"  preload server's imports, beside it  {ph['preload']:7.1f} s")
        for name in ("before chapters", "chapters", "jupyter-book", "verify"):
            if name in ph:
                print(f"  phase {name:<22} {ph[name]:7.1f} s")
        rest = clean - sum(ph.get(k, 0.0) for k in ("before chapters", "chapters", "jupyter-book", "verify"))
        print(f"  phase other (staging, hashing) {rest:7.1f} s")
        cpu = first.cpu
        print(f"CPU time of the build's processes: {cpu.get('total', float('nan')):7.1f} CPU-s "
              f"({clean:.1f} s wall, {a.jobs} jobs)")
        for name in ("chapters", "staging", "jupyter-book", "verify and install"):
            if name in cpu:
                print(f"  CPU {name:<28} {cpu[name]:7.1f} CPU-s")
        print(f"  {'chapter':<22} {'status':<7} {'wall':>7} {'start-up':>9} {'import':>8} "
              f"{'cells':>7} {'longest cell':>13}")
        for r in sorted(first.runs, key=lambda r: -r.seconds):
            if r.name in rows:
                su, imp, lc, li, cells = rows[r.name]
                print(f"  {r.name:<22} {'ok':<7} {r.seconds:7.1f} {su:9.1f} {imp:8.1f} {cells:7.1f} "
                      f"{lc:8.1f} (#{li})")
            else:
                print(f"  {r.name:<22} {'FAILED':<7} {r.seconds:7.1f}")
        work = sum(r.seconds for r in first.runs)
        print(f"  chapters' summed wall {work:.1f} s over {a.jobs} jobs "
              f"(ideal {work / a.jobs:.1f} s, longest {max(r.seconds for r in first.runs):.1f} s)")
        print(f"cached rebuild (HTML only):   {cached:7.1f} s "
              f"({sum(r.cached for r in second.runs)}/{len(second.runs)} notebooks cached)")
        if first.failed:
            print("failed: " + "; ".join(r.error for r in first.failed))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
