"""Which chapters run, and when: :func:`execute` skips the cached ones and runs the rest
with the numba warm-up in one schedule (:func:`_schedule` of :class:`_Task`), the
longest chapters first (:func:`_last_seconds`, :data:`EXPECTED_SECONDS`)."""
from __future__ import annotations

import json
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from .. import preload
from ..cache import cache_files, cached_manifest
from ..validation import check
from ..warmup import CHAPTER_GROUPS, GROUPS, NEEDS
from .contents import PACKAGE_DIR, BuildError, Page, Paths
from .execution import (DEFAULT_TIMEOUT, RunResult, _execute_chapter, _warm_group, ensure_kernel,
                        start_preloader)
from .inputs import cache_state

#: seconds of each chapter at the paper's settings (a clean build with a cold numba cache
#: on a quiet two-core machine, ``benchmarks/bench_build.py --full``; their order is
#: what counts): a build without earlier runs starts the chapters in this order, the
#: longest first
EXPECTED_SECONDS = {"12_identification_benchmark": 253.4, "10_noise_statistics": 92.9,
                    "08_microgrid": 74.0, "07_parameter_change": 65.0, "09_methods": 55.7,
                    "04_ukf": 55.0, "06_noise_sweep": 53.4, "02_identification": 43.0,
                    "05_sparsity_sweep": 27.7, "01_models": 15.0, "03_observability": 9.5,
                    "11_own_record": 5.0}
#: the same for a fast build (``benchmarks/bench_build.py``), whose order differs: the
#: sweeps shrink most, the event chapters least
EXPECTED_SECONDS_FAST = {"08_microgrid": 48.6, "07_parameter_change": 39.0, "02_identification": 38.0,
                         "09_methods": 34.6, "04_ukf": 23.3, "10_noise_statistics": 19.6,
                         "12_identification_benchmark": 17.0, "01_models": 8.4, "05_sparsity_sweep": 7.5,
                         "06_noise_sweep": 5.8, "11_own_record": 5.3, "03_observability": 4.8}


@dataclass
class _Task:
    """One unit of a build's schedule: ``fn(*args)`` once every task named in ``needs``
    has ended (a name that is not in the schedule is no wait)."""

    name: str
    needs: tuple
    fn: object
    args: tuple = ()


def _schedule(tasks, jobs, on_done=None):
    """Run ``tasks`` on ``jobs`` threads: whenever a thread is free it takes the first
    task, in list order, whose needs have all ended (successfully or not: a failed
    warm-up only costs the chapters a compile). ``on_done(task, result)`` is called in
    this thread as each ends; a task's exception propagates, and on any exception
    (or signal) no further task starts."""
    names = {t.name for t in tasks}
    pending, running, ended = list(tasks), {}, set()
    pool = ThreadPoolExecutor(max_workers=jobs)
    try:
        while pending or running:
            for task in list(pending):
                if len(running) >= jobs:
                    break
                if all(n in ended or n not in names for n in task.needs):
                    pending.remove(task)
                    running[pool.submit(task.fn, *task.args)] = task
            if not running:
                raise BuildError("the build's schedule waits in a circle: "
                                 + ", ".join(f"{t.name} needs {list(t.needs)}" for t in pending))
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in finished:
                task = running.pop(fut)
                ended.add(task.name)
                result = fut.result()
                if on_done is not None:
                    on_done(task, result)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def execute(pages, paths: Paths, *, fast=False, force=False, jobs=2, timeout=DEFAULT_TIMEOUT,
            parameters=None, progress=True, timings=None, preload_imports=True) -> list:
    """Execute the chapter notebooks among ``pages`` (cached ones are skipped).

    Parameters
    ----------
    pages : list of Page
        From :func:`resolve_toc` (book pages are ignored).
    paths : Paths
    fast : bool
        Inject ``fast=True`` (shorter horizons, fewer seeds).
    force : bool
        Re-execute even when the cache is valid.
    jobs : int
        Parallel papermill processes (>= 1).
    timeout : float
        Per-notebook limit, s.
    parameters : dict, optional
        ``{notebook: {name: value}}`` extra parameters per notebook.
    progress : bool
        A tqdm bar over notebooks (and papermill's bar when ``jobs == 1``).
    timings : dict, optional
        Filled with the phases' seconds: ``numba`` (each compiled group,
        :func:`_warm_group`), ``numba warm-up`` (until its last group ended),
        ``preload`` (the preload server's imports), ``before chapters`` (until the first
        chapter started) and ``chapters`` (from then to the last chapter's end; the
        warm-up's last groups overlap it).
    preload_imports : bool
        Fork every papermill process and kernel from one server that imported their
        libraries once (:mod:`pvdse_helpers.preload`), instead of starting each cold;
        where that server cannot run, a warning says so and they start cold.

    Returns
    -------
    list of RunResult
        In ``pages`` order; ``note`` says why a chapter whose cache entry was damaged or
        incomplete was re-executed (also printed as a warning).
    """
    jobs = check("jobs", jobs, low=1, integer=True)
    timeout = check("timeout", timeout, low=0, low_open=True)
    chapters = [p for p in pages if p.is_notebook]
    ensure_kernel()
    paths.build.mkdir(parents=True, exist_ok=True)
    paths.logs.mkdir(parents=True, exist_ok=True)
    results, todo = {}, []
    for page in chapters:
        params = {**(parameters or {}).get(page.name, {}), "fast": bool(fast)}
        hit, problem = cache_state(page, paths, params)
        note = ""
        if problem:
            note = f"re-executing {page.name}: {problem}"
            print("WARNING: " + note, file=sys.stderr)
        if hit and not force:
            man = cached_manifest(page.name, paths)
            results[page.name] = RunResult(
                page.name, True, paths.executed / f"{page.name}.ipynb", cached=True,
                parameters=params, claims_dir=cache_files(page.name, paths)[1],
                provenance=man.get("provenance", {}))
        else:
            todo.append((page, params, note))
    timings = {} if timings is None else timings
    preloader = (start_preloader(paths, [page.source for page, _, _ in todo])
                 if todo and preload_imports else None)
    try:
        _run_chapters(todo, paths, jobs, timeout, progress, preloader, results, timings)
    finally:
        if preloader is not None:
            preloader.close()
    return [results[p.name] for p in chapters]


