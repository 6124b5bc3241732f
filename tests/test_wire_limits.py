"""The controllers' own limits, written at bring-up: a wild target is clamped to 0x6080 and ramped
at 0x6083 by the (simulated) controller itself, whatever the master sent."""
import dataclasses


from missionbot.drivers import gen4_objects as g4
from missionbot.drivers.kinematics import wheel_speed_to_motor_rpm
from missionbot.messages import DriveCommand, Side
from missionbot.wiring.session import open_session


def _limits(robot):
    speed = wheel_speed_to_motor_rpm(robot.limits.max_speed_mps, robot.geometry, 1) * robot.can.controller_speed_margin
    return round(speed), round(speed / robot.can.controller_ramp_s)


def test_bring_up_writes_the_speed_and_ramp_limits(session):
    speed, accel = _limits(session.robot)
    for side in Side:
        od = session.sim.controller(side).od
        assert od.get(g4.MAX_MOTOR_SPEED) == speed and od.get(g4.PROFILE_ACCELERATION) == accel
        assert od.get(g4.PROFILE_DECELERATION) == session.robot.can.controller_decel_rpm_s
    assert 1000 < speed < 1300  # 1.5 m/s and 20 % more, on a 0.30 m wheel and a 20:1 gear


def _wild_target(session, seconds):
    session.drive.set_command(DriveCommand.stop(), True)
    session.runtime.run(duration=1.0)
    left = session.sim.controller(Side.LEFT)
    session.drive.rpm_override = {Side.LEFT: 67_108_864.0}  # the master itself sends it: only the controller can stop it
    session.drive.set_command(DriveCommand(0.01, 0.0), True)
    peak, t0 = 0.0, session.clock.now()
    while session.clock.now() - t0 < seconds:
        session.runtime.run(duration=0.02)
        peak = max(peak, abs(left.setpoint_rpm))
    return left, peak


def test_a_wild_target_is_clamped_and_ramped_by_the_controller(session):
    speed, accel = _limits(session.robot)
    left, peak = _wild_target(session, 0.1)
    assert peak <= accel * 0.1 + 1 and peak <= speed
    left, peak = _wild_target(session, 1.0)
    assert peak <= speed and abs(left.drive.rpm) <= speed * 1.05


def test_without_the_limits_the_same_target_goes_through(robot):
    robot = dataclasses.replace(robot, can=dataclasses.replace(robot.can, controller_limits=False))
    s = open_session(robot, "sim")
    s.drive.bring_up(s.clock.now())
    s.runtime.add("drive", robot.can.command_rate_hz, s.drive.tick)
    try:
        speed, _accel = _limits(robot)
        _left, peak = _wild_target(s, 0.1)
        assert peak > speed  # the EDS's factory values bind nothing: the check above is what holds it
    finally:
        s.close()
