"""Sweeps: expansion of the grid, gathering of the records, a failing run that neither
stops nor loses the others, locally and on a Dask LocalCluster."""
import contextlib

import pytest

from pvdse_helpers import sweep as S
from pvdse_helpers.__main__ import main
from pvdse_helpers.validation import ParameterError

from conftest import write_tiny_notebook


def test_expand_is_the_cartesian_product():
    combos = S.expand({"a": [1, 2], "b": ["x", "y", "z"]})
    assert len(combos) == 6
    assert combos[0] == {"a": 1, "b": "x"} and combos[-1] == {"a": 2, "b": "z"}
    assert S.expand({"a": [[5, 8], [10]]}) == [{"a": [5, 8]}, {"a": [10]}]


@pytest.mark.parametrize("grid,message", [
    ({"a": []}, "'a' needs a non-empty list"),
    ({"a": 3}, "'a' needs a non-empty list"),
    ({"a b": [1]}, "must be a Python identifier"),
    ({"status": [1]}, "clashes with a table column"),
])
def test_expand_rejects_bad_grids(grid, message):
    with pytest.raises(ParameterError, match=message):
        S.expand(grid)


@pytest.fixture
def sweep_notebook(tmp_path):
    """A chapter whose ``fail`` parameter makes it raise, and which records a claim."""
    return write_tiny_notebook(tmp_path / "01_models.ipynb")


def test_unknown_parameter_named_before_running(sweep_notebook, tmp_path):
    with pytest.raises(ParameterError, match=r"no parameter\(s\) \['gamma'\].*'fail'"):
        S.sweep(sweep_notebook, {"gamma": [1, 2]}, out=tmp_path / "o", progress=False)
    with pytest.raises(ParameterError, match="parameter 'jobs'"):
        S.sweep(sweep_notebook, {"fail": [False]}, jobs=0, out=tmp_path / "o", progress=False)


def _check_result(res, n_runs):
    assert len(res.runs) == n_runs
    failed = res.failed
    assert len(failed) == 1 and failed[0].parameters["fail"] is True
    assert "failed in cell 2" in failed[0].error and "asked to fail" in failed[0].error
    table = res.table
    ok = table[table["status"] != "run-failed"]
    assert len(ok) == n_runs - 1
    assert set(ok["id"]) == {"model.b_columns"}
    # each record's robustness beside its status (this claim records no seeds)
    assert set(ok["robustness"]) == {"not assessed"} and ok["margin"].isna().all()
    assert list(table.columns[:1]) == ["fail"]
    bad = table[table["status"] == "run-failed"]
    assert len(bad) == 1 and bool(bad["fail"].iloc[0]) is True
    assert "asked to fail" in bad["note"].iloc[0]


def test_local_sweep_with_a_failing_run(sweep_notebook, tmp_path):
    res = S.sweep(sweep_notebook, {"fail": [False, True, False]}, fast=True, jobs=2,
                  out=tmp_path / "runs", progress=False)
    _check_result(res, 3)
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["run-000", "run-001", "run-002"]
    assert (tmp_path / "runs" / "run-001" / "01_models.ipynb").exists()
    page = S.render_page(res)
    assert "## Failed runs" in page and "model.b_columns" in page
    assert "| status | robustness | note |" in page
    assert all(r.parameters["fast"] is True for r in res.runs)
    # forked from the sweep's own preload server, which ended with the sweep
    from pvdse_helpers import preload

    assert [r.served for r in res.runs] == [preload.available()] * 3
    assert not (tmp_path / "runs" / S.SERVER).exists()


