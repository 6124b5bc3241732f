"""Walk every transition of the NMT and CiA 402 tables."""
import pytest

from missionbot.fsm import cia402, nmt


def _pairs(transitions, states):
    for t in transitions:
        sources = t["source"] if isinstance(t["source"], list) else [t["source"]]
        for source in sources:
            yield t["trigger"], source, t["dest"]


@pytest.mark.parametrize("trigger,source,dest", list(_pairs(cia402.TRANSITIONS, cia402.STATES)))
def test_cia402_every_transition(trigger, source, dest):
    m = cia402.PowerStateMachine("t", initial=source)
    assert m.apply(trigger)
    assert m.state == dest
    # the host side reaches the same state from the statusword the device then reports
    host = cia402.PowerStateMachine("h", initial=source)
    host.follow(cia402.decode_statusword(cia402.STATUSWORD[dest]))
    assert host.state == dest


def test_cia402_refuses_what_the_table_lacks():
    m = cia402.PowerStateMachine("t", initial=cia402.DISABLED)
    assert not m.apply("enable_operation")
    assert m.state == cia402.DISABLED
    assert not m.apply("fault_reset")


@pytest.mark.parametrize("state", cia402.STATES)
def test_statusword_round_trip(state):
    assert cia402.decode_statusword(cia402.STATUSWORD[state]) == state
    assert cia402.decode_statusword(cia402.STATUSWORD[state] | 0x0210) == state  # remote + voltage bits


def test_controlword_commands():
    assert cia402.commands_of_controlword(0x06) == ["shutdown"]
    assert cia402.commands_of_controlword(0x07) == ["switch_on", "disable_operation"]
    assert cia402.commands_of_controlword(0x0F) == ["enable_operation"]
    assert cia402.commands_of_controlword(0x00) == ["disable_voltage"]
    assert cia402.commands_of_controlword(0x02) == ["quick_stop"]
    assert cia402.commands_of_controlword(0x80, previous=0x00) == ["fault_reset"]
    assert cia402.commands_of_controlword(0x80, previous=0x80) == []  # edge, not level


def test_path_to_enabled_follows_the_table():
    m = cia402.PowerStateMachine("t", initial=cia402.FAULT)
    seen = []
    for _ in range(6):
        cw = m.command_toward(True)
        if cw is None:
            break
        seen.append(cw)
        assert any(m.apply(c) for c in cia402.commands_of_controlword(cw))
    assert m.state == cia402.ENABLED
    assert seen == [0x80, 0x06, 0x07, 0x0F]


def test_unexpected_jump_is_counted():
    m = cia402.PowerStateMachine("t", initial=cia402.DISABLED)
    m.follow(cia402.ENABLED)
    assert m.state == cia402.ENABLED and m.unexpected_jumps == 1


@pytest.mark.parametrize("trigger,source,dest", list(_pairs(nmt.TRANSITIONS, nmt.STATES)))
def test_nmt_every_transition(trigger, source, dest):
    n = nmt.NodeNmtState("t")
    n.machine.set_state(source)
    n.trigger(trigger)
    assert n.state == dest


def test_nmt_heartbeat_bytes():
    n = nmt.NodeNmtState("t")
    assert n.heard(0x7F) and n.state == nmt.PRE_OPERATIONAL
    assert not n.heard(0x7F)
    assert n.heard(0x05) and n.state == nmt.OPERATIONAL
    assert n.heard(0x00) and n.state == nmt.PRE_OPERATIONAL  # boot-up
    n.heartbeat_timeout()
    assert n.state == nmt.LOST


def test_diagrams_are_mermaid():
    text = cia402.diagram()
    assert "stateDiagram" in text and "OperationEnabled" in text and "fault_reset" in text
    assert "heartbeat_timeout" in nmt.diagram()


def test_a_heartbeat_heard_while_resetting_is_stale_and_ignored_only_the_boot_up_counts():
    from missionbot.fsm import nmt

    node = nmt.NodeNmtState("left")
    node.reset_sent()
    assert node.heard(0x05) is False and node.state == nmt.RESETTING  # sent before our reset command
    assert node.heard(0x7F) is False and node.state == nmt.RESETTING
    assert node.heard(0x00) is True and node.state == nmt.PRE_OPERATIONAL
    assert node.heard(0x05) is True and node.state == nmt.OPERATIONAL
