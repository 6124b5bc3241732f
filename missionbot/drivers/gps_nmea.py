"""The GPS receiver: NMEA bytes from any pyserial URL or device → GpsFix in the local ENU frame.

``/dev/ttyUSB0@115200``, a pty, ``socket://127.0.0.1:5000``, ``loop://``; or an already open
port (the in-process simulation hands one over). Polled from the tick without blocking."""
from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass

import serial

from missionbot.geodesy import LocalFrame
from missionbot.messages import FixQuality, GpsFix, GpsVelocity
from missionbot.drivers.nmea import NmeaFramer, NmeaParser, ParsedGga, ParsedVelocity

logger = logging.getLogger(__name__)

KNOTS = 0.514444
MIN_COURSE_SPEED = 0.3  # m/s: below this a receiver's course is noise

# 1-σ horizontal error per unit HDOP, by fix quality (user equivalent range error, m)
UERE = {
    FixQuality.STANDALONE: 1.5, FixQuality.DGPS: 0.5, FixQuality.PPS: 1.0, FixQuality.RTK_FLOAT: 0.2,
    FixQuality.RTK_FIXED: 0.015, FixQuality.DEAD_RECKONING: 5.0,
}
MIN_SIGMA = 0.01
CAUTIOUS_HDOP = 5.0  # assumed where a receiver leaves HDOP empty: a poor sky, not a good one


def fix_sigma(quality: FixQuality, hdop: float | None) -> float:
    return max(MIN_SIGMA, UERE.get(quality, 5.0) * max(CAUTIOUS_HDOP if hdop is None else hdop, 0.5))


def open_port(device: str, baudrate: int = 115200) -> serial.SerialBase:
    """``DEVICE[@BAUD]`` or a pyserial URL, opened non-blocking."""
    if "@" in device and "://" not in device:
        device, rate = device.rsplit("@", 1)
        baudrate = int(rate)
    return serial.serial_for_url(device, baudrate=baudrate, timeout=0)


class ReceiverClock:
    """Receiver UTC (time of day) onto the loop clock. The offset (arrival − fix time) is learnt as
    the least seen over a sliding window: the least-delayed fixes tell the clocks' relation, and
    a serial stall only makes offsets larger, so fixes that waited are known to be old by how long
    they waited — never re-based to look fresh. Midnight is unwrapped; a true jump of the clocks is
    learnt when the whole window agrees on it (a jump back at once: it is a smaller offset)."""

    def __init__(self, window_s: float = 20.0):
        self.window_s = window_s
        self._offsets: collections.deque = collections.deque()  # (arrival, offset), offsets increasing
        self._day = 0.0  # days of receiver time elapsed (midnight rollovers)
        self._last_seconds: float | None = None

    @property
    def offset(self) -> float | None:
        return self._offsets[0][1] if self._offsets else None

    def fix_time(self, seconds_of_day: float, now: float) -> float:
        if self._last_seconds is not None and seconds_of_day < self._last_seconds - 43200.0:
            self._day += 86400.0  # past midnight
        self._last_seconds = seconds_of_day
        offset = now - (seconds_of_day + self._day)
        window = self._offsets
        while window and window[-1][1] >= offset:  # a monotone deque: the running minimum
            window.pop()
        window.append((now, offset))
        while window[0][0] < now - self.window_s:
            window.popleft()
        return min(now, seconds_of_day + self._day + window[0][1])


@dataclass
class GpsHealth:
    last_fix_t: float | None = None
    last_quality: FixQuality | None = None


class GpsReceiver:
    def __init__(self, port, frame: LocalFrame | None = None, *, allow_missing_checksum: bool = False,
                 max_hdop: float = 20.0):
        self.port = port
        self.frame = frame
        self.counts: collections.Counter = collections.Counter()
        self.framer = NmeaFramer(self.counts)
        self.parser = NmeaParser(self.counts, allow_missing_checksum=allow_missing_checksum, max_hdop=max_hdop)
        self.health = GpsHealth()
        self.read_errors = 0
        self.clock = ReceiverClock()

    def _read(self) -> bytes:
        try:
            waiting = self.port.in_waiting
            return self.port.read(waiting) if waiting else b""
        except (serial.SerialException, OSError) as exc:
            self.read_errors += 1
            self.counts["read_error"] += 1
            logger.warning("GPS read error: %s", exc)
            return b""

    def feed(self, data: bytes, now: float) -> list[GpsFix | GpsVelocity]:
        out: list[GpsFix | GpsVelocity] = []
        for line in self.framer.feed(data):
            parsed = self.parser.parse(line)
            if isinstance(parsed, ParsedGga):
                out.append(self._fix(parsed, now))
            elif isinstance(parsed, ParsedVelocity):
                speed = parsed.speed_knots * KNOTS
                course = None
                if parsed.course_deg is not None and speed >= MIN_COURSE_SPEED:
                    course = math.atan2(math.cos(math.radians(parsed.course_deg)),
                                        math.sin(math.radians(parsed.course_deg)))
                out.append(GpsVelocity(now, speed, course))
        return out

    def poll(self, now: float) -> list[GpsFix | GpsVelocity]:
        return self.feed(self._read(), now)

    def _fix(self, p: ParsedGga, now: float) -> GpsFix:
        if self.frame is None:
            self.frame = LocalFrame(p.lat, p.lon)
            logger.info("GPS datum from the first good fix: %.7f, %.7f", p.lat, p.lon)
        x, y = self.frame.to_local(p.lat, p.lon)
        fix_time = self._fix_time(p.utc, now)
        self.health.last_fix_t = now
        self.health.last_quality = p.quality
        return GpsFix(fix_time, p.utc, p.talker, p.quality, p.satellites, p.hdop, p.lat, p.lon, p.altitude, x, y,
                      fix_sigma(p.quality, p.hdop))

    def _fix_time(self, utc: str, now: float) -> float:
        """The loop time the fix was taken, from the receiver's own clock (``ReceiverClock``)."""
        try:
            seconds = int(utc[0:2]) * 3600 + int(utc[2:4]) * 60 + float(utc[4:])
        except (ValueError, IndexError):
            return now
        return self.clock.fix_time(seconds, now)

    @property
    def rejected(self) -> int:
        ignore = {"accepted", "velocity", "other_sentence"}
        return sum(v for k, v in self.counts.items() if k not in ignore)
