"""The one clock of a run: simulated (lockstep, jumps) or wall (sleeps to the deadline)."""
from __future__ import annotations

import logging
import time

logger = logging.getLogger(__name__)


class SimClock:
    """Simulated time that jumps straight to the next deadline: deterministic, as fast as the CPU."""

    realtime = False

    def __init__(self, start: float = 0.0):
        self._now = start

    def now(self) -> float:
        return self._now

    def sleep_until(self, deadline: float) -> None:
        if deadline > self._now:
            self._now = deadline


class WallClock:
    """Real time from ``time.monotonic``, counted from the clock's creation."""

    realtime = True

    def __init__(self):
        self._origin = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._origin

    def sleep_until(self, deadline: float) -> None:
        # sleep most of the way, then spin the last fraction of a millisecond for a tight period
        while True:
            remaining = deadline - self.now()
            if remaining <= 0:
                return
            if remaining > 0.0015:
                time.sleep(remaining - 0.001)
            elif remaining > 0.0002:
                time.sleep(0)
            else:
                while self.now() < deadline:
                    pass
                return
