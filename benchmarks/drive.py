"""Drive figures: the 20 Hz wall-clock loop against the simulated robot in another process
(slcan over a pty), heartbeat-loss reaction, and lockstep speed-up of drive + simulated robot
alone. Prints figures; not a test."""
from __future__ import annotations

import logging
import time

from missionbot.bench import heartbeat_reaction, realtime_loop
from missionbot.config import load_robot
from missionbot.messages import DriveCommand
from missionbot.session import open_session

logging.basicConfig(level=logging.ERROR)


def lockstep(sim_seconds: float = 120.0) -> dict:
    robot = load_robot()
    s = open_session(robot, "sim")
    s.drive.bring_up(0.0)
    s.runtime.add("drive", robot.can.command_rate_hz, s.drive.tick)
    s.drive.set_command(DriveCommand(0.8, 0.1), True)
    start = time.perf_counter()
    s.runtime.run(duration=sim_seconds)
    wall = time.perf_counter() - start
    s.close()
    return {"lockstep_speedup_drive_sim": sim_seconds / wall}


def main() -> None:
    figures = {}
    figures.update(lockstep())
    figures.update(heartbeat_reaction())
    figures.update(realtime_loop())
    for key, value in figures.items():
        print(f"{key:32s} {value:.3f}" if isinstance(value, float) else f"{key:32s} {value}")


if __name__ == "__main__":
    main()