def _run_chapters(todo, paths, jobs, timeout, progress, preloader, results, timings):
    """Compile the numba kernels and run the chapters of ``todo`` on ``jobs`` threads in
    one schedule (:func:`_schedule`): the warm-up groups the chapters use first
    (:func:`warm_groups`), each after the groups it needs
    (:data:`pvdse_helpers.warmup.NEEDS`), then the chapters longest first (by their
    last run's time, when known, so that the last one to finish is a short one), each as
    soon as the groups it uses (:data:`pvdse_helpers.warmup.CHAPTER_GROUPS`) are compiled,
    rather than after all of them; a chapter not listed there waits for every group."""
    # tqdm.auto takes 0.08 s (python -X importtime), which --help would pay for nothing
    from tqdm.auto import tqdm

    todo = sorted(todo, key=lambda item: -_last_seconds(item[0], paths, bool(item[1].get("fast"))))
    # the chapters use this package's kernels when its code is in their cache key
    warm = bool(todo) and PACKAGE_DIR in [Path(p) for p in paths.hash_inputs]
    tasks = []
    if warm:
        paths.numba_cache.mkdir(parents=True, exist_ok=True)
        if progress:
            print("compiling the numba kernels (or loading them from build/numba-cache)",
                  file=sys.stderr, flush=True)
        tasks += [_Task(f"numba:{g}", tuple(f"numba:{n}" for n in NEEDS.get(g, ())),
                        _warm_group, (g, paths, timeout)) for g in warm_groups(p.name for p, _, _ in todo)]
    state = {"preloader": preloader}
    lock = threading.Lock()

    def chapter(page, params, note):
        with lock:                     # the first chapter waits for the server's imports
            pre = state["preloader"]
            if pre is not None and "preload" not in timings:
                try:
                    timings["preload"] = pre.wait().seconds
                except preload.PreloadError as err:
                    print(f"WARNING: {err}; the chapters start cold", file=sys.stderr)
                    state["preloader"] = pre = None
            if "chapters start" not in state:
                state["chapters start"] = time.perf_counter()
        return _execute_chapter(page, paths, params, timeout, progress and one, note, pre)

    for page, params, note in todo:
        groups = CHAPTER_GROUPS.get(page.name, tuple(GROUPS)) if warm else ()
        tasks.append(_Task(page.name, tuple(f"numba:{g}" for g in groups), chapter,
                           (page, params, note)))
    t0 = time.perf_counter()
    bar = tqdm(total=len(todo), desc="notebooks", unit="nb", disable=not progress or not todo)
    one = jobs == 1 or len(todo) == 1

    def done(task, result):
        if task.name.startswith("numba:"):
            if result is not None:
                timings.setdefault("numba", {})[task.name[len("numba:"):]] = round(result, 1)
            timings["numba warm-up"] = time.perf_counter() - t0
            return
        results[result.name] = result
        bar.set_postfix_str(f"{result.name} {'ok' if result.ok else 'FAILED'} {result.seconds:.0f} s")
        bar.update()

    try:
        _schedule(tasks, jobs, done)
    finally:
        bar.close()
        # from the first chapter's start (the warm-up overlaps the chapters)
        start = state.get("chapters start", t0)
        timings["before chapters"] = start - t0
        timings["chapters"] = time.perf_counter() - start


def warm_groups(chapters) -> list:
    """The numba groups the build compiles before ``chapters`` run, in the order of
    :data:`pvdse_helpers.warmup.GROUPS`: those the chapters use
    (:data:`~pvdse_helpers.warmup.CHAPTER_GROUPS`; a chapter not listed there uses all)
    and those they must follow (:data:`~pvdse_helpers.warmup.NEEDS`). A build of one
    chapter compiles only its own groups: ``build --only 01_models`` compiles the plants,
    not the filter or the microgrid."""
    wanted = set()
    for name in chapters:
        wanted.update(CHAPTER_GROUPS.get(name, tuple(GROUPS)))
    todo = list(wanted)
    while todo:
        for need in NEEDS.get(todo.pop(), ()):
            if need not in wanted:
                wanted.add(need)
                todo.append(need)
    return [g for g in GROUPS if g in wanted]


def _last_seconds(page: Page, paths: Paths, fast: bool = False) -> float:
    """Seconds of the chapter's last promoted run (its manifest), else its expected share
    (:data:`EXPECTED_SECONDS`, or :data:`EXPECTED_SECONDS_FAST` for a ``fast`` build),
    else 0."""
    try:
        man = json.loads(cache_files(page.name, paths)[2].read_text(encoding="utf-8"))
        return float(man["provenance"]["seconds"])
    except (OSError, ValueError, KeyError, TypeError):
        return (EXPECTED_SECONDS_FAST if fast else EXPECTED_SECONDS).get(page.name, 0.0)
