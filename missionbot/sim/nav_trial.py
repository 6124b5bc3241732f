"""One navigation trial on the simulated robot: a behaviour drives from a start to a goal pose
with perfect, RTK-grade or standalone localisation; the figures a benchmark or test needs."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from ..behaviors.base import Goal, Status, wrap
from ..config import RobotConfig
from ..messages import DriveCommand, Pose
from ..mission import yaw_to_compass_deg
from ..scenario import GpsSpec, ImuSpec, Scenario, StartSpec
from ..session import open_session

PIVOT_SPEED = 0.05  # m/s: turning while slower than this counts as turning on the spot


@dataclass
class TrialResult:
    status: str
    time_s: float
    est_error_m: float
    est_error_deg: float
    true_error_m: float
    true_error_deg: float
    path_m: float
    max_curvature: float
    pivot_rad: float
    initial_pivot_rad: float
    wall_s: float
    truth: list = field(default_factory=list, repr=False)  # (x, y) path


def run_trial(robot: RobotConfig, make_behaviour, start: Pose, goal: Goal, localisation: str = "perfect",
              seed: int = 1, timeout_s: float = 240.0, before_tick=None) -> TrialResult:
    """``localisation``: perfect (the behaviour sees the truth), rtk_fixed, rtk_float, dgps, standalone.
    ``before_tick(now, session)`` may inject faults (a GPS jump, …)."""
    scenario = Scenario(start=StartSpec(start.x, start.y, yaw_to_compass_deg(start.yaw)),
                        gps=GpsSpec(model="perfect" if localisation == "perfect" else localisation, rate_hz=5.0),
                        imu=ImuSpec(compass_offset_deg=0.0 if localisation == "perfect" else 5.0))
    sensors = localisation != "perfect"
    s = open_session(robot, "sim", scenario=scenario, sensors=sensors, seed=seed)
    sim, drive = s.sim, s.drive
    drive.bring_up(0.0)
    behaviour = make_behaviour(goal)
    state = {"status": Status.RUNNING, "started": False, "t": 0.0, "pivot": 0.0, "initial": 0.0,
             "moved": False, "curv": 0.0, "path": 0.0, "last": None}
    truth = []

    def estimate() -> Pose | None:
        if not sensors:
            return sim.true_pose
        return s.localiser.ekf.pose if s.localiser.ekf.initialised else None

    def control(now: float) -> None:
        if before_tick is not None:
            before_tick(now, s)
        pose = estimate()
        command = DriveCommand.stop()
        if pose is not None and (not sensors or now > 3.0):  # let the filter settle before moving
            if not state["started"]:
                behaviour.start(now, pose)
                state["started"], state["t0"] = True, now
            out = behaviour.tick(now, pose)
            command = out.command
            state["status"] = out.status
        drive.set_command(command, True)
        drive.tick(now)
        true = sim.true_pose
        v, w = sim.world.v, sim.world.omega
        dt = 1.0 / robot.can.command_rate_hz
        if state["started"]:
            state["path"] += abs(v) * dt
            if abs(v) < PIVOT_SPEED:
                state["pivot"] += abs(w) * dt
                if not state["moved"]:
                    state["initial"] += abs(w) * dt
            else:
                state["moved"] = True
                state["curv"] = max(state["curv"], abs(w / v)) if abs(v) > 0.2 else state["curv"]
        truth.append((true.x, true.y))

    if sensors:
        s.runtime.add("localiser", robot.can.command_rate_hz, s.localiser.tick)
    s.runtime.add("control", robot.can.command_rate_hz, control)
    wall = time.perf_counter()
    s.runtime.run(until=lambda now: state["status"] is not Status.RUNNING, duration=timeout_s)
    wall = time.perf_counter() - wall
    pose, true = estimate() or sim.true_pose, sim.true_pose
    g = goal.pose
    result = TrialResult(
        state["status"].value if state["status"] is not Status.RUNNING else "timeout",
        s.clock.now() - state.get("t0", 0.0),
        math.hypot(pose.x - g.x, pose.y - g.y), abs(math.degrees(wrap(pose.yaw - g.yaw))),
        math.hypot(true.x - g.x, true.y - g.y), abs(math.degrees(wrap(true.yaw - g.yaw))),
        state["path"], state["curv"], state["pivot"], state["initial"], wall, truth)
    s.close()
    return result
