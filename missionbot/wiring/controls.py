"""What a run's observer may do besides watching: press what the pad (or the console) can press,
and end the run. Given to ``run_mission`` as ``RunOptions.controls``; the run takes the presses at
its next control tick, exactly as the pad's, and a stop at the end of the tick that asked."""
from __future__ import annotations

import logging

logger = logging.getLogger(__name__)


class RunControls:
    def __init__(self):
        self._pressed: list[str] = []
        self.stop_requested = False

    def press(self, button: str) -> None:
        """A pad button by its name (``a``, ``b``, ``y``, ``start``, ``back``) or the console's ``abort``."""
        self._pressed.append(button)

    def stop(self) -> None:
        """End the run after this tick, as if its time had run out (outcome ``aborted`` unless it finished)."""
        self.stop_requested = True

    def take(self) -> list[str]:
        pressed, self._pressed = self._pressed, []
        return pressed
