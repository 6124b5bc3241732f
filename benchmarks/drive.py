"""Drive figures: the 20 Hz wall-clock loop against the simulated robot in another process
(slcan over a pty, with and without Lawicel acknowledgements), heartbeat-loss reaction, ticks
from a one-node disable until both nodes are at zero, real frames lost under 200 frames/s of
CAN garbage, and lockstep speed-up of drive + simulated robot alone and of the demo mission.
Prints figures; not a test."""
from __future__ import annotations

import logging
import tempfile
import time
from pathlib import Path

from missionbot.trials.bench import heartbeat_reaction, realtime_loop, sim_speedup
from missionbot.config.robot import load_robot
from missionbot.messages import DriveCommand, Side
from missionbot.wiring.session import open_session

logging.basicConfig(level=logging.ERROR)
ROOT = Path(__file__).resolve().parent.parent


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


def disable_reaction(trials: int = 20) -> dict:
    """One controller drops to Switch On Disabled (no EMCY) at a varying phase against the ticks:
    the ticks until both nodes' command frames carry zero, and the worst true yaw change after."""
    import math

    robot = load_robot()
    worst_ticks, worst_yaw = 0, 0.0
    for trial in range(trials):
        s = open_session(robot, "sim", seed=trial)
        s.drive.bring_up(0.0)
        s.runtime.add("drive", robot.can.command_rate_hz, s.drive.tick)
        s.drive.set_command(DriveCommand(1.0, 0.0), True)
        s.runtime.run(duration=3.0 + trial * 0.0137)
        s.sim.controller(Side.LEFT).force_disabled(True)
        yaw0, ticks, seen = s.sim.true_pose.yaw, None, 0
        for _ in range(40):
            s.runtime.run(duration=1.0 / robot.can.command_rate_hz)
            if s.drive.nodes[Side.LEFT].power.state != "OperationEnabled" or seen:
                seen += 1
                if all(frame[1] == 0 for frame in s.drive.last_sent.values()):
                    ticks = seen - 1  # 0: zero went out to both in the very tick the state was seen
                    break
        s.runtime.run(duration=2.0)
        worst_yaw = max(worst_yaw, abs(math.degrees(s.sim.true_pose.yaw - yaw0)))
        worst_ticks = max(worst_ticks, ticks if ticks is not None else 99)
        s.close()
    return {"disable_ticks_to_zero_worst": worst_ticks, "disable_true_yaw_deg_worst": worst_yaw}


def garbage_frames_lost() -> dict:
    """The demo under 200 random frames a second: real frames the drive did not receive."""
    from missionbot.config.mission import load_mission
    from missionbot.wiring.run import RunOptions, run_mission
    from missionbot.config.scenario import load_scenario

    counts = []

    def observer(snapshot, truth):
        if snapshot.outcome is None:  # the ticks, not the run's last snapshot after the stand-down
            counts.append((truth.frames_sent, snapshot.can.frames_rx,
                           truth.bus_garbage_frames))

    with tempfile.TemporaryDirectory() as tmp:
        summary = run_mission(load_mission(ROOT / "missions/demo.yaml"), load_robot(),
                              RunOptions(db=f"{tmp}/j.db", record=False, observer=observer,
                                         scenario=load_scenario(ROOT / "scenarios/can-garbage.yaml")))
    (sent0, received0, _), (sent, received, garbage) = counts[0], counts[-1]
    return {"garbage_frames": garbage, "garbage_real_frames_lost": (sent - sent0) + garbage - (received - received0),
            "garbage_outcome": summary["outcome"]}


def main() -> None:
    import sys

    figures = {}
    if "--supervision" in sys.argv[1:]:  # only the figures of the drive on real adapters (drive_supervision.py)
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from drive_supervision import figures as supervision

        figures.update(supervision())
        for key, value in figures.items():
            print(f"{key:40s} {value:.3f}" if isinstance(value, float) else f"{key:40s} {value}")
        return
    figures.update(lockstep())
    figures["demo_speedup_norecord"] = sim_speedup(record=False)
    figures.update(heartbeat_reaction())
    figures.update(disable_reaction())
    figures.update(garbage_frames_lost())
    figures.update({f"{k}_plain": v for k, v in realtime_loop().items()})
    figures.update({f"{k}_ack": v for k, v in realtime_loop(10.0, "--ack").items()})
    for key, value in figures.items():
        print(f"{key:36s} {value:.3f}" if isinstance(value, float) else f"{key:36s} {value}")


if __name__ == "__main__":
    main()
