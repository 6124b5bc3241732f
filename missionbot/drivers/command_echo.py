"""The command as the controller received it, compared with the commands sent.

TPDO4 maps the controller's received target velocity (0x60FF) and controlword (0x6040) back to
the master. An echo that matches none of the last few frames sent means the controller acts on a
command the master never gave (a corrupted line, a stale adapter queue): a fault, once two
consecutive echoes agree on it (one garbled echo on the way back is counted, not acted on)."""
from __future__ import annotations

import collections
import logging
from dataclasses import dataclass, field

logger = logging.getLogger(__name__)

HISTORY = 4  # frames sent that an echo may still show: the tick's, and the delay of a slow adapter


@dataclass
class CommandEcho:
    name: str
    sent: collections.deque = field(default_factory=lambda: collections.deque(maxlen=HISTORY))
    armed: bool = False  # an echo has matched since the node started: before that it may show an SDO's value
    pending: tuple[int, int] | None = None
    mismatches: int = 0  # echoes that matched nothing (single ones included)
    checked: int = 0

    def restart(self) -> None:
        """Configured and started (again): earlier frames say nothing of what it holds now."""
        self.sent.clear()
        self.armed, self.pending = False, None

    def record(self, controlword: int, target_rpm: int) -> None:
        self.sent.append((controlword & 0xFFFF, int(target_rpm)))

    def heard(self, target_rpm: int, controlword: int) -> tuple[int, int] | None:
        """An echo arrived: the (controlword, target) the controller acts on, when it is confirmed
        to be none the master sent; else None."""
        echo = (controlword & 0xFFFF, int(target_rpm))
        self.checked += 1
        if echo in self.sent:
            self.armed, self.pending = True, None
            return None
        if not self.armed or not self.sent:
            return None
        self.mismatches += 1
        if self.pending == echo:
            self.pending = None
            return echo
        self.pending = echo
        return None
