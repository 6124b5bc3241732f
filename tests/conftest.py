"""Shared fixtures, and the tiers' core discipline under pytest-xdist.

Tiers (markers, `--strict-markers`): unit tests carry none; `sim` runs whole lockstep missions;
`wallclock` runs in real time (ptys, sim-hw, the browser); `cluster` starts its own process pool
or Dask cluster. Under xdist a `wallclock` or `cluster` test runs alone: it waits for the tests in
flight on the other workers to end and none starts beside it, since its 250 ms watchdogs (or its
own workers) must not compete for the cores. Every other test runs beside the others."""
import os

import pytest
from tiers import ALONE, cores

from missionbot.config.robot import load_robot
from missionbot.wiring.session import open_session


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")  # None: one process, nothing runs beside it
    alone = any(item.get_closest_marker(m) for m in ALONE)
    with cores(run, alone):  # outside pytest-timeout's clock: waiting for the cores is not hanging
        yield


@pytest.fixture
def robot():
    return load_robot("field")


@pytest.fixture
def session(robot):
    """A simulated robot on the sim clock with the drive brought up, sim and drive registered."""
    s = open_session(robot, "sim")
    s.drive.bring_up(s.clock.now())
    s.runtime.add("drive", robot.can.command_rate_hz, s.drive.tick)
    yield s
    s.close()
