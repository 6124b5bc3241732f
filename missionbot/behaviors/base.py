"""The lifecycle every behaviour follows (as in py_trees): start, tick → status, stop; never blocks."""
from __future__ import annotations

import math
from dataclasses import dataclass

from missionbot.messages import DriveCommand, Pose, Status  # noqa: F401  (Status: the behaviours' own)


@dataclass(frozen=True)
class Goal:
    pose: Pose
    tolerance_m: float
    tolerance_rad: float
    speed: float
    reverse: bool = False


@dataclass
class Output:
    status: Status
    command: DriveCommand
    phase: str = ""


def along_and_across(pose: Pose, goal: Pose) -> tuple[float, float]:
    """The robot's position in the goal's frame: along the goal heading (negative before the
    finish line through the goal) and across it (left positive)."""
    dx, dy = pose.x - goal.x, pose.y - goal.y
    c, s = math.cos(goal.yaw), math.sin(goal.yaw)
    return dx * c + dy * s, -dx * s + dy * c
