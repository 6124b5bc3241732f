"""A CAN bus that counts, taps and recovers.

Wraps the adapter's bus: every frame sent or received is counted and passed to taps (the
``--can-log`` writer, ``can dump``); a send or receive error or a bus-off is reported, counted
and answered by reopening the adapter, so communication never silently stops."""
from __future__ import annotations

import logging
import threading
import time
from typing import Callable

import can

from ..messages import CanCounters

logger = logging.getLogger(__name__)

REOPEN_INTERVAL_S = 0.5


class CanLink(can.BusABC):
    def __init__(self, opener: Callable[[], can.BusABC], name: str = "can",
                 on_error: Callable[[str], None] | None = None, stamp: Callable[[], float] = time.time):
        self._opener = opener
        self._stamp = stamp
        self._inner: can.BusABC | None = opener()
        self.counters = CanCounters()
        self.taps: list[Callable[[can.Message], None]] = []
        self.on_error = on_error
        self._last_reopen = float('-inf')
        self._tap_lock = threading.Lock()  # frames are tapped from the tick and from a Notifier thread
        super().__init__(channel=name)

    @property
    def inner(self) -> can.BusABC | None:
        return self._inner

    def _failed(self, what: str, exc: Exception | None) -> None:
        self.counters.errors += 1
        text = f"{what}: {exc}" if exc else what
        logger.warning("CAN %s", text)
        if self.on_error is not None:
            self.on_error(text)
        self._reopen()

    def _reopen(self) -> None:
        now = self._stamp()  # the run's clock: simulated time in a simulated run
        if now - self._last_reopen < REOPEN_INTERVAL_S:
            return
        self._last_reopen = now
        try:
            if self._inner is not None:
                self._inner.shutdown()
        except Exception:  # the old adapter may already be gone
            logger.debug("closing the failed bus raised", exc_info=True)
        try:
            self._inner = self._opener()
            self.counters.recoveries += 1
            logger.info("CAN bus reopened")
        except Exception as exc:
            self._inner = None
            logger.warning("CAN reopen failed: %s", exc)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._inner is None:
            self._reopen()
            if self._inner is None:
                self.counters.errors += 1
                raise can.CanOperationError("CAN adapter is not open")
        if not msg.timestamp:
            msg.timestamp = self._stamp()
        try:
            self._inner.send(msg, timeout)
        except (can.CanError, OSError) as exc:
            self._failed("send error", exc)
            raise can.CanOperationError(str(exc)) from exc
        self.counters.frames_tx += 1
        self._tap(msg)

    def _recv_internal(self, timeout: float | None):
        if self._inner is None:
            self._reopen()
            if self._inner is None:
                return None, False
        try:
            msg = self._inner.recv(timeout)
        except (can.CanError, OSError, ValueError) as exc:
            self._failed("receive error", exc)
            return None, False
        if msg is None:
            return None, False
        if msg.is_error_frame:
            self._failed("error frame (bus-off or bus error)", None)
            return None, False
        self.counters.frames_rx += 1
        self._tap(msg)
        return msg, False

    def _tap(self, msg: can.Message) -> None:
        if self.taps:
            with self._tap_lock:  # a log writer's buffer would be torn by two threads at once
                for tap in self.taps:
                    tap(msg)

    def shutdown(self) -> None:
        if self._inner is not None:
            self._inner.shutdown()
            self._inner = None
        super().shutdown()
