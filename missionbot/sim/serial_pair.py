"""An in-memory serial cable: two ends with pyserial's read/write/in_waiting, one per direction.

pyserial's ``loop://`` echoes a port's writes back to itself, but queues them byte by byte and a
device that also listens (the IMU) needs a cable with two ends anyway."""
from __future__ import annotations

import threading


class _End:
    def __init__(self, lock: threading.Lock):
        self._rx = bytearray()
        self._lock = lock
        self.peer: "_End | None" = None
        self.is_open = True

    @property
    def in_waiting(self) -> int:
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        with self._lock:
            data = bytes(self._rx[:size])
            del self._rx[:size]
        return data

    def write(self, data: bytes) -> int:
        with self._lock:
            self.peer._rx.extend(data)
        return len(data)

    def close(self) -> None:
        self.is_open = False


def serial_pair() -> tuple[_End, _End]:
    lock = threading.Lock()
    a, b = _End(lock), _End(lock)
    a.peer, b.peer = b, a
    return a, b
