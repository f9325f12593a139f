"""Fault injection on the build and the command line, on the tiny book of conftest.py:
reruns outside the build, deleted and damaged records, a truncated cache, bad parameter
names and values, signals, concurrent builds and ``run --out`` into ``build/``."""
import json
import os
import signal
import subprocess
import sys
import threading
import time

import nbformat as nbf
import pytest

from pvdse_helpers import build as B
from pvdse_helpers import guard
from pvdse_helpers.__main__ import main

from conftest import ROOT, write_tiny_notebook


def _report(paths, tmp_path, name="report.md"):
    dest = tmp_path / name
    B.write_report_page(paths, dest, executed=[paths.executed / "01_models.ipynb"])
    return dest.read_text()


def _claims(paths):
    return json.loads((paths.executed / "01_models.claims.json").read_text())


# ------------------------------------------------------------------ records belong to their run
def test_reruns_outside_the_build_and_damaged_cache_entries(tiny_book, tmp_path, capsys):
    P = tiny_book
    pages = B.resolve_toc(P)
    first = B.execute(pages, P, fast=True, progress=False)
    assert first[0].ok and not first[0].cached and first[0].note == ""
    assert "fast=True" in _report(P, tmp_path)

    # a plain papermill rerun with other parameters writes its records elsewhere
    env = {k: v for k, v in os.environ.items() if k != "PVDSE_CLAIMS_DIR"}
    env["PYTHONPATH"] = str(ROOT)
    out = tmp_path / "plain.ipynb"
    subprocess.run([sys.executable, "-m", "papermill", str(P.notebooks / "01_models.ipynb"),
                    str(out), "-p", "fast", "False", "--no-progress-bar"], cwd=P.notebooks,
                   env=env, check=True, capture_output=True)
    plain = ROOT / "build" / "runs" / "claims" / "01_models.json"
    assert json.loads(plain.read_text())[0]["note"] == "fast=False"
    assert B.is_cached(pages[1], P, {"fast": True})
    assert _claims(P)[0]["note"] == "fast=True"
    text = _report(P, tmp_path)
    assert "fast=True" in text and "fast=False" not in text

    # deleted, damaged and edited records, a truncated notebook: re-executed, with the file named
    rec_file = P.executed / "01_models.claims.json"
    nb_file = P.executed / "01_models.ipynb"
    edited = json.dumps([{**_claims(P)[0], "value": False}])
    good = {f: f.read_bytes() for f in (rec_file, nb_file)}
    for label, damage, named, rerun in (
            ("deleted record", lambda: rec_file.unlink(), "claims.json is missing", True),
            ("damaged record", lambda: rec_file.write_text('[{"id": '), "not valid JSON", False),
            ("edited record", lambda: rec_file.write_text(edited), "was changed after", False),
            ("truncated notebook",
             lambda: nb_file.write_bytes(nb_file.read_bytes()[:200]), "01_models.ipynb", True)):
        damage()
        hit, problem = B.cache_state(pages[1], P, {"fast": True})
        assert not hit and named in problem, label
        assert B.chapter_records(P, "01_models") == [], label     # never published
        if not rerun:         # execute() acts on cache_state, shown with the two reruns
            for f, data in good.items():
                f.write_bytes(data)
            assert B.cache_problem("01_models", P) is None
            continue
        capsys.readouterr()
        res = B.execute(pages, P, fast=True, progress=False)[0]
        assert res.ok and not res.cached, label
        assert named in res.note and "re-executing 01_models" in res.note, label
        assert named in capsys.readouterr().err, label
        assert B.cache_problem("01_models", P) is None, label
        assert _claims(P)[0]["value"] is True, label
        good = {f: f.read_bytes() for f in (rec_file, nb_file)}


# ------------------------------------------------------------------ parameters
def _chapter_with_check(path):
    """A chapter whose parameters cell has ``x`` and whose next cell validates it."""
    nb = nbf.v4.new_notebook()
    params = nbf.v4.new_code_cell("fast = False  # True or False\nx = 1.0  # in [0, 10]")
    params.metadata["tags"] = ["parameters"]
    nb.cells = [nbf.v4.new_markdown_cell("# Checked chapter"), params,
                nbf.v4.new_code_cell("from pvdse_helpers.validation import check\n"
                                     "x = check('x', x, low=0, high=10)\nprint(x)")]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbf.write(nb, str(path))
    return path


