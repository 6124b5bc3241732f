"""The simulated CAN bus: a hub that carries frames between simulated devices and adapters.

In one process the master's adapter is a ``SimAdapter`` (a python-can bus): a frame it sends
reaches every simulated device at once, and what the devices send waits in its receive queue
until the driver polls it. Across processes the slcan pty bridge is another adapter on the hub.
Faults are injected here: dropped or corrupted frames, a receive error, bus-off."""
from __future__ import annotations

import collections
import logging
import random
import threading
from typing import Callable, Protocol

import can

logger = logging.getLogger(__name__)


class Attached(Protocol):
    def deliver(self, msg: can.Message) -> None: ...


class SimCanHub:
    def __init__(self, clock_now: Callable[[], float], seed: int = 0, rng=None):
        self.now = clock_now
        self.devices: list[Callable[[can.Message], None]] = []
        self.adapters: list[Attached] = []
        self.rng = rng if rng is not None else random.Random(seed)  # random.Random's calls: sim/streams.Noise
        self.drop_rate = 0.0
        self.corrupt_rate = 0.0
        self.frames = 0
        self.lock = threading.RLock()  # sim-hw: the pty reader and the tick both send
        self.bus_off = False  # the bus itself is off (a short, a babbling node): every adapter on it sees it
        self.garbage_rate = 0.0  # random frames per second from a faulty device on the bus
        self.garbage_sent = 0
        self.reserved_ids: set[int] = set()  # COB-IDs the garbage never uses (the robot's own devices)
        self._garbage_due = 0.0

    def attach_device(self, on_frame: Callable[[can.Message], None]) -> None:
        self.devices.append(on_frame)

    def _mangle(self, msg: can.Message) -> can.Message | None:
        if self.drop_rate and self.rng.random() < self.drop_rate:
            return None
        if self.corrupt_rate and msg.dlc and self.rng.random() < self.corrupt_rate:
            # a frame that passed CRC but carries wrong data (a faulty node, not the wire)
            data = bytearray(msg.data)
            data[self.rng.randrange(len(data))] ^= 1 << self.rng.randrange(8)
            msg = can.Message(arbitration_id=msg.arbitration_id, data=data, is_extended_id=msg.is_extended_id,
                              timestamp=msg.timestamp)
        return msg

    def tick_garbage(self, now: float) -> None:
        """A faulty device: random ids (none of the robot's) and payloads of random length."""
        if not self.garbage_rate:
            self._garbage_due = now
            return
        while self._garbage_due <= now:
            self._garbage_due += 1.0 / self.garbage_rate
            can_id = self.rng.randrange(0x800)
            while can_id in self.reserved_ids:
                can_id = self.rng.randrange(0x800)
            data = bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(9)))
            self.garbage_sent += 1
            self.from_device(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))

    def from_adapter(self, msg: can.Message, sender: Attached | None = None) -> None:
        with self.lock:
            self.frames += 1
            msg = self._mangle(msg)
            if msg is None:
                return
            for device in self.devices:
                device(msg)
            for adapter in self.adapters:
                if adapter is not sender:
                    adapter.deliver(msg)

    def from_device(self, msg: can.Message, sender: Callable | None = None) -> None:
        with self.lock:
            self.frames += 1
            msg.timestamp = self.now()
            msg = self._mangle(msg)
            if msg is None:
                return
            for adapter in self.adapters:
                adapter.deliver(msg)
            for device in self.devices:
                if device is not sender:
                    device(msg)


class SimAdapter(can.BusABC):
    """The master's CAN adapter onto the in-process simulated bus."""

    def __init__(self, hub: SimCanHub, channel: str = "sim"):
        self.hub = hub
        self._queue: collections.deque[can.Message] = collections.deque()
        self._ready = threading.Condition()
        self._pending_error: str | None = None
        self._bus_off = False
        super().__init__(channel=channel)
        hub.adapters.append(self)

    def inject_receive_error(self, text: str = "simulated receive error") -> None:
        self._pending_error = text

    def set_bus_off(self, bus_off: bool) -> None:
        self._bus_off = bus_off

    @property
    def bus_off(self) -> bool:
        return self._bus_off or self.hub.bus_off

    def deliver(self, msg: can.Message) -> None:
        with self._ready:
            self._queue.append(msg)
            self._ready.notify()

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self.bus_off:
            raise can.CanOperationError("simulated bus-off")
        self.hub.from_adapter(msg, sender=self)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """A poll (timeout 0) is one ``_recv_internal`` call, as python-can's ``recv`` makes it
        (with its truth test on the frame), without its
        clock reads and log call on every frame; anything else is python-can's own."""
        if timeout == 0 and self._filters is None:
            msg = self._recv_internal(timeout)[0]
            return msg if msg else None
        return super().recv(timeout)

    def _recv_internal(self, timeout: float | None):
        if self._pending_error is not None:
            text, self._pending_error = self._pending_error, None
            raise can.CanOperationError(text)
        if self.bus_off:
            # as socketcan reports it (linux/can/error.h): CAN_ERR_BUSOFF in the id
            return can.Message(arbitration_id=0x040, is_error_frame=True, dlc=8, data=bytes(8),
                               timestamp=self.hub.now()), False
        if not timeout:  # polled from the tick: no lock needed, deque pops are atomic
            return (self._queue.popleft() if self._queue else None), False
        with self._ready:
            if not self._queue and timeout:
                self._ready.wait(timeout)
            if self._queue:
                return self._queue.popleft(), False
        return None, False

    def shutdown(self) -> None:
        if self in self.hub.adapters:
            self.hub.adapters.remove(self)
        super().shutdown()
