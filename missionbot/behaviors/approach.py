"""Navigate: drive to the neighbourhood of a goal pose on the Park & Kuipers manifold, arriving
with the goal heading, and hand over to precision parking."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from missionbot.messages import DriveCommand, Pose, wrap_angle as wrap
from missionbot.behaviors.base import Goal, Output, Status
from missionbot.behaviors.graceful import GracefulGains, MotionLimits, control, limit, polar

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ApproachConfig:
    gains: GracefulGains = GracefulGains()
    handover_radius: float = 0.3  # m: precision parking takes over inside this
    initial_rotation: bool = False  # turn on the spot to face the line of sight first (Nav2's option)
    initial_rotation_min_angle: float = math.radians(100.0)
    rotation_speed: float = 0.5  # rad/s for the initial rotation
    timeout_s: float = 600.0


class GracefulApproach:
    def __init__(self, goal: Goal, limits: MotionLimits, cfg: ApproachConfig = ApproachConfig(),
                 done_when=None):
        """``done_when(pose)``: an extra hand-over condition (e.g. "on the final line")."""
        self.done_when = done_when
        self.goal = goal
        self.limits = limits
        self.cfg = cfg
        self.gains = GracefulGains(**{**vars(cfg.gains), "v_max": min(goal.speed, limits.max_speed)})
        self.previous = DriveCommand.stop()
        self._last_t: float | None = None
        self._start_t = 0.0
        self._rotating = False
        self.max_abs_curvature = 0.0

    def start(self, now: float, pose: Pose, previous: DriveCommand = DriveCommand.stop()) -> None:
        self._start_t = now
        self._last_t = now
        self.previous = previous
        e = polar(pose, self.goal.pose, self.goal.reverse)
        self._rotating = self.cfg.initial_rotation and abs(e.delta) > self.cfg.initial_rotation_min_angle

    def tick(self, now: float, pose: Pose) -> Output:
        dt = max(1e-3, now - (self._last_t if self._last_t is not None else now))
        self._last_t = now
        e = polar(pose, self.goal.pose, self.goal.reverse)
        if not self._rotating and (e.r <= self.cfg.handover_radius
                                   or (self.done_when is not None and self.done_when(pose))):
            return Output(Status.SUCCESS, self.previous, "handover")
        if now - self._start_t > self.cfg.timeout_s:
            return self._out(Status.FAILURE, DriveCommand.stop(), dt, "timeout")
        if self._rotating:
            if abs(e.delta) < math.radians(10.0):
                self._rotating = False
            else:
                return self._out(Status.RUNNING, DriveCommand(0.0, -math.copysign(self.cfg.rotation_speed, e.delta)),
                                 dt, "initial-rotation")
        command, kappa = control(pose, self.goal.pose, self.gains, self.goal.reverse)
        self.max_abs_curvature = max(self.max_abs_curvature, abs(kappa))
        return self._out(Status.RUNNING, command, dt, "graceful")

    def _out(self, status: Status, command: DriveCommand, dt: float, phase: str) -> Output:
        limited = limit(command, self.previous, dt, self.limits)
        self.previous = limited
        return Output(status, limited, phase)

    def stop(self) -> None:
        self.previous = DriveCommand.stop()


def heading_error(pose: Pose, goal: Pose) -> float:
    return wrap(goal.yaw - pose.yaw)
