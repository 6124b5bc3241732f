"""A CAN bus that counts, taps and recovers.

Wraps the adapter's bus: every frame sent or received is counted and passed to taps (the
``--can-log`` writer, ``can dump``); a send or receive error or a bus-off is reported, counted
and answered by reopening the adapter, so communication never silently stops.

A real adapter (``threaded``) is read by a receive thread of its own: every frame is stamped
with the run's clock when it arrives and queued (bounded), so the tick drains all an adapter has
delivered, whatever status lines it interleaves (python-can's slcan returns None for a Lawicel
``z`` acknowledgement), and the watchdog judges arrival times. Reopening a failed adapter happens
on that thread too: it never blocks the tick, and frames already queued are kept. The in-process
simulation is read straight from the tick instead (no thread: lockstep stays deterministic)."""
from __future__ import annotations

import collections
import logging
import threading
import time
from typing import Callable

import can

from ..messages import CanCounters

logger = logging.getLogger(__name__)

REOPEN_INTERVAL_S = 0.5
RX_POLL_S = 0.02  # the receive blocks at most this long: frames wake it at once; only stopping waits
RX_QUEUE_FRAMES = 20000  # ~10 s of a busy 500 kbit/s bus: beyond it the oldest go, counted


class CanLink(can.BusABC):
    def __init__(self, opener: Callable[[], can.BusABC], name: str = "can",
                 on_error: Callable[[str], None] | None = None, stamp: Callable[[], float] = time.monotonic,
                 threaded: bool = False):
        self._opener = opener
        self._stamp = stamp
        self.counters = CanCounters()
        self.taps: list[Callable[[can.Message], None]] = []
        self.on_error = on_error
        self._last_reopen = float("-inf")
        self._tap_lock = threading.Lock()  # frames are tapped from the tick and from receive threads
        self._inner: can.BusABC | None = opener()
        self.threaded = threaded
        self._queue: collections.deque[can.Message] = collections.deque()
        self._ready = threading.Condition()
        self._errors: collections.deque[str] = collections.deque()  # reported from the tick's thread
        self._inner_lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._reopen_requested = False
        super().__init__(channel=name)
        if threaded:
            self._thread = threading.Thread(target=self._receive_loop, name=f"can-rx {name}", daemon=True)
            self._thread.start()

    @property
    def inner(self) -> can.BusABC | None:
        return self._inner

    def now(self) -> float:
        """The run's clock, as frames are stamped with it."""
        return self._stamp()

    # -- errors and recovery ---------------------------------------------------------------------
    def _failed(self, what: str, exc: Exception | None) -> None:
        self.counters.errors += 1
        text = f"{what}: {exc}" if exc else what
        logger.warning("CAN %s", text)
        if self.threaded:
            self._errors.append(text)  # the receive thread: reported in the tick
            with self._ready:
                self._ready.notify()
        elif self.on_error is not None:
            self.on_error(text)
        if not self.threaded:
            self._reopen()

    def _report_errors(self) -> None:
        while self._errors:
            text = self._errors.popleft()
            if self.on_error is not None:
                self.on_error(text)

    def _reopen(self) -> None:
        now = self._stamp()  # the run's clock: simulated time in a simulated run
        if now - self._last_reopen < REOPEN_INTERVAL_S:
            return
        self._last_reopen = now
        with self._inner_lock:
            old, self._inner = self._inner, None
            try:
                if old is not None:
                    old.shutdown()
            except Exception:  # the old adapter may already be gone
                logger.debug("closing the failed bus raised", exc_info=True)
            try:
                self._inner = self._opener()
                self.counters.recoveries += 1
                logger.info("CAN bus reopened")
            except Exception as exc:
                self._inner = None
                logger.warning("CAN reopen failed: %s", exc)

    # -- sending (from the tick) -----------------------------------------------------------------
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        inner = self._inner
        if inner is None:
            if not self.threaded:
                self._reopen()
                inner = self._inner
            if inner is None:  # threaded: the receive thread is reopening it; never wait here
                self.counters.errors += 1
                raise can.CanOperationError("CAN adapter is not open")
        if not msg.timestamp:
            msg.timestamp = self._stamp()
        try:
            inner.send(msg, timeout)
        except (can.CanError, OSError, ValueError) as exc:
            if self.threaded:
                self.counters.errors += 1
                self._errors.append(f"send error: {exc}")
                self._reopen_soon()
            else:
                self._failed("send error", exc)
            raise can.CanOperationError(str(exc)) from exc
        self.counters.frames_tx += 1
        self._tap(msg)

    def _reopen_soon(self) -> None:
        self._reopen_requested = True

    # -- receiving -------------------------------------------------------------------------------
    def _receive_loop(self) -> None:
        while not self._stop.is_set():
            if self._inner is None or self._reopen_requested:
                self._reopen_requested = False
                self._reopen()
                if self._inner is None:
                    self._stop.wait(0.05)
                    continue
            try:
                msg = self._inner.recv(RX_POLL_S)
            except (can.CanError, OSError, ValueError, AttributeError) as exc:
                if self._stop.is_set():
                    return
                self._failed("receive error", exc)
                self._reopen()
                continue
            if msg is None:
                continue  # nothing, or a status line (an slcan 'z' acknowledgement): read on
            if msg.is_error_frame:
                self._failed("error frame (bus-off or bus error)", None)
                self._reopen()
                continue
            msg.timestamp = self._stamp()
            with self._ready:
                if len(self._queue) >= RX_QUEUE_FRAMES:
                    self._queue.popleft()
                    self.counters.errors += 1
                self._queue.append(msg)
                self._ready.notify()

    def _recv_internal(self, timeout: float | None):
        if self.threaded:
            self._report_errors()
            with self._ready:
                if not self._queue and timeout:
                    self._ready.wait(timeout)
                msg = self._queue.popleft() if self._queue else None
            self._report_errors()
        else:
            msg = self._recv_direct(timeout)
        if msg is None:
            return None, False
        self.counters.frames_rx += 1
        self._tap(msg)
        return msg, False

    def _recv_direct(self, timeout: float | None) -> can.Message | None:
        if self._inner is None:
            self._reopen()
            if self._inner is None:
                return None
        try:
            msg = self._inner.recv(timeout)
        except (can.CanError, OSError, ValueError) as exc:
            self._failed("receive error", exc)
            return None
        if msg is not None and msg.is_error_frame:
            self._failed("error frame (bus-off or bus error)", None)
            return None
        return msg

    def _tap(self, msg: can.Message) -> None:
        if self.taps:
            with self._tap_lock:  # a log writer's buffer would be torn by two threads at once
                for tap in self.taps:
                    tap(msg)

    def shutdown(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        with self._inner_lock:
            if self._inner is not None:
                self._inner.shutdown()
                self._inner = None
        super().shutdown()
