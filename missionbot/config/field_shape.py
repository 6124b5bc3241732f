"""The field's outlines as shapely polygons: the one definition of "inside" that the mission's
checks, the geofence and the planner share.

Every outline is a closed set: a point on an edge or a vertex lies in it, a point off the edge by
any distance outward does not. So a robot whose axle stands on the boundary line has not left the
field (the planner's footprints may touch it too: ``covers``), and a plot on a keep-out's edge lies
in the keep-out (the planner refuses a footprint that touches one: ``intersects``)."""
from __future__ import annotations

import logging

import shapely
from shapely.geometry import Polygon

logger = logging.getLogger(__name__)


def boundary_polygon(points) -> Polygon:
    """The field boundary; one that crosses itself is repaired to the area it encloses."""
    polygon = Polygon(points)
    if not polygon.is_valid:
        polygon = shapely.make_valid(polygon).buffer(0)
    return polygon


def keep_out_polygon(points) -> Polygon:
    return Polygon(points).buffer(0)


def covers_point(polygon, x: float, y: float) -> bool:
    """The point lies in the polygon or on its edge (a point meets an area iff the closed area covers it)."""
    return bool(shapely.intersects_xy(polygon, x, y))


def prepared(polygon):
    """The polygon, prepared in place for many point tests (the geofence asks every tick)."""
    shapely.prepare(polygon)
    return polygon
