"""Bring-up retries an SDO that got no answer, after a doubling pause; an abort is an answer."""
import dataclasses

import canopen
import pytest

from missionbot.drivers.gen4_node import BringUpError
from missionbot.messages import Side
from missionbot.wiring.session import open_session


def _session(robot, **can):
    return open_session(dataclasses.replace(robot, can=dataclasses.replace(robot.can, **can)), "sim")


def test_lost_sdo_replies_at_bring_up_are_tried_again(robot):
    s = _session(robot)
    try:
        for side in Side:
            s.sim.controller(side).faults.sdo_unanswered = 2  # two requests lost in a row
        s.drive.bring_up(s.clock.now())
        assert all(node.watching for node in s.drive.nodes.values())
        assert [s.drive.nodes[side].sdo_retried for side in Side] == [2, 2]
    finally:
        s.close()


def test_without_retries_the_same_bring_up_fails(robot):
    s = _session(robot, sdo_retries=0)
    try:
        s.sim.controller(Side.LEFT).faults.sdo_unanswered = 1
        with pytest.raises(BringUpError, match="SDO"):
            s.drive.bring_up(s.clock.now())
    finally:
        s.close()


def test_the_pause_doubles_and_an_abort_is_not_retried(robot):
    s = _session(robot, sdo_retries=3, sdo_retry_backoff_s=0.05)
    try:
        node = s.drive.nodes[Side.LEFT]
        pauses = []
        node.retry_wait = pauses.append
        s.sim.controller(Side.LEFT).faults.sdo_unanswered = 3
        node.sdo_write(0x1017, 0, 100, retry=True)
        assert pauses == pytest.approx([0.05, 0.1, 0.2])
        pauses.clear()
        with pytest.raises(canopen.SdoAbortedError):
            node.sdo_write(0x1000, 0, 1, retry=True)  # read-only: the controller says no, once
        assert pauses == []
        s.sim.controller(Side.LEFT).faults.sdo_unanswered = 4  # more than the retries
        with pytest.raises(canopen.SdoCommunicationError):
            node.sdo_write(0x1017, 0, 100, retry=True)
    finally:
        s.close()
