"""The simulated soil-gas chamber: a relay on a controller output drives it down (on) or up (off)
over its travel time. Its true position is for tests and recordings."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SimChamber:
    travel_s: float
    position: float = 0.0  # 0 = up, 1 = down
    moves: int = 0

    def step(self, relay_on: bool, dt: float) -> None:
        target = 1.0 if relay_on else 0.0
        if self.position != target:
            if (self.position in (0.0, 1.0)):
                self.moves += 1
            rate = dt / self.travel_s
            self.position = min(target, self.position + rate) if target > self.position else \
                max(target, self.position - rate)

    @property
    def is_up(self) -> bool:
        return self.position == 0.0

    @property
    def is_down(self) -> bool:
        return self.position == 1.0
