"""One build per checkout, and a build that stops cleanly on SIGINT or SIGTERM.

- :func:`build_lock`: an exclusive ``fcntl`` lock on ``build/.lock`` holding the pid,
  host and start of its owner; a second build waits for it or exits naming the holder.
  The operating system releases it when its process dies, so no stale lock stays.
- :class:`Processes`: the papermill processes a build started. :meth:`Processes.stop_all`
  ends each with its whole process tree (papermill starts its kernel in a session of
  its own, so a process-group signal would leave the kernel running).
- :func:`stop_on_signals`: while a build runs, SIGINT and SIGTERM set a stop flag, end
  every registered process and raise :class:`Interrupted` in the main thread.
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import json
import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import psutil

EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Interrupted(BaseException):
    """The build was stopped by a signal (BaseException: no ``except Exception`` eats it)."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return EXIT_CODES.get(self.signum, 128 + int(self.signum))

    def __str__(self):
        return f"stopped by {signal.Signals(self.signum).name}"


class LockHeld(RuntimeError):
    """Another build holds the checkout's lock (the message names it)."""


def stop_tree(proc: subprocess.Popen, grace: float = 5.0):
    """End ``proc`` and all its descendants: SIGTERM, then SIGKILL after ``grace`` s."""
    try:
        root = psutil.Process(proc.pid)
        procs = [root] + root.children(recursive=True)
    except psutil.NoSuchProcess:
        procs = []
    for p in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            p.terminate()
    _, alive = psutil.wait_procs(procs, timeout=grace)
    for p in alive:
        with contextlib.suppress(psutil.NoSuchProcess):
            p.kill()
    psutil.wait_procs(alive, timeout=grace)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=grace)


class Processes:
    """The live subprocesses of a build, and its stop flag."""

    def __init__(self):
        self._lock = threading.Lock()
        self._live = set()
        self.stopped = threading.Event()

    def start(self, *args, **kwargs) -> subprocess.Popen:
        """``subprocess.Popen`` that is refused once the build is stopping."""
        with self._lock:
            if self.stopped.is_set():
                raise Interrupted(signal.SIGTERM)
            proc = subprocess.Popen(*args, **kwargs)
            self._live.add(proc)
            return proc

    def done(self, proc):
        with self._lock:
            self._live.discard(proc)

    def stop_all(self):
        """Set the stop flag and end every live process tree (in parallel)."""
        self.stopped.set()
        with self._lock:
            live = list(self._live)
        threads = [threading.Thread(target=stop_tree, args=(p,)) for p in live]
        for t in threads:
            t.start()
        for t in threads:
            t.join()


PROCESSES = Processes()


@contextlib.contextmanager
def stop_on_signals(processes: Processes = PROCESSES):
    """Within the block, SIGINT/SIGTERM end the registered processes and raise
    :class:`Interrupted` (main thread only; elsewhere the block runs unguarded)."""
    if threading.current_thread() is not threading.main_thread():
        yield processes
        return
    processes.stopped.clear()

    def handler(signum, frame):
        processes.stop_all()
        raise Interrupted(signum)

    old = {s: signal.signal(s, handler) for s in EXIT_CODES}
    try:
        yield processes
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def build_lock(build_dir, wait: bool = False, poll: float = 0.5):
    """Hold ``<build_dir>/.lock`` for the block.

    Raises
    ------
    LockHeld
        When ``wait`` is False and another process holds it (naming its pid, host and
        start).
    """
    build_dir = Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    path = build_dir / ".lock"
    fh = open(path, "a+")
    acquired = False
    try:
        announced = False
        while True:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read().strip() or "an unknown process"
                try:
                    info = json.loads(holder)
                    holder = (f"pid {info.get('pid')} on {info.get('host')}, "
                              f"started {info.get('started')}")
                except ValueError:
                    pass
                if not wait:
                    raise LockHeld(f"another build holds {path} ({holder}); wait for it to "
                                   "finish, or pass --wait") from None
                if not announced:
                    print(f"waiting for the build holding {path} ({holder}) ...", flush=True)
                    announced = True
                time.sleep(poll)
        acquired = True
        fh.seek(0)
        fh.truncate()
        fh.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                             "started": _dt.datetime.now(_dt.timezone.utc)
                             .isoformat(timespec="seconds")}))
        fh.flush()
        yield path
    finally:
        if acquired:
            with contextlib.suppress(OSError):
                fh.seek(0)
                fh.truncate()
        fh.close()          # closing releases the lock


__all__ = ["build_lock", "stop_on_signals", "stop_tree", "Processes", "PROCESSES",
           "Interrupted", "LockHeld", "EXIT_CODES"]