def test_dask_sweep_with_a_failing_run(sweep_notebook, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster:
        res = S.sweep(sweep_notebook, {"fail": [True, False]}, fast=True,
                      scheduler=cluster.scheduler_address, out=tmp_path / "d", progress=False)
    _check_result(res, 2)


def test_sweep_command_writes_csv_and_exits_nonzero(sweep_notebook, tmp_path, capsys):
    import pandas as pd

    csv = tmp_path / "t.csv"
    page = tmp_path / "t.md"
    rc = main(["sweep", str(sweep_notebook), "-p", "fail", "false", "true", "--fast",
               "--out", str(tmp_path / "c"), "--csv", str(csv), "--page", str(page),
               "--no-progress"])
    assert rc == 1
    table = pd.read_csv(csv)
    assert set(table["status"]) == {"reproduced", "run-failed"}
    assert page.read_text().startswith("# Sweep of 01_models")
    assert "FAILED {'fail': True" in capsys.readouterr().err


# ------------------------------------------------------------ a real chapter
def _chapter_sweep(tmp_path, **kw):
    """Chapter 06 over n_seeds = [0, 1]: 0 is refused by its validation cell (naming the
    parameter), 1 runs (fast, 0.05 s records) and records the noise claims."""
    from pathlib import Path

    nb = Path(__file__).resolve().parents[1] / "notebooks" / "06_noise_sweep.ipynb"
    return S.sweep(nb, {"n_seeds": [0, 1]}, fixed={"t_estimate": 0.05, "sigmas": [0.001, 1.0]},
                   fast=True, progress=False, out=tmp_path / "runs", **kw)


def _check_chapter_result(res):
    assert [r.parameters["n_seeds"] for r in res.runs] == [0, 1]
    bad, good = res.runs
    assert not bad.ok and "n_seeds" in bad.error and "ParameterError" in bad.error
    assert good.ok
    table = res.table
    ok = table[table.status != "run-failed"]
    assert set(ok.id) == {"noise.sigma_set", "noise.error_grows", "noise.max_error"}
    assert (ok.n_seeds == 1).all()
    # the sigma set is the one given, so it differs from the paper's
    assert ok.set_index("id").loc["noise.sigma_set", "status"] == "differs"
    failed = table[table.status == "run-failed"]
    assert len(failed) == 1 and failed.n_seeds.iloc[0] == 0 and "n_seeds" in failed.note.iloc[0]


@pytest.mark.slow
def test_chapter_sweep_with_a_failing_run_locally(tmp_path):
    _check_chapter_result(_chapter_sweep(tmp_path, jobs=2))


@pytest.mark.slow
def test_chapter_sweep_with_a_failing_run_on_dask(tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster:
        _check_chapter_result(_chapter_sweep(tmp_path, scheduler=cluster.scheduler_address))


# ------------------------------------------------------------ isolation of sweeps and runs
def _sleepy_notebook(path, seconds):
    """The tiny chapter, sleeping ``seconds`` after it has recorded its claim."""
    return write_tiny_notebook(path, extra_source=f"import time\ntime.sleep({seconds})\n")


def _held_notebook(path, hold, seconds):
    """The tiny chapter, waiting after it has recorded its claim while the file ``hold``
    exists, ``seconds`` at most."""
    return write_tiny_notebook(path, extra_source=(
        f"import os, time\nuntil = time.monotonic() + {seconds}\n"
        f"while os.path.exists({str(hold)!r}) and time.monotonic() < until:\n"
        "    time.sleep(0.1)\n"))


def test_task_keys_hold_notebook_folder_and_token(tmp_path):
    base = dict(notebook=tmp_path / "a" / "01_models.ipynb", out=tmp_path / "A",
                grid={"fail": [False]}, fixed={}, fast=True, token="t1", i=0)
    key = S.task_key(**base)
    assert key == S.task_key(**base)
    for change in (dict(notebook=tmp_path / "b" / "01_models.ipynb"), dict(out=tmp_path / "B"),
                   dict(token="t2"), dict(i=1), dict(fast=False)):
        assert S.task_key(**{**base, **change}) != key, change


def test_concurrent_sweeps_on_one_cluster_keep_their_results(tmp_path):
    """Two sweeps of one grid into two folders, and a second chapter with the same grid,
    at the same time on one cluster: each run lands in its own sweep's folder."""
    import threading

    from distributed import LocalCluster

    nb1 = _sleepy_notebook((tmp_path / "a").mkdir() or tmp_path / "a" / "01_models.ipynb", 1)
    nb2 = _sleepy_notebook((tmp_path / "b").mkdir() or tmp_path / "b" / "01_models.ipynb", 1)
    plan = {"A": nb1, "B": nb1, "C": nb2}
    results, errors = {}, []
    with LocalCluster(n_workers=1, threads_per_worker=3, processes=False,
                      dashboard_address=None) as cluster:
        start = threading.Barrier(len(plan))

        def one(name):
            try:
                start.wait(timeout=30)
                results[name] = S.sweep(plan[name], {"fail": [False]}, fast=True,
                                        scheduler=cluster.scheduler_address,
                                        out=tmp_path / name, progress=False)
            except Exception as err:  # reported below
                errors.append(err)

        threads = [threading.Thread(target=one, args=(n,)) for n in plan]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=120)
    assert not errors, errors
    for name in plan:
        (run,) = results[name].runs
        assert run.ok, run.error
        assert run.output == tmp_path / name / "run-000" / "01_models.ipynb"
        assert run.output.is_file() and (tmp_path / name / "run-000" / "claims").is_dir()
        assert sorted(p.name for p in (tmp_path / name).iterdir()) == ["run-000"]
        assert list(results[name].table.status) == ["reproduced"]


def test_a_second_sweep_into_a_busy_folder_is_refused(sweep_notebook, tmp_path):
    out = tmp_path / "busy"
    out.mkdir()
    with S._folder_lock(out):
        with pytest.raises(S.SweepError, match="another sweep is writing into"):
            S.sweep(sweep_notebook, {"fail": [False]}, out=out, progress=False)
    assert not (out / S.LOCK).exists()


def test_stale_run_folders_are_replaced_only_by_a_success(sweep_notebook, tmp_path):
    out = tmp_path / "o"
    for k in (0, 1):
        (out / f"run-00{k}").mkdir(parents=True)
        (out / f"run-00{k}" / "stale.txt").write_text("an earlier attempt\n")
    res = S.sweep(sweep_notebook, {"fail": [False, True]}, out=out, progress=False)
    good, bad = res.runs
    assert good.ok and not bad.ok
    assert sorted(p.name for p in (out / "run-000").iterdir()) == ["01_models.ipynb", "claims",
                                                                    "papermill.log"]
    assert (out / "run-001" / "stale.txt").exists()          # kept: the new attempt failed
    assert bad.output == out / "run-001.failed" / "01_models.ipynb" and bad.output.is_file()
    assert sorted(p.name for p in out.iterdir()) == ["run-000", "run-001", "run-001.failed"]


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_is_one_line_within_the_timeout(sweep_notebook, tmp_path):
    import os
    import subprocess
    import sys
    import time

    from conftest import ROOT

    address = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(S.SweepError, match=f"scheduler at {address} within 0.5 s"):
        S.sweep(sweep_notebook, {"fail": [False]}, scheduler=address, connect_timeout=0.5,
                out=tmp_path / "o", progress=False)
    with pytest.raises(ParameterError, match="parameter 'connect_timeout'"):
        S.sweep(sweep_notebook, {"fail": [False]}, scheduler=address, connect_timeout=0,
                out=tmp_path / "o", progress=False)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "pvdse_helpers", "sweep", str(sweep_notebook),
                           "-p", "fail", "false", "--scheduler", address, "--connect-timeout", "1",
                           "--out", str(tmp_path / "c"), "--no-progress"],
                          capture_output=True, text=True, env=env, timeout=120)
    waited = time.monotonic() - t0
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and address in lines[0] and "within 1 s" in lines[0], proc.stderr
    # the option is honoured: distributed's own default would wait 30 s
    assert waited < 25, waited
    assert not (tmp_path / "c").exists()      # nothing written before the connection


