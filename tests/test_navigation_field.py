"""Run-time navigation near the edge (fsm/navigation.py): the speed limit drops, an estimate eating
the margin replans (a bounded number of times), and a park's staging is capped to what fits."""
import math
from pathlib import Path
from types import SimpleNamespace

from missionbot.behaviors.base import Goal, Status
from missionbot.config.robot import load_robot
from missionbot.executive.navigation import MAX_REPLANS, SLOW_SPEED_MPS, Navigation
from missionbot.messages import DriveCommand, Pose
from missionbot.config.mission import load_mission
from missionbot.behaviors.controllers import planner_for
from missionbot.planning.plan import target_of

ROOT = Path(__file__).resolve().parent.parent


def navigation(tmp_path):
    path = tmp_path / "edge.yaml"
    path.write_text("name: edge\nboundary: [{x: -3, y: -6}, {x: 12, y: -6}, {x: 12, y: 6}, {x: -3, y: 6}]\n"
                    "waypoints:\n  - {id: e, x: 10.7, y: 0.0, heading_deg: 270, tasks: [lower_chamber, measure, "
                    "raise_chamber]}\n")
    robot, mission = load_robot(), load_mission(path)
    planner = planner_for(mission, robot)
    runner = SimpleNamespace(mission=mission, index=0, waypoint=mission.waypoints[0], robot=robot, position_sigma=None,
                             last_parked_id=lambda: None,
                             limits=SimpleNamespace(max_speed=robot.limits.max_speed_mps),
                             parking_tolerance_m=lambda: mission.waypoints[0].tolerance_m)
    return Navigation(runner, planner), planner, mission


def begun(nav, pose):
    """The leg search run to its end (lockstep: answered at once), then the approach."""
    search = nav.begin(0.0)
    search.start(0.0, pose)
    assert search.tick(0.0, pose).status is Status.SUCCESS
    return nav.approach()


def test_the_speed_limit_drops_near_the_edge_keeping_the_curvature(tmp_path):
    nav, _, _ = navigation(tmp_path)
    fast = DriveCommand(1.2, 0.3)
    assert nav.slow_near_edge(Pose(0.0, 0.0, 0.0), fast) == fast  # far from the edge: untouched
    near = nav.slow_near_edge(Pose(10.7, 0.0, 0.0), fast)  # the front 0.4 m from the edge
    assert near.v < 0.6 and near.v >= SLOW_SPEED_MPS - 1e-9
    assert math.isclose(near.omega / near.v, fast.omega / fast.v)


def test_an_estimate_eating_the_margin_replans_a_bounded_number_of_times(tmp_path):
    nav, _, _ = navigation(tmp_path)
    assert begun(nav, Pose(0.0, 0.0, 0.0)) is not None
    assert not nav.drifting(1.0, Pose(5.0, 0.0, 0.0))
    edge = Pose(11.0, 0.0, 0.0)  # the front 0.1 m from the boundary: half the 0.3 m margin is gone
    assert nav.drifting(2.0, edge)
    assert not nav.drifting(2.5, edge)  # not again at once
    replans = 1 + sum(bool(nav.drifting(5.0 + 3.0 * k, edge)) for k in range(10))
    assert replans == MAX_REPLANS


def test_a_park_staging_is_capped_to_what_fits_and_refused_when_nothing_does(tmp_path):
    nav, planner, mission = navigation(tmp_path)
    target = target_of(mission.waypoints[0])
    goal = Goal(planner.legs.goal_of(target), 0.05, math.radians(2), 1.0)
    # facing west, a forward approach stages east of the plot, toward the edge 1.3 m behind its back
    assert planner.legs.staging_distance(Pose(8.0, 1.0, 0.0), goal, 4.0, {"e"}) is None
    reverse = Goal(goal.pose, 0.05, math.radians(2), 1.0, reverse=True)
    assert planner.legs.staging_distance(Pose(6.0, 1.0, math.pi), reverse, 2.0, {"e"}) == 2.0
    park = begun(nav, Pose(0.0, 0.0, 0.0)) and nav.park()
    assert park is not None and park.staging_planner is not None
