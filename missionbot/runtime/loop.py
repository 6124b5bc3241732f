"""The tick loop: components registered with a rate, stepped in a fixed order from one clock."""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Callable, Protocol

logger = logging.getLogger(__name__)


class Component(Protocol):
    def tick(self, now: float) -> None: ...


@dataclass
class _Entry:
    name: str
    period_us: int  # integer microseconds, so components at different rates meet exactly
    tick: Callable[[float], None]
    start_us: int
    count: int = 0

    @property
    def next_due_us(self) -> int:
        return self.start_us + self.count * self.period_us


@dataclass
class TickStats:
    """Wall-clock lateness of each due time, kept for the loop benchmark."""

    lateness: list = field(default_factory=list)


class Runtime:
    """Steps every registered component at its rate. Components with the same due time run in
    registration order, so a simulated device registered before a driver is seen fresh by it."""

    def __init__(self, clock, *, keep_stats: bool = False):
        self.clock = clock
        self._entries: list[_Entry] = []
        self._stopped = False
        self.stats = TickStats() if keep_stats else None

    def add(self, name: str, rate_hz: float, tick: Callable[[float], None]) -> None:
        if rate_hz <= 0:
            raise ValueError(f"{name}: rate must be positive")
        start_us = round(self.clock.now() * 1e6)
        self._entries.append(_Entry(name, max(1, round(1e6 / rate_hz)), tick, start_us))

    def remove(self, name: str) -> None:
        self._entries = [e for e in self._entries if e.name != name]

    def stop(self) -> None:
        self._stopped = True

    @property
    def stopped(self) -> bool:
        return self._stopped

    def run(self, until: Callable[[float], bool] | None = None, duration: float | None = None) -> float:
        """Run until ``until(now)`` is true, ``duration`` has elapsed or ``stop()`` is called."""
        if not self._entries:
            raise RuntimeError("no components registered")
        end_us = None if duration is None else round((self.clock.now() + duration) * 1e6)
        self._stopped = False
        entries = self._entries
        while not self._stopped:
            due_us = min(e.next_due_us for e in entries)
            if end_us is not None and due_us > end_us:
                self.clock.sleep_until(end_us * 1e-6)
                break
            due = due_us * 1e-6
            self.clock.sleep_until(due)
            now = self.clock.now()
            if self.stats is not None:
                self.stats.lateness.append(now - due)
            for entry in entries:
                if entry.next_due_us <= due_us:
                    entry.tick(due)
                    entry.count += 1
                    if self.clock.realtime and entry.next_due_us < now * 1e6:
                        # late on the wall clock: skip the missed ticks instead of bursting them
                        missed = int((now * 1e6 - entry.next_due_us) // entry.period_us) + 1
                        entry.count += missed
            if until is not None and until(due):
                break
        return self.clock.now()
