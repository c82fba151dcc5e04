"""The live viewer's meshcat server: bound to one address, and ended with its parent.

``meshcat.Visualizer()`` starts ``meshcat-server``, whose web server listens on every
interface (0.0.0.0 and [::]) whatever URL it prints, and which keeps running and listening
when the process that started it is killed (it is a session of its own, ended only by an
``atexit`` hook that SIGTERM skips). :func:`live_viewer` starts meshcat's own server code in
a child process (``python -m planar_biped.viz.meshcat_server``) that binds its web and ZeroMQ
sockets to ``host`` (loopback, 127.0.0.1, unless asked otherwise) and ends when its parent
does: on Linux the kernel sends it SIGTERM (``PR_SET_PDEATHSIG``), elsewhere it notices
within a second that its parent is gone.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from typing import Any

from planar_biped.errors import BadInput

LOOPBACK = "127.0.0.1"
PARENT_POLL = 1000  # [ms] between two checks that the parent is alive


def live_viewer(host: str = LOOPBACK) -> Any:
    """A ``meshcat.Visualizer`` drawing into a new server bound to ``host``; its process is
    ``vis.window.server_proc`` (terminated at exit, and ending by itself with this process).

    Raises BadInput (one line) when the server cannot listen on ``host``.
    """
    import meshcat
    from meshcat.visualizer import ViewerWindow

    server, zmq_url = _start(host)
    window = ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
    window.server_proc = server
    return meshcat.Visualizer(window=window)


def _start(host: str) -> tuple[subprocess.Popen, str]:
    """The server process bound to ``host`` and its ZeroMQ URL."""
    command = [sys.executable, "-u", "-m", __name__, "--host", host, "--parent", str(os.getpid())]
    errors = tempfile.TemporaryFile()  # read only if it fails; a pipe nobody reads would fill
    server = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=errors, stdin=subprocess.DEVNULL,
        start_new_session=True,  # Ctrl-C in a terminal or a notebook goes to the parent only
    )  # fmt: skip
    atexit.register(_stop, server)
    stdout = server.stdout
    assert stdout is not None  # stdout=PIPE
    line = stdout.readline().decode("utf-8", "replace").strip()  # "" if it exited first
    if not line.startswith("zmq_url="):
        _stop(server)
        errors.seek(0)
        last = (errors.read().decode("utf-8", "replace").strip().splitlines() or ["no output"])[-1]
        raise BadInput(f"--host {host}: the meshcat server could not listen there ({last})")
    errors.close()
    return server, line.removeprefix("zmq_url=")


def _stop(server: subprocess.Popen) -> None:
    """End the server process (if it still runs) and reap it."""
    if server.poll() is None:
        server.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            server.wait(10)
    if server.poll() is None:
        server.kill()
        server.wait()


def _end_with(parent: int) -> None:
    """Be sent SIGTERM when ``parent`` dies (Linux), and exit now if it already has."""
    with contextlib.suppress(OSError, AttributeError):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:
        sys.exit(0)


def main(argv: Sequence[str] | None = None) -> None:
    """The server process: meshcat's ZeroMQ-websocket bridge, listening on ``--host`` only."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default=LOOPBACK)
    parser.add_argument("--parent", type=int, required=True)
    args = parser.parse_args(argv)
    _end_with(args.parent)
    import tornado.ioloop
    import tornado.web
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    listen = tornado.web.Application.listen

    def on_host(self: Any, port: int, address: str = "", **kwargs: Any) -> Any:
        return listen(self, port, address=args.host, **kwargs)

    # meshcat gives no address (every interface): this process's server listens on --host
    tornado.web.Application.listen = on_host  # type: ignore[method-assign, assignment]
    bridge = ZMQWebSocketBridge(host=args.host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    with open(os.devnull, "wb") as null:  # nobody reads stdout any more
        os.dup2(null.fileno(), sys.stdout.fileno())

    def check_parent() -> None:
        if os.getppid() != args.parent:
            tornado.ioloop.IOLoop.current().stop()

    tornado.ioloop.PeriodicCallback(check_parent, PARENT_POLL).start()
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
