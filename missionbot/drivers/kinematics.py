"""Differential-drive kinematics: (v, ω) ↔ wheel rim speeds ↔ motor rpm."""
from __future__ import annotations

import math

from missionbot.config.robot import Geometry, Limits
from missionbot.messages import DriveCommand, WheelSpeeds

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


def body_to_wheels(cmd: DriveCommand, geometry: Geometry) -> WheelSpeeds:
    half = geometry.wheel_separation_m / 2.0
    return WheelSpeeds(left=cmd.v - cmd.omega * half, right=cmd.v + cmd.omega * half)


def wheels_to_body(wheels: WheelSpeeds, geometry: Geometry) -> DriveCommand:
    return DriveCommand(
        v=(wheels.left + wheels.right) / 2.0,
        omega=(wheels.right - wheels.left) / geometry.wheel_separation_m,
    )


def wheel_speed_to_motor_rpm(speed_mps: float, geometry: Geometry, direction: int) -> float:
    return direction * speed_mps / geometry.wheel_radius_m * geometry.gear_ratio * RPM_PER_RAD_S


def motor_rpm_to_wheel_speed(rpm: float, geometry: Geometry, direction: int) -> float:
    return direction * rpm / RPM_PER_RAD_S / geometry.gear_ratio * geometry.wheel_radius_m


def saturate(cmd: DriveCommand, geometry: Geometry, limits: Limits) -> DriveCommand:
    """Scale (v, ω) together so that neither wheel nor the yaw rate exceeds its limit.

    Scaling both keeps the curvature ω/v, so a path is slowed down, never bent."""
    scale = 1.0
    if abs(cmd.omega) > limits.max_yaw_rate_rps:
        scale = min(scale, limits.max_yaw_rate_rps / abs(cmd.omega))
    wheels = body_to_wheels(cmd, geometry)
    fastest = max(abs(wheels.left), abs(wheels.right))
    if fastest > limits.max_speed_mps:
        scale = min(scale, limits.max_speed_mps / fastest)
    if scale >= 1.0:
        return cmd
    return DriveCommand(cmd.v * scale, cmd.omega * scale)
