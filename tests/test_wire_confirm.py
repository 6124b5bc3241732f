"""A changed NMT state, a fault bit or an EMCY is acted on only when two consecutive frames agree;
every frame's length is checked against its mapping. One garbled frame is counted, holds the
wheels at zero for that moment, and latches nothing."""
import struct

import can

from missionbot.fsm import cia402, nmt
from missionbot.messages import DriveCommand, FaultKind, Side


def _moving(session, seconds=1.0):
    session.drive.set_command(DriveCommand(0.5, 0.0), True)
    session.runtime.run(duration=seconds)
    assert session.drive.all_enabled


def _inject(session, can_id, data):
    session.sim.hub.from_device(can.Message(arbitration_id=can_id, data=bytes(data), is_extended_id=False))


def _kinds(session, side=Side.LEFT):
    return {f.kind for f in session.drive.faults if f.source == side.value}


def _left_statusword_frame(session, statusword):
    rpm = int(round(session.sim.controller(Side.LEFT).drive.rpm))
    return struct.pack("<Hi", statusword, rpm)


def test_one_heartbeat_read_as_stopped_neither_faults_nor_resets_the_node(session):
    _moving(session)
    _inject(session, 0x701, [0x04])  # a flipped bit: Operational 0x05 read as Stopped 0x04
    session.runtime.run(duration=0.5)
    node = session.drive.nodes[Side.LEFT]
    assert FaultKind.NMT_STATE not in _kinds(session)
    assert session.drive.recovery.completed == 0 and not node.needs_configure
    assert node.nmt.state == nmt.OPERATIONAL and node.nmt_vote.unconfirmed == 1
    assert session.link.counters.by_type.get("unconfirmed change") == 1


def test_two_heartbeats_that_agree_are_acted_on(session):
    _moving(session)
    _inject(session, 0x701, [0x04])
    _inject(session, 0x701, [0x04])
    session.runtime.run(duration=0.1)
    assert FaultKind.NMT_STATE in _kinds(session)


def test_a_true_reboot_is_still_seen_at_once(session):
    """Boot-up and the first heartbeat behind it agree (pre-operational): the same tick."""
    _moving(session)
    session.sim.controller(Side.RIGHT).power_on(session.clock.now())
    t = session.clock.now()
    session.runtime.run(duration=0.06)
    reboot = [f for f in session.drive.faults if f.kind is FaultKind.NMT_STATE and f.source == "right"]
    assert reboot and reboot[0].t - t <= 0.05 + 1e-9 and "rebooted" in reboot[0].text


def test_one_statusword_with_the_fault_bit_latches_nothing(session):
    _moving(session)
    sent = []
    session.link.taps.append(lambda m: sent.append(m) if m.arbitration_id in (0x201, 0x202) else None)
    _inject(session, 0x181, _left_statusword_frame(session, 0x0008 | 0x0200))  # Fault, one frame
    session.drive.tick(session.clock.now())  # a tick that hears it last: pending, not yet contradicted
    node = session.drive.nodes[Side.LEFT]
    assert node.power.state == cia402.ENABLED and node.power_vote.suspect
    session.runtime.run(duration=0.5)
    assert FaultKind.DRIVE_STATE not in _kinds(session)
    assert node.power.state == cia402.ENABLED and node.power_vote.unconfirmed >= 1
    assert all(struct.unpack("<Hi", bytes(m.data))[1] != 0 for m in sent)  # it never stopped


def test_one_emcy_zeroes_the_wheels_until_the_statusword_says(session):
    """An EMCY the last statusword does not confirm: zero to every wheel for that tick, nothing latched."""
    _moving(session)
    sent = []
    session.link.taps.append(lambda m: sent.append(m) if m.arbitration_id in (0x201, 0x202) else None)
    _inject(session, 0x081, struct.pack("<HBH3x", 0x1000, 0x01, 0x4301))
    session.drive.tick(session.clock.now())
    assert len(sent) == 2 and all(struct.unpack("<Hi", bytes(m.data)) == (0x000F, 0) for m in sent)


def test_a_true_drive_fault_is_acted_on(session):
    _moving(session)
    session.sim.controller(Side.LEFT).raise_fault(0x1000, 0x4301)
    session.runtime.run(duration=0.1)
    assert {FaultKind.EMCY, FaultKind.DRIVE_STATE} <= _kinds(session)


def test_one_emcy_the_statusword_does_not_confirm_is_ignored(session):
    _moving(session)
    _inject(session, 0x081, struct.pack("<HBH3x", 0x4310, 0x01, 0x4681))  # e.g. a TPDO1 id with one bit flipped
    session.runtime.run(duration=0.5)
    node = session.drive.nodes[Side.LEFT]
    assert FaultKind.EMCY not in _kinds(session)
    assert node.active_emcy is None and node.emcy_unconfirmed == 1


def test_a_tpdo_longer_than_its_mapping_is_counted_and_not_decoded(session):
    _moving(session)
    node = session.drive.nodes[Side.LEFT]
    before = session.link.counters.malformed
    _inject(session, 0x181, _left_statusword_frame(session, 0x0027) + b"\x00")  # 7 bytes, 6 mapped
    _inject(session, 0x181, struct.pack("<Hi", 0x0027, 60_000_000) + b"\x00")
    _inject(session, 0x701, [0x05, 0x00])  # a heartbeat is one byte
    session.drive.tick(session.clock.now())
    assert session.link.counters.malformed - before == 3
    assert abs(node.feedback.motor_rpm) < 10_000
