"""The localisation component: polls the GPS and IMU drivers, takes wheel odometry from the drive,
and runs the EKF once per tick (the IMU's gyro averaged over the tick, its latest attitude)."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from ..config import RobotConfig
from ..messages import GpsFix, GpsVelocity, ImuReading, Side
from .ekf import EstimatorConfig, PoseEstimator
from .odometry import odometry

logger = logging.getLogger(__name__)

MAX_IMU_AGE_S = 0.5


@dataclass
class LocaliserLog:
    fixes: list = field(default_factory=list)  # accepted or not: (t, x, y, sigma, accepted)
    estimates: list = field(default_factory=list)  # (t, x, y, yaw)


class Localiser:
    def __init__(self, robot: RobotConfig, gps, imu, drive, keep_log: bool = True,
                 learn_compass_offset: bool = True):
        self.robot = robot
        self.gps = gps
        self.imu = imu
        self.drive = drive
        lever = tuple(robot.gps.lever_arm_m)
        self.ekf = PoseEstimator(EstimatorConfig(lever_arm=lever, learn_compass_offset=learn_compass_offset))
        self.log = LocaliserLog() if keep_log else None
        self.last_imu: ImuReading | None = None
        self.now = 0.0

    def tick(self, now: float) -> None:
        readings = self.imu.poll(now) if self.imu is not None else []
        imu = None
        if readings:
            rate = sum(r.yaw_rate for r in readings) / len(readings)
            last = readings[-1]
            imu = self.last_imu = ImuReading(now, last.roll, last.pitch, last.yaw, last.roll_rate, last.pitch_rate,
                                             rate, last.device_time)
        left = self.drive.nodes[Side.LEFT].feedback
        right = self.drive.nodes[Side.RIGHT].feedback
        odo = odometry(left, right, self.robot.geometry, t=now) if left is not None and right is not None else None
        if odo is not None or imu is not None:
            self.ekf.update_motion(odo, imu)
        for item in self.gps.poll(now) if self.gps is not None else []:
            if isinstance(item, GpsFix):
                accepted = self.ekf.update_gps(item)
                if self.log is not None:
                    self.log.fixes.append((now, item.x, item.y, item.sigma, accepted))
            elif isinstance(item, GpsVelocity):
                self.ekf.update_course(item)
        self.ekf.predict(now)
        self.ekf.refresh_health(now)
        self.now = now
        if self.log is not None and self.ekf.initialised:
            pose = self.ekf.pose
            self.log.estimates.append((now, pose.x, pose.y, pose.yaw))

    @property
    def imu_age(self) -> float:
        return float("inf") if self.last_imu is None else self.now - self.last_imu.t

    @property
    def healthy(self) -> bool:
        """Good enough to drive on: the filter's own health, and the IMU streaming."""
        return self.ekf.health.healthy and (self.imu is None or self.imu_age <= MAX_IMU_AGE_S)


def rmse(errors: list[float]) -> float | None:
    return math.sqrt(sum(e * e for e in errors) / len(errors)) if errors else None
