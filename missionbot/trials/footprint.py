"""Truth invariants of the field, from the simulator's true pose (every physics step): the true
footprint never outside the boundary nor over a keep-out; the wheels never inside the clearance
disc of a plot other than the one being approached (or the one just left)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from missionbot.planning.footprint import Footprint

MAX_KEPT = 5  # texts kept per kind (a long excursion is one violation, not a thousand)
QUAD_SEGS = 16  # the buffers' arcs: a chord lies inside its arc by r·(1 − cos(π/4/QUAD_SEGS)) < 0.25 % r
FAST_MARGIN_M = 1e-3  # beyond the chords' error: the cheap tests decide only with this much to spare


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
    _fast: "_FastTests | None" = field(default=None, repr=False)
    _safe: tuple | None = field(default=None, repr=False)  # (x, y, radius, allowed) of the last safe disc

    @classmethod
    def of(cls, mission, robot) -> "FootprintChecker":
        return cls(Footprint.of(robot), Polygon(mission.boundary) if mission.boundary else None,
                   [Polygon(k) for k in mission.keep_outs],
                   [(wp.id, wp.x, wp.y) for wp in mission.waypoints if wp.tasks], mission.plot_clearance_m)

    def check(self, now: float, x: float, y: float, yaw: float, allowed: frozenset = frozenset()) -> None:
        """One true pose; ``allowed``: plots whose disc the wheels may enter (target, the one just left)."""
        found = self._found(now, x, y, yaw, allowed)
        for kind in ("boundary", "keep_out", "plot_trampled"):
            if kind in found and not self._inside.get(kind):
                self.counts[kind] = self.counts.get(kind, 0) + 1
                kept = self.texts.setdefault(kind, [])
                if len(kept) < MAX_KEPT:
                    kept.append(found[kind])
            self._inside[kind] = kind in found

    def _found(self, now: float, x: float, y: float, yaw: float, allowed: frozenset) -> dict:
        """What the exact polygon check finds at this pose. Cheapest first: inside the last safe
        disc (every axle point in it is clear of everything, at any heading) nothing is found;
        otherwise the conservative disc tests, and the polygons only where those cannot decide."""
        safe = self._safe
        if safe is not None and safe[3] == allowed and math.hypot(x - safe[0], y - safe[1]) < safe[2]:
            return {}
        found = self._found_fast(now, x, y, yaw, allowed)
        self._safe = None if found else self._safe_disc(x, y, allowed)
        return found

    def _safe_disc(self, x: float, y: float, allowed: frozenset):
        """(x, y, radius, allowed): how far the axle may move from here, any heading, and stay
        clear of the boundary, every keep-out and every plot disc not exempt under ``allowed``."""
        fast = self._fast
        point = Point(x, y)
        radius = math.inf
        R = self.footprint.circumradius
        if self.boundary is not None:
            if not shapely.contains_xy(fast.boundary, x, y):
                return None
            radius = float(shapely.distance(fast.boundary_ring, point)) - R
        for polygon in self.keep_outs:
            radius = min(radius, float(shapely.distance(polygon, point)) - R)
        near_allowed = [(px, py) for pid, px, py in self.plots if pid in allowed]
        reach = self.footprint.wheel_reach  # only the wheels count against plot discs
        for pid, px, py in self.plots:
            if pid in allowed or any(math.hypot(px - ax, py - ay) < 0.01 for ax, ay in near_allowed):
                continue
            radius = min(radius, math.hypot(px - x, py - y) - self.clearance_m - reach)
        radius -= FAST_MARGIN_M
        return (x, y, radius, allowed) if radius > 0.0 else None

    def _found_fast(self, now: float, x: float, y: float, yaw: float, allowed: frozenset) -> dict:
        """The polygons built only where a conservative disc test cannot decide."""
        if self._fast is None:
            self._fast = _FastTests.of(self)
        fast = self._fast
        found = {}
        body = None
        if self.boundary is not None and not shapely.contains_xy(fast.boundary_eroded, x, y):
            if fast.axle_inside_body and not shapely.intersects_xy(fast.boundary, x, y):
                found["boundary"] = self._text_boundary(now, x, y)  # the axle (inside the body) outside
            else:
                body = self.footprint.polygons(np.array([[x, y, yaw]]))[0]
                if not self.boundary.covers(body):
                    found["boundary"] = self._text_boundary(now, x, y)
        for k, (polygon, grown) in enumerate(zip(self.keep_outs, fast.keep_outs_grown)):
            if shapely.intersects_xy(grown, x, y):
                if body is None:
                    body = self.footprint.polygons(np.array([[x, y, yaw]]))[0]
                if polygon.intersects(body):
                    found["keep_out"] = self._text_keep_out(now, k, x, y)
        wheels = None
        c, s = math.cos(yaw), math.sin(yaw)
        near_allowed = [(px, py) for pid, px, py in self.plots if pid in allowed] if allowed else ()
        for pid, px, py in self.plots:
            if pid in allowed or any(math.hypot(px - ax, py - ay) < 0.01 for ax, ay in near_allowed) or math.hypot(px - x, py - y) > self.clearance_m + self.footprint.wheel_reach:
                continue
            nearest = min(math.hypot(px - (x - s * cy), py - (y + c * cy)) for cy in fast.wheel_offsets)
            if nearest - fast.wheel_extent > self.clearance_m + FAST_MARGIN_M:
                continue  # every wheel's disc clear of the plot's
            if wheels is None:
                wheels = self.footprint.wheel_polygons(np.array([[x, y, yaw]]))[0]
            d = float(min(shapely.distance(Point(px, py), wheels)))
            if d < self.clearance_m:
                found["plot_trampled"] = self._text_trampled(now, pid, d)
        return found

    def found_exact(self, now: float, x: float, y: float, yaw: float, allowed: frozenset = frozenset()) -> dict:
        """The plain polygon check at one pose (the reference the fast path must equal)."""
        pose = np.array([[x, y, yaw]])
        body = self.footprint.polygons(pose)[0]
        found = {}
        if self.boundary is not None and not self.boundary.covers(body):
            found["boundary"] = self._text_boundary(now, x, y)
        for k, polygon in enumerate(self.keep_outs):
            if polygon.intersects(body):
                found["keep_out"] = self._text_keep_out(now, k, x, y)
        wheels = self.footprint.wheel_polygons(pose)[0]
        near_allowed = [(px, py) for pid, px, py in self.plots if pid in allowed]
        for pid, px, py in self.plots:
            if pid in allowed or any(math.hypot(px - ax, py - ay) < 0.01 for ax, ay in near_allowed) or math.hypot(px - x, py - y) > self.clearance_m + self.footprint.wheel_reach:
                continue
            d = float(min(shapely.distance(Point(px, py), wheels)))
            if d < self.clearance_m:
                found["plot_trampled"] = self._text_trampled(now, pid, d)
        return found

    @staticmethod
    def _text_boundary(now, x, y) -> str:
        return f"t={now:.2f}: the true footprint left the boundary at ({x:.2f}, {y:.2f})"

    @staticmethod
    def _text_keep_out(now, k, x, y) -> str:
        return f"t={now:.2f}: the true footprint over keep_out[{k}] at ({x:.2f}, {y:.2f})"

    def _text_trampled(self, now, pid, d) -> str:
        return f"t={now:.2f}: a wheel {d:.2f} m from plot {pid} (clearance {self.clearance_m} m)"

    def observe(self, truth, snapshot) -> None:
        """A run's truth observer (``RunOptions.truth_observer``, every physics step): the true pose,
        and from the run's latest snapshot the plots the wheels may near (the target, the one left from)."""
        allowed = frozenset(p for p in (snapshot.waypoint_id, snapshot.left_from) if p is not None)
        pose = truth.pose
        self.check(truth.t_s, pose.x, pose.y, pose.yaw, allowed)

    def violations(self) -> list[str]:
        return [f"{kind}: {text}" for kind, texts in self.texts.items() for text in texts]


