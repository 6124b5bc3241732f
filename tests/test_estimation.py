"""The EKF: gating, lasting shifts, offset learning on a simulated run, the real Husky run."""
import math

import pytest

from missionbot.estimation.ekf import EstimatorConfig, PoseEstimator
from missionbot.estimation.state import IBX
from missionbot.estimation.odometry import STATIONARY_VARIANCE, OdometryReading, odometry
from missionbot.messages import FixQuality, GpsFix, ImuReading, Pose
from missionbot.config.scenario import GpsSpec, ImuSpec, Scenario
from missionbot.trials.drive_pattern import run_pattern
from missionbot.sim.imu import compass_offset

from husky_data import HUSKY, REFERENCE_XY, events


def fix(t, x, y, quality=FixQuality.RTK_FIXED, sigma=0.02):
    return GpsFix(t, "000000", "GP", quality, 12, 0.8, 0.0, 0.0, None, x, y, sigma)


def imu(t, yaw):
    return ImuReading(t, 0.0, 0.0, yaw, 0.0, 0.0, 0.0, t)


def standing_filter():
    ekf = PoseEstimator()
    ekf.update_imu(imu(0.0, 0.3))
    ekf.update_gps(fix(0.0, 10.0, 5.0))
    for k in range(1, 50):
        t = k * 0.2
        ekf.update_odometry(OdometryReading(t, 0.0, 0.0, STATIONARY_VARIANCE, STATIONARY_VARIANCE))
        ekf.update_imu(imu(t, 0.3))
        ekf.update_gps(fix(t, 10.0, 5.0))
    return ekf


def test_initialised_from_first_fix_and_compass():
    ekf = PoseEstimator()
    assert not ekf.initialised
    ekf.update_imu(imu(0.0, 0.3))
    ekf.update_gps(fix(0.0, 10.0, 5.0))
    assert ekf.initialised and ekf.pose == Pose(10.0, 5.0, pytest.approx(0.3))


def test_a_five_metre_jump_is_rejected():
    ekf = standing_filter()
    accepted_before = ekf.health.gps_accepted
    for k in range(10):  # two seconds of jumped fixes
        assert not ekf.update_gps(fix(10.0 + k * 0.2, 15.0, 5.0))
    assert ekf.health.gps_rejected == 10 and ekf.health.gps_accepted == accepted_before
    assert ekf.pose.x == pytest.approx(10.0, abs=0.02)
    assert ekf.update_gps(fix(12.2, 10.0, 5.0))  # and the true fixes come back in


def test_a_five_metre_jump_is_rejected_with_standalone_too():
    ekf = PoseEstimator()
    ekf.update_imu(imu(0.0, 0.3))
    for k in range(100):
        ekf.update_gps(fix(k * 0.2, 10.0 + 0.3 * math.sin(k), 5.0, FixQuality.STANDALONE, 1.9))
    assert not ekf.update_gps(fix(20.0, 15.0, 5.0, FixQuality.STANDALONE, 1.9))


def test_a_lasting_shift_after_a_quality_change_is_accepted_in_bounded_time():
    ekf = standing_filter()
    t, accepted_at = 10.0, None
    while t < 20.0:  # DGPS now, 1.2 m off from the RTK position
        if ekf.update_gps(fix(t, 11.2, 5.0, FixQuality.DGPS, 0.5)) or ekf.health.shifts_accepted:
            accepted_at = accepted_at or t
        t += 0.2
    assert accepted_at is not None and accepted_at - 10.0 <= 2.5
    # the new solution's offset is its own correlated error (a Gauss-Markov state restarted at the
    # quality change), not a move the wheels did not see: the estimate keeps to where RTK had it,
    # it is never inconsistent, and the offset is in the GPS error state
    assert ekf.health.consistent and ekf.pose.x == pytest.approx(10.0, abs=0.3)
    assert ekf.kf.x[IBX, 0] == pytest.approx(1.2, abs=0.3)


def test_a_lasting_shift_beyond_the_new_solutions_error_is_accepted_in_bounded_time():
    ekf = standing_filter()
    t, accepted_at = 10.0, None
    while t < 20.0:  # DGPS now, 4 m off from the RTK position: no DGPS error is that large
        if ekf.update_gps(fix(t, 14.0, 5.0, FixQuality.DGPS, 0.5)) or ekf.health.shifts_accepted:
            accepted_at = accepted_at or t
        t += 0.2
    assert accepted_at is not None and accepted_at - 10.0 <= 2.5
    assert ekf.pose.x == pytest.approx(14.0, abs=1.0) and ekf.health.consistent


def test_process_noise_grows_with_motion_only():
    ekf = standing_filter()
    before = ekf.kf.P[0, 0]
    from missionbot.config.robot import load_robot
    from missionbot.messages import Side, WheelFeedback

    geometry = load_robot().geometry
    for k in range(50):  # standing still (both wheels at 0 rpm), no GPS for ten seconds
        t = 10.0 + k * 0.2
        still = [WheelFeedback(side, t, 0.0, 0.0, 0x27) for side in Side]
        ekf.update_odometry(odometry(*still, geometry, t=t))
    assert ekf.kf.P[0, 0] == pytest.approx(before, rel=0.05)
    for k in range(50):  # driving, no GPS
        ekf.update_odometry(OdometryReading(20.0 + k * 0.2, 1.0, 0.0, 1e-4, 1e-4))
    assert ekf.kf.P[0, 0] + ekf.kf.P[1, 1] > 5 * before


