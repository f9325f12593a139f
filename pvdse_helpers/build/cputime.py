"""CPU seconds spent by this process and every process it started, for the build's phases.

The chapters run in other processes (papermill and its kernel, forked from the preload
server or started fresh), and so do the numba warm-up and jupyter-book, so the build's
own ``time.process_time`` sees almost none of the work. :func:`tree_cpu_seconds` adds up,
with psutil, the user and system time of this process, of every live descendant, and the
time of the children each of them has already reaped (``children_user``,
``children_system``): every process of the build is counted once, alive or ended, as long
as an ancestor of it within the build reaps it (the server reaps its forks, papermill
its kernel, this process its subprocesses). The difference of two readings is the CPU
time of what ran between them.
"""
from __future__ import annotations

import os

import psutil


def tree_cpu_seconds(pid: int | None = None) -> float:
    """User plus system CPU seconds of process ``pid`` (default this one), of its live
    descendants and of the children they have reaped, so far."""
    try:
        root = psutil.Process(os.getpid() if pid is None else pid)
        procs = [root] + root.children(recursive=True)
    except psutil.NoSuchProcess:
        return 0.0          # ended: its time is its parent's now
    total = 0.0
    for p in procs:
        try:
            t = p.cpu_times()
        except (psutil.NoSuchProcess, psutil.ZombieProcess, psutil.AccessDenied):
            continue        # ended between the listing and the reading: its parent reaps it
        total += t.user + t.system + t.children_user + t.children_system
    return total
