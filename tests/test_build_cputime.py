"""pvdse_helpers.build.cputime: the CPU time of a process tree."""
import subprocess
import sys

from pvdse_helpers.build.cputime import tree_cpu_seconds

_SPIN = "import time\nt = time.process_time()\nwhile time.process_time() - t < {s}: pass\n"


def test_a_reaped_child_counts_in_its_parents_tree():
    before = tree_cpu_seconds()
    subprocess.run([sys.executable, "-c", _SPIN.format(s=0.6)], check=True)
    assert tree_cpu_seconds() - before >= 0.55


def test_a_grandchild_reaped_by_a_live_child_counts():
    """A child that starts a grandchild, waits on it and lives on: the grandchild's CPU is
    in the child's children time, which the tree reads while the child lives."""
    code = ("import subprocess, sys, time\n"
            f"p = subprocess.Popen([sys.executable, '-c', {_SPIN.format(s=0.6)!r}])\n"
            "p.wait()\ntime.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", code])
    try:
        import psutil
        import time
        deadline = time.monotonic() + 20
        # wait until the grandchild has ended and been reaped by the child (its spin is
        # CPU time, user and system together: a user time alone may never reach 0.55 s)
        while time.monotonic() < deadline:
            kids = psutil.Process(child.pid).children()
            times = psutil.Process(child.pid).cpu_times()
            if not kids and times.children_user + times.children_system >= 0.55:
                break
            time.sleep(0.05)
        assert time.monotonic() < deadline, "the grandchild was not reaped within 20 s"
        assert tree_cpu_seconds(child.pid) >= 0.55
        assert tree_cpu_seconds() >= tree_cpu_seconds(child.pid)
    finally:
        child.kill()
        child.wait()


def test_a_process_that_has_ended_reads_zero():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    assert tree_cpu_seconds(p.pid) == 0.0
