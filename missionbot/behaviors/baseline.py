"""The baseline to compare against: rotate on the spot toward the goal, drive straight to it,
rotate on the spot to the goal heading; then the same settle check as precision parking."""
from __future__ import annotations

import math

from missionbot.messages import DriveCommand, Pose, wrap_angle as wrap
from missionbot.behaviors.base import Goal, Output, Status
from missionbot.behaviors.graceful import MotionLimits, limit
from missionbot.behaviors.park import ParkConfig, PrecisionPark


class RotateDriveRotate:
    def __init__(self, goal: Goal, limits: MotionLimits, cfg: ParkConfig = ParkConfig(), rotation_rate: float = 0.6):
        self.goal = goal
        self.limits = limits
        self.cfg = cfg
        self.rotation_rate = rotation_rate
        self.phase = "face"
        self.previous = DriveCommand.stop()
        self._last_t: float | None = None
        self._leg_heading = 0.0
        self._final: PrecisionPark | None = None
        self.max_abs_curvature = 0.0

    def start(self, now: float, pose: Pose, previous: DriveCommand = DriveCommand.stop()) -> None:
        self._last_t = now
        self.previous = previous
        self.phase = "face"

    def _rotate_to(self, heading: float, pose: Pose, dt: float) -> tuple[bool, DriveCommand]:
        error = wrap(heading - pose.yaw)
        if abs(error) < math.radians(1.0) and abs(self.previous.omega) < 0.05:
            return True, DriveCommand.stop()
        rate = max(0.04, min(self.rotation_rate, 1.5 * abs(error)))
        return False, DriveCommand(0.0, math.copysign(rate, error))

    def tick(self, now: float, pose: Pose) -> Output:
        dt = max(1e-3, now - (self._last_t if self._last_t is not None else now))
        self._last_t = now
        g = self.goal.pose
        if self.phase == "face":
            if math.hypot(g.x - pose.x, g.y - pose.y) < self.goal.tolerance_m:
                self.phase = "turn"
            else:
                self._leg_heading = math.atan2(g.y - pose.y, g.x - pose.x)
                done, command = self._rotate_to(self._leg_heading, pose, dt)
                if not done:
                    return self._out(Status.RUNNING, command, dt)
                self.phase = "drive"
        if self.phase == "drive":
            c, s = math.cos(self._leg_heading), math.sin(self._leg_heading)
            remaining = (g.x - pose.x) * c + (g.y - pose.y) * s
            across = -(pose.x - g.x) * s + (pose.y - g.y) * c
            if remaining > 0.002:
                speed = max(self.cfg.min_speed, min(self.goal.speed, self.cfg.speed_gain * remaining + 0.02))
                desired = self._leg_heading - math.atan(self.cfg.cross_gain * across)
                command = DriveCommand(speed, self.cfg.heading_gain * wrap(desired - pose.yaw))
                return self._out(Status.RUNNING, command, dt)
            self.phase = "turn"
        if self.phase == "turn":
            if abs(self.previous.v) > 1e-3:
                return self._out(Status.RUNNING, DriveCommand.stop(), dt)
            done, command = self._rotate_to(g.yaw, pose, dt)
            if not done:
                return self._out(Status.RUNNING, command, dt)
            self._final = PrecisionPark(self.goal, self.limits, self.cfg)
            self._final.start(now, pose, self.previous)
            self._final.phase = "align"
            self.phase = "park"
        out = self._final.tick(now, pose)
        self.previous = out.command
        return out

    def _out(self, status: Status, command: DriveCommand, dt: float) -> Output:
        limited = limit(command, self.previous, dt, self.limits)
        if abs(limited.v) > 1e-3:
            self.max_abs_curvature = max(self.max_abs_curvature, abs(limited.omega / limited.v))
        self.previous = limited
        return Output(status, limited, self.phase)

    def stop(self) -> None:
        self.previous = DriveCommand.stop()
