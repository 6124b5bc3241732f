"""Which CAN rates and timeouts can work together, and why not when they cannot.

The tick sends every command frame and the master heartbeat, and sees what arrived only when it
pumps the bus: each watch therefore has one tick less than its nominal time. These checks refuse
a robot config whose watches would trip on a healthy bus, or never let it be healthy."""
from __future__ import annotations

import math

CONTROLLER_RPDO_TIMEOUT_MS = 500  # Gen4 0x5902 scheme 2: inhibit drive after this long without an RPDO
RPDO_TIMEOUT_SCHEMES = (0, 2)


def check_can_timing(can) -> tuple[str, str] | None:
    """(field, reason) for the first thing that cannot work, or None."""
    if not can.tpdo_periods_ms or len(can.tpdo_periods_ms) > 3 or \
            not all(isinstance(p, int) and 1 <= p <= 65535 for p in can.tpdo_periods_ms):
        return "tpdo_periods_ms", "one to three event timers in ms (TPDO1 feedback, TPDO2, TPDO3), each 1..65535"
    if can.rpdo_timeout_scheme not in RPDO_TIMEOUT_SCHEMES:
        return "rpdo_timeout_scheme", f"must be one of {RPDO_TIMEOUT_SCHEMES} (0 none, 2 inhibit drive)"
    if not can.enable_timeout_s > 0:
        return "enable_timeout_s", "must be positive"
    tick_ms = 1000.0 / can.command_rate_hz
    if can.heartbeat_consumer_ms - tick_ms <= can.node_heartbeat_ms:
        return "command_rate_hz", (
            f"{can.command_rate_hz:g} Hz: a tick of {tick_ms:.0f} ms leaves {can.heartbeat_consumer_ms - tick_ms:.0f} ms "
            f"of heartbeat_consumer_ms ({can.heartbeat_consumer_ms}) for a node heartbeat every "
            f"{can.node_heartbeat_ms} ms: the nodes would never be healthy; raise the rate or the consumer time")
    beat_ms = math.ceil(can.master_heartbeat_ms / tick_ms - 1e-9) * tick_ms  # sent from the tick
    if beat_ms >= can.controller_consumer_ms:
        return "controller_consumer_ms", (
            f"our heartbeat goes out every {beat_ms:.0f} ms (master_heartbeat_ms {can.master_heartbeat_ms} "
            f"at {can.command_rate_hz:g} Hz): the controllers' {can.controller_consumer_ms} ms watch would trip")
    if can.rpdo_timeout_scheme == 2 and 2 * tick_ms >= CONTROLLER_RPDO_TIMEOUT_MS:
        return "command_rate_hz", (
            f"{can.command_rate_hz:g} Hz: with rpdo_timeout_scheme 2 the controllers stop after "
            f"{CONTROLLER_RPDO_TIMEOUT_MS} ms without a command; one lost frame at a {tick_ms:.0f} ms tick trips it")
    if can.feedback_timeout_ms <= tick_ms + can.tpdo_periods_ms[0]:
        return "feedback_timeout_ms", (
            f"{can.feedback_timeout_ms} ms: feedback comes every {can.tpdo_periods_ms[0]} ms and is seen up to a "
            f"{tick_ms:.0f} ms tick later; it must exceed {tick_ms + can.tpdo_periods_ms[0]:.0f} ms")
    return None
