"""What a CAN adapter's errors mean, and error storms told once.

Error frames are classified as socketcan (linux/can/error.h) encodes them in the arbitration id
and data byte 1: a controller warning or error-passive, bus-off, or restarted; anything else is a
bus error (a CRC, a stuffing, an ACK error). A full transmit queue (ENOBUFS) is its own kind: the
adapter works, the bus is only busy or nobody acknowledges."""
from __future__ import annotations

import enum
import errno
from dataclasses import dataclass, field

import can

CAN_ERR_CRTL, CAN_ERR_BUSOFF, CAN_ERR_RESTARTED = 0x004, 0x040, 0x100
CAN_ERR_CRTL_RX_WARNING, CAN_ERR_CRTL_TX_WARNING = 0x04, 0x08
CAN_ERR_CRTL_RX_PASSIVE, CAN_ERR_CRTL_TX_PASSIVE = 0x10, 0x20
EPISODE_QUIET_S = 1.0  # an error storm ends after this long without another error of its kind


class ErrorClass(enum.Enum):
    WARNING = "warning"
    PASSIVE = "passive"
    BUS_OFF = "bus-off"
    RESTARTED = "restarted"
    BUS_ERROR = "bus error"


def classify(msg: can.Message) -> ErrorClass:
    can_id = msg.arbitration_id
    if can_id & CAN_ERR_BUSOFF:
        return ErrorClass.BUS_OFF
    if can_id & CAN_ERR_RESTARTED:
        return ErrorClass.RESTARTED
    if can_id & CAN_ERR_CRTL and len(msg.data) > 1:
        status = msg.data[1]
        if status & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE):
            return ErrorClass.PASSIVE
        if status & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING):
            return ErrorClass.WARNING
    return ErrorClass.BUS_ERROR


def is_tx_queue_full(exc: BaseException) -> bool:
    """ENOBUFS, as python-can's socketcan raises it (an OSError, or a CanOperationError with its code)."""
    while exc is not None:
        if getattr(exc, "errno", None) == errno.ENOBUFS or getattr(exc, "error_code", None) == errno.ENOBUFS:
            return True
        exc = exc.__cause__ or exc.__context__
    return False


@dataclass
class Episodes:
    """Error storms, one report per kind and episode; every error is still counted."""

    quiet_s: float = EPISODE_QUIET_S
    _last: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)  # errors in the episode under way, per kind

    def begins(self, kind: str, now: float) -> bool:
        """Note one error; True when it opens a new episode (so it is to be reported)."""
        last = self._last.get(kind)
        self._last[kind] = now
        if last is None or now - last >= self.quiet_s:
            self.counts[kind] = 1
            return True
        self.counts[kind] = self.counts.get(kind, 0) + 1
        return False

    def active(self, kind: str, now: float) -> bool:
        last = self._last.get(kind)
        return last is not None and now - last < self.quiet_s
