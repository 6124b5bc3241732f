"""What a leg is rolled out through: the robot's real controllers, handed in by the caller
(planning imports no behaviour; the arrow is fsm → behaviors → planning). ``behaviors/controllers.py``
gives the robot's own."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from missionbot.messages import Pose


@dataclass(frozen=True)
class Via:
    """A point a planned leg passes, driven to on a straight line (backing up where ``reverse``)."""
    x: float
    y: float
    reverse: bool = False


class Controllers(Protocol):
    approach_timeout_s: float
    park_timeout_s: float
    staging_m: float  # the precision park's configured staging distance

    def goal(self, pose: Pose, tolerance_m: float, tolerance_rad: float, speed: float, reverse: bool):
        """A goal as the controllers take it (opaque to planning)."""

    def approach(self, goal, vias: tuple[Via, ...] = (), final_yaw: float | None = None, curve_in: bool = False):
        """The approach behaviour (start / tick → Output): Park & Kuipers, or along ``vias`` (then
        turning to ``final_yaw``, or with ``curve_in`` the Park & Kuipers curve to the goal)."""

    def park(self, goal):
        """The precision park behaviour; its ``staging_planner`` may be set to cap the staging."""
