"""The interim main job, until the mission executive lands: a scripted drive on the robot
(forward, turn in place, stop), judged by the controllers' own wheel feedback."""
from __future__ import annotations

import enum
import logging
import math
import time
from dataclasses import dataclass

from .config import RobotConfig
from .drivers.canopen_drive import CanopenDrive
from .messages import DriveCommand, Pose, Side
from .mission import Mission, compass_deg_to_yaw
from .scenario import Scenario
from .session import open_session

logger = logging.getLogger(__name__)

COMMAND_SETTLE_S = 1.0


class Status(enum.Enum):
    RUNNING = "running"
    SUCCESS = "success"
    FAILURE = "failure"


@dataclass
class Step:
    kind: str  # forward | turn | hold
    amount: float  # m, rad, s


class ScriptedDrive:
    """A behaviour (start / tick → status / stop) that never blocks."""

    def __init__(self, drive: CanopenDrive, steps: list[Step], speed: float, yaw_rate: float):
        self.drive = drive
        self.steps = list(steps)
        self.speed = speed
        self.yaw_rate = yaw_rate
        self.distance = 0.0
        self.turned = 0.0
        self._step_start = 0.0
        self._last: float | None = None
        self._index = 0

    def start(self, now: float) -> None:
        self._last = now
        self._step_start = now

    def _odometry(self, now: float) -> None:
        left = self.drive.nodes[Side.LEFT].feedback
        right = self.drive.nodes[Side.RIGHT].feedback
        dt = now - (self._last if self._last is not None else now)
        self._last = now
        if left is None or right is None:
            return
        self.distance += (left.wheel_speed + right.wheel_speed) / 2.0 * dt
        self.turned += (right.wheel_speed - left.wheel_speed) / self.drive.robot.geometry.wheel_separation_m * dt

    def tick(self, now: float) -> Status:
        self._odometry(now)
        if self._index >= len(self.steps):
            self.drive.set_command(DriveCommand.stop(), True)
            return Status.SUCCESS
        step = self.steps[self._index]
        done = False
        if step.kind == "forward":
            remaining = step.amount - self.distance
            done = remaining <= 0.02
            v = min(self.speed, max(0.1, 1.2 * remaining))
            command = DriveCommand(v if not done else 0.0, 0.0)
        elif step.kind == "turn":
            remaining = step.amount - self.turned
            done = abs(remaining) <= math.radians(1.0)
            rate = math.copysign(min(self.yaw_rate, max(0.1, 1.5 * abs(remaining))), remaining)
            command = DriveCommand(0.0, rate if not done else 0.0)
        else:
            command = DriveCommand.stop()
            done = now - self._step_start >= step.amount
        self.drive.set_command(command, True)
        if done:
            self._index += 1
            self._step_start = now
            self.distance = self.turned = 0.0
        return Status.RUNNING

    def stop(self) -> None:
        self.drive.set_command(DriveCommand.stop(), False)


def wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def steps_for(mission: Mission, start: Pose) -> list[Step]:
    """Forward the first leg's length, turn toward the second waypoint (or to the first's
    heading), stop."""
    first = mission.waypoints[0]
    if len(mission.waypoints) > 1:
        second = mission.waypoints[1]
        target_yaw = math.atan2(second.y - first.y, second.x - first.x)
    else:
        target_yaw = first.yaw
    return [Step("forward", math.hypot(first.x - start.x, first.y - start.y)),
            Step("turn", wrap(target_yaw - start.yaw)),
            Step("hold", COMMAND_SETTLE_S)]


