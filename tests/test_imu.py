"""3DM-GX3-25 packets built byte by byte, including corrupted and truncated ones."""
import math
import random
import struct

import pytest

from missionbot.drivers import imu_3dmgx3 as gx3
from missionbot.sim.imu import SimImu, compass_offset
from missionbot.sim.serial_pair import serial_pair
from missionbot.messages import Pose


def euler_packet(roll, pitch, yaw, timer=62500):
    body = bytes([0xCE]) + struct.pack(">fffI", roll, pitch, yaw, timer)
    return body + struct.pack(">H", sum(body) & 0xFFFF)


def test_packet_by_hand_decodes_with_conventions():
    # device yaw 0 = magnetic north (NED) → ENU yaw π/2; yaw 90° (east) → ENU 0
    imu = gx3.Imu3dmGx3(None)
    north, east = imu.feed(euler_packet(0.01, 0.02, 0.0) + euler_packet(0.0, 0.0, math.pi / 2), now=5.0)
    assert north.yaw == pytest.approx(math.pi / 2, abs=1e-6)
    assert east.yaw == pytest.approx(0.0, abs=1e-6)
    assert north.roll == pytest.approx(0.01, abs=1e-6) and north.pitch == pytest.approx(-0.02, abs=1e-6)
    assert north.device_time == pytest.approx(1.0) and north.t == 5.0
    assert len(euler_packet(0, 0, 0)) == 19


def test_mounting_and_declination():
    mounting = gx3.ImuMounting(yaw_offset_rad=math.radians(10), declination_rad=math.radians(3))
    reading, = gx3.Imu3dmGx3(None, mounting).feed(euler_packet(0, 0, math.radians(90)), 0.0)
    # true heading = 93° (east-ish, 3° south of east) → ENU −3°, minus the 10° the device is turned
    assert math.degrees(reading.yaw) == pytest.approx(-13.0, abs=1e-4)


def test_rates_packet_and_sign_of_yaw_rate():
    packet = gx3.build_packet(gx3.REPLY_FORMATS[gx3.CMD_EULER_RATES], gx3.CMD_EULER_RATES,
                              0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0)
    assert len(packet) == 31
    reading, = gx3.Imu3dmGx3(None).feed(packet, 0.0)
    assert reading.yaw_rate == pytest.approx(-0.3, abs=1e-6)  # z down → z up
    assert reading.pitch_rate == pytest.approx(-0.2, abs=1e-6)


def test_orientation_matrix_packet():
    yaw = math.radians(30)
    m = [math.cos(yaw), math.sin(yaw), 0.0, -math.sin(yaw), math.cos(yaw), 0.0, 0.0, 0.0, 1.0]
    packet = gx3.build_packet(gx3.REPLY_FORMATS[gx3.CMD_ACCEL_RATES_MATRIX], gx3.CMD_ACCEL_RATES_MATRIX,
                              0.0, 0.0, -1.0, 0.0, 0.0, 0.0, *m, 0)
    assert len(packet) == 67
    reading, = gx3.Imu3dmGx3(None).feed(packet, 0.0)
    assert math.degrees(reading.yaw) == pytest.approx(60.0, abs=1e-4)  # 30° east of north


def test_corrupted_truncated_and_lost_bytes_resynchronise():
    good = [euler_packet(0, 0, 0.1 * i) for i in range(6)]
    corrupted = bytearray(good[1])
    corrupted[7] ^= 0x40
    stream = b"\x00\x13garbage" + good[0] + bytes(corrupted) + good[2][:-1] + good[3] + good[4][1:] + good[5]
    imu = gx3.Imu3dmGx3(None)
    readings = []
    for i in range(0, len(stream), 5):  # byte-wise arrival in small reads
        readings += imu.feed(stream[i:i + 5], 0.0)
    yaws = [round(math.pi / 2 - r.yaw, 3) for r in readings]
    assert yaws[0] == 0.0 and 0.3 in yaws and 0.5 in yaws
    assert 0.1 not in yaws  # the corrupted one is dropped, not decoded wrong
    assert imu.counts["bad_checksum"] >= 1 and imu.counts["garbage_bytes"] >= 1
    truncated = gx3.Imu3dmGx3(None)
    assert truncated.feed(good[0][:10], 0.0) == []
    assert len(truncated.feed(good[0][10:], 0.0)) == 1


def test_commands_and_continuous_mode_against_the_simulated_device():
    host, device = serial_pair()
    sim = SimImu(device, 100.0, random.Random(1), compass_offset_deg=0.0)
    imu = gx3.Imu3dmGx3(host)
    imu.start()
    readings = []
    for i in range(20):
        sim.tick(i * 0.01, Pose(0, 0, 0.5), 0.2)
        readings += imu.poll(i * 0.01)
    assert imu.device_model.startswith("3DM-GX3-25")
    assert imu.counts["continuous_ack"] == 1 and len(readings) == 20
    assert sum(r.yaw for r in readings) / 20 == pytest.approx(0.5, abs=0.01)
    assert sum(r.yaw_rate for r in readings) / 20 == pytest.approx(0.2, abs=0.01)
    imu.stop()
    sim.tick(1.0, Pose(0, 0, 0.5), 0.2)
    assert imu.poll(1.0) == []


def test_compass_offset_is_smooth_and_bounded():
    values = [compass_offset(math.radians(d), math.radians(7.0)) for d in range(0, 360, 2)]
    assert max(abs(v) for v in values) <= math.radians(7.0) + 1e-9
    assert max(abs(v) for v in values) > math.radians(6.0)
    assert max(abs(a - b) for a, b in zip(values, values[1:])) < math.radians(0.5)
