"""Programs forked from one process that has imported the chapters' libraries once.

Every chapter runs in a papermill process of its own, which starts a Jupyter kernel of
its own. Started cold, each of the two imports numpy, scipy, pandas, scikit-learn,
pysindy, numba, matplotlib, IPython and this package again, the same work ten times
over (in a full build, forking them instead cut the chapters' summed time from 159 s to
133 s; ``benchmarks/bench_build.py`` prints the figures). A
:class:`Preloader` imports them once in a server process and then forks it for each
papermill run and each kernel. A build's server imports what its chapters need
(:func:`modules_for`): all of the libraries for the book, the light ones for a small
chapter. The forked program gets the environment, working
directory and standard streams of a stand-in process (:mod:`._preload_client`), so
papermill and jupyter_client start and stop it as they would ``python -m ...``.

Only the import work is shared: each program is a fresh fork of the server, which runs
no code of a chapter, so no state passes from one chapter to the next. The server runs
nothing but the imports of :data:`MODULES` before it forks, and starts no thread, since
a fork copies only the thread that calls it. Settings that libraries read at import time
(the numba cache folder, the BLAS threads, the matplotlib backend) are those of the
environment the server is started with, which is why :func:`start` takes the kernels'.

POSIX only (``fork`` and file-descriptor passing); :func:`available` says whether this
platform has them, and the build runs its processes cold without them.

A server can also outlive one command: ``python -m pvdse_helpers serve`` starts one and
writes where it listens (:func:`write_record`, ``build/preload/server.json``), and
``run`` and ``sweep`` then fork their papermill and kernel from it (:func:`attach`),
so that a rerun pays its compute and not the imports. A record whose server has ended,
or whose server imported other sources of this package than the checkout's (an edit
since it started), is not attached to: the command says so and starts cold.
"""
from __future__ import annotations

import ast
import atexit
import importlib
import json
import os
import runpy
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from pathlib import Path

from . import _numba_cache_dir

CLIENT = Path(__file__).with_name("_preload_client.py")
KERNEL_NAME = "pvdse-preloaded"

#: What the server imports before it forks: what papermill and an ipykernel import at
#: start, and the libraries and modules the chapters import (their import cells and
#: ``configure``). ``matplotlib.pyplot`` is imported, its backend is not: the inline
#: backend sets itself up on import inside a kernel, so it must be imported there.
MODULES = (
    "numpy", "scipy.linalg", "scipy.integrate", "scipy.optimize", "scipy.signal",
    "scipy.stats", "scipy.interpolate", "pandas", "sklearn.linear_model", "yaml",
    "numba", "pysindy", "filterpy.kalman", "matplotlib", "matplotlib.pyplot",
    "papermill", "papermill.execute", "nbclient", "nbformat", "jupyter_client",
    "ipykernel.kernelapp", "ipykernel.ipkernel", "IPython", "myst_nb",
    "pvdse_helpers", "pvdse_helpers.config", "pvdse_helpers.paper", "pvdse_helpers.plots",
    # the paper's tables and claim rules, which pvdse_helpers.paper loads on first use
    "pvdse_helpers.claimdata.evidence", "pvdse_helpers.claimdata.ledger",
    "pvdse_helpers.claimdata.recorder", "pvdse_helpers.claimdata.tables", "pvdse_helpers.paper.report",
    "pvdse_helpers.paper.identification", "pvdse_helpers.paper.estimation",
    "pvdse_helpers.paper.sparsity", "pvdse_helpers.paper.noise",
    "pvdse_helpers.paper.grid_resistance", "pvdse_helpers.paper.microgrid",
    "pvdse_helpers.paper.methods", "pvdse_helpers.paper.noise_statistics",
    "pvdse_helpers.paper.own_record", "pvdse_helpers.paper.models",
    "pvdse_helpers.paper.observability",
    "pvdse_helpers.systems", "pvdse_helpers.simulate", "pvdse_helpers.identify",
    "pvdse_helpers.estimate", "pvdse_helpers.studies", "pvdse_helpers.metrics",
    "pvdse_helpers.methods", "pvdse_helpers.microgrid",
)


#: What a kernel that papermill runs imports, whatever its notebook holds.
KERNEL_MODULES = (
    "numpy", "matplotlib", "matplotlib.pyplot", "papermill", "papermill.execute", "nbclient",
    "nbformat", "jupyter_client", "ipykernel.kernelapp", "ipykernel.ipkernel", "IPython",
)

