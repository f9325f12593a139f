"""Time a chapter's rerun (``python -m pvdse_helpers run``) cold and from a preload
server (``python -m pvdse_helpers serve``), back to back; print figures.

Usage: python benchmarks/bench_rerun.py [--chapter 01_models] [--repeat 3]

Each rerun is ``run <chapter> --fast`` into a temporary folder. Per mode it prints the
median over ``--repeat`` runs of the command's wall time and of its parts, read from
papermill's timings in the executed notebook (bench_build.chapter_breakdown): the
kernel's start-up (until its first cell runs), the import and configuration cells
(``configure``; with the imports, often one cell), the other cells (the chapter's compute), and what is left of the wall
time (the command's own start, papermill's, writing the notebook). The server is started
once, before its runs; its own import time is printed beside.

Measured on 2026-12-25 on a 2-core machine otherwise idle (medians of 3, seconds: wall,
start-up, imports and configuration, compute, rest). At commit dfbe364: cold 19.91, 1.57,
0.68, 9.89, 7.83; served 10.49, 0.56, 0.13, 5.28, 4.04 (the server's imports 4.7 s).
A profile of the served command put 4.0 s of its rest in hashing the package's sources
(the cache key, every file parsed again) and 1.1 s in importing papermill to read the
chapter's parameters. At 5bbc9a6, with the digests kept across processes (codehash.store_path):
cold 20.09, 1.65, 0.85, 11.54, 5.86; served 10.28, 0.55, 0.18, 6.88, 2.70.

Measured again on 2026-12-25 in one session on the same machine, idle (load 0.9-1.0):
at 50e3a7e cold 11.35, 1.02, 0.46, 6.72, 3.08; served 6.81, 0.43, 0.10, 4.40, 1.83. At
d9b5690 (parameters read back per notebook without importing papermill, the kernel check
without jupyter_client's search, which imported IPython): cold 12.08, 1.12, 0.58, 7.53,
2.79; served 6.29, 0.44, 0.11, 4.68, 1.06.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_build import chapter_breakdown  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _cells(path):
    """Seconds of the cells that import or configure (the first code cell that imports,
    after the parameters, and the first that calls ``configure``; often one cell), and
    of all code cells, from papermill's metadata."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    durations = [c.get("metadata", {}).get("papermill", {}).get("duration") or 0.0 for c in cells]
    src = ["".join(c["source"]) for c in cells]
    setup = {next((i for i in range(2, len(cells)) if any(
                 line.lstrip().startswith(("import ", "from ")) for line in src[i].splitlines())), None),
             next((i for i in range(len(cells)) if "configure(" in src[i]), None)} - {None}
    return sum(durations[i] for i in setup), sum(durations)


def one_run(chapter, out):
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pvdse_helpers", "run", chapter, "--fast",
                           "--out", str(out), "--no-progress"], cwd=ROOT, capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(f"run failed:\n{proc.stderr}")
    nb = out / f"{chapter}.ipynb"
    startup = chapter_breakdown(nb)[0]
    setup, cells = _cells(nb)
    return {"wall": wall, "start-up": startup, "imports+configuration": setup,
            "compute": cells - setup, "rest": wall - startup - cells,
            "served": "from the preload server" in proc.stderr}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--chapter", default="01_models")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows["cold"] = [one_run(a.chapter, tmp / f"cold{i}") for i in range(a.repeat)]
        server = subprocess.Popen([sys.executable, "-m", "pvdse_helpers", "serve"], cwd=ROOT,
                                  stderr=subprocess.PIPE, text=True)
        try:
            line = server.stderr.readline()
            print(line.strip())
            one_run(a.chapter, tmp / "warm")          # the server's first fork compiles nothing new
            rows["served"] = [one_run(a.chapter, tmp / f"served{i}") for i in range(a.repeat)]
        finally:
            server.send_signal(2)
            server.wait(timeout=30)
    assert all(r["served"] for r in rows["served"]) and not any(r["served"] for r in rows["cold"])
    keys = ["wall", "start-up", "imports+configuration", "compute", "rest"]
    print(f"\n{a.chapter} --fast, median of {a.repeat} runs [s] (load {os.getloadavg()[0]:.1f}):")
    print(f"{'mode':8s}" + "".join(f"{k:>23s}" for k in keys))
    for mode, rs in rows.items():
        print(f"{mode:8s}" + "".join(f"{statistics.median(r[k] for r in rs):23.2f}" for k in keys))


if __name__ == "__main__":
    main()
