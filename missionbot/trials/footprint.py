"""Truth invariants of the field, from the simulator's true pose (every physics step): the true
footprint never outside the boundary nor over a keep-out; the wheels never inside the clearance
disc of a plot other than the one being approached (or the one just left)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from ..planning.footprint import Footprint

MAX_KEPT = 5  # texts kept per kind (a long excursion is one violation, not a thousand)


@dataclass
class FootprintChecker:
    footprint: Footprint
    boundary: Polygon | None
    keep_outs: list
    plots: list  # (id, x, y)
    clearance_m: float
    counts: dict = field(default_factory=dict)
    texts: dict = field(default_factory=dict)
    _inside: dict = field(default_factory=dict)  # kind -> currently violating (an episode counts once)

    @classmethod
    def of(cls, mission, robot) -> "FootprintChecker":
        return cls(Footprint.of(robot), Polygon(mission.boundary) if mission.boundary else None,
                   [Polygon(k) for k in mission.keep_outs],
                   [(wp.id, wp.x, wp.y) for wp in mission.waypoints if wp.tasks], mission.plot_clearance_m)

    def check(self, now: float, x: float, y: float, yaw: float, allowed: frozenset = frozenset()) -> None:
        """One true pose; ``allowed``: plots whose disc the wheels may enter (target, the one just left)."""
        pose = np.array([[x, y, yaw]])
        body = self.footprint.polygons(pose)[0]
        found = {}
        if self.boundary is not None and not self.boundary.covers(body):
            found["boundary"] = f"t={now:.2f}: the true footprint left the boundary at ({x:.2f}, {y:.2f})"
        for k, polygon in enumerate(self.keep_outs):
            if polygon.intersects(body):
                found["keep_out"] = f"t={now:.2f}: the true footprint over keep_out[{k}] at ({x:.2f}, {y:.2f})"
        wheels = self.footprint.wheel_polygons(pose)[0]
        near_allowed = [(px, py) for pid, px, py in self.plots if pid in allowed]
        for pid, px, py in self.plots:
            if pid in allowed or any(math.hypot(px - ax, py - ay) < 0.01 for ax, ay in near_allowed) or math.hypot(px - x, py - y) > self.clearance_m + self.footprint.circumradius:
                continue
            d = float(min(shapely.distance(Point(px, py), wheels)))
            if d < self.clearance_m:
                found["plot_trampled"] = (f"t={now:.2f}: a wheel {d:.2f} m from plot {pid} "
                                          f"(clearance {self.clearance_m} m)")
        for kind in ("boundary", "keep_out", "plot_trampled"):
            if kind in found and not self._inside.get(kind):
                self.counts[kind] = self.counts.get(kind, 0) + 1
                kept = self.texts.setdefault(kind, [])
                if len(kept) < MAX_KEPT:
                    kept.append(found[kind])
            self._inside[kind] = kind in found

    def observe(self, now: float, true_pose, runner) -> None:
        """For run_mission's truth_observer: the runner tells which plots the wheels may near."""
        wps = runner.mission.waypoints
        allowed = set()
        if runner.index < len(wps):
            allowed.add(wps[runner.index].id)
        last = runner.last_parked_id()  # the robot leaves from there (a skipped plot was never reached)
        if last is not None:
            allowed.add(last)
        self.check(now, true_pose.x, true_pose.y, true_pose.yaw, frozenset(allowed))

    def violations(self) -> list[str]:
        return [f"{kind}: {text}" for kind, texts in self.texts.items() for text in texts]