@pytest.mark.sim
def test_compass_offset_is_learned_on_a_simulated_run(robot):
    scenario = Scenario(gps=GpsSpec(model="rtk_fixed"), imu=ImuSpec(compass_offset_deg=7.0))
    run = run_pattern(robot, scenario, 120.0, seed=2, keep_session=True)
    try:
        assert run.heading_rmse_deg <= 1.5
        ekf = run.session.localiser.ekf
        worst = max(abs(ekf.compass_offset(math.radians(d)) - compass_offset(math.radians(d), math.radians(7.0)))
                    for d in range(0, 360, 10))
        assert math.degrees(worst) < 2.0
        assert run.position_rmse < 0.05
    finally:
        run.session.close()


@pytest.mark.sim
def test_without_learning_the_offset_shows_in_the_heading(robot):
    scenario = Scenario(gps=GpsSpec(model="rtk_fixed"), imu=ImuSpec(compass_offset_deg=7.0))
    fixed = run_pattern(robot, scenario, 90.0, seed=3, learn_compass_offset=False)
    learned = run_pattern(robot, scenario, 90.0, seed=3)
    assert fixed.heading_rmse_deg > 2.0 * learned.heading_rmse_deg
    assert learned.heading_rmse_deg <= 1.5


@pytest.mark.skipif(not HUSKY.is_dir(), reason="../shared/data/husky is absent (a fresh clone has no shared data)")
def test_husky_run_ends_where_robot_localization_does():
    ekf = PoseEstimator(EstimatorConfig(learn_compass_offset=False))
    for t, reading in events():
        if isinstance(reading, ImuReading):
            if not ekf.initialised:
                ekf.initialise_at(Pose(0.0, 0.0, reading.yaw), t, 0.01, 0.01)
            ekf.update_imu(reading)
        elif ekf.initialised:
            ekf.update_odometry(reading)
    final = ekf.pose
    assert math.hypot(final.x - REFERENCE_XY[0], final.y - REFERENCE_XY[1]) <= 1.05
    assert ekf.health.compass_rejected == 0


def test_a_heading_gone_wrong_is_in_doubt_then_restarted_from_a_compass_that_agrees_with_the_track():
    from missionbot.messages import GpsVelocity

    ekf = standing_filter()  # heading 0.3 rad, standing
    truth = 1.3  # the robot really heads 1.3 rad: the filter's heading is a radian off
    t = 10.0
    healthy_while_rejected = []
    while t < 16.0:
        t += 0.05
        ekf.update_odometry(OdometryReading(t, 1.0, 0.0, 1e-4, 1e-4))
        ekf.update_imu(imu(t, truth))
        if round(t * 20) % 4 == 0:  # 5 Hz: the track's course, and fixes that follow it
            ekf.update_course(GpsVelocity(t, 1.0, truth))
        ekf.refresh_health(t)
        if ekf.health.compass_rejected and not any(e.kind == "heading_reinit" for e in ekf.events):
            healthy_while_rejected.append(ekf.health.healthy and t - 10.0 > 2.5)
    reinit = [e for e in ekf.events if e.kind == "heading_reinit"]
    assert len(reinit) == 1 and "agrees with the GPS course" in reinit[0].text
    assert 12.0 <= reinit[0].t <= 13.0  # after the bounded time of rejections
    assert not any(healthy_while_rejected)  # never healthy while every compass reading was rejected
    assert abs(math.remainder(ekf.pose.yaw - truth, 2 * math.pi)) < math.radians(3.0)
    assert ekf.health.heading_ok


def test_a_gps_step_without_a_quality_change_is_never_accepted_by_itself():
    ekf = standing_filter()
    t = 10.0
    while t < 80.0:  # a minute of RTK fixes 1.5 m off, the wheels saying the robot stands
        t += 0.2
        ekf.update_odometry(OdometryReading(t, 0.0, 0.0, STATIONARY_VARIANCE, STATIONARY_VARIANCE))
        ekf.update_gps(fix(t, 11.5, 5.0))
        ekf.refresh_health(t)
    assert ekf.pose.x == pytest.approx(10.0, abs=0.02) and ekf.health.shifts_accepted == 0
    assert not ekf.health.consistent
    assert ekf.accept_gps_solution(t)  # the operator's decision moves it
    assert ekf.pose.x == pytest.approx(11.5, abs=0.05) and ekf.health.shifts_accepted == 1
    ekf.update_gps(fix(t + 0.2, 11.5, 5.0))
    assert ekf.refresh_health(t + 0.2).consistent
    assert [e.kind for e in ekf.events] == ["gps_inconsistent", "shift_accepted"]
