"""The one-struct PDO layout agrees with canopen's own variable-by-variable encoding."""
import canopen
import pytest

from missionbot.drivers import gen4_objects as g4
from missionbot.config.robot import load_robot
from missionbot.drivers.pdo_layout import pdo_layout


@pytest.fixture
def node():
    network = canopen.Network()
    node = canopen.RemoteNode(1, g4.object_dictionary(load_robot().eds_path, 1))
    network.add_node(node)
    node.tpdo.read(from_od=True)
    node.rpdo.read(from_od=True)
    return node


def _mapped(pdo_map, entries):
    pdo_map.clear()
    for index, sub in entries:
        pdo_map.add_variable(index, sub)
    return pdo_map


@pytest.mark.parametrize("entries,values", [
    (g4.TPDO1_MAP, [0x0627, -3210]),
    (g4.TPDO2_MAP, [-160, 48, -2000, 770]),
    (g4.TPDO3_MAP, [-12, 780]),
])
def test_unpack_matches_canopen(node, entries, values):
    pdo_map = _mapped(node.tpdo[1], entries)
    for var, value in zip(pdo_map, values):
        var.raw = value  # canopen encodes each variable into the map's data
    layout = pdo_layout(pdo_map)
    assert layout is not None and len(pdo_map.data) == layout.packer.size
    assert layout.unpack(pdo_map.data) == dict(zip(entries, values))


def test_pack_matches_canopen(node):
    pdo_map = _mapped(node.rpdo[1], g4.RPDO1_MAP)
    for var, value in zip(pdo_map, [0x000F, -1500]):
        var.raw = value
    assert pdo_layout(pdo_map).pack(0x000F, -1500) == pdo_map.data


def test_a_bit_field_mapping_has_no_single_struct(node):
    pdo_map = node.tpdo[1]
    pdo_map.clear()
    pdo_map.add_variable(g4.STATUSWORD, 0, length=4)  # 4 bits of a 16-bit object
    assert pdo_layout(pdo_map) is None


def test_the_parsed_eds_is_shared_and_reparsed_on_change(tmp_path):
    eds = tmp_path / "gen4.eds"
    eds.write_bytes(load_robot().eds_path.read_bytes())
    first = g4.object_dictionary(eds, 1)
    assert g4.object_dictionary(eds, 1) is first
    assert g4.object_dictionary(eds, 2) is not first
    import os
    os.utime(eds, ns=(1, 1))
    assert g4.object_dictionary(eds, 1) is not first


def test_a_short_feedback_frame_is_ignored_not_fatal(session, caplog):
    session.runtime.run(duration=0.5)
    node = session.drive.nodes[next(iter(session.drive.nodes))]
    before = node.feedback
    session.drive.network.notify(0x180 + node.cfg.node_id, bytearray(b"\x27"), 0.0)
    assert node.feedback is before
    assert "frame of 1 bytes" in caplog.text
    session.runtime.run(duration=0.2)
    assert node.feedback is not before  # the next full frame is decoded as usual
