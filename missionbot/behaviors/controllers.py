"""The robot's own controllers as the planner rolls them out (planning.controllers.Controllers):
the planned approach (Park & Kuipers, or along via points) and the precision park, with the
robot's limits and gains."""
from __future__ import annotations

from missionbot.messages import Pose
from missionbot.planning.controllers import Via
from missionbot.planning.plan import MissionPlanner
from missionbot.behaviors.base import Goal
from missionbot.behaviors.goto import approach_config, motion_limits, park_config
from missionbot.behaviors.leg import PlannedApproach
from missionbot.behaviors.park import PrecisionPark


class RobotControllers:
    def __init__(self, robot):
        self.limits, self.approach_cfg, self.park_cfg = motion_limits(robot), approach_config(robot), park_config(robot)
        self.approach_timeout_s = self.approach_cfg.timeout_s
        self.park_timeout_s = self.park_cfg.timeout_s
        self.staging_m = self.park_cfg.staging_m

    def goal(self, pose: Pose, tolerance_m: float, tolerance_rad: float, speed: float, reverse: bool) -> Goal:
        return Goal(pose, tolerance_m, tolerance_rad, speed, reverse)

    def approach(self, goal: Goal, vias: tuple[Via, ...] = (), final_yaw: float | None = None,
                 curve_in: bool = False) -> PlannedApproach:
        return PlannedApproach(goal, self.limits, self.approach_cfg, vias, final_yaw, curve_in=curve_in)

    def park(self, goal: Goal) -> PrecisionPark:
        return PrecisionPark(goal, self.limits, self.park_cfg)


def planner_for(mission, robot) -> MissionPlanner:
    """The mission's planner, its legs rolled out through this robot's controllers."""
    return MissionPlanner(mission, robot, RobotControllers(robot))
