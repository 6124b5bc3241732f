"""One struct for a whole PDO, built from canopen's mapping and canopen's own per-type structs.

canopen encodes and decodes a PDO variable by variable (bit offsets, logging, a lookup per
access): general, but it was a third of the drive's time at 20 Hz. For a byte-aligned mapping of
plain integer types the frame is those types back to back, so one ``struct`` does it; anything
else (bit fields, 24-bit types) returns None and stays with canopen's per-variable path."""
from __future__ import annotations

import logging
import struct

logger = logging.getLogger(__name__)


class PdoLayout:
    def __init__(self, keys: list[tuple[int, int]], packer: struct.Struct):
        self.keys = keys  # (index, subindex) in frame order
        self.packer = packer

    def unpack(self, data: bytes | bytearray) -> dict[tuple[int, int], int]:
        return dict(zip(self.keys, self.packer.unpack_from(data)))

    def pack(self, *values: int) -> bytearray:
        return bytearray(self.packer.pack(*values))


def pdo_layout(pdo_map) -> PdoLayout | None:
    """The layout of a configured canopen ``PdoMap``, or None where one struct cannot carry it."""
    fmt, keys, offset = "<", [], 0
    for var in pdo_map:
        od = var.od
        packer = od.STRUCT_TYPES.get(od.data_type)
        if not isinstance(packer, struct.Struct) or var.offset != offset or var.length != packer.size * 8:
            logger.debug("%s: no single-struct layout at 0x%04X:%d", pdo_map.name, var.index, var.subindex)
            return None
        fmt += packer.format.lstrip("<")
        keys.append((var.index, var.subindex))
        offset += var.length
    return PdoLayout(keys, struct.Struct(fmt)) if keys else None
