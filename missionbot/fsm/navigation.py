"""The mission runner's navigation: a planned leg for each waypoint (the planner's approach and
its park, whose staging is replanned inside the free space), slower near the field's edge, and a
new leg from where the robot is when its estimate drifts toward the margin (no fault latched)."""
from __future__ import annotations

import dataclasses
import logging
import math

from ..messages import DriveCommand, Pose
from .plot_integrity import body_point

logger = logging.getLogger(__name__)

SLOW_ZONE_M = 1.0  # closer than this to the boundary (footprint): the speed limit drops
SLOW_SPEED_MPS = 0.3  # ... to this at the margin, rising linearly to the full limit at SLOW_ZONE_M
MAX_REPLANS = 5  # per waypoint: after these the drift is the approach's own failure rule's
REPLAN_GAP_S = 2.0
R95_PER_SIGMA = 2.45  # the 2-D 95 % radius of a circular Gaussian, in σ
MAX_DOUBT_M = 2.0  # the margin grows by at most this


def chamber_at(robot, pose: Pose) -> tuple[float, float]:
    return body_point(pose, robot.chamber.offset_m)


def axle_goal(robot, wp) -> Pose:
    """The axle-centre pose that puts the chamber on the waypoint with its heading."""
    forward, left = robot.chamber.offset_m
    c, s = math.cos(wp.yaw), math.sin(wp.yaw)
    return Pose(wp.x - c * forward + s * left, wp.y - s * forward - c * left, wp.yaw)


class Navigation:
    def __init__(self, runner, planner=None):
        self.runner, self.planner = runner, planner
        self.leg = None
        self.replans = 0
        self._replan_t = -math.inf
        self._waypoint_id = None
        self._doubt: dict = {}
        self._active = planner.legs if planner is not None else None
        self.driven_legs: list = []  # (waypoint id, the planned poses) of each leg begun, for the recording

    def _exclude(self) -> set:
        r = self.runner
        return {r.mission.waypoints[r.index - 1].id} if r.index > 0 else set()

    def begin(self, now: float, pose: Pose):
        """The approach behaviour of a leg planned from ``pose``, or None when no leg fits."""
        from ..planning.plan import target_of

        r = self.runner
        wp = r.waypoint
        if wp.id != self._waypoint_id:
            self._waypoint_id, self.replans = wp.id, 0
        # the tolerance the runner parks to (widened to what a poor sky's estimate can resolve)
        self._target = dataclasses.replace(target_of(wp), tolerance_m=r.parking_tolerance_m())
        self.leg = None
        legs = self._legs_with_doubt()
        if legs is not None:  # the margin on top of the localisation's 95 % radius, where a leg fits so
            self.leg = legs.plan(pose, self._target, exclude=self._exclude())
            self._active = legs if self.leg is not None else self.planner.legs
        if self.leg is None:
            self._active = self.planner.legs
            self.leg = self.planner.legs.plan(pose, self._target, exclude=self._exclude(), quick=True)
        if self.leg is None:
            logger.warning("no leg to %s fits from (%.2f, %.2f)", wp.id, pose.x, pose.y)
            return None
        if self.leg.rollout is not None:
            self.driven_legs.append((wp.id, self.leg.rollout.poses[:, :2].copy()))
        return self._active.approach_behaviour(self.leg, self._target)

    def _legs_with_doubt(self):
        """A leg planner whose margin grows by the estimate's 95 % radius (2.45 σ), or None when the
        doubt is small or there is no boundary."""
        sigma = getattr(self.runner, "position_sigma", None)
        if sigma is None or not self.planner.field.bounded:
            return None
        extra = min(MAX_DOUBT_M, R95_PER_SIGMA * sigma)
        if extra < 0.05:
            return None
        key = round(extra, 1)
        if key not in self._doubt:
            from ..planning.field import Field
            from ..planning.legs import LegPlanner

            f, legs = self.planner.field, self.planner.legs
            wider = Field(list(f.boundary.exterior.coords), [list(k.exterior.coords) for k in f.keep_outs], f.plots,
                          f.clearance, f.margin + key)
            self._doubt[key] = LegPlanner(wider, legs.footprint, legs.limits, legs.approach_cfg, legs.park_cfg)
        return self._doubt[key]

    def park(self):
        if self.planner is None or self.leg is None:
            return None
        return self._active.park_behaviour(self.leg, self._target, frozenset(self._exclude()) | {self._target.id})

    def _edge(self, pose: Pose) -> float:
        fp = self.planner.footprint
        return self.planner.field.edge_clearance(fp.polygon(pose))

    def slow_near_edge(self, pose: Pose, command: DriveCommand) -> DriveCommand:
        """The same curvature, slower, close to the boundary."""
        if self.planner is None or not self.planner.field.bounded or abs(command.v) < 1e-6:
            return command
        edge = self._edge(pose)
        if edge >= SLOW_ZONE_M:
            return command
        margin = self.planner.field.margin
        share = max(0.0, min(1.0, (edge - margin) / max(SLOW_ZONE_M - margin, 1e-6)))
        cap = SLOW_SPEED_MPS + share * (self.runner.limits.max_speed - SLOW_SPEED_MPS)
        if abs(command.v) <= cap:
            return command
        scale = cap / abs(command.v)
        return DriveCommand(command.v * scale, command.omega * scale)

    def drifting(self, now: float, pose: Pose) -> bool:
        """The estimated footprint has eaten half the margin: replan (a bounded number of times)."""
        if self.planner is None or not self.planner.field.bounded or self.leg is None:
            return False
        if self.replans >= MAX_REPLANS or now - self._replan_t < REPLAN_GAP_S:
            return False
        if self._edge(pose) >= 0.5 * self.planner.field.margin:
            return False
        self.replans += 1
        self._replan_t = now
        logger.info("estimate %.2f m from the boundary: replanning (%d)", self._edge(pose), self.replans)
        return True
