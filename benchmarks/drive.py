"""Drive figures: the 20 Hz wall-clock loop against the simulated robot in another process
(slcan over a pty), heartbeat-loss reaction, and lockstep speed-up. Prints figures; not a test."""
from __future__ import annotations

import json
import logging
import statistics
import subprocess
import sys
import time

from missionbot.config import load_robot
from missionbot.messages import DriveCommand, FaultKind, Side
from missionbot.session import open_session

logging.basicConfig(level=logging.ERROR)


def realtime_loop(seconds: float = 10.0) -> dict:
    proc = subprocess.Popen([sys.executable, "-m", "missionbot.cli", "sim-hw"], stdout=subprocess.PIPE, text=True)
    try:
        spec = json.loads(proc.stdout.readline())["can"]
        robot = load_robot()
        session = open_session(robot, spec, keep_stats=True)
        drive = session.drive
        drive.bring_up(session.clock.now())
        session.runtime.add("drive", robot.can.command_rate_hz, drive.tick)
        drive.set_command(DriveCommand(0.8, 0.2), True)
        cpu0, wall0 = time.process_time(), time.perf_counter()
        session.runtime.run(duration=seconds)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        errors_ms = sorted(abs(x) * 1000 for x in session.runtime.stats.lateness)
        healthy = drive.healthy
        session.close()
    finally:
        proc.terminate()
        proc.wait(timeout=5)
    return {
        "loop_period_p50_ms_err": statistics.median(errors_ms),
        "loop_period_p99_ms_err": errors_ms[int(0.99 * (len(errors_ms) - 1))],
        "loop_cpu_fraction": cpu / wall,
        "ticks": len(errors_ms),
        "healthy_at_end": healthy,
    }


def heartbeat_reaction(trials: int = 20) -> dict:
    robot = load_robot()
    detections = []
    for trial in range(trials):
        s = open_session(robot, "sim", seed=trial)
        s.drive.bring_up(0.0)
        s.runtime.add("drive", robot.can.command_rate_hz, s.drive.tick)
        s.drive.set_command(DriveCommand(1.0, 0.0), True)
        s.runtime.run(duration=2.0 + trial * 0.0137)  # vary the phase of the loss against the ticks
        s.sim.controller(Side.LEFT).faults.heartbeat_stopped = True
        last = s.sim.controller(Side.LEFT).last_heartbeat_sent
        s.runtime.run(duration=1.0)
        fault = next(f for f in s.drive.faults if f.kind is FaultKind.HEARTBEAT_LOSS)
        zero_same_tick = all(frame[1] == 0 for frame in s.drive.last_sent.values())
        detections.append((fault.t - last, zero_same_tick))
        s.close()
    ms = [d * 1000 for d, _ in detections]
    return {"heartbeat_reaction_ms": max(ms), "heartbeat_reaction_ms_mean": statistics.mean(ms),
            "zero_in_same_tick": all(z for _, z in detections)}


def lockstep(sim_seconds: float = 120.0) -> dict:
    robot = load_robot()
    s = open_session(robot, "sim")
    s.drive.bring_up(0.0)
    s.runtime.add("drive", robot.can.command_rate_hz, s.drive.tick)
    s.drive.set_command(DriveCommand(0.8, 0.1), True)
    t0 = time.perf_counter()
    s.runtime.run(duration=sim_seconds)
    wall = time.perf_counter() - t0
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
