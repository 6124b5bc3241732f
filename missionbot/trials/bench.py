"""`missionbot bench [--json]`: the figures, measured in one run on this machine.

Keys (DESIGN.md): sim_speedup_norecord, sim_speedup_record, loop_period_p50_ms_err,
loop_period_p99_ms_err, loop_cpu_fraction, ekf_update_us, heartbeat_reaction_ms, rss_mb_1h,
rrd_mb_per_h, park_p95_est_m, park_p95_true_m, park_p95_true_deg."""
from __future__ import annotations

import json
import logging
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from missionbot.config.robot import PACKAGE_ROOT, load_robot
from missionbot.messages import DriveCommand, FaultKind, FixQuality, GpsFix, ImuReading, Side

logger = logging.getLogger(__name__)
DEMO = PACKAGE_ROOT / "missions" / "demo.yaml"


def sim_speedup(record: bool, repeats: int = 5) -> float:
    """Simulated seconds per wall second of the demo mission, the best of ``repeats`` (what else
    the machine does can only slow a run down)."""
    from missionbot.config.mission import load_mission
    from missionbot.wiring.run import RunOptions, run_mission

    speeds = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            start = time.perf_counter()
            summary = run_mission(load_mission(DEMO), load_robot(), RunOptions(db=f"{tmp}/j.db", record=record))
            speeds.append(summary["sim_time_s"] / (time.perf_counter() - start))
    return max(speeds)


def realtime_loop(seconds: float = 10.0, *sim_hw_options: str) -> dict:
    """The 20 Hz drive loop on the wall clock against the simulated robot in another process
    (``--ack``: its adapter acknowledges every frame as a Lawicel CANUSB does)."""
    from missionbot.wiring.session import open_session

    proc = subprocess.Popen([sys.executable, "-m", "missionbot.cli", "sim-hw", *sim_hw_options],
                            stdout=subprocess.PIPE, text=True)
    try:
        spec = json.loads(proc.stdout.readline())["can"]
        robot = load_robot()
        session = open_session(robot, spec, keep_stats=True)
        session.drive.bring_up(session.clock.now())
        session.runtime.add("drive", robot.can.command_rate_hz, session.drive.tick)
        session.drive.set_command(DriveCommand(0.8, 0.2), True)
        cpu0, wall0 = time.process_time(), time.perf_counter()
        session.runtime.run(duration=seconds)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        errors = sorted(abs(x) * 1000 for x in session.runtime.stats.lateness)
        session.close()
    finally:
        proc.terminate()
        proc.wait(timeout=5)
    return {"loop_period_p50_ms_err": statistics.median(errors),
            "loop_period_p99_ms_err": errors[int(0.99 * (len(errors) - 1))], "loop_cpu_fraction": cpu / wall}


def heartbeat_reaction(trials: int = 20) -> dict:
    """Silence of a controller's heartbeat → fault and zero command, in simulated time."""
    from missionbot.wiring.session import open_session

    robot = load_robot()
    worst, same_tick = 0.0, True
    for trial in range(trials):
        s = open_session(robot, "sim", seed=trial)
        s.drive.bring_up(0.0)
        s.runtime.add("drive", robot.can.command_rate_hz, s.drive.tick)
        s.drive.set_command(DriveCommand(1.0, 0.0), True)
        s.runtime.run(duration=2.0 + trial * 0.0137)  # vary the phase of the loss against the ticks
        left = s.sim.controller(Side.LEFT)
        left.faults.heartbeat_stopped = True
        last = left.last_heartbeat_sent
        s.runtime.run(duration=1.0)
        fault = next(f for f in s.drive.faults if f.kind is FaultKind.HEARTBEAT_LOSS)
        worst = max(worst, fault.t - last)
        same_tick &= all(frame[1] == 0 for frame in s.drive.last_sent.values())
        s.close()
    return {"heartbeat_reaction_ms": worst * 1000.0, "heartbeat_zero_same_tick": same_tick}


def ekf_update_us(n: int = 3000) -> float:
    from missionbot.estimation.ekf import PoseEstimator
    from missionbot.estimation.odometry import OdometryReading

    ekf = PoseEstimator()
    ekf.update_imu(ImuReading(0.0, 0, 0, 0.1, 0, 0, 0, 0))
    ekf.update_gps(GpsFix(0.0, "", "GP", FixQuality.RTK_FIXED, 12, 0.8, 0, 0, None, 0.0, 0.0, 0.02))
    start = time.perf_counter()
    for k in range(1, n + 1):
        ekf.update_odometry(OdometryReading(k * 0.05, 1.0, 0.05, 1e-4, 1e-4))  # predict + update
    return (time.perf_counter() - start) / n * 1e6


def hour_mission_text(hours: float = 1.0) -> str:
    """Plots round a 20 m square, a minute's measurement each, for about ``hours``."""
    corners = [(20.0, 0.0, 0), (20.0, 20.0, 270), (0.0, 20.0, 180), (0.0, 0.0, 90)]
    count = int(hours * 3600 / 95)
    lines = ["name: one-hour", "defaults: {speed_mps: 1.0, measure_s: 60}", "waypoints:"]
    for i in range(count):
        x, y, heading = corners[i % 4]
        lines.append(f"  - {{id: p{i}, x: {x}, y: {y}, heading_deg: {heading}, "
                     f"tasks: [lower_chamber, measure, raise_chamber]}}")
    return "\n".join(lines) + "\n"


