"""--realtime asks for SCHED_FIFO and a memory lock; refused, it says so once and goes on; the
session (and so the run summary) records what was granted."""
import logging
import os

from missionbot.runtime import realtime
from missionbot.wiring.session import open_session


def _refuse(*args):
    raise PermissionError(1, "Operation not permitted")


def test_refused_it_says_so_once_and_goes_on(robot, monkeypatch, caplog):
    monkeypatch.setattr(os, "sched_setscheduler", _refuse)
    monkeypatch.setattr(realtime, "_lock_memory", lambda: "Operation not permitted")
    monkeypatch.setattr(realtime, "_told", set())
    with caplog.at_level(logging.WARNING, logger="missionbot.runtime.realtime"):
        for _ in range(2):
            s = open_session(robot, "sim", realtime=True)
            s.close()
    assert s.realtime.as_json() == {"scheduler": "SCHED_OTHER", "priority": 0, "memory_locked": False}
    refused = [r for r in caplog.records if "refused" in r.getMessage()]
    assert len(refused) == 2  # one for the scheduler, one for the memory lock: once each


def test_granted_it_is_recorded_with_the_robot_config_s_priority(robot, monkeypatch):
    asked = []
    monkeypatch.setattr(os, "sched_setscheduler", lambda pid, policy, param: asked.append((policy, param.sched_priority)))
    monkeypatch.setattr(realtime, "_lock_memory", lambda: None)
    s = open_session(robot, "sim", realtime=True)
    s.close()
    assert asked == [(os.SCHED_FIFO, robot.runtime.priority)]
    assert s.realtime.as_json() == {"scheduler": "SCHED_FIFO", "priority": 20, "memory_locked": True}


def test_without_realtime_nothing_is_asked(robot, monkeypatch):
    monkeypatch.setattr(os, "sched_setscheduler", _refuse)
    s = open_session(robot, "sim")
    s.close()
    assert s.realtime.scheduler == "SCHED_OTHER"
