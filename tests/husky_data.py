"""Reading the Husky run in ../shared/data/husky (robot_localization's test1 bag as CSV)."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from missionbot.estimation.odometry import OdometryReading
from missionbot.messages import ImuReading

HUSKY = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "husky"
REFERENCE_XY = (-40.05, -77.00)  # robot_localization's expected fused final position (odom frame)


def _quat(r, p, y):
    cr, sr, cp, sp, cy, sy = (math.cos(r / 2), math.sin(r / 2), math.cos(p / 2), math.sin(p / 2),
                              math.cos(y / 2), math.sin(y / 2))
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def _qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _rotation(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


MOUNT = _quat(math.pi / 2, 0.0, -math.pi / 2)  # base → imu_link
MOUNT_INV = MOUNT * np.array([1, -1, -1, -1])
MOUNT_R = _rotation(MOUNT)


def events():
    """Time-ordered (t, reading) from t = 0: OdometryReading at 10 Hz, ImuReading (base frame) at 30 Hz."""
    rows = []
    with open(HUSKY / "odom.csv") as f:
        for r in csv.DictReader(f):
            rows.append((float(r["stamp"]), "odom", r))
    with open(HUSKY / "imu.csv") as f:
        for r in csv.DictReader(f):
            rows.append((float(r["stamp"]), "imu", r))
    rows.sort(key=lambda e: e[0])
    t0 = rows[0][0]
    for stamp, kind, r in rows:
        t = stamp - t0
        if kind == "odom":
            yield t, OdometryReading(t, float(r["vx"]), float(r["wz"]), float(r["cov_vx"]), float(r["cov_wz"]))
        else:
            q = _qmul(np.array([float(r["qw"]), float(r["qx"]), float(r["qy"]), float(r["qz"])]), MOUNT_INV)
            w, x, y, z = q
            yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            rates = MOUNT_R @ np.array([float(r["gx"]), float(r["gy"]), float(r["gz"])])
            yield t, ImuReading(t, 0.0, 0.0, yaw, float(rates[0]), float(rates[1]), float(rates[2]), t)
