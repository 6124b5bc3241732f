"""Follow a planned leg: turn on the spot to face each via point, drive the straight line to it
(forward, or backing up), and at the last one turn to the heading the precision park starts from.
Without via points it is the Park & Kuipers approach (GracefulApproach) as before."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from missionbot.messages import DriveCommand, Pose, wrap_angle as wrap
from missionbot.planning.controllers import Via
from missionbot.behaviors.approach import ApproachConfig, GracefulApproach
from missionbot.behaviors.base import Goal, Output, Status
from missionbot.behaviors.graceful import MotionLimits, limit

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class LineConfig:
    turn_tolerance: float = math.radians(3.0)
    turn_rate: float = 0.6  # rad/s at most when turning on the spot
    turn_min_rate: float = 0.05
    cross_gain: float = 2.0  # 1/m
    heading_gain: float = 1.5  # 1/s
    reach_m: float = 0.05  # a via point is passed this close to its finish line
    min_speed: float = 0.05


class PlannedApproach:
    def __init__(self, goal: Goal, limits: MotionLimits, cfg: ApproachConfig = ApproachConfig(),
                 vias: tuple[Via, ...] = (), final_yaw: float | None = None, line: LineConfig = LineConfig(),
                 curve_in: bool = False):
        self.goal, self.limits, self.cfg, self.line = goal, limits, cfg, line
        self.vias, self.final_yaw, self.curve_in = tuple(vias), final_yaw, curve_in
        self.graceful = GracefulApproach(goal, limits, cfg) if not self.vias else None
        self.previous = DriveCommand.stop()
        self.index, self.phase = 0, "turn"
        self._last_t: float | None = None
        self._start_t = 0.0

    @property
    def max_abs_curvature(self) -> float:
        return self.graceful.max_abs_curvature if self.graceful is not None else 0.0

    def start(self, now: float, pose: Pose, previous: DriveCommand = DriveCommand.stop()) -> None:
        self._start_t = self._last_t = now
        self.previous = previous
        if self.graceful is not None:
            self.graceful.start(now, pose, previous)

    def tick(self, now: float, pose: Pose) -> Output:
        if self.graceful is not None:
            out = self.graceful.tick(now, pose)
            self.previous = self.graceful.previous
            return out
        dt = max(1e-3, now - (self._last_t if self._last_t is not None else now))
        self._last_t = now
        if now - self._start_t > self.cfg.timeout_s:
            return self._out(Status.FAILURE, DriveCommand.stop(), dt)
        if self.index >= len(self.vias):
            if self.curve_in:  # from the last via on, the Park & Kuipers law
                self.graceful = GracefulApproach(self.goal, self.limits, self.cfg)
                self.graceful.start(now, pose, self.previous)
                out = self.graceful.tick(now, pose)
                self.previous = self.graceful.previous
                return out
            if self.final_yaw is None or self._turned(pose, self.final_yaw):
                if abs(self.previous.v) > 1e-3 or abs(self.previous.omega) > 1e-3:
                    return self._out(Status.RUNNING, DriveCommand.stop(), dt)
                return Output(Status.SUCCESS, self.previous, "handover")
            return self._turn(pose, self.final_yaw, dt)
        via = self.vias[self.index]
        heading = math.atan2(via.y - pose.y, via.x - pose.x)
        if via.reverse:
            heading = wrap(heading + math.pi)
        if self.phase == "turn":
            if self._turned(pose, heading) or math.hypot(via.x - pose.x, via.y - pose.y) < self.line.reach_m:
                self.phase = "drive"
                self._line_start = (pose.x, pose.y)
            else:
                return self._turn(pose, heading, dt)
        return self._drive(pose, via, dt)

    def _turned(self, pose: Pose, yaw: float) -> bool:
        return abs(wrap(yaw - pose.yaw)) <= self.line.turn_tolerance

    def _turn(self, pose: Pose, yaw: float, dt: float) -> Output:
        if abs(self.previous.v) > 1e-3:  # stand first
            return self._out(Status.RUNNING, DriveCommand.stop(), dt)
        error = wrap(yaw - pose.yaw)
        rate = max(self.line.turn_min_rate, min(self.line.turn_rate, 1.5 * abs(error)))
        return self._out(Status.RUNNING, DriveCommand(0.0, math.copysign(rate, error)), dt)

    def _drive(self, pose: Pose, via: Via, dt: float) -> Output:
        sx, sy = self._line_start
        seg = math.atan2(via.y - sy, via.x - sx) if math.hypot(via.x - sx, via.y - sy) > 1e-6 else pose.yaw
        c, s = math.cos(seg), math.sin(seg)
        dx, dy = pose.x - via.x, pose.y - via.y
        remaining, across = -(dx * c + dy * s), -dx * s + dy * c
        if remaining <= self.line.reach_m:
            self.index += 1
            self.phase = "turn"
            return self._out(Status.RUNNING, DriveCommand.stop(), dt)
        direction = -1.0 if via.reverse else 1.0
        v_max = min(self.goal.speed, self.limits.max_speed)
        speed = max(self.line.min_speed, min(v_max, math.sqrt(self.limits.max_accel * remaining)))
        base = seg if not via.reverse else wrap(seg + math.pi)
        desired = base - math.atan(self.line.cross_gain * across)  # the motion turns onto the line
        omega = self.line.heading_gain * wrap(desired - pose.yaw)
        return self._out(Status.RUNNING, DriveCommand(direction * speed, omega), dt)

    def _out(self, status: Status, command: DriveCommand, dt: float) -> Output:
        limited = limit(command, self.previous, dt, self.limits)
        self.previous = limited
        return Output(status, limited, "turn" if self.phase == "turn" else "line")

    def stop(self) -> None:
        self.previous = DriveCommand.stop()
