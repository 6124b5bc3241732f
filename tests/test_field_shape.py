""""Inside the field" has one definition (config.field_shape, shapely's): the geofence's
``Mission.inside``, the mission file's checks and the planner's field give the same answer, on an
edge too. An outline is a closed set: its edge is in it, a point off it by 1e-9 m is not."""
import random

import pytest
from shapely.geometry import Point

from missionbot.config.mission import Mission, load_mission
from missionbot.config.yamlsource import ConfigError
from missionbot.planning.plan import field_of

SQUARE = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0))
# an L: the notch's inner corner at (14, 10) is a reflex vertex (missions/field.yaml's shape)
ELL = ((-3.0, -3.0), (24.0, -3.0), (24.0, 10.0), (14.0, 10.0), (14.0, 20.0), (-3.0, 20.0))
EPS = 1e-9

ON_SQUARE = [(0.0, 5.0), (10.0, 5.0), (5.0, 0.0), (5.0, 10.0), (0.0, 0.0), (10.0, 10.0), (10.0, 0.0)]
JUST_OUT_OF_SQUARE = [(-EPS, 5.0), (10.0 + EPS, 5.0), (5.0, -EPS), (5.0, 10.0 + EPS), (10.0 + EPS, 10.0 + EPS)]
ON_ELL = [(14.0, 15.0), (19.0, 10.0), (14.0, 10.0), (24.0, 10.0), (-3.0, 20.0)]
JUST_OUT_OF_ELL = [(14.0 + EPS, 15.0), (19.0, 10.0 + EPS), (14.0 + EPS, 10.0 + EPS), (24.0 + EPS, 0.0)]


def test_a_point_on_the_boundary_line_is_in_the_field_on_every_edge():
    """The old ray cast said in on the left and bottom edges and out on the right and top ones."""
    square, ell = Mission("m", "", (), None, SQUARE), Mission("m", "", (), None, ELL)
    assert all(square.inside(x, y) for x, y in ON_SQUARE)
    assert all(ell.inside(x, y) for x, y in ON_ELL)


def test_a_point_just_outside_the_boundary_line_is_out_of_the_field():
    square, ell = Mission("m", "", (), None, SQUARE), Mission("m", "", (), None, ELL)
    assert not any(square.inside(x, y) for x, y in JUST_OUT_OF_SQUARE)
    assert not any(ell.inside(x, y) for x, y in JUST_OUT_OF_ELL)
    assert square.inside(EPS, 5.0) and square.inside(10.0 - EPS, 10.0 - EPS)  # just inside
    assert Mission("m", "", (), None, None).inside(1e6, -1e6)  # no boundary: everywhere


def test_the_geofence_and_the_planner_s_field_agree_everywhere():
    rng = random.Random(7)
    for outline, special in ((SQUARE, ON_SQUARE + JUST_OUT_OF_SQUARE), (ELL, ON_ELL + JUST_OUT_OF_ELL)):
        mission = Mission("m", "", (), None, outline)
        field = field_of(mission)
        points = special + [(rng.uniform(-5, 26), rng.uniform(-5, 22)) for _ in range(500)]
        for x, y in points:
            assert mission.inside(x, y) == field.boundary.covers(Point(x, y)) == field.hard.covers(Point(x, y))
            if mission.inside(x, y) and field.boundary.exterior.distance(Point(x, y)) == 0.0:
                assert field.axle_clearance(x, y) == 0.0  # on the line: no room left


def _mission(tmp_path, waypoint: str, keep_out: str = ""):
    path = tmp_path / "m.yaml"
    path.write_text("name: m\nboundary: [{x: 0, y: 0}, {x: 10, y: 0}, {x: 10, y: 10}, {x: 0, y: 10}]\n"
                    + (f"keep_out: [{keep_out}]\n" if keep_out else "") + f"waypoints:\n  - {waypoint}\n")
    return path


def test_a_waypoint_on_the_boundary_line_loads_and_one_just_beyond_is_refused(tmp_path):
    for x, y in ((10, 5), (5, 10), (0, 5), (10, 10)):  # the ray cast refused the first two and the last
        assert load_mission(_mission(tmp_path, f"{{id: a, x: {x}, y: {y}, heading_deg: 90}}")).waypoints[0].x == x
    with pytest.raises(ConfigError, match="lies outside the field boundary"):
        load_mission(_mission(tmp_path, "{id: a, x: 10.000001, y: 5, heading_deg: 90}"))


def test_a_plot_on_a_keep_out_s_edge_lies_in_the_keep_out(tmp_path):
    """The keep-out is closed as the field is: the planner refuses a footprint that touches it."""
    keep_out = "[{x: 4, y: 4}, {x: 6, y: 4}, {x: 6, y: 6}, {x: 4, y: 6}]"
    for x, y in ((6, 5), (5, 6), (4, 5), (6, 6)):  # the ray cast let the first, second and last through
        with pytest.raises(ConfigError, match=r"inside keep_out\[0\]"):
            load_mission(_mission(tmp_path, f"{{id: a, x: {x}, y: {y}, heading_deg: 90}}", keep_out))
    assert load_mission(_mission(tmp_path, "{id: a, x: 6.000001, y: 5, heading_deg: 90}", keep_out))
