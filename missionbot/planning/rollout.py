"""Roll a behaviour forward on a kinematic unicycle: the poses it would drive, at the control rate,
with the robot's limits (the behaviours apply them to their own commands)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from missionbot.messages import Pose, Status

DT = 0.05  # s: the control rate (20 Hz)


@dataclass
class Rollout:
    poses: np.ndarray  # (N, 3): x, y, yaw
    ok: bool  # the behaviour ended in success
    time_s: float
    length_m: float
    reason: str = ""

    @property
    def end(self) -> Pose:
        x, y, yaw = self.poses[-1]
        return Pose(float(x), float(y), float(yaw))


def roll(behaviour, start: Pose, max_s: float = 300.0, dt: float = DT, started: bool = False,
         t0: float = 0.0) -> Rollout:
    """Tick ``behaviour`` (start/tick lifecycle) from ``start`` until it succeeds, fails or ``max_s``."""
    x, y, yaw = start.x, start.y, start.yaw
    if not started:
        behaviour.start(t0, start)
    poses, length, t = [(x, y, yaw)], 0.0, t0
    status = Status.RUNNING
    while t - t0 < max_s:
        t += dt
        out = behaviour.tick(t, Pose(x, y, yaw))
        status = out.status
        if status is not Status.RUNNING:
            break
        v, w = out.command.v, out.command.omega
        if abs(w) > 1e-9:
            x += v / w * (math.sin(yaw + w * dt) - math.sin(yaw))
            y -= v / w * (math.cos(yaw + w * dt) - math.cos(yaw))
        else:
            x += v * dt * math.cos(yaw)
            y += v * dt * math.sin(yaw)
        yaw = math.atan2(math.sin(yaw + w * dt), math.cos(yaw + w * dt))
        length += abs(v) * dt
        poses.append((x, y, yaw))
    ok = status is Status.SUCCESS
    reason = "" if ok else ("failed" if status is Status.FAILURE else f"not done after {max_s:.0f} s")
    return Rollout(np.array(poses), ok, t - t0, length, reason)
