"""Figures for the drive on real adapters (issue 19): the healthy node's largest frame gap while
the other is brought back after a reboot, the time to recover from a killed receive thread,
faults and CPU during 5 s of an unplugged adapter (an slcan pty whose far end is gone), the 20 Hz
loop with both cores busy (default and --realtime where granted), and the frame-level check of
all wheels or none over every fault scenario. Prints figures; not a test. Imported by drive.py."""
from __future__ import annotations

import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tty
from pathlib import Path

import can

from missionbot.runtime.clock import WallClock
from missionbot.config.robot import load_robot
from missionbot.drivers.can_link import CanLink
from missionbot.drivers.can_spec import open_bus, parse_can_spec
from missionbot.drivers.canopen_drive import CanopenDrive
from missionbot.messages import DriveCommand, FaultKind, Side
from missionbot.sim.hw import SimHardware

ROOT = Path(__file__).resolve().parent.parent


def _tick_for(drive, clock, seconds, until=None):
    period = 1.0 / drive.cfg.command_rate_hz
    due, end = clock.now(), clock.now() + seconds
    while clock.now() < end and not (until and until()):
        clock.sleep_until(due)
        drive.tick(clock.now())
        due += period


def reboot_gap(trials: int = 3) -> dict:
    """slcan over a pty, every frame acknowledged, 4 ms a frame (a slow USB adapter): the right
    controller reboots; the left one's RPDOs as its own tap records them, wall clock."""
    robot = load_robot()
    gaps, before_gaps, durations = [], [], []
    for _ in range(trials):
        hardware = SimHardware(robot, pty=True, ack=True, frame_ms=4).start()
        clock = WallClock()
        link = CanLink(lambda: open_bus(parse_can_spec(hardware.can_spec)), name="pty", stamp=clock.now, threaded=True)
        drive = CanopenDrive(link, robot)
        received = []

        class Tap:
            def rpdo(self, controller, t, cob_id, target, operational):
                if controller == "left":
                    received.append(t)

            def state(self, *args):
                pass

        try:
            drive.bring_up(clock.now())
            hardware.robot.controller(Side.LEFT).tap = Tap()
            _tick_for(drive, clock, 1.0)
            rebooted = hardware.clock.now()
            hardware.robot.controller(Side.RIGHT).power_on(rebooted)
            start = time.monotonic()
            _tick_for(drive, clock, 0.2)
            _tick_for(drive, clock, 10.0, until=lambda: drive.recovery.completed)
            durations.append(time.monotonic() - start)
            _tick_for(drive, clock, 0.3)
            during = [t for t in received if t >= rebooted]
            gaps.append(max(b - a for a, b in zip(during, during[1:])))
            before = [t for t in received if t < rebooted]
            before_gaps.append(max(b - a for a, b in zip(before, before[1:])))
        finally:
            link.shutdown()
            hardware.stop()
    return {"reboot_healthy_node_gap_ms_max": max(gaps) * 1000,
            "no_reboot_healthy_node_gap_ms_max": max(before_gaps) * 1000,  # the same loop's jitter, for comparison "reboot_recovery_s_median": statistics.median(durations),
            "reboot_trials": trials, "tick_ms": 1000.0 / robot.can.command_rate_hz}


def rx_kill_recovery(trials: int = 5) -> dict:
    """The receive thread killed (an exception its own loop cannot catch) while the drive ticks:
    the time until frames flow again, and whether any node fault followed."""
    robot = load_robot()
    hardware = SimHardware(robot).start()
    clock = WallClock()
    link = CanLink(hardware.robot.adapter, name="sim", stamp=clock.now, threaded=True)
    drive = CanopenDrive(link, robot)
    times = []
    try:
        drive.bring_up(clock.now())
        _tick_for(drive, clock, 0.5)
        for _ in range(trials):
            inner = link.inner
            plain = inner.recv

            def die_once(timeout=None, plain=plain, inner=inner):
                inner.recv = plain
                raise SystemExit("killed")

            before = link.counters.frames_rx
            inner.recv = die_once
            killed = time.monotonic()
            while link._thread.is_alive() and time.monotonic() - killed < 1:
                time.sleep(0.001)
            died = time.monotonic()
            _tick_for(drive, clock, 2.0, until=lambda: link.counters.frames_rx > before + 5 and link._thread.is_alive())
            times.append(time.monotonic() - died)
            _tick_for(drive, clock, 0.5)
        node_faults = [f for f in drive.faults if f.source != "can"]
    finally:
        link.shutdown()
        hardware.stop()
    return {"rx_kill_recover_ms_median": statistics.median(times) * 1000, "rx_kill_recover_ms_max": max(times) * 1000,
            "rx_kill_trials": trials, "rx_kill_node_faults": len(node_faults)}


