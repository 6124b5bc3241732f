"""Mission files (missions/*.yaml) as typed objects, in the local ENU frame.

Headings in the file are compass degrees (0 = north, clockwise, as on a map); inside they become
ENU yaw in radians (0 = east, counter-clockwise)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from .estimation.geodesy import LocalFrame
from .yamlsource import ConfigError, LocatedDict, bind, load_yaml

TASK_NAMES = ("lower_chamber", "measure", "raise_chamber", "wait")


def compass_deg_to_yaw(heading_deg: float) -> float:
    yaw = math.radians(90.0 - heading_deg)
    return math.atan2(math.sin(yaw), math.cos(yaw))


def yaw_to_compass_deg(yaw: float) -> float:
    return (90.0 - math.degrees(yaw)) % 360.0


@dataclass(frozen=True)
class Datum:
    lat: float
    lon: float

    def validate(self):
        if not -90.0 <= self.lat <= 90.0:
            return "lat", "must be within -90..90"
        if not -180.0 <= self.lon <= 180.0:
            return "lon", "must be within -180..180"
        return None


@dataclass(frozen=True)
class Defaults:
    speed_mps: float = 1.0
    tolerance_m: float = 0.05
    tolerance_deg: float = 2.0
    measure_s: float = 30.0

    def validate(self):
        for key in ("speed_mps", "tolerance_m", "tolerance_deg", "measure_s"):
            if getattr(self, key) <= 0:
                return key, "must be positive"
        return None


@dataclass(frozen=True)
class WaypointSpec:
    id: str
    heading_deg: float
    x: Optional[float] = None
    y: Optional[float] = None
    lat: Optional[float] = None
    lon: Optional[float] = None
    tasks: list[Any] = field(default_factory=list)
    speed_mps: Optional[float] = None
    tolerance_m: Optional[float] = None
    tolerance_deg: Optional[float] = None

    def validate(self):
        local = self.x is not None or self.y is not None
        geodetic = self.lat is not None or self.lon is not None
        if local and geodetic:
            return "lat", "give either x/y or lat/lon, not both"
        if not local and not geodetic:
            return "x", "missing position: give x/y or lat/lon"
        if local and (self.x is None or self.y is None):
            return "y" if self.y is None else "x", "missing key"
        if geodetic and (self.lat is None or self.lon is None):
            return "lon" if self.lon is None else "lat", "missing key"
        if not 0.0 <= self.heading_deg <= 360.0:
            return "heading_deg", "must be within 0..360 (compass degrees, 0 = north, clockwise)"
        for key in ("speed_mps", "tolerance_m", "tolerance_deg"):
            value = getattr(self, key)
            if value is not None and value <= 0:
                return key, "must be positive"
        return None


@dataclass(frozen=True)
class MissionSpec:
    name: str
    waypoints: list[WaypointSpec]
    datum: Optional[Datum] = None
    defaults: Defaults = field(default_factory=Defaults)


@dataclass(frozen=True)
class Task:
    kind: str
    duration_s: float = 0.0


@dataclass(frozen=True)
class Waypoint:
    id: str
    x: float
    y: float
    yaw: float
    speed_mps: float
    tolerance_m: float
    tolerance_rad: float
    tasks: tuple[Task, ...]


@dataclass(frozen=True)
class Mission:
    name: str
    source: str
    waypoints: tuple[Waypoint, ...]
    frame: Optional[LocalFrame] = None


def _parse_task(item: Any, file: str, line: int, where: str, defaults: Defaults) -> Task:
    if isinstance(item, str):
        if item not in TASK_NAMES:
            raise ConfigError(file, line, where, f"unknown task {item!r} (known: {', '.join(TASK_NAMES)})")
        if item == "wait":
            raise ConfigError(file, line, where, "wait needs a duration: {wait_s: N}")
        return Task(item, defaults.measure_s if item == "measure" else 0.0)
    if isinstance(item, dict) and len(item) == 1:
        (key, value), = item.items()
        kind = {"measure_s": "measure", "wait_s": "wait"}.get(key)
        if kind is None:
            raise ConfigError(file, line, where, f"unknown task {key!r} (known: measure_s, wait_s)")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
            raise ConfigError(file, line, f"{where}.{key}", "must be a positive number of seconds")
        return Task(kind, float(value))
    raise ConfigError(file, line, where, "a task is a name or {measure_s: N} / {wait_s: N}")


def load_mission(path: str | Path) -> Mission:
    path = Path(path)
    data = load_yaml(path)
    spec: MissionSpec = bind(MissionSpec, data, path)
    file = str(path)
    if not spec.waypoints:
        raise ConfigError(file, data.line_of("waypoints"), "waypoints", "a mission needs at least one waypoint")
    frame = LocalFrame(spec.datum.lat, spec.datum.lon) if spec.datum else None
    seen: set[str] = set()
    waypoints = []
    for i, (wp, raw) in enumerate(zip(spec.waypoints, data["waypoints"])):
        line = data["waypoints"].line_of(i)
        where = f"waypoints[{i}]"
        raw_lines = raw if isinstance(raw, LocatedDict) else LocatedDict()
        if wp.id in seen:
            raise ConfigError(file, raw_lines.line_of("id"), f"{where}.id", f"duplicate waypoint id {wp.id!r}")
        seen.add(wp.id)
        if wp.lat is not None:
            if frame is None:
                raise ConfigError(file, raw_lines.line_of("lat"), f"{where}.lat", "lat/lon needs a datum")
            x, y = frame.to_local(wp.lat, wp.lon)
        else:
            x, y = wp.x, wp.y
        task_lines = raw.get("tasks") if isinstance(raw, dict) else None
        tasks = tuple(
            _parse_task(t, file, task_lines.line_of(k) if hasattr(task_lines, "line_of") else line,
                        f"{where}.tasks[{k}]", spec.defaults)
            for k, t in enumerate(wp.tasks))
        waypoints.append(Waypoint(
            wp.id, x, y, compass_deg_to_yaw(wp.heading_deg), wp.speed_mps or spec.defaults.speed_mps,
            wp.tolerance_m or spec.defaults.tolerance_m,
            math.radians(wp.tolerance_deg or spec.defaults.tolerance_deg), tasks))
    return Mission(spec.name, file, tuple(waypoints), frame)
