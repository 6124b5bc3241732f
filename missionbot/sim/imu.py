"""A simulated 3DM-GX3-25: answers its single-byte commands and streams packets in continuous
mode from the true pose, with gyro noise and bias and a heading-dependent compass offset."""
from __future__ import annotations

import math
import random
import struct

from missionbot.messages import Pose

# the device's side of its protocol (3DM-GX3-25 data communications protocol): commands, and the
# replies it writes — the command byte echoed, big-endian fields, the 62 500 Hz timer, a 16-bit
# big-endian sum of every byte before it
TIMER_HZ = 62500.0
EULER, EULER_RATES, CONTINUOUS, DEVICE_ID = 0xCE, 0xCF, 0xC4, 0xEA
CONTINUOUS_CONFIRM = (0xC1, 0x29)
STOP = bytes([0xFA, 0x75, 0xB4])
REPLIES = {EULER: ">B3fI", EULER_RATES: ">B6fI", CONTINUOUS: ">BBI", DEVICE_ID: ">BB16s"}


def reply(command: int, *fields) -> bytes:
    body = struct.pack(REPLIES[command], command, *fields)
    return body + struct.pack(">H", sum(body) & 0xFFFF)


def compass_offset(yaw: float, amplitude_rad: float) -> float:
    """A smooth function of heading within ±amplitude (what a failed hard/soft-iron calibration
    leaves): mostly once per turn, a little twice per turn."""
    return amplitude_rad * (0.75 * math.sin(yaw + 0.6) + 0.25 * math.cos(2.0 * yaw - 0.3))


class SimImu:
    def __init__(self, port, rate_hz: float, rng: random.Random, compass_offset_deg: float = 0.0,
                 gyro_noise: float = 0.003, gyro_bias: float = 0.002, attitude_noise_deg: float = 0.3):
        self.port = port
        self.period = 1.0 / rate_hz
        self.rng = rng
        self.offset_amplitude = math.radians(compass_offset_deg)
        self.gyro_noise = gyro_noise
        self.gyro_bias = gyro_bias
        self.attitude_noise = math.radians(attitude_noise_deg)
        self.streaming: int | None = None
        self.stopped_until = -1.0  # fault: stream stops
        self.corruption_rate = 0.0
        self._commands = bytearray()
        self._next = 0.0

    def _handle_commands(self) -> None:
        waiting = self.port.in_waiting
        if waiting:
            self._commands.extend(self.port.read(waiting))
        while self._commands:
            if self._commands[:3] == STOP:
                self.streaming = None
                del self._commands[:3]
            elif self._commands[0] == CONTINUOUS and len(self._commands) >= 4:
                if tuple(self._commands[1:3]) == CONTINUOUS_CONFIRM:
                    self.streaming = self._commands[3]
                    self.port.write(reply(CONTINUOUS, self._commands[3], 0))
                del self._commands[:4]
            elif self._commands[0] == DEVICE_ID and len(self._commands) >= 2:
                self.port.write(reply(DEVICE_ID, self._commands[1], b"3DM-GX3-25 (sim)".ljust(16)))
                del self._commands[:2]
            elif self._commands[0] in (CONTINUOUS, DEVICE_ID, 0xFA) and len(self._commands) < 4:
                break  # the rest of the command has not arrived yet
            else:
                del self._commands[:1]

    def tick(self, now: float, pose: Pose, yaw_rate: float) -> None:
        """Every packet due since the last tick (the device's rate may exceed the physics rate)."""
        self._handle_commands()
        if self.streaming is None or now < self.stopped_until:
            self._next = max(self._next, now)
            return
        while self._next <= now + 1e-9:
            self._packet(self._next, pose, yaw_rate)
            self._next += self.period

    def _packet(self, now: float, pose: Pose, yaw_rate: float) -> None:
        measured_yaw = pose.yaw + compass_offset(pose.yaw, self.offset_amplitude) + \
            self.rng.gauss(0.0, self.attitude_noise)
        ned_yaw = math.atan2(math.cos(measured_yaw), math.sin(measured_yaw))  # π/2 − yaw, wrapped
        roll = self.rng.gauss(0.0, 0.002)
        pitch = self.rng.gauss(0.0, 0.002)
        rate_z = -(yaw_rate + self.gyro_bias + self.rng.gauss(0.0, self.gyro_noise))  # z down
        timer = int(now * TIMER_HZ) & 0xFFFFFFFF
        if self.streaming == EULER:
            packet = reply(EULER, roll, pitch, ned_yaw, timer)
        else:
            packet = reply(EULER_RATES, roll, pitch, ned_yaw, self.rng.gauss(0, 0.003), self.rng.gauss(0, 0.003),
                           rate_z, timer)
        if self.corruption_rate:
            packet = bytes(b if self.rng.random() >= self.corruption_rate else self.rng.randrange(256) for b in packet)
        self.port.write(packet)
