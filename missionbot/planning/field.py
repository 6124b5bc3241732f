"""The field as the planner sees it: where the footprint may be (boundary shrunk by the margin,
minus keep-outs) and the other plots' clearance discs, which differ per leg."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from missionbot.config.field_shape import boundary_polygon, covers_point, keep_out_polygon

logger = logging.getLogger(__name__)

FAR = 1e4
SAME_PLOT_M = 0.01  # as mission.SAME_PLOT_M  # a field without a boundary: a square this large


@dataclass(frozen=True)
class Plot:
    id: str
    x: float
    y: float


class Field:
    def __init__(self, boundary, keep_outs=(), plots: list[Plot] = (), clearance_m: float = 0.5,
                 margin_m: float = 0.3):
        self._given = (boundary, keep_outs)
        self.bounded = bool(boundary)
        self.boundary = boundary_polygon(boundary) if boundary else Polygon(
            [(-FAR, -FAR), (FAR, -FAR), (FAR, FAR), (-FAR, FAR)])
        self.keep_outs = [keep_out_polygon(k) for k in keep_outs]
        self.plots = list(plots)
        self.clearance = clearance_m
        self.margin = margin_m
        inner = self.boundary.buffer(-margin_m) if margin_m > 0 else self.boundary
        # the margin is kept from keep-outs as from the boundary: a tree is no softer than a fence
        grown = [k.buffer(margin_m, quad_segs=4) for k in self.keep_outs] if margin_m > 0 else self.keep_outs
        self.allowed = shapely.difference(inner, shapely.union_all(grown)) if self.keep_outs else inner
        self.hard = shapely.difference(self.boundary, shapely.union_all(self.keep_outs)) if self.keep_outs \
            else self.boundary  # what a robot starting inside the margin must still never leave
        shapely.prepare(self.hard)
        self._discs = {p.id: _disc(p.x, p.y, clearance_m) for p in self.plots if clearance_m > 0}
        self._regions: dict = {}
        self._obstacles: dict = {}
        self.bare: Field | None = None  # a field grown by the estimate's doubt: the one it was grown from
        self.same = {p.id: frozenset(q.id for q in self.plots if math.hypot(p.x - q.x, p.y - q.y) < SAME_PLOT_M)
                     for p in self.plots}  # one plot visited again under other ids

    def grown(self, doubt_m: float) -> "Field":
        """This field for an estimate that may be ``doubt_m`` off: the margin and the plots'
        clearance grown by it (``bare``: this one)."""
        wider = Field(*self._given, self.plots, self.clearance + doubt_m, self.margin + doubt_m)
        wider.bare = self
        return wider

    def opened(self, exclude) -> frozenset:
        """The plots whose discs a leg between ``exclude`` opens (their own, and the same plot's other visits)."""
        out = set(exclude)
        for pid in exclude:
            out |= self.same.get(pid, frozenset())
        return frozenset(out)

    def region(self, exclude: frozenset = frozenset()):
        """Where the footprint may be on a leg between the plots in ``exclude`` (their discs open)."""
        key = self.opened(exclude)
        if key not in self._regions:
            if not key:
                discs = list(self._discs.values())
                region = shapely.difference(self.allowed, shapely.union_all(discs)) if discs else self.allowed
            else:  # the closed region with the leg's own discs opened again (minus any other disc they touch)
                base = self.region(frozenset())
                patch = shapely.union_all([self._discs[pid] for pid in key if pid in self._discs])
                if patch.is_empty:
                    region = base
                else:
                    patch = shapely.intersection(patch, self.allowed)
                    others = [d for pid, d in self._discs.items() if pid not in key and d.intersects(patch)]
                    if others:
                        patch = shapely.difference(patch, shapely.union_all(others))
                    region = shapely.union(base, patch)
            shapely.prepare(region)
            if len(self._regions) > 64:
                self._regions = {frozenset(): self._regions[frozenset()]} if frozenset() in self._regions else {}
            self._regions[key] = region
        return self._regions[key]

    def obstacles(self, exclude=frozenset()) -> list:
        """Everything the footprint keeps off on a leg between ``exclude``, one by one, each with
        whether it is a plot's disc: the boundary's line, each keep-out, each other plot's disc."""
        key = self.opened(exclude)
        if key not in self._obstacles:
            parts = [(p, False) for p in ([self.boundary.exterior] if self.bounded else []) + self.keep_outs]
            parts += [(d, True) for d in self.discs(key)]
            for part, _ in parts:
                shapely.prepare(part)
            if len(self._obstacles) > 32:
                self._obstacles.clear()
            self._obstacles[key] = parts
        return self._obstacles[key]

    def discs(self, exclude=frozenset()):
        exclude = self.opened(exclude)
        return [d for pid, d in self._discs.items() if pid not in exclude]

    def clearances(self, polygons: np.ndarray, exclude=frozenset()) -> dict:
        """Smallest distance of the polygons to the boundary (inside it), the keep-outs and the other
        plots' centres (m)."""
        out = {"boundary_m": float(shapely.distance(self.boundary.exterior, polygons).min()) if self.bounded else None,
               "keep_out_m": min((float(shapely.distance(k, polygons).min()) for k in self.keep_outs), default=None)}
        exclude = self.opened(exclude)
        hull = shapely.envelope(shapely.union_all(shapely.envelope(polygons)))
        others = [p for p in self.plots if p.id not in exclude]
        near = sorted(others, key=lambda p: hull.distance(Point(p.x, p.y)))[:8]
        out["plots_m"] = min((float(shapely.distance(Point(p.x, p.y), polygons).min()) for p in near), default=None)
        return out

    def axle_clearance(self, x: float, y: float) -> float:
        """Distance of a point to the boundary (inf without one); 0 when outside it or on it."""
        if not self.bounded:
            return math.inf
        if not covers_point(self.boundary, x, y):
            return 0.0
        return float(shapely.distance(self.boundary.exterior, Point(x, y)))

    def edge_clearance(self, polygon) -> float:
        """Distance of one footprint to the boundary (inf without one); 0 when over it."""
        if not self.bounded:
            return math.inf
        if not self.boundary.covers(polygon):
            return 0.0
        return float(self.boundary.exterior.distance(polygon))


def _disc(x: float, y: float, r: float) -> Polygon:
    """A circumscribed 16-gon: never smaller than the circle."""
    n = 16
    R = r / math.cos(math.pi / n)
    return Polygon([(x + R * math.cos(2 * math.pi * k / n), y + R * math.sin(2 * math.pi * k / n)) for k in range(n)])
