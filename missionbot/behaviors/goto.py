"""Go to a pose: the graceful approach, then precision parking (the two mission phases in one
behaviour, for benchmarks and tests)."""
from __future__ import annotations

from missionbot.messages import DriveCommand, Pose
from missionbot.behaviors.approach import ApproachConfig, GracefulApproach
from missionbot.behaviors.base import Goal, Output, Status
from missionbot.behaviors.graceful import GracefulGains, MotionLimits
from missionbot.behaviors.park import ParkConfig, PrecisionPark


class GracefulGoTo:
    def __init__(self, goal: Goal, limits: MotionLimits, approach: ApproachConfig = ApproachConfig(),
                 park: ParkConfig = ParkConfig()):
        self.approach = GracefulApproach(goal, limits, approach)
        self.park = PrecisionPark(goal, limits, park)
        self.active = self.approach

    @property
    def max_abs_curvature(self) -> float:
        return self.approach.max_abs_curvature

    def start(self, now: float, pose: Pose) -> None:
        self.approach.start(now, pose)

    def tick(self, now: float, pose: Pose) -> Output:
        out = self.active.tick(now, pose)
        if self.active is self.approach and out.status is Status.SUCCESS:
            self.active = self.park
            self.park.start(now, pose, self.approach.previous)
            out = self.park.tick(now, pose)
        return out

    def stop(self) -> None:
        self.active.stop()


def motion_limits(robot) -> MotionLimits:
    lim = robot.limits
    return MotionLimits(lim.max_speed_mps, lim.max_accel_mps2, lim.max_yaw_rate_rps, lim.max_yaw_accel_rps2)


def approach_config(robot, **overrides) -> ApproachConfig:
    nav = robot.navigation
    gains = GracefulGains(k1=nav.k1, k2=nav.k2, k3=nav.k3, beta=nav.beta, lam=nav.lam)
    return ApproachConfig(**{"gains": gains, "handover_radius": nav.handover_radius_m,
                             "initial_rotation": nav.initial_rotation, **overrides})


def park_config(robot) -> ParkConfig:
    nav = robot.navigation
    return ParkConfig(approach_speed=nav.park_speed_mps, settle_s=nav.settle_s, staging_m=nav.staging_m)


__all__ = ["GracefulGoTo", "motion_limits", "approach_config", "park_config", "Goal", "DriveCommand"]
