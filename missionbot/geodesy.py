"""The shared frames: lat/lon ↔ local ENU metres (transverse Mercator, k = 1, centred on a datum,
by pyproj) and compass degrees (0 = north, clockwise, as on a map) ↔ ENU yaw (rad, 0 = east,
counter-clockwise)."""
from __future__ import annotations

import logging
import math
from functools import lru_cache

from pyproj import Transformer

logger = logging.getLogger(__name__)


def compass_deg_to_yaw(heading_deg: float) -> float:
    """A compass heading as ENU yaw, wrapped to ±π."""
    yaw = math.radians(90.0 - heading_deg)
    # messages.wrap_angle's formula, written out: geodesy and messages are siblings that never import each other
    return math.atan2(math.sin(yaw), math.cos(yaw))


def yaw_to_compass_deg(yaw: float) -> float:
    """ENU yaw as a compass heading in [0, 360)."""
    return (90.0 - math.degrees(yaw)) % 360.0


@lru_cache(maxsize=8)
def _transformer(lat0: float, lon0: float) -> Transformer:
    local = f"+proj=tmerc +lat_0={lat0!r} +lon_0={lon0!r} +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
    return Transformer.from_crs("EPSG:4326", local, always_xy=True)


class LocalFrame:
    def __init__(self, lat0: float, lon0: float):
        self.lat0, self.lon0 = lat0, lon0
        self._t = _transformer(lat0, lon0)

    def to_local(self, lat: float, lon: float) -> tuple[float, float]:
        x, y = self._t.transform(lon, lat)
        return float(x), float(y)

    def to_geodetic(self, x: float, y: float) -> tuple[float, float]:
        lon, lat = self._t.transform(x, y, direction="INVERSE")
        return float(lat), float(lon)
