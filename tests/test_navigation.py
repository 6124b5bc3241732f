"""Park & Kuipers law values, limits, convergence, precision parking and the GPS-jump case."""
import math

import pytest

from missionbot.behaviors.base import Goal, Status, along_and_across
from missionbot.behaviors.baseline import RotateDriveRotate
from missionbot.behaviors.goto import GracefulGoTo, motion_limits
from missionbot.behaviors.graceful import (
    GracefulGains, MotionLimits, PolarError, control, curvature, limit, polar, speed,
)
from missionbot.messages import DriveCommand, Pose
from missionbot.trials.nav_trial import run_trial

LIMITS = MotionLimits(max_speed=1.5, max_accel=0.8, max_yaw_rate=0.8, max_yaw_accel=1.5)


def test_polar_coordinates():
    # target 2 m north of the robot, robot facing east, target facing west
    e = polar(Pose(0, 0, 0), Pose(0, 2, math.pi))
    assert e.r == pytest.approx(2.0)
    assert e.delta == pytest.approx(-math.pi / 2)  # heading is 90° right of the line of sight
    assert e.theta == pytest.approx(math.pi / 2)  # target heading is 90° left of it
    back = polar(Pose(0, 0, 0), Pose(0, 2, math.pi), reverse=True)
    assert back.delta == pytest.approx(math.pi / 2) and back.theta == pytest.approx(-math.pi / 2)


def test_curvature_at_known_points():
    g = GracefulGains(k1=1.0, k2=3.0)
    assert curvature(PolarError(2.0, 0.0, 0.0), g) == pytest.approx(0.0)  # on the manifold, straight
    # θ = 0, δ = 0.5: κ = −(1/r)[k2·δ + (1 + k1)·sin δ]
    assert curvature(PolarError(2.0, 0.0, 0.5), g) == pytest.approx(-(3 * 0.5 + 2 * math.sin(0.5)) / 2)
    # θ = 1, δ = 0: κ = −(1/r)[k2·(0 − atan(−1))] = −(3·π/4)/r
    assert curvature(PolarError(1.5, 1.0, 0.0), g) == pytest.approx(-(3 * math.pi / 4) / 1.5)
    k1t = 2.0 * -0.4
    expected = -(1 / 0.7) * (4.0 * (0.3 - math.atan(-k1t)) + (1 + 2.0 / (1 + k1t ** 2)) * math.sin(0.3))
    assert curvature(PolarError(0.7, -0.4, 0.3), GracefulGains(k1=2.0, k2=4.0)) == pytest.approx(expected)


def test_speed_law():
    g = GracefulGains(beta=0.4, lam=2.0, v_max=1.2, k3=0.8)
    assert speed(0.0, 10.0, g) == pytest.approx(1.2)
    assert speed(1.0, 10.0, g) == pytest.approx(1.2 / 1.4)
    assert speed(0.0, 0.5, g) == pytest.approx(1.2 * 0.8 * 0.5)  # near the goal the parking speed wins
    command, kappa = control(Pose(0, 0, 0.3), Pose(5, 0, 0), g)
    assert command.omega == pytest.approx(kappa * command.v)


def test_limits_keep_the_curvature():
    previous = DriveCommand(0.5, 0.4)
    requested = DriveCommand(1.4, 1.4)  # κ = 1, too fast a turn
    out = limit(requested, previous, 0.05, LIMITS)
    assert out.omega / out.v == pytest.approx(1.0)
    assert abs(out.omega) <= LIMITS.max_yaw_rate + 1e-9
    assert out.v - previous.v <= LIMITS.max_accel * 0.05 + 1e-9
    assert abs(out.omega - previous.omega) <= LIMITS.max_yaw_accel * 0.05 + 1e-9
    # a curvature jump no speed can follow within both limits: the speed limit holds, ω catches up
    jump = limit(DriveCommand(1.4, 1.4), DriveCommand(0.5, 0.1), 0.05, LIMITS)
    assert jump.omega / jump.v == pytest.approx(1.0) and abs(jump.v - 0.5) <= 0.04 + 1e-9
    stop = limit(DriveCommand(0.0, 0.0), DriveCommand(1.0, 0.0), 0.05, LIMITS)
    assert stop.v == pytest.approx(1.0 - 0.04)  # decelerates at the limit, never reverses curvature
    backwards = limit(DriveCommand(-0.3, 0.3), DriveCommand(-0.3, 0.0), 0.05, LIMITS)
    assert backwards.v < 0 and backwards.omega / backwards.v == pytest.approx(-1.0)


def kinematic(behaviour, start: Pose, t_max=200.0, dt=0.05):
    """A unicycle with a first-order drive lag: fast enough to sweep many cases."""
    x, y, yaw, v, w, t = start.x, start.y, start.yaw, 0.0, 0.0, 0.0
    behaviour.start(0.0, start)
    while t < t_max:
        out = behaviour.tick(t, Pose(x, y, yaw))
        if out.status is not Status.RUNNING:
            return out.status, Pose(x, y, yaw), t
        v += (out.command.v - v) * 0.5
        w += (out.command.omega - w) * 0.5
        x, y, yaw, t = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt, t + dt
    return Status.RUNNING, Pose(x, y, yaw), t


