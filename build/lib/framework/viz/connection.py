"""The link to a meshcat server: started here, or an existing one, always with timeouts.

meshcat's own client blocks for ever on a server that does not answer; a
viewer must never hang a run, so every request here has a deadline. A
server that does not answer at startup is a :class:`ViewerError` (the run
has not started yet); one that stops answering later is
:class:`ViewerLost`, which the live view reports once and then ignores.
"""

from __future__ import annotations

import atexit
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any

import meshcat
import umsgpack
import zmq
from meshcat.visualizer import ViewerWindow

from ..exceptions import ViewerError

#: Time allowed for a server to start, or for an existing one to answer its first request [s].
CONNECT_TIMEOUT = 10.0
#: Time allowed for one command once connected [s]; longer means the viewer is lost.
REQUEST_TIMEOUT = 3.0
#: The server program, run as ``python -m SERVER_MODULE`` (prints its zmq_url and web_url).
SERVER_MODULE = "meshcat.servers.zmqserver"


class ViewerLost(ViewerError):
    """A meshcat server stopped answering during a run."""


class _Window(ViewerWindow):
    """meshcat's client window, with deadlines on every request and no printing."""

    def __init__(self, zmq_url: str, timeout: float):
        # ViewerWindow.__init__ would start or query a server without a deadline: not called.
        self.server_proc: subprocess.Popen[bytes] | None = None
        self.zmq_url = zmq_url
        self.web_url = ""
        self.timeout = timeout
        self.connect_zmq()

    def connect_zmq(self) -> None:
        """A fresh REQ socket (a REQ socket whose reply timed out cannot be used again)."""
        old = getattr(self, "zmq_socket", None)
        if old is not None:
            old.close(linger=0)
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, int(self.timeout * 1000))
        self.zmq_socket.setsockopt(zmq.SNDTIMEO, int(self.timeout * 1000))
        self.zmq_socket.connect(self.zmq_url)

    def _request(self, frames: list[bytes]) -> bytes:
        try:
            self.zmq_socket.send_multipart(frames)
            return self.zmq_socket.recv()
        except zmq.Again:
            raise ViewerLost(f"the meshcat server at {self.zmq_url} did not answer within "
                             f"{self.timeout:g} s") from None
        except zmq.ZMQError as err:
            raise ViewerLost(f"the meshcat server at {self.zmq_url} cannot be reached: {err}") from None

    def request_web_url(self) -> str:
        return self._request([b"url"]).decode("utf-8")

    def send(self, command: Any) -> None:  # a meshcat.commands object
        data = command.lower()
        self._request([data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)])

    def get_scene(self) -> str:
        return self._request([b"get_scene"]).decode("utf-8")

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


def _die_with_parent() -> None:
    """In the server's process, before exec (Linux): be sent SIGTERM when the framework's process dies."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _start_server(timeout: float) -> tuple[subprocess.Popen, str, str]:
    """Start ``python -m meshcat.servers.zmqserver``; its (process, zmq_url, web_url)."""
    errors = tempfile.TemporaryFile()
    try:
        process = subprocess.Popen([sys.executable, "-u", "-m", SERVER_MODULE], stdin=subprocess.DEVNULL,
                                   stdout=subprocess.PIPE, stderr=errors, start_new_session=True,
                                   preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
    except OSError as err:
        raise ViewerError(f"cannot start the meshcat server ({sys.executable} -m {SERVER_MODULE}): {err}") from None
    assert process.stdout is not None  # stdout=PIPE
    found: dict[str, str] = {}
    selector = selectors.DefaultSelector()
    selector.register(process.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    buffer = b""
    while len(found) < 2:
        remaining = deadline - time.monotonic()
        if remaining <= 0 or not selector.select(remaining):
            _stop(process)
            raise ViewerError(f"the meshcat server did not report its address within {timeout:g} s")
        chunk = os.read(process.stdout.fileno(), 4096)
        if not chunk:  # the server exited
            process.wait()
            errors.seek(0)
            messages = [x for x in errors.read().decode("utf-8", "replace").splitlines() if x.strip()]
            last = messages[-1] if messages else "no message"
            raise ViewerError(f"the meshcat server exited at startup (code {process.returncode}): {last}")
        buffer += chunk
        *lines, buffer = buffer.split(b"\n")
        for line in lines:
            key, _, value = line.decode("utf-8", "replace").strip().partition("=")
            if key in ("zmq_url", "web_url"):
                found[key] = value
    selector.close()
    errors.close()
    atexit.register(_stop, process)
    return process, found["zmq_url"], found["web_url"]


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=2)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    if process.stdout is not None:
        process.stdout.close()


class MeshcatConnection:
    """A meshcat server and a client to it.

    Args:
        zmq_url: An existing server's ZeroMQ address (``tcp://127.0.0.1:6000``,
            printed by ``meshcat-server``); None starts a server here, which
            stops with :meth:`close` or at exit.
        connect_timeout: Deadline for the server to start or answer [s]
            (default :data:`CONNECT_TIMEOUT`).
        request_timeout: Deadline of each later command [s] (default
            :data:`REQUEST_TIMEOUT`).

    Raises:
        ViewerError: The server cannot be started, the address is not a
            ZeroMQ address, or nothing answers there in time.
    """

    def __init__(self, zmq_url: str | None = None, *, connect_timeout: float | None = None,
                 request_timeout: float | None = None):
        connect_timeout = CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
        request_timeout = REQUEST_TIMEOUT if request_timeout is None else request_timeout
        self.process: subprocess.Popen | None = None
        if zmq_url is None:
            self.process, zmq_url, _ = _start_server(connect_timeout)
        try:
            window = _Window(zmq_url, connect_timeout)
        except zmq.ZMQError as err:
            raise ViewerError(f'"{zmq_url}" is not a ZeroMQ address such as tcp://127.0.0.1:6000 ({err})') from None
        try:
            window.web_url = window.request_web_url()
        except ViewerLost:
            window.close()
            self.close()
            raise ViewerError(f"no meshcat server answered at {zmq_url} within {connect_timeout:g} s "
                              "(start one with meshcat-server, or let the framework start one)") from None
        # meshcat's client reconnects after asking for the URL (the server's receiver needs it).
        window.timeout = request_timeout
        window.connect_zmq()
        window.server_proc = self.process
        self.window = window
        self.zmq_url: str = zmq_url
        self.web_url: str = window.web_url
        self.visualizer = meshcat.Visualizer(window=window)

    @property
    def started_here(self) -> bool:
        """True if this connection started (and will stop) the server."""
        return self.process is not None

    def close(self) -> None:
        """Close the client and stop the server if it was started here."""
        window = getattr(self, "window", None)
        if window is not None:
            window.close()
        if self.process is not None:
            _stop(self.process)
            self.process = None
