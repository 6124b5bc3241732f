"""Lowering and raising the soil-gas chamber through a controller's contactor output, confirmed
by a timed model (the travel time) with a timeout. The timer runs only while the output is
really being commanded (the drive healthy), so a dead controller ends in a timeout, not a lie."""
from __future__ import annotations

from ..config import ChamberConfig
from .base import Status


class ChamberMove:
    def __init__(self, cfg: ChamberConfig, down: bool, set_output, output_live):
        """``set_output(on)`` commands the relay; ``output_live()`` says the command reaches it."""
        self.cfg = cfg
        self.down = down
        self.set_output = set_output
        self.output_live = output_live
        self._started = 0.0
        self._confirmed_s = 0.0
        self._last: float | None = None

    def start(self, now: float) -> None:
        self._started = now
        self._last = now
        self._confirmed_s = 0.0
        self.set_output(self.down)

    def tick(self, now: float) -> Status:
        self.set_output(self.down)
        dt = now - (self._last if self._last is not None else now)
        self._last = now
        if self.output_live():
            self._confirmed_s += dt
        if self._confirmed_s >= self.cfg.travel_s:
            return Status.SUCCESS
        if now - self._started > self.cfg.timeout_s:
            return Status.FAILURE
        return Status.RUNNING


class Measurement:
    """A timed soil-gas measurement with the chamber down; ``done_s`` carries over what an
    interrupted measurement already had (the mission's 'continue' rule)."""

    def __init__(self, duration_s: float, done_s: float = 0.0):
        self.duration_s = duration_s
        self.done_s = done_s
        self._last: float | None = None

    def start(self, now: float) -> None:
        self._last = now

    def tick(self, now: float) -> Status:
        self.done_s += now - (self._last if self._last is not None else now)
        self._last = now
        return Status.SUCCESS if self.done_s >= self.duration_s - 1e-9 else Status.RUNNING

    @property
    def remaining_s(self) -> float:
        return max(0.0, self.duration_s - self.done_s)
