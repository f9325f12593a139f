"""The stand-in process of a program forked by :mod:`pvdse_helpers.preload`.

Usage: python _preload_client.py SOCKET MODULE [ARG ...]

It is run as a plain script (not ``-m``), so that starting it imports nothing of the
package: it asks the preloaded server listening on ``SOCKET`` to fork ``python -m MODULE
ARG ...`` with this process's environment, working directory and standard streams,
then stands in for it: the signals it receives are passed on to the forked program, it
ends when that program ends, with its exit code, and when its own parent dies it ends
the program (as a kernel's parent poller would).
"""
import json
import os
import signal
import socket
import struct
import sys
import threading

FORWARDED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT,
             signal.SIGUSR1, signal.SIGUSR2)


def _recv_exact(sock, n):
    data = b""
    while len(data) < n:
        part = sock.recv(n - len(data))
        if not part:
            return None
        data += part
    return data


def main(argv):
    if len(argv) < 2:
        sys.exit("usage: _preload_client.py SOCKET MODULE [ARG ...]")
    path, module, args = argv[0], argv[1], argv[2:]
    # the parent as it was when this process started, watched from the start: a parent
    # that dies while the server is still forking the program (a loaded machine, a
    # killed sweep worker) must end it too, not leave it running under another parent
    parent = os.getppid()
    # a kernel's launcher names itself (jupyter_client sets JPY_PARENT_PID on POSIX): one
    # that is not our parent any more ended before this process got this far
    launcher = os.environ.get("JPY_PARENT_PID", "") if module == "ipykernel_launcher" else ""
    if launcher.isdigit() and int(launcher) != parent:
        sys.exit("_preload_client: the kernel's launcher ended before the kernel started")
    program = []                     # the forked program's pid, once the server sent it
    stop = threading.Event()

    def forward(signum, _frame):
        if program:
            try:
                os.kill(program[0], signum)
            except ProcessLookupError:
                pass

    def watch_parent():
        # polled, as ipykernel's parent poller does: a prctl death signal would fire
        # when the parent's launching thread ends, not the parent. Exiting closes the
        # socket, which ends a program forked meanwhile (the server's side watches it)
        while not stop.wait(1.0):
            if os.getppid() != parent:
                forward(signal.SIGTERM, None)
                os._exit(1)

    threading.Thread(target=watch_parent, daemon=True).start()
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.connect(path)
    except OSError as err:
        sys.exit(f"_preload_client: no preload server at {path} ({err})")
    body = json.dumps({"module": module, "args": args, "env": dict(os.environ),
                       "cwd": os.getcwd()}).encode()
    socket.send_fds(sock, [struct.pack("!Q", len(body))], [0, 1, 2])
    sock.sendall(body)
    head = _recv_exact(sock, 8)
    if head is None:
        sys.exit("_preload_client: the preload server did not start the program")
    program.append(struct.unpack("!q", head)[0])
    for sig in FORWARDED:
        signal.signal(sig, forward)
    tail = _recv_exact(sock, 8)      # the program's exit code, or EOF if it was killed
    stop.set()
    sys.exit(struct.unpack("!q", tail)[0] if tail is not None else 1)


if __name__ == "__main__":
    main(sys.argv[1:])