def test_names_outside_the_parameters_cell_are_refused(tiny_book, tmp_path, capsys):
    nb = str(tiny_book.notebooks / "01_models.ipynb")
    out = tmp_path / "out"
    rc = main(["run", nb, "-p", "fial", "true", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "'fial'" in err and "valid names: fast, fail" in err
    assert not out.exists()
    marker = tmp_path / "F"
    rc = main(["run", nb, "-p", f"import os; os.system('touch {marker}'); fail", "1",
               "--out", str(out)])
    assert rc == 2 and not marker.exists() and not out.exists()
    pfile = tmp_path / "p.yaml"
    pfile.write_text("fail: false\nfsat: true\n")
    rc = main(["run", nb, "-f", str(pfile), "--out", str(out)])
    assert rc == 2 and "'fsat'" in capsys.readouterr().err
    rc = main(["sweep", nb, "-p", "fial", "true", "false", "--out", str(out)])
    assert rc == 2 and "valid names: fast, fail" in capsys.readouterr().err
    assert not out.exists()


def test_yaml_tags_are_refused_in_one_line(tiny_book, tmp_path, capsys):
    pfile = tmp_path / "p.yaml"
    pfile.write_text("fail: !!python/object/apply:os.system ['true']\n")
    rc = main(["run", str(tiny_book.notebooks / "01_models.ipynb"), "-f", str(pfile),
               "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "line 1: YAML tags" in err[0] and str(pfile) in err[0]


def test_values_are_read_as_yaml_1_2():
    from pvdse_helpers.__main__ import split_parameters
    from pvdse_helpers.chapter_params import parse_value

    assert parse_value("1e-4") == 1e-4 and isinstance(parse_value("1e-4"), float)
    assert parse_value("010") == 10 and parse_value("-1e-4") == -1e-4
    assert parse_value("[5, 1e-3]") == [5, 1e-3] and parse_value("true") is True
    assert parse_value("0o10") == 8 and parse_value("yes") == "yes"
    rest, groups = split_parameters(["run", "04_ukf", "-p", "dt", "-1e-4", "--fast"], "run")
    assert rest == ["run", "04_ukf", "--fast"] and groups == [["dt", "-1e-4"]]
    rest, groups = split_parameters(["sweep", "nb", "-p", "dt", "-1e-4", "-.5", "--jobs", "1",
                                     "-p", "seed", "0", "1"], "sweep")
    assert rest == ["sweep", "nb", "--jobs", "1"]
    assert groups == [["dt", "-1e-4", "-.5"], ["seed", "0", "1"]]


def test_infeasible_memory_is_refused_with_the_estimate(capsys, tmp_path):
    from pvdse_helpers.knobs.catalogue import check_record_memory
    from pvdse_helpers.validation import ParameterError

    defaults = {"dt": 1e-4, "t_end": 5.0}
    assert check_record_memory(defaults, "04_ukf", available=16 * 2**30) < 2**30   # the defaults fit
    with pytest.raises(ParameterError, match=r"'t_end' = 20 s and 'dt' = 1e-06 s of 04_ukf need about .* GiB"):
        check_record_memory({"dt": 1e-6, "t_end": 20}, "04_ukf", available=16 * 2**30)
    rc = main(["run", "04_ukf", "-p", "dt", "0.000001", "-p", "t_end", "100",
               "--out", str(tmp_path / "o")])
    assert rc == 2 and "GiB" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_parameter_error_in_the_chapter_is_one_line(tmp_path, capsys):
    nb = _chapter_with_check(tmp_path / "checked.ipynb")
    rc = main(["run", str(nb), "-p", "x", "-1e-4", "--out", str(tmp_path / "o"),
               "--no-progress"])
    err = [ln for ln in capsys.readouterr().err.strip().splitlines()
           if not ln.startswith("running ")]
    assert rc == 2 and len(err) == 1, err
    assert "parameter 'x' must be in [0, 10], got -0.0001" in err[0]
    log = err[0].split("full log: ")[1].rstrip(")")
    with open(log) as fh:
        assert "ParameterError" in fh.read()


def test_run_out_never_touches_the_build_folders(capsys):
    paths = B.Paths()
    for target in (paths.executed, paths.executed / "sub", paths.build / "claims",
                   paths.html, paths.build):
        before = sorted(p.name for p in target.iterdir()) if target.is_dir() else None
        rc = main(["run", "01_models", "--out", str(target)])
        assert rc == 2 and "only the build writes" in capsys.readouterr().err, target
        after = sorted(p.name for p in target.iterdir()) if target.is_dir() else None
        assert before == after


# ------------------------------------------------------------------ one build at a time
def test_a_second_build_exits_naming_the_holder(tiny_book, capsys):
    P = tiny_book
    with guard.build_lock(P.build):
        rc = main(["build", "--fast", "--no-progress", "--book-dir", str(P.book),
                   "--notebooks-dir", str(P.notebooks), "--build-dir", str(P.build)])
        err = capsys.readouterr().err
        assert rc == 1 and f"pid {os.getpid()}" in err and ".lock" in err
        got = []
        waiter = threading.Thread(target=lambda: got.append(
            guard.build_lock(P.build, wait=True, poll=0.05).__enter__()))
        waiter.start()
        time.sleep(0.5)
        assert not got                       # still waiting while the first one holds it
    waiter.join(timeout=10)
    assert got and got[0] == P.build / ".lock"


# ------------------------------------------------------------------ signals
def _sleeping_chapter(path, pid_file):
    nb = nbf.v4.new_notebook()
    params = nbf.v4.new_code_cell("fast = False  # True or False")
    params.metadata["tags"] = ["parameters"]
    nb.cells = [nbf.v4.new_markdown_cell("# Sleeping chapter"), params,
                nbf.v4.new_code_cell(f"import os, time\nopen({str(pid_file)!r}, 'w')"
                                     ".write(str(os.getpid()))\ntime.sleep(120)")]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbf.write(nb, str(path))


@pytest.mark.parametrize("signum,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_build_cleanly(tiny_book_warm, tmp_path, signum, code):
    import psutil

    P = tiny_book_warm
    pid_file = tmp_path / "kernel.pid"
    # chapters start longest first (build.EXPECTED_SECONDS): 02 runs, 01 waits behind it
    _sleeping_chapter(P.notebooks / "02_identification.ipynb", pid_file)
    write_tiny_notebook(P.notebooks / "01_models.ipynb")             # queued behind it
    (P.book / "_toc.yml").write_text("format: jb-book\nroot: intro\nchapters:\n"
                                     "- file: 01_models\n- file: 02_identification\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "pvdse_helpers", "build", "--jobs", "1",
                             "--no-progress", "--book-dir", str(P.book), "--notebooks-dir",
                             str(P.notebooks), "--build-dir", str(P.build)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # the build's start (its preload server's imports, the kernel's start): the whole
        # test took 51-57 s with the suite alone on the two cores, the start alone over
        # 120 s with about five times as many busy processes as cores
        deadline = time.time() + 400
        while not (pid_file.exists() and pid_file.read_text()) and time.time() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.2)
        assert pid_file.exists(), "the sleeping chapter's kernel did not start within 400 s"
        kernel = int(pid_file.read_text())
        tree = psutil.Process(proc.pid).children(recursive=True)
        assert kernel in {p.pid for p in tree}
        t0 = time.time()
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=30)
        took = time.time() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert took < 15
    assert err.strip().splitlines()[-1].startswith(f"build stopped by {signum.name}")
    assert len([ln for ln in err.splitlines() if "Traceback" in ln]) == 0, err
    time.sleep(0.5)
    alive = [p for p in tree if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    assert not alive, alive
    assert not list(P.build.glob(".scratch-*")) and not list(P.build.glob(".staging-*"))
    assert not list(P.build.glob(".html-*"))
    assert not (P.executed / "01_models.ipynb").exists()
    assert not (P.executed / "02_identification.ipynb").exists()
    with guard.build_lock(P.build):            # the lock went with the process
        pass


def test_a_chapter_that_records_nothing_is_a_warning(tiny_book):
    from pvdse_helpers.paper import load_ledger

    P = tiny_book
    nb = P.executed / "01_models.ipynb"
    P.executed.mkdir(parents=True)
    write_tiny_notebook(nb)
    prov = B.chapter_provenance(nb, {"fast": False}, "0" * 64)
    rec = B.write_records([], prov, P.executed / "01_models.claims.json")
    import hashlib

    digest = lambda f: hashlib.sha256(f.read_bytes()).hexdigest()      # noqa: E731
    (P.executed / "01_models.hash").write_text(json.dumps(
        {"version": B.MANIFEST_VERSION, "key": "0" * 64, "notebook_sha256": digest(nb),
         "claims_sha256": digest(rec), "provenance": prov}))
    n = sum(c["notebook"] == "01_models" for c in load_ledger(P.ledger))
    assert B.unrecorded_claims(P, ["01_models"]) == [
        f"01_models recorded none of its {n} claims of the ledger ({rec}): they show as "
        "not reproduced"]
    B.write_records([{"id": "model.b_columns", "value": True, "status": "reproduced",
                      "note": ""}], prov, rec)
    (P.executed / "01_models.hash").write_text(json.dumps(
        {"version": B.MANIFEST_VERSION, "key": "0" * 64, "notebook_sha256": digest(nb),
         "claims_sha256": digest(rec), "provenance": prov}))
    assert B.unrecorded_claims(P, ["01_models"]) == []


def test_sweep_records_carry_their_provenance(tiny_book, tmp_path):
    out = tmp_path / "sweep"
    rc = main(["sweep", str(tiny_book.notebooks / "01_models.ipynb"), "-p", "fail", "false",
               "--fast", "--jobs", "1", "--out", str(out), "--no-progress"])
    assert rc == 0
    (records,) = [json.loads(f.read_text()) for f in out.glob("run-*/claims/*.json")]
    prov = records[0]["provenance"]
    assert prov["parameters"] == {"fast": True, "fail": False} and prov["changed"] == ["fast"]