def _memory_mb(pid: int) -> tuple[float, float] | None:
    """Resident set and its anonymous part (the rest is shared-library pages) of a process."""
    try:
        fields = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines()
                      if ":" in line)
        return int(fields["VmRSS"].split()[0]) / 1024.0, int(fields["RssAnon"].split()[0]) / 1024.0
    except (OSError, KeyError, ValueError):
        return None


_IMPORTS_OF_A_RUN = "import missionbot.cli, missionbot.wiring.run, missionbot.sim.robot, missionbot.wiring.session"


def import_floor() -> dict:
    """Resident memory of a process that has only imported what a run imports, with and without
    the recorder: what no change to missionbot's own code can go below."""
    figures = {}
    for key, extra in (("rss_mb_imports_norecord", ""), ("rss_mb_imports_record", ", missionbot.record.recorder")):
        code = (f"{_IMPORTS_OF_A_RUN}{extra}\n"
                "print(next(l for l in open('/proc/self/status') if l.startswith('VmRSS')).split()[1])")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        figures[key] = int(out) / 1024.0
    return figures


def _sampled_hour(record: bool) -> tuple[dict, list[tuple[float, float]]]:
    """A one-hour simulated mission in its own process: its summary and its memory each second."""
    with tempfile.TemporaryDirectory() as tmp:
        mission = Path(tmp) / "hour.yaml"
        mission.write_text(hour_mission_text())
        summary = Path(tmp) / "s.json"
        proc = subprocess.Popen([sys.executable, "-m", "missionbot.cli", "run", str(mission), "--db",
                                 f"{tmp}/j.db", "--summary", str(summary), "--max-sim-s", "7200"]
                                + ([] if record else ["--no-record"]),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        samples = []
        while proc.poll() is None:
            memory = _memory_mb(proc.pid)
            if memory is not None:
                samples.append(memory)
            time.sleep(1.0)
        data = json.loads(summary.read_text())
        if record:
            data["rrd_mb"] = Path(data["recording"]).stat().st_size / 1e6
    return data, samples


def hour_run() -> dict:
    """The one-hour mission with recording (the figures) and without (what the recorder costs)."""
    data, samples = _sampled_hour(record=True)
    rss = [s[0] for s in samples] or [math.nan]
    third = max(1, len(rss) // 3)
    plain, plain_samples = _sampled_hour(record=False)
    return {"rss_mb_1h": max(rss), "rss_mb_first_third": max(rss[:third]), "rss_mb_last_third": max(rss[-third:]),
            "rss_anon_mb_1h": max((s[1] for s in samples), default=math.nan),
            "rss_mb_1h_norecord": max((s[0] for s in plain_samples), default=math.nan),
            "rrd_mb_per_h": data["rrd_mb"] / (data["sim_time_s"] / 3600.0),
            "hour_sim_s": data["sim_time_s"], "hour_outcome": data["outcome"],
            "hour_outcome_norecord": plain["outcome"],
            "hour_speedup_record": data["sim_time_s"] / data["wall_time_s"]}


def parking() -> dict:
    from missionbot.trials import nav_set

    summary = nav_set.summarise(nav_set.run_set(load_robot(), "rtk_fixed", names=["graceful"]))["graceful"]
    return {"park_p95_est_m": summary["p95_est_m"], "park_p95_true_m": summary["p95_true_m"],
            "park_p95_true_deg": summary["p95_true_deg"], "park_failed": summary["failed"]}


KEYS = ["sim_speedup_norecord", "sim_speedup_record", "loop_period_p50_ms_err", "loop_period_p99_ms_err",
        "loop_cpu_fraction", "ekf_update_us", "heartbeat_reaction_ms", "rss_mb_1h", "rrd_mb_per_h",
        "park_p95_est_m", "park_p95_true_m", "park_p95_true_deg"]


def run_all(progress=None) -> dict:
    figures: dict = {}
    steps = [("lockstep speed-up", lambda: {"sim_speedup_norecord": sim_speedup(False),
                                            "sim_speedup_record": sim_speedup(True)}),
             ("EKF", lambda: {"ekf_update_us": ekf_update_us()}),
             ("heartbeat loss", heartbeat_reaction),
             ("20 Hz real-time loop", realtime_loop),
             ("navigation set", parking),
             ("import floor", import_floor),
             ("one-hour mission", hour_run)]
    for name, step in steps:
        if progress is not None:
            progress(name)
        figures.update(step())
    return figures


def main(as_json: bool) -> int:
    logging.getLogger("missionbot").setLevel(logging.ERROR)
    from missionbot.console.progress import StepBar

    progress = None if as_json else StepBar(7, "bench: ")  # a bar on a terminal, "… step" lines elsewhere
    figures = run_all(progress)
    if progress is not None:
        progress.close()
    if as_json:
        print(json.dumps({key: figures.get(key) for key in KEYS} | {"extra": {k: v for k, v in figures.items()
                                                                             if k not in KEYS}}))
    else:
        for key, value in figures.items():
            print(f"{key:28s} {value:.4g}" if isinstance(value, float) else f"{key:28s} {value}")
    return 0


__all__ = ["main", "run_all", "KEYS", "os"]
