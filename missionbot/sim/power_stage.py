"""The simulated controller's CiA 402 power state machine, as the device runs it: a controlword
arrives, the state moves. Written from CiA 402 itself, not from the driver's table."""
from __future__ import annotations

NOT_READY, DISABLED, READY = "NotReadyToSwitchOn", "SwitchOnDisabled", "ReadyToSwitchOn"
SWITCHED_ON, ENABLED, QUICK_STOP = "SwitchedOn", "OperationEnabled", "QuickStopActive"
FAULT_REACTION, FAULT = "FaultReactionActive", "Fault"

# what the device reports (bits 0-3, 5, 6; bit 4 'voltage enabled' and 9 'remote' added by the device)
STATUS_BITS = {NOT_READY: 0x0000, DISABLED: 0x0040, READY: 0x0021, SWITCHED_ON: 0x0023, ENABLED: 0x0027,
               QUICK_STOP: 0x0007, FAULT_REACTION: 0x000F, FAULT: 0x0008}
POWERED = (SWITCHED_ON, ENABLED, QUICK_STOP)  # the power stage is on


def next_state(state: str, controlword: int, previous: int) -> str:
    """CiA 402 device control: the state after ``controlword`` arrives in ``state``."""
    if state in (FAULT, FAULT_REACTION):
        return DISABLED if state == FAULT and controlword & 0x80 and not previous & 0x80 else state  # 15
    if state == NOT_READY:
        return state
    if not controlword & 0x02:  # disable voltage: 7, 9, 10, 12
        return DISABLED
    if not controlword & 0x04:  # quick stop
        return QUICK_STOP if state == ENABLED else DISABLED if state in (READY, SWITCHED_ON) else state
    low = controlword & 0x0F
    if low in (0x06, 0x0E):  # shutdown: 2, 6, 8
        return READY if state in (DISABLED, SWITCHED_ON, ENABLED) else state
    if low == 0x07:  # switch on (3), or disable operation (5)
        return SWITCHED_ON if state in (READY, ENABLED) else state
    if low == 0x0F:  # enable operation: 4 (and 3+4 from ready), 16
        return ENABLED if state in (READY, SWITCHED_ON, ENABLED, QUICK_STOP) else state
    return state
