"""A simulated Sevcon Gen4 in slave mode: a CANopen slave on the simulated bus.

Object dictionary from the EDS in robots/ and canopen's SDO server (LocalNode); NMT slave with
boot-up and heartbeat producer; PDO mapping honoured as written over SDO; CiA 402 power state
from the shared table; RPDO timeout (0x5902) and master-heartbeat consumer (0x1016), both going
neutral with an EMCY; contactor outputs 0x6C11; injectable faults."""
from __future__ import annotations

import logging
import struct
from dataclasses import dataclass

import can
import canopen
from canopen.sdo.exceptions import SdoAbortedError

from .. import gen4_objects as g4
from ..config import Geometry, SimMotorConfig
from ..fsm import cia402
from .bus import SimCanHub
from .motor import DriveTrain

logger = logging.getLogger(__name__)

NMT_INITIALISING, NMT_STOPPED, NMT_OPERATIONAL, NMT_PRE_OPERATIONAL = 0x00, 0x04, 0x05, 0x7F
NMT_COMMAND_STATE = {1: NMT_OPERATIONAL, 2: NMT_STOPPED, 128: NMT_PRE_OPERATIONAL}
NMT_RESET_NODE, NMT_RESET_COMMUNICATION = 129, 130
OVERTEMPERATURE_C = 90.0
ABORT_LOCKED = 0x08000022  # cannot be stored because of the present device state
ABORT_LOCAL_CONTROL = 0x08000021
ABORT_MAPPING_WHILE_VALID = 0x08000022
PDO_INVALID = 0x80000000


class _HubNetwork(canopen.Network):
    """canopen's Network for the simulated slave: sends go onto the simulated hub."""

    def __init__(self, hub: SimCanHub, owner: "SimGen4"):
        super().__init__(bus=None)
        self.hub = hub
        self.owner = owner

    def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
        if self.owner.silent:
            return
        msg = can.Message(arbitration_id=can_id, data=bytes(data), is_extended_id=False, is_remote_frame=remote)
        self.owner.frames_sent += 1
        self.hub.from_device(msg, sender=self.owner.on_frame)


@dataclass
class _Pdo:
    cob_id: int
    valid: bool
    entries: list  # [(index, subindex, bytes)]
    event_ms: int = 0
    next_due: float = 0.0
    struct_fmt: str = ""


@dataclass
class SimGen4Faults:
    heartbeat_stopped: bool = False  # producer silent (node alive otherwise)
    locked_mapping: bool = False  # PDO mapping writes refused (access level too low)
    tpdo_stopped: bool = False  # feedback stops while heartbeats go on
    forced_disabled: bool = False  # an interlock: Switch On Disabled, no EMCY, enable refused


_TYPE_FMT = {1: "B", 2: "b", 3: "h", 4: "i", 5: "B", 6: "H", 7: "I"}


