"""The simulated controller's own object dictionary, read from its EDS (an INI file, CiA 306)
with the standard library: each entry's data type, access and default, values kept as the
little-endian bytes the bus carries. Shares nothing with the driver's object dictionary."""
from __future__ import annotations

import configparser
import functools
import logging
import os
import re
import struct
from dataclasses import dataclass

logger = logging.getLogger(__name__)

# CiA 301 basic data types: code → struct format (None: a byte string)
FORMATS = {0x0001: "<?", 0x0002: "<b", 0x0003: "<h", 0x0004: "<i", 0x0005: "<B", 0x0006: "<H", 0x0007: "<I",
           0x0008: "<f", 0x0009: None, 0x000A: None, 0x000F: None}
VAR, ARRAY, RECORD = 0x7, 0x8, 0x9


class OdError(KeyError):
    """No such object (``sub`` is None) or no such sub-index."""

    def __init__(self, index: int, sub: int | None):
        super().__init__(f"0x{index:04X}" + ("" if sub is None else f":{sub}"))
        self.index, self.sub = index, sub


@dataclass(frozen=True)
class Entry:
    index: int
    sub: int
    name: str
    data_type: int
    access: str  # ro, wo, rw, rww, rwr, const
    default: bytes
    mappable: bool

    @property
    def fmt(self) -> str | None:
        return FORMATS.get(self.data_type)

    @property
    def bits(self) -> int:
        return 8 * (struct.calcsize(self.fmt) if self.fmt else len(self.default))

    def encode(self, value) -> bytes:
        if self.fmt is None:
            return value if isinstance(value, bytes) else str(value).encode("latin-1")
        if self.fmt[-1] in "bhiBHI":
            bits = 8 * struct.calcsize(self.fmt)
            value = int(value)
            value = value & ((1 << bits) - 1) if self.fmt[-1] in "BHI" else max(-(1 << bits - 1), min((1 << bits - 1) - 1, value))
        return struct.pack(self.fmt, value)

    def decode(self, data: bytes):
        if self.fmt is None:
            return bytes(data)
        return struct.unpack(self.fmt, bytes(data).ljust(struct.calcsize(self.fmt), b"\0")[:struct.calcsize(self.fmt)])[0]


def _number(text: str, node_id: int) -> int:
    text = text.strip().replace("$NODEID", str(node_id))
    total = 0
    for term in re.split(r"\+", text):
        term = term.strip()
        total += int(term, 0) if term else 0
    return total


@functools.lru_cache(maxsize=16)
def _parse(path: str, _mtime_ns: int, node_id: int) -> dict[tuple[int, int], Entry]:
    eds = configparser.ConfigParser(interpolation=None, strict=False)
    eds.optionxform = str
    eds.read(path, encoding="utf-8")
    entries: dict[tuple[int, int], Entry] = {}
    for section in eds.sections():
        match = re.fullmatch(r"([0-9A-Fa-f]{4})(?:sub([0-9A-Fa-f]+))?", section)
        if not match:
            continue
        s = eds[section]
        if int(s.get("ObjectType", "0x7"), 0) != VAR or "DataType" not in s:
            continue  # a record or array header: its entries are the subN sections
        index, sub = int(match.group(1), 16), int(match.group(2) or "0", 16)
        data_type = int(s["DataType"], 0)
        raw = s.get("DefaultValue", "")
        if FORMATS.get(data_type) is None:
            default = raw.encode("latin-1")
        else:
            probe = Entry(index, sub, "", data_type, "", b"", False)
            default = probe.encode(float(raw) if data_type == 0x0008 else _number(raw or "0", node_id))
        entries[(index, sub)] = Entry(index, sub, s.get("ParameterName", section), data_type,
                                      s.get("AccessType", "rw").lower(), default, s.get("PDOMapping", "0") == "1")
    return entries


class ObjectDictionary:
    def __init__(self, eds_path: str | os.PathLike, node_id: int):
        path = os.fspath(eds_path)
        self.entries = _parse(path, os.stat(path).st_mtime_ns, node_id)
        self.indices = {index for index, _ in self.entries}
        self.values: dict[tuple[int, int], bytes] = {}
        self.factory_reset()

    def factory_reset(self) -> None:
        self.values = {key: entry.default for key, entry in self.entries.items()}

    def entry(self, index: int, sub: int) -> Entry:
        try:
            return self.entries[(index, sub)]
        except KeyError:
            raise OdError(index, None if index not in self.indices else sub) from None

    def get(self, index: int, sub: int = 0):
        return self.entry(index, sub).decode(self.values[(index, sub)])

    def set(self, index: int, sub: int, value) -> None:
        self.values[(index, sub)] = self.entry(index, sub).encode(value)
