"""The preload server (pvdse_helpers.preload): a forked program behaves as the
``python -m`` it stands for (arguments, environment, working directory, streams, exit
code, signals), dies with its stand-in, and a papermill run through it executes a
notebook as a cold one does."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import nbformat as nbf
import pytest

from conftest import ROOT
from pvdse_helpers import preload
from pvdse_helpers.build import kernel_env

pytestmark = pytest.mark.skipif(not preload.available(), reason="needs fork and fd passing")

PROGRAM = textwrap.dedent("""
    import json, os, signal, sys, time
    mode = sys.argv[1]
    if mode == "echo":
        print(json.dumps({"argv": sys.argv, "cwd": os.getcwd(), "var": os.environ.get("PL_VAR"),
                          "pid": os.getpid(), "numpy": "numpy" in sys.modules}), flush=True)
        sys.exit(int(sys.argv[2]))
    if mode == "sleep":
        def on_term(signum, frame):
            open(sys.argv[2], "w").write("got %d" % signum)
            sys.exit(7)
        signal.signal(signal.SIGTERM, on_term)
        open(sys.argv[2] + ".pid", "w").write(str(os.getpid()))
        time.sleep(60)
""")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    folder = tmp_path_factory.mktemp("preload")
    (folder / "pl_program.py").write_text(PROGRAM)
    pre = preload.start(kernel_env(folder / "claims"), modules=("numpy", "pvdse_helpers"))
    try:
        yield pre, folder
    finally:
        pre.close()


def _wait_for(path, timeout=30):
    deadline = time.time() + timeout
    while not (path.exists() and path.read_text()) and time.time() < deadline:
        time.sleep(0.05)
    assert path.exists(), f"{path} never written"
    return path.read_text()


def test_a_forked_program_is_the_module_it_stands_for(server):
    pre, folder = server
    env = {**os.environ, "PL_VAR": "seen"}
    out = subprocess.run(pre.command("pl_program", "echo", 3), cwd=folder, env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 3, out.stderr
    got = json.loads(out.stdout)
    assert got["argv"] == [str(folder / "pl_program.py"), "echo", "3"]   # as `python -m` sets it
    assert got["cwd"] == str(folder) and got["var"] == "seen"
    assert got["numpy"]                       # imported by the server, not by the program
    assert got["pid"] != pre.proc.pid
    out = subprocess.run(pre.command("pl_program", "echo", 0), cwd=folder, env=os.environ,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and json.loads(out.stdout)["var"] is None   # its own env


def test_signals_reach_the_program_and_it_dies_with_its_stand_in(server):
    import psutil

    pre, folder = server
    mark = folder / "term"
    proc = subprocess.Popen(pre.command("pl_program", "sleep", mark), cwd=folder)
    pid = int(_wait_for(folder / "term.pid"))
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 7                         # the program's exit code
    assert mark.read_text() == f"got {int(signal.SIGTERM)}"

    (folder / "term.pid").unlink()
    proc = subprocess.Popen(pre.command("pl_program", "sleep", folder / "kill"), cwd=folder)
    pid = int(_wait_for(folder / "kill.pid"))
    proc.kill()                                               # no chance to pass it on
    proc.wait(timeout=30)
    deadline = time.time() + 30
    while psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE \
            and time.time() < deadline:
        time.sleep(0.05)
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE


def test_closing_the_server_ends_its_programs(tmp_path):
    import psutil

    (tmp_path / "pl_program.py").write_text(PROGRAM)
    pre = preload.start(kernel_env(tmp_path / "claims"), modules=())
    proc = subprocess.Popen(pre.command("pl_program", "sleep", tmp_path / "x"), cwd=tmp_path)
    pid = int(_wait_for(tmp_path / "x.pid"))
    pre.close()
    assert not pre.alive() and not pre.folder.exists()
    proc.wait(timeout=30)
    time.sleep(0.2)
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE


def test_a_stand_in_whose_parent_dies_while_the_server_forks_ends(tmp_path):
    """The stand-in watches its parent from its start: a parent that dies while the
    server has not yet answered (a loaded machine, a killed sweep worker) ends it, and so
    a kernel stand-in whose launcher has already gone never starts a kernel."""
    import socket

    import psutil

    path = tmp_path / "slow.sock"
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(path))
    listener.listen(1)
    # a parent that starts the stand-in, says its pid and exits once the stand-in has
    # connected (while the server has not answered)
    parent = subprocess.run(
        [sys.executable, "-c", "import subprocess, sys, time; p = subprocess.Popen([sys.executable, "
         f"{str(preload.CLIENT)!r}, {str(path)!r}, 'some_module'], stdout=subprocess.DEVNULL, "
         "stderr=subprocess.DEVNULL); print(p.pid, flush=True); time.sleep(2)"],
        capture_output=True, text=True, timeout=60)
    stand_in = psutil.Process(int(parent.stdout))
    listener.settimeout(30)
    conn, _ = listener.accept()              # a server that takes its time: no answer yet
    alive = [stand_in]
    try:
        _, alive = psutil.wait_procs([stand_in], timeout=15)
        assert not alive, "the stand-in outlived its parent while waiting for the server"
    finally:
        conn.close()
        listener.close()
        for p in alive:
            p.kill()
    env = {**os.environ, "JPY_PARENT_PID": "1"}          # a launcher that is not the parent
    out = subprocess.run([sys.executable, str(preload.CLIENT), str(path), "ipykernel_launcher"],
                         env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "launcher ended before the kernel started" in out.stderr


def test_no_server_and_a_late_server_are_named(tmp_path):
    out = subprocess.run([sys.executable, str(preload.CLIENT), str(tmp_path / "none"), "x"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and f"no preload server at {tmp_path / 'none'}" in out.stderr
    with pytest.raises(preload.PreloadError, match="did not start within"):
        preload.start(kernel_env(tmp_path / "claims"), modules=("numpy",), timeout=1e-6)


def test_papermill_through_the_server_executes_a_notebook(server, tmp_path):
    pre, _ = server
    nb = nbf.v4.new_notebook(cells=[
        nbf.v4.new_code_cell("x = 1", metadata={"tags": ["parameters"]}),
        nbf.v4.new_code_cell("import os\nimport matplotlib.pyplot as plt\n"
                             "plt.plot([0, x]); plt.show()\n"
                             "print(os.environ['PVDSE_CLAIMS_DIR'], x)")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    src, dest = tmp_path / "in.ipynb", tmp_path / "out.ipynb"
    nbf.write(nb, str(src))
    env = pre.env(kernel_env(tmp_path / "claims"))
    out = subprocess.run(pre.command("papermill", src, dest, "-k", preload.KERNEL_NAME, "-p", "x", 5,
                                     "--no-progress-bar", "--cwd", tmp_path),
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "Ctrl-C will not work" not in out.stdout + out.stderr   # the kernel knows its parent
    cells = json.loads(dest.read_text())["cells"]
    outputs = cells[-1]["outputs"]
    assert any("image/png" in o.get("data", {}) for o in outputs)   # the inline backend
    text = "".join("".join(o.get("text", "")) for o in outputs)
    assert text.split() == [str(tmp_path / "claims"), "5"]


def test_a_run_whose_server_has_ended_starts_cold(tmp_path, capsys):
    from pvdse_helpers.build import run_notebook

    pre = preload.start(kernel_env(tmp_path / "claims"), modules=())
    pre.proc.kill()
    pre.proc.wait()
    nb = nbf.v4.new_notebook(cells=[nbf.v4.new_code_cell("print(6 * 7)")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    src = tmp_path / "cold.ipynb"
    nbf.write(nb, str(src))
    try:
        res = run_notebook(src, tmp_path / "out" / "cold.ipynb", preloader=pre,
                           log=tmp_path / "log.txt")
    finally:
        pre.close()
    assert res.ok, res.error
    assert "the preload server has ended; cold starts cold" in capsys.readouterr().err
    out = json.loads((tmp_path / "out" / "cold.ipynb").read_text())["cells"][0]["outputs"]
    assert "".join(out[0]["text"]).strip() == "42"


def test_a_recorded_server_is_attached_to_and_outlives_its_users(server, tmp_path):
    """What ``serve`` records, ``run`` and ``sweep`` attach to (preload.attach): the
    attached server forks the program as the one that started it does, and closing the
    attachment leaves the server running."""
    pre, folder = server
    assert preload.attach(tmp_path / "none") == (None, "")            # nothing recorded
    preload.write_record(tmp_path, pre)
    got, why = preload.attach(tmp_path)
    assert why == "" and isinstance(got, preload.AttachedPreloader) and got.alive()
    out = subprocess.run(got.command("pl_program", "echo", 0), cwd=folder, env=os.environ,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and json.loads(out.stdout)["numpy"], out.stderr
    got.close()
    assert pre.alive()


@pytest.mark.parametrize("change, says", [
    ({"source": "0000"}, "older sources"),
    ({"pid": 2 ** 22 + 12345}, "has ended"),
    ({"python": "/nowhere/python"}, "not "),
    (None, "damaged"),
])
def test_a_stale_dead_or_damaged_record_is_not_attached_to(server, tmp_path, change, says):
    pre, _ = server
    record = preload.write_record(tmp_path, pre)
    if change is None:
        record.write_text("{not json")
    else:
        record.write_text(json.dumps({**json.loads(record.read_text()), **change}))
    got, why = preload.attach(tmp_path)
    assert got is None and says in why, why


# --------------------------------------------------------------------------- what a server imports
def _notebook(path, *sources):
    nb = nbf.v4.new_notebook()
    nb.cells = [nbf.v4.new_markdown_cell("import pysindy  (prose, not code)")]
    nb.cells += [nbf.v4.new_code_cell(src) for src in sources]
    nbf.write(nb, str(path))
    return path


def test_a_notebook_names_what_it_imports(tmp_path):
    nb = _notebook(tmp_path / "a.ipynb", "%matplotlib inline\nimport numpy as np, scipy.signal",
                   "from pvdse_helpers.paper import Recorder\nfrom pvdse_helpers import metrics",
                   "def f():\n    import pandas\n", "this is not python (")
    named, sources = preload.notebook_imports([nb])
    assert named == {"numpy", "scipy.signal", "pvdse_helpers.paper.Recorder",
                     "pvdse_helpers.metrics", "pandas"}
    assert sources == {"pvdse_helpers.paper", "pvdse_helpers"}
    mods = preload.modules_for([nb])
    assert mods[:len(preload.KERNEL_MODULES)] == preload.KERNEL_MODULES
    # the package named in `from pvdse_helpers import metrics` brings no other of its modules
    assert {"pvdse_helpers.metrics", "pvdse_helpers.paper", "pandas"} <= set(mods)
    assert "pvdse_helpers.studies" not in mods and "pysindy" not in mods
    assert preload.modules_for([tmp_path / "missing.ipynb"]) == preload.MODULES


_IMPORTED = """
import sys
from pvdse_helpers import preload
preload._import(preload.modules_for(sys.argv[1:]))
print(" ".join(m for m in preload.MODULES if m in sys.modules))
print(" ".join(m for m in ("pysindy", "sklearn", "numba") if m in sys.modules))
"""


def _server_imports(notebooks):
    out = subprocess.run([sys.executable, "-c", _IMPORTED, *map(str, notebooks)], check=True,
                         capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    done, heavy = out.stdout.splitlines()[-2:]
    return done.split(), heavy.split()


def test_the_books_server_imports_every_library_and_a_small_chapters_leaves_the_heavy_out(tmp_path):
    """For the book's chapters a server imports all of MODULES (what the chapters import,
    and what those make needed: scipy's submodules, filterpy with the estimators, the
    claim data with the paper package); for a chapter that plots and records a claim,
    neither pysindy nor scikit-learn nor numba."""
    done, _ = _server_imports(sorted((ROOT / "notebooks").glob("*.ipynb")))
    assert sorted(done) == sorted(preload.MODULES)
    small = _notebook(tmp_path / "01_models.ipynb",
                      "import matplotlib.pyplot as plt\nfrom pvdse_helpers.paper import Recorder")
    done, heavy = _server_imports([small])
    assert heavy == [] and "pvdse_helpers.paper" in done and "matplotlib.pyplot" in done
