"""Park & Kuipers (ICRA 2011) smooth control law to a target pose, as in the thesis (§5.5).

Egocentric polar coordinates: r the distance to the target, θ the target's orientation and δ
the robot's heading, both measured from the line of sight (robot → target). The curvature
κ = −(1/r)[k2(δ − atan(−k1·θ)) + (1 + k1/(1 + (k1·θ)²))·sin δ] steers onto the manifold that
arrives with the target heading; the speed v = v_max / (1 + β|κ|^λ) slows in turns, and near the
goal v ≤ v_max·k3·r (the smaller wins); ω = κ·v."""
from __future__ import annotations

import math
from dataclasses import dataclass

from missionbot.messages import DriveCommand, Pose, wrap_angle as wrap


@dataclass(frozen=True)
class GracefulGains:
    k1: float = 1.0
    k2: float = 3.0
    k3: float = 0.8  # 1/m: parking speed slope near the goal
    beta: float = 0.1  # P&K suggest 0.4; 0.1 keeps speed up in wide turns, the yaw-rate limit caps tight ones
    lam: float = 2.0
    v_max: float = 1.0
    min_r: float = 1e-3  # below this the polar coordinates are undefined


@dataclass(frozen=True)
class PolarError:
    r: float
    theta: float
    delta: float


def polar(pose: Pose, target: Pose, reverse: bool = False) -> PolarError:
    """(r, θ, δ) of the target seen from the robot. In reverse the robot's back leads, so both
    headings turn half a circle."""
    dx, dy = target.x - pose.x, target.y - pose.y
    r = math.hypot(dx, dy)
    line_of_sight = math.atan2(dy, dx) if r > 0 else pose.yaw
    heading = pose.yaw + (math.pi if reverse else 0.0)
    target_heading = target.yaw + (math.pi if reverse else 0.0)
    return PolarError(r, wrap(target_heading - line_of_sight), wrap(heading - line_of_sight))


def curvature(e: PolarError, g: GracefulGains) -> float:
    r = max(e.r, g.min_r)
    k1t = g.k1 * e.theta
    return -(1.0 / r) * (g.k2 * (e.delta - math.atan(-k1t)) + (1.0 + g.k1 / (1.0 + k1t * k1t)) * math.sin(e.delta))


def speed(kappa: float, r: float, g: GracefulGains) -> float:
    cruise = g.v_max / (1.0 + g.beta * abs(kappa) ** g.lam)
    return min(cruise, g.v_max * g.k3 * r)


def control(pose: Pose, target: Pose, g: GracefulGains, reverse: bool = False) -> tuple[DriveCommand, float]:
    """The law's command and its curvature (in the robot's own sense of travel)."""
    e = polar(pose, target, reverse)
    kappa = curvature(e, g)
    v = speed(kappa, e.r, g)
    if reverse:  # the mirrored robot drives forward: ours backs up with the same turn rate
        return DriveCommand(-v, kappa * v), -kappa
    return DriveCommand(v, kappa * v), kappa


@dataclass(frozen=True)
class MotionLimits:
    max_speed: float
    max_accel: float
    max_yaw_rate: float
    max_yaw_accel: float


def limit(cmd: DriveCommand, previous: DriveCommand, dt: float, lim: MotionLimits) -> DriveCommand:
    """Apply speed, acceleration and yaw-rate limits by choosing the speed along the requested
    curvature, so the path is never bent by a limit (only walked more slowly). When the
    curvature jumps so far that no speed satisfies both the acceleration and the yaw-acceleration
    limit, the acceleration limit holds and ω follows the drive's own ramp."""
    dv, dw = lim.max_accel * dt, lim.max_yaw_accel * dt
    if abs(cmd.v) < 1e-6:  # turning on the spot: limit ω alone
        omega = max(-lim.max_yaw_rate, min(lim.max_yaw_rate, cmd.omega))
        omega = max(previous.omega - dw, min(previous.omega + dw, omega))
        v = max(previous.v - dv, min(previous.v + dv, 0.0))
        return DriveCommand(v, omega if v == 0.0 else 0.0)
    kappa = cmd.omega / cmd.v
    sign = 1.0 if cmd.v > 0 else -1.0
    speed_abs = min(abs(cmd.v), lim.max_speed)
    if abs(kappa) > 1e-9:
        speed_abs = min(speed_abs, lim.max_yaw_rate / abs(kappa))
    # speeds reachable this tick from the previous command (in the direction of travel)
    low, high = sign * previous.v - dv, sign * previous.v + dv
    if abs(kappa) > 1e-9:  # and those that keep ω within its acceleration limit
        w_low, w_high = sorted(((previous.omega - dw) / (kappa * sign), (previous.omega + dw) / (kappa * sign)))
        if max(low, w_low) <= min(high, w_high):
            low, high = max(low, w_low), min(high, w_high)
    v = max(low, min(high, speed_abs))
    v = max(v, 0.0) if speed_abs > 0 else v
    return DriveCommand(sign * v, kappa * sign * v)