@dataclass
class _FastTests:
    """Conservative shapes for one checker. The body lies inside the disc of the circumradius R
    around the axle, each wheel inside a disc around its centre: an axle point inside the boundary
    eroded by a bit more than R proves the body covered; one outside every keep-out grown by a bit
    more than R proves it clear of them. Anything else goes to the polygons."""
    boundary: object
    boundary_eroded: object
    boundary_ring: object
    keep_outs_grown: list
    axle_inside_body: bool
    wheel_offsets: tuple  # lateral offsets of the wheel centres (the axle is at x = 0)
    wheel_extent: float  # half diagonal of a wheel's patch

    @classmethod
    def of(cls, checker: "FootprintChecker") -> "_FastTests":
        f = checker.footprint
        grow = f.circumradius * 1.01 + FAST_MARGIN_M  # 1 % > the chords' 0.25 %
        boundary = eroded = ring = None
        if checker.boundary is not None:
            boundary = shapely.Polygon(checker.boundary)
            eroded = boundary.buffer(-grow, quad_segs=QUAD_SEGS)
            ring = boundary.exterior
            shapely.prepare(boundary)
            shapely.prepare(eroded)
        grown = []
        for polygon in checker.keep_outs:
            g = polygon.buffer(grow, quad_segs=QUAD_SEGS)
            shapely.prepare(g)
            grown.append(g)
        half = f.wheel_separation / 2.0
        extent = math.hypot(f.wheel_radius, f.wheel_width / 2.0) * 1.001
        return cls(boundary, eroded, ring, grown, f.contains_axle,
                   (half, -half), extent)
