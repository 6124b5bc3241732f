"""The simulated controller's SDO server (CiA 301 §7.2.4): expedited and segmented download and
upload, abort codes. ``read(index, sub) → bytes`` and ``write(index, sub, bytes)`` raise
SdoAbort with the code a real device would send."""
from __future__ import annotations

import logging
import struct
from typing import Callable

logger = logging.getLogger(__name__)

ABORT_TOGGLE = 0x05030000
ABORT_COMMAND = 0x05040001
ABORT_WRITE_ONLY = 0x06010001
ABORT_READ_ONLY = 0x06010002
ABORT_NO_OBJECT = 0x06020000
ABORT_LENGTH = 0x06070010
ABORT_NO_SUBINDEX = 0x06090011
ABORT_LOCAL_CONTROL = 0x08000021
ABORT_DEVICE_STATE = 0x08000022


class SdoAbort(Exception):
    def __init__(self, code: int):
        super().__init__(f"SDO abort 0x{code:08X}")
        self.code = code


class SdoServer:
    def __init__(self, send: Callable[[bytes], None], read: Callable[[int, int], bytes],
                 write: Callable[[int, int, bytes], None]):
        self.send, self.read, self.write = send, read, write
        self._download: tuple | None = None  # index, sub, data, toggle, announced size (or None)
        self._upload: tuple[int, int, bytes, int] | None = None

    def _abort(self, index: int, sub: int, code: int) -> None:
        self._download = self._upload = None
        self.send(struct.pack("<BHBI", 0x80, index, sub, code))

    def on_request(self, data: bytes) -> None:
        if len(data) != 8:
            return  # not an SDO request at all: a device ignores it
        command = data[0]
        ccs = command >> 5
        index, sub = struct.unpack_from("<HB", data, 1)
        try:
            if ccs == 1:
                self._initiate_download(command, index, sub, data)
            elif ccs == 0:
                self._download_segment(command, data)
            elif ccs == 2:
                self._initiate_upload(index, sub)
            elif ccs == 3:
                self._upload_segment(command)
            elif ccs == 4:
                self._download = self._upload = None  # the client aborted
            else:
                raise SdoAbort(ABORT_COMMAND)
        except SdoAbort as abort:
            if self._download is not None and ccs == 0:
                index, sub = self._download[:2]
            elif self._upload is not None and ccs == 3:
                index, sub = self._upload[:2]
            self._abort(index, sub, abort.code)

    def _initiate_download(self, command: int, index: int, sub: int, data: bytes) -> None:
        expedited, sized = command & 0x02, command & 0x01
        if expedited:
            size = 4 - ((command >> 2) & 0x03) if sized else 4
            self.write(index, sub, bytes(data[4:4 + size]))
            self._download = None
        else:
            announced = struct.unpack_from("<I", data, 4)[0] if sized else None
            self._download = (index, sub, bytearray(), 0, announced)
        self.send(struct.pack("<BHB4x", 0x60, index, sub))

    def _download_segment(self, command: int, data: bytes) -> None:
        if self._download is None:
            raise SdoAbort(ABORT_COMMAND)
        index, sub, buffer, toggle, announced = self._download
        if (command >> 4) & 1 != toggle:
            raise SdoAbort(ABORT_TOGGLE)
        buffer.extend(data[1:8 - ((command >> 1) & 0x07)])
        if announced is not None and len(buffer) > announced:
            raise SdoAbort(ABORT_LENGTH)
        if command & 0x01:  # the last segment: acknowledged only once the write has succeeded
            if announced is not None and len(buffer) != announced:
                raise SdoAbort(ABORT_LENGTH)
            self.write(index, sub, bytes(buffer))  # an SdoAbort here is the answer instead
            self._download = None
        else:
            self._download = (index, sub, buffer, toggle ^ 1, announced)
        self.send(bytes([0x20 | (toggle << 4)]) + bytes(7))

    def _initiate_upload(self, index: int, sub: int) -> None:
        value = self.read(index, sub)
        if len(value) <= 4:
            self._upload = None
            self.send(struct.pack("<BHB", 0x43 | ((4 - len(value)) << 2), index, sub) + value.ljust(4, b"\0"))
        else:
            self._upload = (index, sub, value, 0)
            self.send(struct.pack("<BHBI", 0x41, index, sub, len(value)))

    def _upload_segment(self, command: int) -> None:
        if self._upload is None:
            raise SdoAbort(ABORT_COMMAND)
        index, sub, rest, toggle = self._upload
        if (command >> 4) & 1 != toggle:
            raise SdoAbort(ABORT_TOGGLE)
        chunk, rest = rest[:7], rest[7:]
        last = not rest
        self.send(bytes([(toggle << 4) | ((7 - len(chunk)) << 1) | int(last)]) + chunk.ljust(7, b"\0"))
        self._upload = None if last else (index, sub, rest, toggle ^ 1)
