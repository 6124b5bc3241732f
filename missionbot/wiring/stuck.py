"""A run that makes no progress ends early: neither a phase change (waypoint, mission phase,
executive mode) nor distance driven (the true pose in simulation, else the estimate) for
``after_s`` of simulated time. Used by ``run_mission`` when ``RunOptions.stuck_after_s`` is set
(campaigns: ``stuck_s`` in the spec), so a robot waiting where nobody will help it costs a few
simulated minutes instead of the whole ``max_sim_s``."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

logger = logging.getLogger(__name__)

MOVED_M = 0.25  # this far from where the last progress was: the robot is going somewhere


@dataclass
class StuckWatcher:
    after_s: float
    since_s: float = 0.0
    marker: tuple | None = None
    anchor: tuple[float, float] | None = None
    cause: str | None = None  # set once the run is stuck

    def tick(self, now: float, marker: tuple, position: tuple[float, float] | None) -> bool:
        """``marker``: what counts as a phase (changes are progress); True once stuck."""
        if self.cause is not None:
            return True
        moved = (position is not None and self.anchor is not None
                 and math.hypot(position[0] - self.anchor[0], position[1] - self.anchor[1]) > MOVED_M)
        if marker != self.marker or moved or self.anchor is None and position is not None:
            self.marker, self.anchor, self.since_s = marker, position, now
            return False
        if now - self.since_s >= self.after_s:
            where = "" if position is None else f" at ({position[0]:.1f}, {position[1]:.1f})"
            self.cause = (f"no phase change and no distance for {now - self.since_s:.0f} s "
                          f"(since t={self.since_s:.0f} s) in {' / '.join(str(m) for m in marker)}{where}")
            logger.warning("%s", self.cause)
            return True
        return False

    def as_json(self) -> dict:
        return {"cause": self.cause, "since_s": round(self.since_s, 3), "after_s": self.after_s}
