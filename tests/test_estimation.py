"""The EKF: gating, lasting shifts, offset learning on a simulated run, the real Husky run."""
import math

import pytest

from missionbot.estimation.ekf import EstimatorConfig, PoseEstimator
from missionbot.estimation.odometry import STATIONARY_VARIANCE, OdometryReading, odometry
from missionbot.messages import FixQuality, GpsFix, ImuReading, Pose
from missionbot.scenario import GpsSpec, ImuSpec, Scenario
from missionbot.sim.drive_pattern import run_pattern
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
    assert ekf.pose.x == pytest.approx(11.2, abs=0.3)


def test_process_noise_grows_with_motion_only():
    ekf = standing_filter()
    before = ekf.kf.P[0, 0]
    from missionbot.config import load_robot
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
