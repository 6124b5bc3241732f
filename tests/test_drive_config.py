"""The CAN timing in the robot config: what cannot work is refused with its reason (file:line:
field: message), and the enable timeout, TPDO periods and RPDO timeout scheme reach the controllers."""
from pathlib import Path

import pytest

from missionbot.cli.main import main
from missionbot.config.robot import load_robot
from missionbot.messages import Side
from missionbot.wiring.session import open_session

ROOT = Path(__file__).resolve().parent.parent


def _robot(tmp_path, **can):
    text = (ROOT / "robots/field.yaml").read_text().replace("eds: gen4.eds", f"eds: {ROOT / 'robots/gen4.eds'}")
    for key, value in can.items():
        lines = text.splitlines()
        i = next(n for n, line in enumerate(lines) if line.strip().startswith(f"{key}:"))
        lines[i] = f"  {key}: {value}"
        text = "\n".join(lines) + "\n"
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    return path, text


@pytest.mark.parametrize("changes,field,reason", [
    ({"command_rate_hz": 5}, "can.command_rate_hz", "never be healthy"),
    ({"command_rate_hz": 2, "heartbeat_consumer_ms": 1000}, "can.controller_consumer_ms", "would trip"),
    ({"command_rate_hz": 3, "heartbeat_consumer_ms": 1000, "controller_consumer_ms": 800, "feedback_timeout_ms": 900},
     "can.command_rate_hz", "one lost frame"),
    ({"feedback_timeout_ms": 60}, "can.feedback_timeout_ms", "must exceed 75 ms"),
    ({"rpdo_timeout_scheme": 1}, "can.rpdo_timeout_scheme", "must be one of"),
])
def test_validate_refuses_timing_that_cannot_work(tmp_path, capsys, changes, field, reason):
    path, text = _robot(tmp_path, **changes)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:" in err and f"{field}:" in err and reason in err, err
    line = int(err.split(f"{path}:")[1].split(":")[0])
    assert 0 < line <= len(text.splitlines())


def test_the_can_section_reaches_the_controllers(tmp_path):
    path, _ = _robot(tmp_path, tpdo_periods_ms="[20, 200, 200]", rpdo_timeout_scheme=0, enable_timeout_s=2.5)
    robot = load_robot(str(path))
    assert robot.can.enable_timeout_s == 2.5
    s = open_session(robot, "sim")
    try:
        s.drive.bring_up(s.clock.now())
        sim = s.sim.controller(Side.LEFT)
        assert [sim.tpdos[n].event_ms for n in (1, 2, 3)] == [20, 200, 200]
        assert sim.od.get(0x5902) == 0
    finally:
        s.close()
