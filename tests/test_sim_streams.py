"""The simulator's random streams are keyed by subsystem name (sim/streams.py): attaching,
removing or reordering a sensor or a fault never shifts another's draws, and a seed replays."""
from missionbot.config.robot import load_robot
from missionbot.geodesy import LocalFrame
from missionbot.sim.gps import SimGps
from missionbot.sim.imu import SimImu
from missionbot.sim.robot import SimRobot
from missionbot.sim.serial_pair import serial_pair
from missionbot.sim.streams import Noise
from missionbot.sim.world import FIELD_DATUM


def _run(seed, imu_first=False, with_imu=True, garbage_rate=0.0, steps=500):
    """Ticks a simulated robot with a GPS (and an IMU, and CAN garbage) while its world moves
    with slip; returns what the GPS sent, the world's pose, the IMU's bytes and the garbage count."""
    t = [0.0]
    sim = SimRobot(load_robot(), lambda: t[0], seed=seed, slip=0.05)
    gps_out, gps_dev = serial_pair()
    imu_out, imu_dev = serial_pair()

    def attach_gps():
        sim.gps = SimGps(LocalFrame(*FIELD_DATUM), "dgps", 5.0, gps_dev, sim.sensor_rng("gps"))

    def attach_imu():
        if with_imu:
            sim.imu = SimImu(imu_dev, 100.0, sim.sensor_rng("imu"), compass_offset_deg=3.0)

    for attach in ((attach_imu, attach_gps) if imu_first else (attach_gps, attach_imu)):
        attach()
    sim.hub.garbage_rate = garbage_rate
    imu_out.write(bytes([0xC4, 0xC1, 0x29, 0xCF]))  # continuous Euler angles and rates: it draws noise
    nmea = bytearray()
    for _ in range(steps):
        t[0] += 0.02
        sim.tick(t[0])
        sim.world.step(0.8, 1.0, 0.02)  # driving on a curve: the slip noise moves the pose
        nmea += gps_out.read(gps_out.in_waiting)
    return bytes(nmea), sim.world.pose, imu_out.read(imu_out.in_waiting), sim.hub.garbage_sent


def test_another_sensor_or_a_fault_or_the_order_never_shifts_the_gps_nor_the_world():
    alone = _run(11, with_imu=False)
    crowded = _run(11, imu_first=True, garbage_rate=200.0)  # the IMU drawn first, the hub drawing garbage
    assert crowded[3] > 500 and alone[3] == 0 and len(crowded[2]) > 10000 and alone[2] == b""
    assert alone[0].count(b"$G") >= 40
    assert crowded[0] == alone[0]  # the GPS's NMEA bytes, byte for byte
    assert crowded[1] == alone[1]  # the world's slip noise: the same true pose


def test_a_seed_replays_bit_identically_and_another_seed_differs():
    first, again, other = _run(5), _run(5), _run(6)
    assert first == again
    assert first[0] != other[0] and first[1] != other[1] and first[2] != other[2]


def test_streams_are_keyed_by_name_not_by_call_order():
    a, b = Noise.named(3, "sensor/gps"), Noise.named(3, "sensor/imu")
    draws_a = [a.gauss() for _ in range(5)]
    fresh = Noise.named(3, "sensor/gps")  # made after the IMU's: the same sequence all the same
    assert [fresh.gauss() for _ in range(5)] == draws_a
    assert [b.gauss() for _ in range(5)] != draws_a
    u = Noise.named(3, "bus")
    values = [u.randrange(8) for _ in range(4000)]
    assert set(values) == set(range(8)) and all(0.0 <= u.random() < 1.0 for _ in range(4000))
