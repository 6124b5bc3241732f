"""A controller's NMT state as the master sees it (heartbeat, boot-up, our own commands)."""
from __future__ import annotations

import logging

from missionbot.fsm.tables import make_machine, mermaid

logger = logging.getLogger(__name__)

UNKNOWN = "Unknown"
RESETTING = "Resetting"
PRE_OPERATIONAL = "PreOperational"
OPERATIONAL = "Operational"
STOPPED = "Stopped"
LOST = "Lost"

STATES = [UNKNOWN, RESETTING, PRE_OPERATIONAL, OPERATIONAL, STOPPED, LOST]
_HEARD = [UNKNOWN, PRE_OPERATIONAL, OPERATIONAL, STOPPED, LOST]

TRANSITIONS = [
    {"trigger": "reset_sent", "source": STATES, "dest": RESETTING},
    {"trigger": "boot_up", "source": STATES, "dest": PRE_OPERATIONAL},
    {"trigger": "heard_pre_operational", "source": [s for s in _HEARD if s != PRE_OPERATIONAL],
     "dest": PRE_OPERATIONAL},
    {"trigger": "heard_operational", "source": [s for s in _HEARD if s != OPERATIONAL], "dest": OPERATIONAL},
    {"trigger": "heard_stopped", "source": [s for s in _HEARD if s != STOPPED], "dest": STOPPED},
    {"trigger": "heartbeat_timeout", "source": [UNKNOWN, RESETTING, PRE_OPERATIONAL, OPERATIONAL, STOPPED],
     "dest": LOST},
]

# heartbeat state byte (CiA 301) -> trigger
HEARTBEAT_TRIGGER = {0x7F: "heard_pre_operational", 0x05: "heard_operational", 0x04: "heard_stopped"}
_TRIGGER_DEST = {"heard_pre_operational": PRE_OPERATIONAL, "heard_operational": OPERATIONAL,
                 "heard_stopped": STOPPED}


class NodeNmtState:
    def __init__(self, name: str):
        self.name = name
        self.machine = make_machine(self, STATES, TRANSITIONS, UNKNOWN)

    def heard(self, state_byte: int) -> bool:
        """A heartbeat arrived; returns True if it changed the state."""
        if state_byte == 0x00:
            self.boot_up()
            return True
        trigger = HEARTBEAT_TRIGGER.get(state_byte & 0x7F)
        if trigger is None or _TRIGGER_DEST[trigger] == self.state:
            return False
        if trigger not in self.machine.get_triggers(self.state):
            return False  # while resetting, a heartbeat sent before the reset is stale: only the boot-up counts
        self.trigger(trigger)
        return True


def diagram() -> str:
    return mermaid(STATES, TRANSITIONS, UNKNOWN, "controller NMT state (master's view)")