#: Modules of :data:`MODULES` that a module imports on first use only: preloaded once
#: that module is.
ON_FIRST_USE = {
    # what recording a claim loads (the Xi tables come with pvdse_helpers.paper.identification)
    "pvdse_helpers.paper": ("pvdse_helpers.claimdata.evidence", "pvdse_helpers.claimdata.ledger",
                            "pvdse_helpers.claimdata.recorder"),
    "pvdse_helpers.estimate": ("filterpy.kalman",),          # the filterpy engine
}


def notebook_imports(notebooks) -> tuple:
    """The modules the code cells of ``notebooks`` import by name, as two sets: what
    ``import a.b`` and ``from a import x`` name in full (``a.b``, ``a.x``; ``x`` may be a
    name, not a module) and the ``a`` of ``from a import x``. Cells that do not parse as
    Python (magics) are skipped."""
    named, sources = set(), set()
    for path in notebooks:
        cells = json.loads(Path(path).read_text(encoding="utf-8")).get("cells", [])
        for cell in cells:
            if cell.get("cell_type") != "code":
                continue
            src = cell.get("source", "")
            src = "".join(src) if isinstance(src, list) else src
            try:
                tree = ast.parse("\n".join(ln for ln in src.splitlines()
                                           if not ln.lstrip().startswith(("%", "!"))))
            except SyntaxError:
                continue
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    named |= {a.name for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    sources.add(node.module)
                    named |= {f"{node.module}.{a.name}" for a in node.names}
    return named, sources


def modules_for(notebooks) -> tuple:
    """What a server for the chapters ``notebooks`` imports first: the kernel's own
    (:data:`KERNEL_MODULES`) and, of :data:`MODULES`, each module the chapters import
    (:func:`notebook_imports`) and the submodules of those they import in full (not of
    ``a`` in ``from a import x``: ``from pvdse_helpers import metrics`` wants one module of
    the package, not all). :func:`serve` then adds the rest of :data:`MODULES` that these
    have made needed (:func:`_needed`): a small chapter's server leaves pysindy and
    scikit-learn out (5 s of imports against 2 s), the book's imports all of them."""
    try:
        named, sources = notebook_imports(notebooks)
    except (OSError, ValueError):        # a notebook not read: its run says why
        return MODULES
    wanted = [m for m in MODULES if m in named or m in sources
              or any(m.startswith(n + ".") for n in named)]
    return tuple(dict.fromkeys(KERNEL_MODULES + tuple(wanted)))


def _needed(name: str) -> bool:
    """Whether the module ``name`` of :data:`MODULES` is needed by what the server has
    imported: a library's submodule once the library is in (the chapters reach
    ``scipy.signal`` through ``scipy``), or a module that an imported one loads on first
    use (:data:`ON_FIRST_USE`)."""
    if any(name in later and first in sys.modules for first, later in ON_FIRST_USE.items()):
        return True
    top = name.partition(".")[0]
    return top != __name__.partition(".")[0] and top in sys.modules


class PreloadError(RuntimeError):
    """The preload server could not start (the message says why)."""


def available() -> bool:
    """Whether this platform can fork programs from a server (``fork`` and fd passing)."""
    return hasattr(os, "fork") and hasattr(socket, "send_fds") and hasattr(socket, "AF_UNIX")


# --------------------------------------------------------------------------- server
def _recv_exact(sock, n):
    data = b""
    while len(data) < n:
        part = sock.recv(n - len(data))
        if not part:
            raise EOFError("connection closed")
        data += part
    return data


def _exit_code(err: SystemExit) -> int:
    code = err.code
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


#: Trait defaults that their class reads from the environment when it is defined, i.e.
#: in the server: (module, class, trait, variable), set again from the program's.
ENV_DEFAULTS = (("ipykernel.kernelapp", "IPKernelApp", "parent_handle", "JPY_PARENT_PID"),
                ("ipykernel.kernelapp", "IPKernelApp", "interrupt", "JPY_INTERRUPT_EVENT"))


def _reset_env_defaults():
    for module, cls, trait, var in ENV_DEFAULTS:
        mod = sys.modules.get(module)
        if mod is None:
            continue
        klass, value = getattr(mod, cls), int(os.environ.get(var) or 0)
        getattr(klass, trait).default_value = value
        # traitlets keeps a static default per class too, read when an instance is made
        static = klass.__dict__.get("_static_immutable_initial_values")
        if isinstance(static, dict) and trait in static:
            static[trait] = value


def _run_child(conn, request, fds):
    """In the forked process: become ``python -m <module> <args>`` and exit with its code."""
    code = 1
    try:
        os.setpgid(0, 0)
        for target, fd in enumerate(fds):
            os.dup2(fd, target)
            os.close(fd)
        for sig in (signal.SIGCHLD, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        os.environ.clear()
        os.environ.update(request["env"])
        os.chdir(request["cwd"])
        sys.argv = [request["module"], *request["args"]]
        sys.path[0] = os.getcwd()            # as `python -m` sets it
        _reset_env_defaults()
        conn.sendall(struct.pack("!q", os.getpid()))

        def watch_client():
            # the stand-in has nothing more to send: its end of the socket closes only
            # when it dies, and the program must not outlive it
            try:
                conn.recv(1)
            except OSError:
                pass
            os._exit(1)

        threading.Thread(target=watch_client, daemon=True).start()

        try:
            runpy.run_module(request["module"], run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as err:
            code = _exit_code(err)
        except BaseException:
            traceback.print_exc()
            code = 1
        atexit._run_exitfuncs()
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except Exception:
            pass
        try:
            conn.sendall(struct.pack("!q", code))
        except OSError:
            pass
        os._exit(code)


def _import(modules):
    """Import ``modules``, then those of :data:`MODULES` they have made needed
    (:func:`_needed`)."""
    modules = tuple(modules)
    for name in modules + tuple(m for m in MODULES if m not in modules):
        if name not in modules and not _needed(name):
            continue
        try:
            importlib.import_module(name)
        except ImportError as err:              # then the program imports it itself
            print(f"preload: {name} not imported ({err})", file=sys.stderr)


def serve(path, modules=MODULES):
    """Import ``modules``, and then those of :data:`MODULES` they have made needed
    (:func:`_needed`), then fork a program for each request on the Unix socket ``path``
    until stdin closes or SIGTERM (which ends the programs still running)."""
    t0 = time.perf_counter()
    _import(modules)
    if threading.active_count() != 1:
        raise PreloadError(f"preload: importing {modules} started a thread; forking "
                           "would copy none of it")
    children = set()

    def stop(_signum=None, _frame=None):
        for pid in children:
            try:
                os.killpg(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        os._exit(0)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the build's Ctrl-C is the build's
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(path))
    listener.listen(16)
    sys.stdout.write(f"ready {time.perf_counter() - t0:.2f}\n")
    sys.stdout.flush()
    while True:
        ready, _, _ = select.select([listener, sys.stdin], [], [], 1.0)
        while True:                             # reap the programs that ended
            try:
                pid, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            children.discard(pid)
        if sys.stdin in ready and not sys.stdin.buffer.read1(1):
            stop()
        if listener not in ready:
            continue
        conn, _ = listener.accept()
        try:
            head, fds, _, _ = socket.recv_fds(conn, 8, 3)
            if len(head) != 8 or len(fds) != 3:
                raise EOFError("bad request")
            request = json.loads(_recv_exact(conn, struct.unpack("!Q", head)[0]))
        except (OSError, EOFError, ValueError) as err:
            print(f"preload: request refused ({err})", file=sys.stderr)
            conn.close()
            continue
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            listener.close()
            _run_child(conn, request, fds)      # never returns
        children.add(pid)
        conn.close()
        for fd in fds:
            os.close(fd)


# --------------------------------------------------------------------------- client side
class Preloader:
    """A running preload server: :meth:`command` is the command line that runs
    ``python -m <module> ...`` forked from it, :attr:`jupyter_path` a folder whose kernel
    spec :data:`KERNEL_NAME` starts kernels the same way (put it on ``JUPYTER_PATH``)."""

    def __init__(self, proc, folder: Path, log=None):
        self.proc, self.folder, self.log = proc, folder, log
        self.socket = folder / "socket"
        self.seconds = None          # the server's imports, s (once ready)

    def wait(self, timeout: float = 120.0) -> "Preloader":
        """Wait until the server has imported its modules and listens.

        Raises
        ------
        PreloadError
            When it exits or is not ready within ``timeout`` s (it is then ended).
        """
        if self.seconds is not None:
            return self
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        line = self.proc.stdout.readline().decode() if ready else ""
        if not line.startswith("ready"):
            self.close()
            where = f" (log: {getattr(self.log, 'name', self.log)})" if self.log is not None else ""
            raise PreloadError(f"preload: the server did not start within {timeout:g} s{where}")
        self.seconds = float(line.split()[1])
        return self

    def command(self, module, *args) -> list:
        return [sys.executable, str(CLIENT), str(self.socket), module, *map(str, args)]

    @property
    def jupyter_path(self) -> Path:
        return self.folder / "jupyter"

    def env(self, env: dict) -> dict:
        """``env`` with :attr:`jupyter_path` first on ``JUPYTER_PATH``."""
        env = dict(env)
        env["JUPYTER_PATH"] = os.pathsep.join(
            [str(self.jupyter_path)] + ([env["JUPYTER_PATH"]] if env.get("JUPYTER_PATH") else []))
        return env

    def alive(self) -> bool:
        return self.proc.poll() is None

    def close(self):
        """End the server and every program it forked that still runs."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdin:
            self.proc.stdin.close()
        if self.proc.stdout:
            self.proc.stdout.close()
        shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def start(env: dict, modules=MODULES, timeout: float = 120.0, log=None, wait=True) -> Preloader:
    """Start a preload server with environment ``env`` (the kernels', with their
    ``MATPLOTLIBRC``, which matplotlib reads when the server imports it) and write its
    kernel spec; with ``wait``, also wait until it listens (:meth:`Preloader.wait`).

    Raises
    ------
    PreloadError
        When the platform cannot fork (:func:`available`), or (``wait``) the server exits
        or is not ready within ``timeout`` s; the message names its log when given.
    """
    if not available():
        raise PreloadError("preload: this platform has no fork or file-descriptor passing")
    folder = Path(tempfile.mkdtemp(prefix="pvdse-preload-"))
    spec_dir = folder / "jupyter" / "kernels" / KERNEL_NAME
    spec_dir.mkdir(parents=True)
    (spec_dir / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, str(CLIENT), str(folder / "socket"), "ipykernel_launcher",
                 "-f", "{connection_file}"],
        "display_name": "Python 3 (pvdse, preloaded)", "language": "python",
        "metadata": {"debugger": False}}))
    code = (f"from pvdse_helpers.preload import serve; "
            f"serve({str(folder / 'socket')!r}, {tuple(modules)!r})")
    # the server's cwd is its folder, so that '' on its sys.path shadows nothing
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, cwd=folder,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=log if log is not None else None, start_new_session=True)
    pre = Preloader(proc, folder, log)
    if wait:
        pre.wait(timeout)
    return pre


# --------------------------------------------------------------------------- a server for many commands
SERVER_RECORD = "server.json"


def source_key() -> str:
    """The hash of this package's sources (the numba cache folder's key): a server that
    imported other sources than these runs other code."""
    return Path(_numba_cache_dir()).name


class AttachedPreloader(Preloader):
    """A server that another command started (``python -m pvdse_helpers serve``): used
    as :class:`Preloader` is, but :meth:`close` leaves it running, since it is not ours."""

    def __init__(self, folder: Path, pid: int):
        super().__init__(None, folder)
        self.pid = int(pid)

    def alive(self) -> bool:
        try:
            os.kill(self.pid, 0)
        except (ProcessLookupError, PermissionError):
            return False
        return self.socket.exists()

    def close(self):
        pass


def write_record(record_dir: Path, pre: Preloader) -> Path:
    """Write where ``pre`` listens, its process and the sources it imported, to
    ``record_dir/server.json`` (replaced atomically); returns the file."""
    record_dir = Path(record_dir)
    record_dir.mkdir(parents=True, exist_ok=True)
    data = {"folder": str(pre.folder), "pid": pre.proc.pid, "source": source_key(),
            "python": sys.executable}
    tmp = record_dir / f".{SERVER_RECORD}.{os.getpid()}"
    tmp.write_text(json.dumps(data))
    os.replace(tmp, record_dir / SERVER_RECORD)
    return record_dir / SERVER_RECORD


def attach(record_dir: Path):
    """``(preloader, why)``: the server recorded in ``record_dir/server.json`` when it
    runs this interpreter and these sources, else ``(None, why not)`` (``why`` is empty
    when no server was recorded)."""
    path = Path(record_dir) / SERVER_RECORD
    if not available() or not path.exists():
        return None, ""
    try:
        data = json.loads(path.read_text())
        pre = AttachedPreloader(Path(data["folder"]), data["pid"])
    except (OSError, ValueError, KeyError, TypeError):
        return None, f"the preload record {path} is damaged"
    if not pre.alive():
        return None, f"the preload server of {path} has ended"
    if data.get("python") != sys.executable:
        return None, f"the preload server runs {data.get('python')}, not {sys.executable}"
    if data.get("source") != source_key():
        return None, ("the preload server imported older sources of pvdse_helpers; restart it "
                      "(python -m pvdse_helpers serve)")
    pre.seconds = 0.0
    return pre, ""
