"""The GPS policy on synthetic fixes: the step test scales with the fix's σ and HDOP (white noise
at HDOP 4 is no step, a 1 m DGPS step is), and dead reckoning that drifts (wheels slipping 5 %)
never locks the GPS out."""
import math
import random

from missionbot.estimation.ekf import PoseEstimator
from missionbot.estimation.odometry import OdometryReading
from missionbot.messages import FixQuality, GpsFix, ImuReading


def _fix(t, x, y, hdop, quality=FixQuality.DGPS):
    return GpsFix(t, "000000", "GP", quality, 12, hdop, 0.0, 0.0, None, x, y, 0.5 * hdop)


def _standing(seconds, hdop, noise, step_at=None, step=(0.0, 0.0), seed=1):
    rng, ekf = random.Random(seed), PoseEstimator()
    for k in range(int(seconds * 20)):
        t = k * 0.05
        ekf.update_motion(OdometryReading(t, 0.0, 0.0, 1e-8, 1e-8), ImuReading(t, 0, 0, 0.3, 0, 0, 0, t))
        if k % 4 == 0:
            dx, dy = step if step_at is not None and t >= step_at else (0.0, 0.0)
            ekf.update_gps(_fix(t, 10.0 + dx + rng.gauss(0, noise), 5.0 + dy + rng.gauss(0, noise), hdop))
    return ekf


def test_white_noise_at_hdop_4_is_no_step():
    ekf = _standing(110.0, hdop=4.0, noise=0.4)
    assert ekf.gps_integrity.consistent and not [e for e in ekf.events if e.kind == "gps_inconsistent"]


def test_a_one_metre_dgps_step_is_one():
    ekf = _standing(20.0, hdop=1.0, noise=0.1, step_at=10.0, step=(0.8, 0.6))
    inconsistent = [e for e in ekf.events if e.kind == "gps_inconsistent"]
    assert inconsistent and 10.0 <= inconsistent[0].t <= 12.0
    assert abs(ekf.pose.x - 10.0) < 0.3  # kept to dead reckoning


def test_dead_reckoning_drifting_never_locks_the_gps_out():
    # the wheels read 5 % more than the ground gives, driving straight east at 1 m/s for 100 s
    rng, ekf = random.Random(2), PoseEstimator()
    for k in range(2000):
        t = k * 0.05
        ekf.update_motion(OdometryReading(t, 1.05, 0.0, 2e-4, 2e-4), ImuReading(t, 0, 0, 0.0, 0, 0, 0, t))
        if k % 4 == 0:
            ekf.update_gps(_fix(t, t + rng.gauss(0, 0.1), rng.gauss(0, 0.1), 1.0))
        ekf.refresh_health(t)
    assert ekf.gps_integrity.consistent
    assert ekf.health.gps_rejected <= 10 and abs(ekf.pose.x - 100.0) < 1.0
    assert math.isclose(ekf.odometry_scale[0], 1.0 / 1.05, abs_tol=0.02)  # the scale is learnt
