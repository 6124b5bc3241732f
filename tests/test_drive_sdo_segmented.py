"""Segmented SDO transfer between canopen's client and the simulated controller's own server:
an object longer than 4 bytes read, a segmented write acknowledged only once it succeeded, the
announced size checked."""
import struct

import canopen
import pytest

from missionbot.messages import Side
from missionbot.sim.sdo_server import ABORT_LENGTH, ABORT_READ_ONLY, SdoServer


def test_the_device_name_is_read_in_segments(session):
    sdo = session.drive.nodes[Side.LEFT].node.sdo
    assert sdo.upload(0x1008, 0) == b"Sevcon Gen4 (simulated)"


def test_a_rejected_segmented_write_is_an_abort_not_a_success(session):
    sdo = session.drive.nodes[Side.LEFT].node.sdo
    with pytest.raises(canopen.SdoAbortedError) as error:
        sdo.download(0x1008, 0, b"Somebody else's name")  # const: the device refuses it
    assert error.value.code == ABORT_READ_ONLY
    assert sdo.upload(0x1008, 0) == b"Sevcon Gen4 (simulated)"


def test_a_forced_segmented_write_lands(session):
    sdo = session.drive.nodes[Side.LEFT].node.sdo
    sdo.download(0x1017, 0, struct.pack("<H", 250), force_segment=True)
    assert session.sim.controller(Side.LEFT).heartbeat_ms == 250


def test_the_announced_size_is_checked():
    sent, written = [], []
    server = SdoServer(sent.append, lambda i, s: b"", lambda i, s, d: written.append(d))
    server.on_request(struct.pack("<BHBI", 0x21, 0x1017, 0, 5))  # segmented, 5 bytes announced
    server.on_request(bytes([0x00 | (5 << 1) | 1]) + b"\x01\x02" + bytes(5))  # the last, with 2
    assert sent[-1][0] == 0x80 and struct.unpack_from("<I", sent[-1], 4)[0] == ABORT_LENGTH
    assert written == []
