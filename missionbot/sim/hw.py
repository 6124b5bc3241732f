"""The simulated robot as hardware: run in real time, its bus reachable like a USB-CAN adapter."""
from __future__ import annotations

import logging
import threading

from ..clock import WallClock
from ..config import RobotConfig
from ..runtime import Runtime
from .robot import PHYSICS_RATE_HZ, SimRobot
from .slcan_pty import SlcanPtyBridge

logger = logging.getLogger(__name__)


class SimHardware:
    """A SimRobot stepped on the wall clock (in a thread of its own when ``background``)."""

    def __init__(self, robot: RobotConfig, seed: int = 0, pty: bool = False):
        self.clock = WallClock()
        self.robot = SimRobot(robot, self.clock.now, seed=seed)
        self.runtime = Runtime(self.clock)
        self.runtime.add("sim", PHYSICS_RATE_HZ, self._tick)
        self.bridge = SlcanPtyBridge(self.robot.hub).start() if pty else None
        self._thread: threading.Thread | None = None

    def _tick(self, now: float) -> None:
        with self.robot.hub.lock:
            self.robot.tick(now)

    @property
    def can_spec(self) -> str | None:
        return f"slcan:{self.bridge.path}@500000" if self.bridge else None

    def run_forever(self) -> None:
        self.runtime.run()

    def start(self) -> "SimHardware":
        self._thread = threading.Thread(target=self.run_forever, name="sim-hw", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self.runtime.stop()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self.bridge is not None:
            self.bridge.stop()
