import pytest

from missionbot.config.robot import load_robot
from missionbot.wiring.session import open_session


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