@pytest.mark.parametrize("quadrant", range(8))
@pytest.mark.parametrize("heading", [0.0, math.pi / 2, math.pi, -math.pi / 2])
def test_converges_from_every_quadrant(quadrant, heading):
    bearing = quadrant * math.pi / 4
    target = Pose(6 * math.cos(bearing), 6 * math.sin(bearing), heading)
    goal = Goal(target, 0.05, math.radians(2), 1.0)
    status, final, _ = kinematic(GracefulGoTo(goal, LIMITS), Pose(0, 0, 0))
    assert status is Status.SUCCESS
    assert math.hypot(final.x - target.x, final.y - target.y) <= 0.05
    assert abs(math.atan2(math.sin(final.yaw - target.yaw), math.cos(final.yaw - target.yaw))) <= math.radians(2)


def test_reverse_approach_backs_in():
    target = Pose(-4.0, 0.0, 0.0)  # behind the robot, same heading: back straight in
    goal = Goal(target, 0.05, math.radians(2), 0.5, reverse=True)
    behaviour = GracefulGoTo(goal, LIMITS)
    status, final, t = kinematic(behaviour, Pose(0, 0, 0))
    assert status is Status.SUCCESS and t < 20
    assert math.hypot(final.x + 4.0, final.y) <= 0.05


def test_finish_line_not_distance_decrease():
    # the park ends on the finish line through the goal, whatever the distance did before
    assert along_and_across(Pose(-0.3, 0.02, 0.0), Pose(0, 0, 0)) == pytest.approx((-0.3, 0.02))
    assert along_and_across(Pose(0.01, 0.0, 0.0), Pose(0, 0, 0))[0] > 0


def test_parks_within_tolerance_on_the_simulated_robot(robot):
    lim = motion_limits(robot)
    goal = Goal(Pose(8.0, 6.0, 0.0), 0.05, math.radians(2.0), 1.0)  # the thesis' second scenario
    for make in (lambda g: GracefulGoTo(g, lim), lambda g: RotateDriveRotate(g, lim)):
        result = run_trial(robot, make, Pose(0, 0, 0), goal, "perfect")
        assert result.status == "success"
        assert result.true_error_m <= 0.05 and result.true_error_deg <= 2.0


@pytest.mark.sim
def test_gps_jump_near_the_goal_neither_ends_nor_diverges(robot):
    """The thesis robot stopped early when GPS jumped 1 m from the goal. A 1.5 m jump when
    r = 0.8 m must neither end the approach early nor make it diverge."""
    lim = motion_limits(robot)
    goal = Goal(Pose(8.0, 6.0, 0.0), 0.05, math.radians(2.0), 1.0)
    jump = {"at": None}

    def inject(now, session):
        true, target = session.sim.true_pose, jump.get("target")
        if target is None:
            return
        r = math.hypot(true.x - target.x, true.y - target.y)
        if jump["at"] is None and r <= 0.8:
            jump["at"] = now
            session.sim.gps.offset = [1.5 * math.cos(true.yaw), 1.5 * math.sin(true.yaw)]  # straight ahead
        elif jump["at"] is not None and now - jump["at"] > 3.0:
            session.sim.gps.offset = [0.0, 0.0]

    def make(g):
        jump["target"] = g.pose
        return GracefulGoTo(g, lim)

    result = run_trial(robot, make, Pose(0, 0, 0), goal, "rtk_fixed", warmup_s=30.0, before_tick=inject)
    assert jump["at"] is not None  # the jump happened during the approach
    assert result.status == "success"
    assert result.true_error_m <= 0.05 and result.true_error_deg <= 2.0
    assert result.path_m < 20.0  # no detour, no divergence


def test_parking_settles_only_when_every_estimate_of_the_window_is_inside():
    """An estimate 30 cm off for most of the settle window, then inside for one tick, is no arrival."""
    import math

    from missionbot.behaviors.base import Goal, Status
    from missionbot.behaviors.park import PrecisionPark
    from missionbot.behaviors.goto import motion_limits
    from missionbot.config.robot import load_robot
    from missionbot.messages import Pose

    goal = Goal(Pose(5.0, 0.0, 0.0), 0.05, math.radians(2.0), 1.0)
    park = PrecisionPark(goal, motion_limits(load_robot()))
    park.start(0.0, Pose(5.0, 0.0, 0.0))
    park._enter("settle", 0.0)
    t, status = 0.0, None
    while t < 0.95:
        t += 0.05
        status = park.tick(t, Pose(5.3, 0.0, 0.0)).status
    status = park.tick(1.05, Pose(5.0, 0.0, 0.0)).status
    assert status is not Status.SUCCESS
    # inside for a whole window: it succeeds; a window in which localisation was in doubt starts again
    park = PrecisionPark(goal, motion_limits(load_robot()))
    park.start(0.0, Pose(5.0, 0.0, 0.0))
    park._enter("settle", 0.0)
    statuses = []
    for k in range(1, 40):
        park.trusted = not 5 <= k <= 10
        statuses.append(park.tick(k * 0.05, Pose(5.01, 0.0, 0.0)).status)
    first = statuses.index(Status.SUCCESS) + 1
    assert first * 0.05 >= 0.5 + 1.0 - 1e-9  # a full settle window after trust came back
