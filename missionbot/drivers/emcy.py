"""CANopen emergency messages decoded: CiA error code, error register, Sevcon fault id and text."""
from __future__ import annotations

from canopen.emcy import EmcyError

from missionbot.drivers.gen4_objects import sevcon_fault_text
from missionbot.messages import EmcyReport

_REGISTER_BITS = ["generic", "current", "voltage", "temperature", "communication", "profile", "reserved",
                  "manufacturer"]


def register_text(register: int) -> str:
    names = [name for bit, name in enumerate(_REGISTER_BITS) if register & (1 << bit)]
    return "+".join(names) or "none"


def decode_emcy(node_id: int, error: EmcyError, now: float) -> EmcyReport:
    fault_id = int.from_bytes(bytes(error.data[0:2]), "little") if len(error.data) >= 2 else None
    if error.code == 0:
        text = "error reset / no error"
    else:
        description = error.get_desc() or "unknown error class"
        text = f"EMCY 0x{error.code:04X} ({description}), register {register_text(error.register)}"
        if fault_id:
            text += f", Sevcon 0x{fault_id:04X}: {sevcon_fault_text(fault_id)}"
    return EmcyReport(node_id, now, error.code, error.register, fault_id or None, text, bytes(error.data))
