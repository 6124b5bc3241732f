"""The truth footprint check's fast path (trials/footprint.py) reports exactly what the plain
polygon check reports, on random poses straddling the boundary, the keep-outs and the plot discs."""
import math

import numpy as np
import shapely

from missionbot.config.robot import load_robot
from missionbot.config.mission import load_mission
from missionbot.trials.footprint import FootprintChecker

FIELD = "missions/field.yaml"


def _poses_near(geometry, rng, n, spread):
    """Random poses within ``spread`` of the geometry's outline, uniformly along it."""
    line = geometry.exterior if hasattr(geometry, "exterior") else geometry
    along = rng.uniform(0.0, line.length, n)
    points = shapely.line_interpolate_point(line, along)
    xy = shapely.get_coordinates(points) + rng.uniform(-spread, spread, (n, 2))
    return np.column_stack([xy, rng.uniform(-math.pi, math.pi, n)])


def test_fast_and_exact_agree_on_random_poses_around_every_edge():
    mission, robot = load_mission(FIELD), load_robot()
    checker = FootprintChecker.of(mission, robot)
    rng = np.random.default_rng(20)
    R = checker.footprint.circumradius
    parts = [_poses_near(checker.boundary, rng, 3000, 2.5 * R)]
    parts += [_poses_near(k, rng, 1500, 2.5 * R) for k in checker.keep_outs]
    for _, px, py in checker.plots:
        ring = shapely.Point(px, py).buffer(checker.clearance_m + R).exterior
        parts.append(_poses_near(ring, rng, 400, 1.5 * R))
    minx, miny, maxx, maxy = checker.boundary.bounds
    parts.append(np.column_stack([rng.uniform(minx - 3, maxx + 3, 2000), rng.uniform(miny - 3, maxy + 3, 2000),
                                  rng.uniform(-math.pi, math.pi, 2000)]))
    poses = np.concatenate(parts)
    ids = [pid for pid, _, _ in checker.plots]
    seen = {"boundary": 0, "keep_out": 0, "plot_trampled": 0}
    for i, (x, y, yaw) in enumerate(poses):
        allowed = frozenset(rng.choice(ids, size=int(rng.integers(0, 3)), replace=False)) if i % 3 else frozenset()
        fast = checker._found_fast(float(i), float(x), float(y), float(yaw), allowed)
        exact = checker.found_exact(float(i), float(x), float(y), float(yaw), allowed)
        assert fast == exact, (x, y, yaw, allowed)
        for kind in fast:
            seen[kind] += 1
    # the sample does straddle every edge: each kind found, and most poses found clean
    assert all(count > 50 for count in seen.values()), seen
    assert sum(seen.values()) < len(poses)


def test_the_cached_safe_disc_agrees_with_exact_along_random_walks_across_every_edge():
    """Walks as the robot drives (2-4 cm a step, the heading drifting), each from a random place
    in or near the field, the allowed plots changing on the way: at every step the cached check
    finds exactly what the polygons find."""
    checker = FootprintChecker.of(load_mission(FIELD), load_robot())
    rng = np.random.default_rng(7)
    ids = [pid for pid, _, _ in checker.plots]
    minx, miny, maxx, maxy = checker.boundary.bounds
    found_any, cached = set(), 0
    for walk in range(24):
        x, y = rng.uniform(minx - 1, maxx + 1), rng.uniform(miny - 1, maxy + 1)
        if walk % 3 == 0:  # start on a plot, to walk through its disc
            _, x, y = checker.plots[walk % len(checker.plots)]
        yaw, heading = rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        allowed = frozenset()
        for step in range(250):
            if step % 80 == 0:
                allowed = frozenset(rng.choice(ids, size=int(rng.integers(0, 2)), replace=False))
            heading += rng.normal(0.0, 0.15)
            yaw += rng.normal(0.0, 0.1)
            d = rng.uniform(0.02, 0.04)
            x, y = x + d * math.cos(heading), y + d * math.sin(heading)
            before = checker._safe
            fast = checker._found(0.0, x, y, yaw, allowed)
            cached += before is not None and checker._safe is before
            assert fast == checker.found_exact(0.0, x, y, yaw, allowed), (walk, step, x, y, yaw, allowed)
            found_any |= set(fast)
    assert found_any == {"boundary", "keep_out", "plot_trampled"}, found_any
    assert cached > 1000  # the walks did mostly run on the cached disc


def test_the_fast_path_builds_no_polygon_well_inside_the_field(monkeypatch):
    checker = FootprintChecker.of(load_mission(FIELD), load_robot())
    calls = []
    real = type(checker.footprint).polygons
    monkeypatch.setattr(type(checker.footprint), "polygons", lambda self, p: calls.append(1) or real(self, p))
    checker.check(0.0, 2.0, 0.0, 0.0)
    assert calls == [] and checker.counts == {}
    checker.check(0.1, -2.8, 0.0, 0.0)  # straddling the edge: decided on the polygon
    assert calls and checker.counts == {"boundary": 1}
