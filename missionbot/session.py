"""Wiring one run: the clock, the CAN link (simulated robot or adapter), the drive, the CAN log."""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import can

from .clock import SimClock, WallClock
from .config import RobotConfig
from .drivers.can_link import CanLink
from .drivers.can_spec import CanSpec, open_bus, parse_can_spec
from .drivers.canopen_drive import CanopenDrive
from .messages import Pose
from .runtime import Runtime

logger = logging.getLogger(__name__)


@dataclass
class Session:
    robot: RobotConfig
    spec: CanSpec
    clock: object
    runtime: Runtime
    link: CanLink
    drive: CanopenDrive
    sim: object | None = None  # missionbot.sim.robot.SimRobot when simulating
    closers: list = field(default_factory=list)

    def close(self) -> None:
        try:
            self.drive.shutdown()
        finally:
            for closer in reversed(self.closers):
                closer()
            self.link.shutdown()


def open_session(robot: RobotConfig, can_spec: str | None = None, *, realtime: bool = False, seed: int = 0,
                 can_log: str | Path | None = None, start: Pose | None = None, slip: float = 0.0,
                 keep_stats: bool = False) -> Session:
    spec = parse_can_spec(can_spec or robot.can.spec)
    sim = None
    if spec.is_sim:
        from .sim.robot import PHYSICS_RATE_HZ, SimRobot

        clock = WallClock() if realtime else SimClock()
        sim = SimRobot(robot, clock.now, seed=seed, start=start, slip=slip)
        sim.power_on(clock.now())
        link = CanLink(sim.adapter, name="sim", stamp=clock.now)
    else:
        clock = WallClock()
        link = CanLink(lambda: open_bus(spec), name=str(spec), stamp=time.time)
    runtime = Runtime(clock, keep_stats=keep_stats)
    if sim is not None:
        runtime.add("sim", PHYSICS_RATE_HZ, sim.tick)  # first, so the drive sees this tick's frames
    drive = CanopenDrive(link, robot)
    session = Session(robot, spec, clock, runtime, link, drive, sim)
    if can_log:
        writer = can.Logger(str(can_log))
        link.taps.append(writer.on_message_received)
        session.closers.append(writer.stop)
    return session