def _descendants_with(proc_pid, word, wait_s):
    """The descendants of ``proc_pid`` once one has ``word`` in its command line."""
    import time

    import psutil

    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        procs = psutil.Process(proc_pid).children(recursive=True)
        try:
            if any(word in " ".join(p.cmdline()) for p in procs):
                return procs
        except psutil.Error:
            pass
        time.sleep(0.2)
    raise AssertionError(f"no process with {word!r} under {proc_pid} within {wait_s} s")


@pytest.mark.parametrize("served", [False, True], ids=["cold", "forked-from-a-server"])
def test_a_dead_worker_takes_its_papermill_and_kernel_with_it(tmp_path, served):
    """A process running a sweep task is killed (SIGKILL, as the kernel's OOM killer
    or a lost node would): the run's papermill and kernel end with it and the run
    folder is not filled by the lost attempt; so does the kernel a sweep's preload
    server forked for it (a child of the server, not of the worker)."""
    import os
    import subprocess
    import sys

    import psutil

    from conftest import ROOT
    from pvdse_helpers import build, preload

    nb = _sleepy_notebook(tmp_path / "01_models.ipynb", 120)
    run_dir = tmp_path / "o" / "run-000"
    with contextlib.ExitStack() as stack:
        server_dir = None
        if served:
            pre = build.start_preloader(build.Paths(build=tmp_path / "b"), [nb],
                                        logs=tmp_path / "server")
            stack.callback(pre.close)
            server_dir = str(preload.write_record(tmp_path / "server", pre.wait()).parent)
        task = (str(nb), str(run_dir), {"fast": True}, str(tmp_path), 300.0, server_dir)
        worker = subprocess.Popen([sys.executable, "-c",
                                   "import sys; from pvdse_helpers import sweep; "
                                   f"sweep._run_one({task!r})"],
                                  env={**os.environ, "PYTHONPATH": str(ROOT)})
        procs, forked = [], []
        try:
            # forked from the server, papermill's stand-in is the worker's, the kernel's
            # the server's (papermill, forked, starts it through the same server)
            procs = _descendants_with(worker.pid, "papermill" if served else "ipykernel", 90)
            assert any("papermill" in " ".join(p.cmdline()) for p in procs)
            forked = _descendants_with(pre.proc.pid, "ipykernel", 90) if served else []
            worker.kill()
            worker.wait(timeout=30)
            gone, alive = psutil.wait_procs(procs + forked, timeout=20)
            assert not alive, [p.cmdline() for p in alive]
            assert not run_dir.exists()
        finally:
            worker.kill()
            for p in procs + forked:
                with contextlib.suppress(psutil.Error):
                    p.kill()


