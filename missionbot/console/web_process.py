"""The web console in its own process, so that NiceGUI's event loop never holds the run's GIL.

The run's side is one small thread: every SEND_EVERY_S it pickles the latest snapshot down a pipe
(when it changed) and takes the pages' presses back onto the executive's input queue. The console
process serves the same WebConsole (web.py) from what it receives."""
from __future__ import annotations

import logging
import multiprocessing
import threading
import time

logger = logging.getLogger(__name__)

SEND_EVERY_S = 0.1
START_TIMEOUT_S = 30.0


class WebConsoleProcess:
    def __init__(self, bus, host: str = "127.0.0.1", port: int = 8080, *, token: str | None = None,
                 control: bool = False, inputs=None):
        self.bus, self.host, self.port, self.token = bus, host, port, token
        self.control, self.inputs = control and inputs is not None, inputs
        self._conn = self._process = self._thread = None
        self._stop = threading.Event()
        self._shown: int | None = None  # the oldest snapshot an open page shows (None: no page open)
        self._sent = -1

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/" + (f"?token={self.token}" if self.token else "")

    def start(self) -> "WebConsoleProcess":
        context = multiprocessing.get_context("spawn")  # no fork of a process with the run's threads
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, self.host, self.port, self.token, self.control),
                                        name="missionbot-console", daemon=True)
        self._process.start()
        child.close()
        if not self._conn.poll(START_TIMEOUT_S):
            self._process.kill()
            raise ValueError(f"the web console did not start on {self.host}:{self.port} within {START_TIMEOUT_S:.0f} s")
        kind, text = self._conn.recv()
        if kind != "ready":
            self._process.join(timeout=5)
            raise ValueError(text)
        self._thread = threading.Thread(target=self._pump, name="web-console-pipe", daemon=True)
        self._thread.start()
        return self

    def _pump(self) -> None:
        while not self._stop.is_set():
            try:
                s = self.bus.latest
                if s is not None and s.seq != self._sent:
                    self._conn.send(("snapshot", s))
                    self._sent = s.seq
                while self._conn.poll(0):
                    kind, payload = self._conn.recv()
                    if kind == "action" and self.inputs is not None and self.control:
                        self.inputs.put(payload)
                    elif kind == "shown":
                        self._shown = payload
            except (EOFError, OSError):
                logger.warning("the web console's process is gone")
                return
            self._stop.wait(SEND_EVERY_S)

    def drain(self, timeout: float = 5.0) -> None:
        """Until every open page shows the latest snapshot (a run's outcome), at most ``timeout``."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            latest = self.bus.latest
            if latest is None or (self._sent == latest.seq and (self._shown is None or self._shown >= latest.seq)):
                break
            time.sleep(0.05)
        time.sleep(0.3)  # NiceGUI's outbox sends the last updates

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self._process is not None:
            try:
                self._conn.send(("stop", None))
            except OSError:
                pass
            self._process.join(timeout=5.0)
            if self._process.is_alive():
                self._process.terminate()


class _PipeInputs:
    """The console process' end of the executive's input queue."""

    def __init__(self, conn, lock):
        self.conn, self.lock = conn, lock

    def put(self, item) -> None:
        with self.lock:
            self.conn.send(("action", item))


def _serve(conn, host: str, port: int, token: str | None, control: bool) -> None:
    from missionbot.snapshot import SnapshotBus
    from missionbot.console.web import WebConsole

    bus, lock = SnapshotBus(), threading.Lock()
    web = WebConsole(bus, host, port, token=token, control=control, inputs=_PipeInputs(conn, lock))
    try:
        web.start()
    except Exception as exc:
        conn.send(("error", str(exc)))
        return
    with lock:
        conn.send(("ready", web.url))
    last_shown = object()
    try:
        while True:
            if conn.poll(0.1):
                kind, payload = conn.recv()
                if kind == "stop":
                    break
                if kind == "snapshot":
                    bus.publish(payload)
            shown = min(web.shown.values()) if web.shown else None
            if shown != last_shown:
                last_shown = shown
                with lock:
                    conn.send(("shown", shown))
    except (EOFError, OSError):
        pass  # the run has gone
    finally:
        web.stop()
