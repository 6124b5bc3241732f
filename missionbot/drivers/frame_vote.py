"""Two consecutive frames must agree before a change is acted on.

A serial CAN adapter's ASCII line (slcan) carries no checksum, so one flipped bit can turn an
Operational heartbeat into "Stopped", a statusword into "Fault" or a TPDO into an EMCY. Each such
reading is held as pending: the next frame of the same kind either agrees (the change is real
and acted on) or does not (the first was garbled: counted, dropped). While an NMT change or an
EMCY is pending the node is suspect, which keeps every wheel at zero for that moment (all wheels
or none) without latching anything."""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Generic, TypeVar

logger = logging.getLogger(__name__)

T = TypeVar("T")
_NOTHING = object()


@dataclass
class Vote(Generic[T]):
    """One quantity read from a stream of frames; ``confirmed`` is what the master acts on."""

    name: str
    pending: object = _NOTHING
    unconfirmed: int = 0  # readings the next frame contradicted (it read what the master believed)

    @property
    def suspect(self) -> bool:
        return self.pending is not _NOTHING

    def clear(self) -> None:
        self.pending = _NOTHING

    def offer(self, value: T, confirmed: T) -> bool:
        """A frame reads ``value`` while the master believes ``confirmed``: True when this frame
        and the one before it agree on a change (act on it now)."""
        if value == confirmed:
            self._drop()
            return False
        if self.pending is not _NOTHING and self.pending == value:
            self.pending = _NOTHING
            return True
        self.pending = value  # a first reading, or a second change (a fault reaction ending in Fault): the next frame decides
        return False

    def _drop(self) -> None:
        if self.pending is not _NOTHING:
            self.unconfirmed += 1
            logger.info("%s: a single frame read %s, the next did not agree: ignored", self.name, self.pending)
            self.pending = _NOTHING
