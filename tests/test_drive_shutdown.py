import pytest

"""A clean stop whatever happens meanwhile: a signal before the loop starts, a second Ctrl-C
during the disarm, a dead controller (skipped, while the master heartbeat goes on for the other)."""
import os
import signal
import sqlite3
import time
from pathlib import Path

from runs import lockstep

from missionbot.config.robot import load_robot
from missionbot.drivers.can_link import CanLink
from missionbot.drivers.canopen_drive import CanopenDrive
from missionbot.messages import Side
from missionbot.runtime.clock import WallClock
from missionbot.runtime.loop import Runtime
from missionbot.sim.hw import SimHardware

ROOT = Path(__file__).resolve().parent.parent


def _run(tmp_path, observer=None):
    return lockstep(tmp_path, observer=observer, max_sim_s=200.0)


@pytest.mark.sim
def test_a_signal_just_before_the_loop_starts_is_not_lost(tmp_path, monkeypatch):
    plain = Runtime.run

    def late(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)  # after the run's own check, before run() begins
        return plain(self, *args, **kwargs)

    monkeypatch.setattr(Runtime, "run", late)
    summary = _run(tmp_path)
    assert summary["outcome"] == "interrupted" and summary["sim_time_s"] < 1.0


@pytest.mark.sim
def test_a_second_ctrl_c_during_the_disarm_changes_nothing(tmp_path, monkeypatch):
    plain = CanopenDrive.shutdown
    seen = {}

    def interrupted_shutdown(self):
        os.kill(os.getpid(), signal.SIGINT)  # the operator presses Ctrl-C again
        plain(self)

    def observer(snapshot, truth):
        seen["truth"] = truth  # the last: the truth after the stand-down
        if snapshot.t_s >= 2.0 and "sent" not in seen:
            seen["sent"] = True
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(CanopenDrive, "shutdown", interrupted_shutdown)
    summary = _run(tmp_path, observer)
    assert summary["outcome"] == "interrupted"
    for controller in seen["truth"].controllers:  # disarmed, disabled, pre-operational
        assert controller.consumer_ms == 0 and controller.nmt_state == 0x7F
    with sqlite3.connect(tmp_path / "j.db") as db:
        assert db.execute("SELECT outcome, ended_utc IS NOT NULL FROM runs").fetchall() == [("interrupted", 1)]


@pytest.mark.wallclock
def test_a_dead_node_is_skipped_and_the_other_keeps_its_master_heartbeat():
    robot = load_robot()
    hardware = SimHardware(robot).start()
    clock = WallClock()
    link = CanLink(hardware.robot.adapter, name="sim", stamp=clock.now, threaded=True)
    drive = CanopenDrive(link, robot)
    left, right = hardware.robot.controller(Side.LEFT), hardware.robot.controller(Side.RIGHT)
    try:
        drive.bring_up(clock.now())
        for _ in range(10):
            drive.tick(clock.now())
            time.sleep(0.05)
        left.silent = True  # it died
        for _ in range(8):
            drive.tick(clock.now())
            time.sleep(0.05)
        start = time.monotonic()
        drive.shutdown()
        took = time.monotonic() - start
        assert took < 1.0, took
        assert right.consumer_ms == 0 and right.fault_log == []  # disarmed, never tripped meanwhile
    finally:
        link.shutdown()
        hardware.stop()