def estimator_summary(session) -> dict:
    """Estimate against truth (where the truth is known: a simulated run) and the gate counts."""
    from .estimation.localiser import rmse

    localiser = session.localiser
    health = localiser.ekf.health
    out = {"position_rmse_m": None, "heading_rmse_deg": None, "gps_raw_rmse_m": None,
           "gps_accepted": health.gps_accepted, "gps_rejected": health.gps_rejected}
    truth = getattr(session.sim, "truth_log", None)
    if truth:
        by_time = {round(t, 4): pose for t, pose in truth}
        pos, head = [], []
        for t, x, y, yaw in localiser.log.estimates:
            pose = by_time.get(round(t, 4))
            if pose is not None:
                pos.append(math.hypot(x - pose.x, y - pose.y))
                head.append(math.degrees(wrap(yaw - pose.yaw)))
        out["position_rmse_m"] = _round(rmse(pos), 4)
        out["heading_rmse_deg"] = _round(rmse(head), 3)
    if session.sim is not None and session.sim.gps is not None:
        out["gps_raw_rmse_m"] = _round(rmse([math.hypot(ex, ey) for _, ex, ey in session.sim.gps.raw_errors]), 4)
    return out


def _round(value, digits):
    return None if value is None else round(value, digits)


def run_scripted(mission: Mission, robot: RobotConfig, *, can_spec: str | None, seed: int, realtime: bool,
                 scenario: Scenario | None, can_log: str | None, max_sim_s: float, gps_device: str | None = None,
                 imu_device: str | None = None) -> dict:
    scenario = scenario or Scenario()
    start = Pose(scenario.start.x, scenario.start.y, compass_deg_to_yaw(scenario.start.heading_deg))
    session = open_session(robot, can_spec, realtime=realtime, seed=seed, can_log=can_log, start=start,
                           slip=scenario.wheels.slip, scenario=scenario, sensors=True, frame=mission.frame,
                           gps_device=gps_device, imu_device=imu_device)
    wall_start = time.monotonic()
    drive = session.drive
    injector = None
    if session.sim is not None and scenario.faults:
        from .sim.faults import FaultInjector

        injector = FaultInjector(session.sim, scenario.faults)
        session.runtime.add("faults", 100.0, injector.tick)
    outcome = "failed"
    behaviour = ScriptedDrive(drive, steps_for(mission, start), mission.waypoints[0].speed_mps,
                              robot.limits.max_yaw_rate_rps * 0.6)
    result = {"status": Status.RUNNING}

    def control(now: float) -> None:
        if injector is not None and injector.master_silent:
            return  # the PC has "hung": no heartbeat, no commands
        if drive.new_faults:
            drive.new_faults.clear()
        if not drive.healthy and all(n.power.state == "Fault" for n in drive.nodes.values() if n.watching):
            drive.acknowledge()  # interim policy: no operator yet, so acknowledge once the cause is gone
        result["status"] = behaviour.tick(now)
        drive.tick(now)

    try:
        drive.bring_up(session.clock.now())
        behaviour.start(session.clock.now())
        session.runtime.add("localiser", robot.can.command_rate_hz, session.localiser.tick)
        session.runtime.add("control", robot.can.command_rate_hz, control)
        session.runtime.run(until=lambda now: result["status"] is not Status.RUNNING, duration=max_sim_s)
        outcome = "completed" if result["status"] is Status.SUCCESS else "aborted"
    except Exception as exc:  # bring-up failure and the like: reported, nothing driven
        logger.error("run failed: %s", exc)
        result["error"] = str(exc)
        outcome = "failed"
    finally:
        behaviour.stop()
        session.close()
    sim_time = session.clock.now()
    true_pose = session.sim.true_pose if session.sim is not None else None
    return {
        "mission": mission.name, "seed": seed, "outcome": outcome,
        "sim_time_s": round(sim_time, 3), "wall_time_s": round(time.monotonic() - wall_start, 3),
        "estimator": estimator_summary(session),
        "waypoints": [{"id": wp.id, "arrived": None, "measured": None, "time_s": None,
                       "park_error_est_m": None, "park_error_est_deg": None,
                       "park_error_true_m": None, "park_error_true_deg": None} for wp in mission.waypoints],
        "faults": [f.as_json() for f in drive.faults],
        "can": session.link.counters.as_json(),
        "scripted_drive": {
            "true_pose": None if true_pose is None else {"x": round(true_pose.x, 3), "y": round(true_pose.y, 3),
                                                          "heading_deg": round((90 - math.degrees(true_pose.yaw)) % 360, 2)},
            "error": result.get("error"),
        },
    }
