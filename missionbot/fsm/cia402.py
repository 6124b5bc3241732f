"""CiA 402 power state machine, as a table.

The same table serves both ends: the drive driver follows a controller's statusword through it
and picks the controlword that leads on toward ``OperationEnabled``; the simulated controller
moves through it when a controlword arrives."""
from __future__ import annotations

import logging

from missionbot.fsm.tables import make_machine, mermaid, trigger_between

logger = logging.getLogger(__name__)

NOT_READY = "NotReadyToSwitchOn"
DISABLED = "SwitchOnDisabled"
READY = "ReadyToSwitchOn"
SWITCHED_ON = "SwitchedOn"
ENABLED = "OperationEnabled"
QUICK_STOP = "QuickStopActive"
FAULT_REACTION = "FaultReactionActive"
FAULT = "Fault"

STATES = [NOT_READY, DISABLED, READY, SWITCHED_ON, ENABLED, QUICK_STOP, FAULT_REACTION, FAULT]

# (trigger, source, dest), numbered as in CiA 402's power state diagram
TRANSITIONS = [
    {"trigger": "initialised", "source": NOT_READY, "dest": DISABLED},  # 1
    {"trigger": "shutdown", "source": [DISABLED, SWITCHED_ON, ENABLED], "dest": READY},  # 2, 6, 8
    {"trigger": "switch_on", "source": READY, "dest": SWITCHED_ON},  # 3
    {"trigger": "enable_operation", "source": [SWITCHED_ON, QUICK_STOP], "dest": ENABLED},  # 4, 16
    {"trigger": "disable_operation", "source": ENABLED, "dest": SWITCHED_ON},  # 5
    {"trigger": "disable_voltage", "source": [READY, SWITCHED_ON, ENABLED, QUICK_STOP], "dest": DISABLED},  # 7, 10, 9, 12
    {"trigger": "quick_stop", "source": [READY, SWITCHED_ON], "dest": DISABLED},  # 7, 10
    {"trigger": "quick_stop", "source": ENABLED, "dest": QUICK_STOP},  # 11
    {"trigger": "fault_detected", "source": [NOT_READY, DISABLED, READY, SWITCHED_ON, ENABLED, QUICK_STOP],
     "dest": FAULT_REACTION},  # 13
    {"trigger": "fault_reaction_done", "source": FAULT_REACTION, "dest": FAULT},  # 14
    {"trigger": "fault_reset", "source": FAULT, "dest": DISABLED},  # 15
]

CONTROLWORD = {
    "shutdown": 0x0006,
    "switch_on": 0x0007,
    "enable_operation": 0x000F,
    "disable_operation": 0x0007,
    "disable_voltage": 0x0000,
    "quick_stop": 0x0002,
    "fault_reset": 0x0080,
}

# the statusword a conformant device reports in each state (bit 4, voltage enabled, left out)
STATUSWORD = {
    NOT_READY: 0x0000, DISABLED: 0x0040, READY: 0x0021, SWITCHED_ON: 0x0023,
    ENABLED: 0x0027, QUICK_STOP: 0x0007, FAULT_REACTION: 0x000F, FAULT: 0x0008,
}

# CiA 402 statusword decoding: (mask, value) per state
_STATUS_PATTERNS = [
    (0x4F, 0x00, NOT_READY), (0x4F, 0x40, DISABLED), (0x6F, 0x21, READY), (0x6F, 0x23, SWITCHED_ON),
    (0x6F, 0x27, ENABLED), (0x6F, 0x07, QUICK_STOP), (0x4F, 0x0F, FAULT_REACTION), (0x4F, 0x08, FAULT),
]

# on the way up to OperationEnabled, the command to give in each state (None: wait)
_TOWARD_ENABLED = {
    NOT_READY: None, DISABLED: "shutdown", READY: "switch_on", SWITCHED_ON: "enable_operation",
    ENABLED: None, QUICK_STOP: "disable_voltage", FAULT_REACTION: None, FAULT: "fault_reset",
}
_TOWARD_DISABLED = {
    NOT_READY: None, DISABLED: None, READY: "disable_voltage", SWITCHED_ON: "disable_voltage",
    ENABLED: "disable_operation", QUICK_STOP: "disable_voltage", FAULT_REACTION: None, FAULT: None,
}


def decode_statusword(statusword: int) -> str | None:
    for mask, value, state in _STATUS_PATTERNS:
        if statusword & mask == value:
            return state
    return None


def commands_of_controlword(controlword: int, previous: int = 0) -> list[str]:
    """The device commands a controlword can mean (0x07 is 'switch on' or 'disable operation',
    by the state it arrives in). Fault reset acts on the rising edge of bit 7."""
    if controlword & 0x80:
        return ["fault_reset"] if not previous & 0x80 else []
    if not controlword & 0x02:
        return ["disable_voltage"]
    if controlword & 0x06 == 0x02:
        return ["quick_stop"]
    low = controlword & 0x0F
    if low == 0x06:
        return ["shutdown"]
    if low == 0x07:
        return ["switch_on", "disable_operation"]
    if low == 0x0F:
        return ["enable_operation"]
    return []


class PowerStateMachine:
    """One controller's CiA 402 power state."""

    def __init__(self, name: str, initial: str = NOT_READY):
        self.name = name
        self.machine = make_machine(self, STATES, TRANSITIONS, initial)
        self.unexpected_jumps = 0

    def apply(self, command: str) -> bool:
        """Device side: carry out a command if the table allows it from here."""
        if command in self.machine.get_triggers(self.state):
            self.trigger(command)
            return True
        return False

    def follow(self, observed: str) -> str | None:
        """Host side: move to the state a statusword reported; returns the trigger used."""
        if observed == self.state:
            return None
        trigger = trigger_between(self.machine, self.state, observed)
        if trigger is not None:
            self.trigger(trigger)
            return trigger
        # e.g. a fault reset and a fresh enable seen only at their end: the device is the truth
        self.unexpected_jumps += 1
        logger.info("%s: statusword jumped %s -> %s", self.name, self.state, observed)
        self.machine.set_state(observed)
        return None

    def command_toward(self, enabled: bool) -> int | None:
        """The controlword that moves one step toward operation enabled (or disabled)."""
        command = (_TOWARD_ENABLED if enabled else _TOWARD_DISABLED)[self.state]
        return None if command is None else CONTROLWORD[command]


def diagram() -> str:
    return mermaid(STATES, TRANSITIONS, NOT_READY, "CiA 402 power state")