# ------------------------------------------------------------ a real cluster
def _wait_for(predicate, wait_s, what):
    import time

    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.2)
    raise AssertionError(f"{what}: not within {wait_s} s")


@pytest.mark.slow
def test_real_cluster_sweep_survives_a_killed_worker(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; a two-run sweep;
    one worker is killed while its run executes: that run's papermill and kernel end,
    the run is retried on the other worker, and the CSV and folders are complete."""
    import contextlib
    import json
    import os
    import shutil
    import signal
    import subprocess
    import sys
    import threading
    from pathlib import Path

    import pandas as pd
    import psutil

    from conftest import ROOT

    dask_cli = shutil.which("dask") or str(Path(sys.executable).with_name("dask"))
    # each run waits, after its kernel has started, while the file `hold` exists (120 s at
    # most), and it exists until the killed run's processes have ended: they must end
    # within 8 s of the kill, so they cannot merely have finished on their own; then the
    # other run and the retried one finish at once
    hold = tmp_path / "hold"
    hold.touch()
    nb = _held_notebook(tmp_path / "01_models.ipynb", hold, 120)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])),
        "OPENBLAS_NUM_THREADS": "1"}
    sched_file = tmp_path / "scheduler.json"
    started = []

    def start(name, *args):
        log = open(tmp_path / f"{name}.log", "w")
        started.append(subprocess.Popen([dask_cli, *args], env=env, cwd=tmp_path, stdout=log,
                                        stderr=subprocess.STDOUT, start_new_session=True))
        log.close()
        return started[-1]

    def stop_all():
        for p in reversed(started):
            family = []
            with contextlib.suppress(psutil.Error):
                family = psutil.Process(p.pid).children(recursive=True)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=15)
            for q in family:
                with contextlib.suppress(psutil.Error):
                    q.kill()

    out, csv = tmp_path / "runs", tmp_path / "sweep.csv"
    victim = []
    try:
        start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", "0",
              "--no-dashboard", "--scheduler-file", str(sched_file))
        _wait_for(sched_file.exists, 60, "the scheduler's address file")
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [start(f"worker{k}", "worker", address, "--host", "127.0.0.1", "--nworkers",
                         "1", "--nthreads", "1", "--no-dashboard", "--name", f"w{k}")
                   for k in range(2)]
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        rc = []
        cli = threading.Thread(target=lambda: rc.append(subprocess.run(
            [sys.executable, "-m", "pvdse_helpers", "sweep", str(nb), "-p", "fail", "false",
             "false", "--fast", "--scheduler", address, "--out", str(out), "--csv", str(csv),
             "--no-progress"], env=env, capture_output=True, text=True, timeout=300)))
        cli.start()
        # one run per worker (one thread each): kill the second worker mid-run
        victim = [p for p in _descendants_with(workers[1].pid, "ipykernel", 120)
                  if "papermill" in " ".join(p.cmdline()) or "ipykernel" in " ".join(p.cmdline())]
        assert len(victim) >= 2, [p.cmdline() for p in victim]
        os.killpg(workers[1].pid, signal.SIGKILL)
        gone, alive = psutil.wait_procs(victim, timeout=8)
        assert not alive, [p.cmdline() for p in alive]
        hold.unlink()
        cli.join(timeout=300)
        assert rc, "the sweep did not end"
        proc = rc[0]
        assert proc.returncode == 0, proc.stderr
        # nothing of this sweep is left running anywhere
        left = [p for p in psutil.process_iter(["cmdline"])
                if str(out) in " ".join(p.info["cmdline"] or [])]
        assert not left, [p.info["cmdline"] for p in left]
    finally:
        hold.unlink(missing_ok=True)
        stop_all()
        for p in victim:            # left running only when the test has failed
            with contextlib.suppress(psutil.Error):
                p.kill()
    table = pd.read_csv(csv)
    assert sorted(table.run) == ["run-000", "run-001"]
    assert set(table.status) == {"reproduced"} and set(table.id) == {"model.b_columns"}
    assert sorted(p.name for p in out.iterdir()) == ["run-000", "run-001"]
    for k in (0, 1):
        assert sorted(p.name for p in (out / f"run-00{k}").iterdir()) == [
            "01_models.ipynb", "claims", "papermill.log"]
        assert (out / f"run-00{k}" / "claims" / "01_models.json").is_file()