class SimGen4:
    def __init__(self, name: str, node_id: int, eds_path: str, hub: SimCanHub, geometry: Geometry,
                 params: SimMotorConfig, current_limit_a: float):
        self.name = name
        self.node_id = node_id
        self.hub = hub
        self.silent = False
        self.frames_sent = 0
        self.faults = SimGen4Faults()
        self.local = canopen.LocalNode(node_id, g4.object_dictionary(eds_path, node_id))
        self.network = _HubNetwork(hub, self)
        self.network.add_node(self.local)
        # NMT and the heartbeat are handled here on the sim clock, not by canopen's thread-based slave
        self.network.unsubscribe(0, self.local.nmt.on_command)
        self.local._write_callbacks.remove(self.local.nmt.on_write)
        self.local.add_read_callback(self._read_live)
        self.local.add_write_callback(self._on_write)
        self.power = cia402.PowerStateMachine(f"sim-{name}")
        self.drive = DriveTrain(geometry, params, current_limit_a)
        self.nmt_state = NMT_INITIALISING
        self.powered = False
        self._heartbeat_ms = 0
        self._next_heartbeat = 0.0
        self._consumer_node = 0
        self._consumer_ms = 0
        self._master_heard_at: float | None = None
        self._last_rpdo_at: float | None = None
        self._controlword = 0
        self.target_rpm = 0
        self.outputs = {1: g4.CONTACTOR_ON, 2: 0, 3: 0}
        self.error_register = 0
        self.error_history: list[int] = []
        self.fault_log: list[tuple[float, int]] = []  # (sim time, Sevcon fault id), for tests
        self.rpdos: dict[int, _Pdo] = {}
        self.tpdos: dict[int, _Pdo] = {}
        self.now = 0.0
        self.last_heartbeat_sent: float | None = None
        self.rpdo_count = 0
        self._rx_dispatch: dict[int, callable] = {}
        self._pdos_stale = True

    # -- power and NMT ---------------------------------------------------------------------
    def power_on(self, now: float) -> None:
        self.powered = True
        self._reset(now, application=True)

    def _reset(self, now: float, application: bool) -> None:
        self.nmt_state = NMT_INITIALISING
        if application:
            self.local.data_store.clear()
            self.power.machine.set_state(cia402.NOT_READY)
            self.target_rpm = 0
            self.error_history.clear()
            self.error_register = 0
        self._master_heard_at = None
        self._last_rpdo_at = None
        self._heartbeat_ms = self._od_int(g4.HEARTBEAT_PRODUCER, 0)
        self._rpdo_timeout_scheme = self._od_int(g4.RPDO_TIMEOUT_SCHEME, 0)
        self._load_consumer()
        self._compile_pdos()
        self._boot(now)

    def _boot(self, now: float) -> None:
        """Boot-up at once: the simulated clock stands still while the master waits for it."""
        self.network.send_message(0x700 + self.node_id, b"\x00")
        self.nmt_state = NMT_PRE_OPERATIONAL
        self._next_heartbeat = now + self._heartbeat_ms / 1000.0
        if self.power.state == cia402.NOT_READY:
            self.power.apply("initialised")

    def _od_int(self, index: int, sub: int) -> int:
        obj = self.local.object_dictionary[index]
        if isinstance(obj, canopen.objectdictionary.ODVariable):
            var = obj
        else:
            var = obj[sub]
        return var.decode_raw(self.local.get_data(index, sub))

    def _load_consumer(self) -> None:
        entry = self._od_int(g4.HEARTBEAT_CONSUMER, 1)
        self._consumer_node = (entry >> 16) & 0x7F
        self._consumer_ms = entry & 0xFFFF

    def _refresh_pdos(self) -> None:
        if self._pdos_stale:
            self._compile_pdos()

    def _compile_pdos(self) -> None:
        """The PDOs as the object dictionary now defines them (after the writes of a bring-up,
        once: not after each of its many SDO writes)."""
        self._pdos_stale = False
        for number in (1, 2):
            self.rpdos[number] = self._read_pdo(0x1400 + number - 1, 0x1600 + number - 1)
        for number in (1, 2, 3):
            self.tpdos[number] = self._read_pdo(0x1800 + number - 1, 0x1A00 + number - 1)
        self._rx_dispatch = {p.cob_id: p for p in self.rpdos.values() if p.valid}

    def _read_pdo(self, comm: int, mapping: int) -> _Pdo:
        cob = self._od_int(comm, 1)
        event_ms = self._od_int(comm, 5) if 5 in self.local.object_dictionary[comm] else 0
        entries = []
        fmt = "<"
        for sub in range(1, self._od_int(mapping, 0) + 1):
            value = self._od_int(mapping, sub)
            index, subindex, bits = value >> 16, (value >> 8) & 0xFF, value & 0xFF
            obj = self.local.object_dictionary[index]
            var = obj if isinstance(obj, canopen.objectdictionary.ODVariable) else obj[subindex]
            entries.append((index, subindex, bits // 8))
            fmt += _TYPE_FMT[var.data_type]
        return _Pdo(cob & 0x7FF, not cob & PDO_INVALID, entries, event_ms, 0.0, fmt)

    def on_frame(self, msg: can.Message) -> None:
        if not self.powered or msg.is_error_frame:
            return
        can_id = msg.arbitration_id
        if can_id == 0:
            if len(msg.data) >= 2 and msg.data[1] in (0, self.node_id):
                self._nmt_command(msg.data[0])
        elif can_id == 0x600 + self.node_id:
            if self.nmt_state != NMT_STOPPED:
                self.network.notify(can_id, msg.data, msg.timestamp)
        else:
            self._refresh_pdos()
            if can_id in self._rx_dispatch:
                if self.nmt_state == NMT_OPERATIONAL:
                    self._receive_rpdo(self._rx_dispatch[can_id], msg.data)
            elif can_id == 0x700 + self._consumer_node and self._consumer_ms:
                self._master_heard_at = self.hub.now()  # the bus clock: frames arrive between ticks too

    def _nmt_command(self, command: int) -> None:
        if command in (NMT_RESET_NODE, NMT_RESET_COMMUNICATION):
            self._reset(self.now, application=command == NMT_RESET_NODE)
        elif command in NMT_COMMAND_STATE and self.nmt_state != NMT_INITIALISING:
            self.nmt_state = NMT_COMMAND_STATE[command]
            if self.nmt_state == NMT_OPERATIONAL:
                self._last_rpdo_at = self.hub.now()
            logger.debug("%s: NMT state 0x%02X", self.name, self.nmt_state)

    def _receive_rpdo(self, pdo: _Pdo, data: bytes) -> None:
        offset = 0
        self._last_rpdo_at = self.hub.now()
        self.rpdo_count += 1
        for index, sub, size in pdo.entries:
            if offset + size > len(data):
                return
            self.local.set_data(index, sub, bytes(data[offset:offset + size]))
            offset += size

    # -- object dictionary hooks ----------------------------------------------------------
    def _read_live(self, index: int, subindex: int, od) -> int | None:
        d = self.drive
        if index == g4.STATUSWORD:
            return cia402.STATUSWORD[self.power.state] | 0x0200 | (0x10 if self.outputs[1] else 0)
        if index == g4.VELOCITY_ACTUAL:
            return int(round(d.rpm))
        if index == g4.MOTOR_CURRENTS and subindex in (g4.IQ_SUB, g4.ID_SUB):
            return int(round((d.iq if subindex == g4.IQ_SUB else d.id) / g4.CURRENT_SCALE))
        if index == g4.BATTERY:
            return {
                g4.BATTERY_VOLTAGE_SUB: int(round(self.drive.params.battery_voltage_v / g4.VOLTAGE_SCALE)),
                g4.BATTERY_CURRENT_SUB: int(round(d.battery_current / g4.CURRENT_SCALE)),
                g4.CAPACITOR_VOLTAGE_SUB: int(round(d.capacitor_voltage / g4.VOLTAGE_SCALE)),
                g4.HEATSINK_SUB: int(round(max(-128, min(127, d.heatsink_temperature)))),
            }.get(subindex)
        if index == g4.MODES_DISPLAY:
            return g4.VELOCITY_MODE
        if index == 0x1001:
            return self.error_register
        if index == 0x1003:
            if subindex == 0:
                return len(self.error_history)
            return self.error_history[subindex - 1] if subindex <= len(self.error_history) else 0
        if index == g4.CONTACTOR_OUTPUTS and subindex in self.outputs:
            return self.outputs[subindex]
        if index == g4.ACCESS_LEVEL and subindex == 1:
            return 1 if self.faults.locked_mapping else 4
        return None

    def _on_write(self, index: int, subindex: int, od, data: bytes) -> None:
        value = od.decode_raw(data)
        if 0x1400 <= index <= 0x1BFF and self.faults.locked_mapping:
            raise SdoAbortedError(ABORT_LOCKED)
        if 0x1600 <= index <= 0x1603 or 0x1A00 <= index <= 0x1A03:
            comm = index - 0x200
            if subindex and not self._od_int(comm, 1) & PDO_INVALID:
                raise SdoAbortedError(ABORT_MAPPING_WHILE_VALID)
        if index == g4.CONTROLWORD:
            if self.faults.forced_disabled:
                self._controlword = value
                return  # the interlock is open: no command leaves Switch On Disabled
            if value == self._controlword:
                return  # the same word every RPDO: nothing new to do
            for command in cia402.commands_of_controlword(value, self._controlword):
                if self.power.apply(command):
                    break
            self._controlword = value
        elif index == g4.TARGET_VELOCITY:
            self.target_rpm = value
        elif index == g4.RPDO_TIMEOUT_SCHEME:
            self._rpdo_timeout_scheme = value
        elif index == g4.HEARTBEAT_PRODUCER:
            self._heartbeat_ms = value
            self._next_heartbeat = self.now
        elif index == g4.CONTACTOR_OUTPUTS:
            if subindex == g4.LINE_CONTACTOR_OUTPUT:
                raise SdoAbortedError(ABORT_LOCAL_CONTROL)
            self.outputs[subindex] = value
        if index == g4.HEARTBEAT_CONSUMER or 0x1400 <= index <= 0x1BFF:
            self.local.data_store.setdefault(index, {})[subindex] = bytes(data)
            self._load_consumer()
            self._pdos_stale = True

    # -- faults ---------------------------------------------------------------------------
    def force_disabled(self, on: bool) -> None:
        """An interlock opens (a seat switch, an enable input): the drive drops to Switch On
        Disabled without an EMCY and refuses to enable until it closes again."""
        self.faults.forced_disabled = on
        if on and self.power.state not in (cia402.FAULT, cia402.FAULT_REACTION):
            self.power.machine.set_state(cia402.DISABLED)
            self.target_rpm = 0

    def raise_fault(self, emcy_code: int, fault_id: int) -> None:
        if self.power.state in (cia402.FAULT, cia402.FAULT_REACTION):
            return
        self.power.trigger("fault_detected")
        self.error_register |= 0x01
        self.error_history.insert(0, (fault_id << 16) | emcy_code)
        self.fault_log.append((self.now, fault_id))
        del self.error_history[4:]
        logger.info("%s: fault %s", self.name, g4.sevcon_fault_text(fault_id))
        self.send_emcy(emcy_code, fault_id)

    def send_emcy(self, code: int, fault_id: int = 0) -> None:
        data = struct.pack("<HBH3x", code, self.error_register, fault_id)
        self.network.send_message(0x80 + self.node_id, data)

    def _clear_faults_on_reset(self) -> None:
        if self.power.state == cia402.DISABLED and self.error_register:
            self.error_register = 0
            self.error_history.clear()
            self.send_emcy(g4.EMCY_NO_ERROR)

    # -- the tick -------------------------------------------------------------------------
    def tick(self, now: float, dt: float) -> None:
        self.now = now
        if not self.powered:
            return
        if self.power.state == cia402.FAULT_REACTION:
            self.power.trigger("fault_reaction_done")
        self._clear_faults_on_reset()
        operational = self.nmt_state == NMT_OPERATIONAL
        self._watch(now, operational)
        enabled = operational and self.power.state == cia402.ENABLED
        braking = not enabled and abs(self.drive.rpm) > 1.0 and self.power.state != cia402.DISABLED
        holding = self.power.state in (cia402.NOT_READY, cia402.DISABLED)  # no torque: the brake is applied
        self.drive.step(self.target_rpm if enabled else 0.0, enabled or braking, dt, brake=holding)
        if self.drive.heatsink_temperature > OVERTEMPERATURE_C:
            self.raise_fault(g4.EMCY_DEVICE_TEMPERATURE, g4.FAULT_OVERTEMPERATURE)
        if self._heartbeat_ms and now >= self._next_heartbeat:
            self._next_heartbeat = max(self._next_heartbeat + self._heartbeat_ms / 1000.0, now)
            if not self.faults.heartbeat_stopped:
                self.network.send_message(0x700 + self.node_id, bytes([self.nmt_state]))
                self.last_heartbeat_sent = now
        if operational and not self.faults.tpdo_stopped:
            self._refresh_pdos()
            for pdo in self.tpdos.values():
                if pdo.valid and pdo.event_ms and now >= pdo.next_due:
                    pdo.next_due = max(pdo.next_due + pdo.event_ms / 1000.0, now)
                    self._send_tpdo(pdo)

    def _watch(self, now: float, operational: bool) -> None:
        enabled = self.power.state == cia402.ENABLED
        if (self._consumer_ms and self._master_heard_at is not None
                and now - self._master_heard_at > self._consumer_ms / 1000.0):
            self._master_heard_at = None  # one EMCY per loss; re-armed by the next heartbeat
            self.target_rpm = 0
            self.raise_fault(g4.EMCY_HEARTBEAT, g4.FAULT_MASTER_HEARTBEAT)
        if (self._rpdo_timeout_scheme == 2 and operational and enabled and self._last_rpdo_at is not None
                and now - self._last_rpdo_at > g4.RPDO_TIMEOUT_S):
            self.target_rpm = 0
            self.raise_fault(g4.EMCY_RPDO_TIMEOUT, g4.FAULT_RPDO_TIMEOUT)

    def _send_tpdo(self, pdo: _Pdo) -> None:
        values = []
        for index, sub, _size in pdo.entries:
            values.append(self._read_live(index, sub, None) if index >= 0x2000 else 0)
        try:
            data = struct.pack(pdo.struct_fmt, *values)
        except struct.error:  # a mapped object with no live value: send what the store holds
            data = b"".join(self.local.get_data(i, s) for i, s, _ in pdo.entries)
        self.network.send_message(pdo.cob_id, data)
