"""The device end of a pseudo-terminal, with pyserial's read/write/in_waiting: a simulated
serial device that a host opens at ``path`` exactly as it would a USB-serial adapter."""
from __future__ import annotations

import os
import tty


class PtyPort:
    def __init__(self):
        self._fd, self._host_fd = os.openpty()
        tty.setraw(self._host_fd)
        os.set_blocking(self._fd, False)
        self.path = os.ttyname(self._host_fd)
        self.dropped = 0
        self._pending = b""

    @property
    def in_waiting(self) -> int:
        if not self._pending:
            try:
                self._pending = os.read(self._fd, 4096)
            except (BlockingIOError, OSError):
                return 0
        return len(self._pending)

    def read(self, size: int = 1) -> bytes:
        self.in_waiting
        data, self._pending = self._pending[:size], self._pending[size:]
        return data

    def write(self, data: bytes) -> int:
        try:
            return os.write(self._fd, data)
        except (BlockingIOError, OSError):
            self.dropped += 1  # nobody is reading: a real device's bytes fall on the floor too
            return 0

    def close(self) -> None:
        for fd in (self._fd, self._host_fd):
            try:
                os.close(fd)
            except OSError:
                pass