def unplugged(seconds: float = 5.0) -> dict:
    """python-can's slcan on a pty whose far end is closed (the USB adapter pulled): every read
    and every reopen fails. The drive's tick goes on at 20 Hz meanwhile."""
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    told = []
    link = CanLink(lambda: can.Bus(interface="slcan", channel=path, bitrate=500000, sleep_after_open=0),
                   name="pty", threaded=True, on_error=lambda text, kind: told.append(kind))
    try:
        time.sleep(0.2)
        os.close(master)
        os.close(slave)
        cpu, wall = time.process_time(), time.monotonic()
        end = wall + seconds
        while time.monotonic() < end:
            try:
                link.send(can.Message(arbitration_id=0x764, data=b"\x05", is_extended_id=False))
            except can.CanError:
                pass
            while link.recv(0.0) is not None:
                pass
            time.sleep(0.05)
        cpu, wall = time.process_time() - cpu, time.monotonic() - wall
    finally:
        link.shutdown()
    return {"unplugged_seconds": seconds, "unplugged_errors_counted": link.counters.errors,
            "unplugged_faults_told": len(told), "unplugged_cpu_fraction": cpu / wall,
            "unplugged_error_types": dict(link.counters.by_type)}


def busy_loop(seconds: float = 10.0, realtime: bool = False) -> dict:
    """The 20 Hz loop (drive + simulated robot on the wall clock) with two busy-loop processes
    beside it (both cores busy)."""
    from missionbot.runtime import realtime as rt
    from missionbot.wiring import session as session_module
    from missionbot.wiring.session import open_session

    robot = load_robot()
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        time.sleep(0.5)
        plain = session_module.ask_realtime
        if not realtime:  # the wall clock as --realtime gives it, without asking for priority
            session_module.ask_realtime = lambda priority, lock: rt.RealtimeGrant("SCHED_OTHER", 0, False)
        try:
            s = open_session(robot, "sim", realtime=True, keep_stats=True)
        finally:
            session_module.ask_realtime = plain
        granted = s.realtime.as_json()
        s.drive.bring_up(s.clock.now())
        s.runtime.add("drive", robot.can.command_rate_hz, s.drive.tick)
        s.drive.set_command(DriveCommand(0.8, 0.2), True)
        cpu0, wall0 = time.process_time(), time.perf_counter()
        s.runtime.run(duration=seconds)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        s.close()
        if realtime:
            rt.release()
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    errors = sorted(abs(x) * 1000 for x in s.runtime.stats.lateness)
    tag = "realtime" if realtime else "default"
    return {f"busy_{tag}_p99_ms_err": errors[int(0.99 * (len(errors) - 1))],
            f"busy_{tag}_p50_ms_err": statistics.median(errors), f"busy_{tag}_cpu_fraction": cpu / wall,
            f"busy_{tag}_ticks": len(errors), f"busy_{tag}_granted": granted}


def frame_check_over_scenarios() -> dict:
    """Every scenario on the demo mission, judged at the frames the simulated controllers received."""
    from missionbot.config.mission import load_mission
    from missionbot.wiring.run import RunOptions, run_mission
    from missionbot.config.scenario import load_scenario
    from missionbot.sim.pad import load_pad_script
    from missionbot.trials import frame_check

    robot = load_robot()
    worst, worst_name, violations, runs = 0.0, None, 0, 0
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        if path.name.endswith(".pad.yaml"):
            continue
        scenario = load_scenario(path)
        observer = frame_check.observer(robot)
        with tempfile.TemporaryDirectory() as tmp:
            run_mission(load_mission(ROOT / "missions/demo.yaml"), robot, RunOptions(
                db=f"{tmp}/j.db", record=False, scenario=scenario, max_sim_s=200.0, observer=observer,
                pad_script=load_pad_script(scenario.pad, robot.pad) if scenario.pad else None))
        runs += 1
        violations += observer.check.violation_count
        if observer.check.worst_latency_s >= worst:
            worst, worst_name = observer.check.worst_latency_s, path.stem
    return {"frame_check_scenarios": runs, "frame_check_violations": violations,
            "frame_check_worst_latency_ms": worst * 1000, "frame_check_worst_scenario": worst_name,
            "frame_check_allowance_ms": frame_check.for_robot(robot).allowance_s * 1000}


def figures() -> dict:
    out = {}
    out.update(reboot_gap())
    out.update(rx_kill_recovery())
    out.update(unplugged())
    out.update(busy_loop(realtime=False))
    out.update(busy_loop(realtime=True))
    out.update(frame_check_over_scenarios())
    return out


if __name__ == "__main__":
    logging.basicConfig(level=logging.ERROR)
    for key, value in figures().items():
        print(f"{key:40s} {value:.3f}" if isinstance(value, float) else f"{key:40s} {value}")
