"""One Gen4 (or any CiA 402 velocity-mode controller) as the master drives it.

Configuration over SDO (heartbeats, mode, RPDO timeout, PDO mapping written or read back),
feedback decoded from TPDOs into typed readings, a per-node watchdog on the loop clock, and the
RPDO1 command frame built each tick."""
from __future__ import annotations

import functools
import logging
import threading

import canopen

from missionbot.drivers import gen4_objects as g4
from missionbot.config.robot import CanConfig, Geometry, NodeConfig
from missionbot.fsm import cia402, nmt
from missionbot.drivers.kinematics import motor_rpm_to_wheel_speed
from missionbot.messages import EmcyReport, Fault, FaultKind, PowerReading, Side, WheelFeedback
from missionbot.drivers.emcy import decode_emcy
from missionbot.drivers.pdo_layout import pdo_layout

logger = logging.getLogger(__name__)

_POWER_SCALE = {
    (g4.MOTOR_CURRENTS, g4.IQ_SUB): g4.CURRENT_SCALE, (g4.MOTOR_CURRENTS, g4.ID_SUB): g4.CURRENT_SCALE,
    (g4.BATTERY, g4.BATTERY_CURRENT_SUB): g4.CURRENT_SCALE, (g4.BATTERY, g4.CAPACITOR_VOLTAGE_SUB): g4.VOLTAGE_SCALE,
    (g4.BATTERY, g4.HEATSINK_SUB): 1.0, (g4.BATTERY, g4.BATTERY_VOLTAGE_SUB): g4.VOLTAGE_SCALE,
}


class BringUpError(RuntimeError):
    pass


class DriveNode:
    def __init__(self, network: canopen.Network, side: Side, node_cfg: NodeConfig, can_cfg: CanConfig,
                 eds_path: str, geometry: Geometry):
        self.side = side
        self.name = side.value
        self.cfg = node_cfg
        self.can_cfg = can_cfg
        self.geometry = geometry
        self.node = canopen.RemoteNode(node_cfg.node_id, g4.object_dictionary(eds_path, node_cfg.node_id))
        self.node.sdo.RESPONSE_TIMEOUT = can_cfg.sdo_timeout_s
        network.add_node(self.node)
        self.sdo_lock = threading.Lock()  # canopen's SDO client is not thread-safe
        self.nmt = nmt.NodeNmtState(self.name)
        self.power = cia402.PowerStateMachine(self.name)
        self.now = 0.0
        self.last_heartbeat: float | None = None
        self.last_feedback: float | None = None
        self.feedback: WheelFeedback | None = None
        self.power_reading: PowerReading | None = None
        self.emcys: list[EmcyReport] = []
        self.active_emcy: EmcyReport | None = None
        self.faults: list[Fault] = []  # new faults, drained by the drive each tick
        self._raised: set[FaultKind] = set()
        self.booted = threading.Event()
        self.reset_sent_at = float("-inf")  # a boot-up stamped before our reset went out is stale
        self.started_at = float("-inf")  # when we last sent it NMT start
        self.malformed = 0  # short TPDOs, unsolicited SDO replies: counted (the drive adds them to the link's)
        self.unsolicited_sdo = 0
        self.needs_configure = False  # it rebooted while running: configure and start it again
        self.reset_requested = False
        self.wants_enabled = False  # the last command frame led toward Operation Enabled
        self._enable_asked_at: float | None = None
        self.tick_period = 1.0 / can_cfg.command_rate_hz
        self.watching = False
        network.subscribe(0x700 + node_cfg.node_id, self._on_heartbeat)
        network.subscribe(0x580 + node_cfg.node_id, self._on_sdo_reply)
        self.node.emcy.add_callback(self._on_emcy)
        self._power_values: dict = {}
        self._command_layout = None  # RPDO1 and RPDO2 as one struct each, once configured
        self._outputs_layout = None
        self.has_outputs = False

    # -- receive callbacks (run while the drive pumps the bus, so self.now is the loop time) --
    def _on_heartbeat(self, can_id: int, data: bytes, timestamp: float) -> None:
        if not data:
            return  # malformed: ignored (the watchdog sees the silence)
        arrived = timestamp or self.now
        self.last_heartbeat = arrived  # when it arrived
        if data[0] == 0x00:
            if arrived >= self.reset_sent_at:
                self.booted.set()
            if self.watching:
                self._fault(FaultKind.NMT_STATE, "controller rebooted (boot-up seen while running)")
                self.needs_configure = True
        if self.nmt.heard(data[0]) and self.watching and self.nmt.state != nmt.OPERATIONAL \
                and arrived > self.started_at:  # one sent before our NMT start reached it says nothing
            # heard outside Operational, boot-up or not: brought back (reset, configure, start)
            self._fault(FaultKind.NMT_STATE, f"NMT state {self.nmt.state}")
            self.needs_configure = True

    def _on_sdo_reply(self, can_id: int, data: bytes, timestamp: float) -> None:
        if not self.sdo_lock.locked():  # nobody asked: canopen drops it at the next request
            self.unsolicited_sdo += 1
            self.malformed += 1

    def _on_emcy(self, error) -> None:
        report = decode_emcy(self.cfg.node_id, error, self.now)
        self.emcys.append(report)
        del self.emcys[:-50]
        if report.is_reset:
            self.active_emcy = None
            self._raised.discard(FaultKind.EMCY)
            return
        self.active_emcy = report
        self._raised.discard(FaultKind.EMCY)  # every EMCY is news
        self._fault(FaultKind.EMCY, report.text)

    def _on_tpdo(self, layout, pdo_map) -> None:
        if layout is None:  # decode_raw directly: Variable.raw logs and formats on every read
            values = {(var.index, var.subindex): var.od.decode_raw(var.data) for var in pdo_map}
        elif len(pdo_map.data) < layout.packer.size:
            self.malformed += 1
            if self.malformed == 1 or self.malformed % 1000 == 0:
                logger.warning("%s: %s frame of %d bytes, %d mapped: ignored (%d so far)", self.name, pdo_map.name,
                               len(pdo_map.data), layout.packer.size, self.malformed)
            return
        else:
            values = layout.unpack(pdo_map.data)
        arrived = pdo_map.timestamp or self.now
        if (g4.VELOCITY_ACTUAL, 0) in values or (g4.STATUSWORD, 0) in values:
            statusword = values.get((g4.STATUSWORD, 0), self.feedback.statusword if self.feedback else 0)
            rpm = float(values.get((g4.VELOCITY_ACTUAL, 0), self.feedback.motor_rpm if self.feedback else 0.0))
            self.feedback = WheelFeedback(
                self.side, arrived, rpm,
                motor_rpm_to_wheel_speed(rpm, self.geometry, self.cfg.motor_direction), statusword)
            self.last_feedback = arrived
            observed = cia402.decode_statusword(statusword)
            if observed is not None:
                before = self.power.state
                self.power.follow(observed)
                if self.watching and observed in (cia402.FAULT, cia402.FAULT_REACTION):
                    self._fault(FaultKind.DRIVE_STATE, f"CiA 402 state {observed}")
                elif self.watching and before == cia402.ENABLED and observed != cia402.ENABLED \
                        and self.wants_enabled:
                    self._fault(FaultKind.DRIVE_STATE, f"left Operation Enabled without an EMCY (now {observed})")
        if any(key in values for key in _POWER_SCALE):
            self._power_values.update(values)
            v = {key: self._power_values.get(key, 0) * scale for key, scale in _POWER_SCALE.items()}
            self.power_reading = PowerReading(
                self.side, self.now, v[(g4.MOTOR_CURRENTS, g4.IQ_SUB)], v[(g4.MOTOR_CURRENTS, g4.ID_SUB)],
                v[(g4.BATTERY, g4.BATTERY_CURRENT_SUB)], v[(g4.BATTERY, g4.CAPACITOR_VOLTAGE_SUB)],
                v[(g4.BATTERY, g4.HEATSINK_SUB)], v[(g4.BATTERY, g4.BATTERY_VOLTAGE_SUB)])

    def _fault(self, kind: FaultKind, text: str) -> None:
        if kind in self._raised:
            return
        self._raised.add(kind)
        logger.warning("%s: %s: %s", self.name, kind.value, text)
        self.faults.append(Fault(self.now, self.name, kind, text))

    # -- bring-up (blocking; the drive runs a receive thread meanwhile) ------------------------
    def _sdo_variable(self, index: int, sub: int):
        obj = self.node.sdo[index]
        return obj if sub == 0 and not hasattr(obj, "keys") else obj[sub]  # a VAR, or a record's entry

    def sdo_write(self, index: int, sub: int, value: int) -> None:
        with self.sdo_lock:
            self._sdo_variable(index, sub).raw = value

    def sdo_read(self, index: int, sub: int = 0):
        with self.sdo_lock:
            return self._sdo_variable(index, sub).raw

    def configure(self) -> None:
        c = self.can_cfg
        self.sdo_write(g4.HEARTBEAT_PRODUCER, 0, c.node_heartbeat_ms)
        self.sdo_write(g4.HEARTBEAT_CONSUMER, 1, (c.master_node_id << 16) | c.controller_consumer_ms)
        self.sdo_write(g4.MODES_OF_OPERATION, 0, g4.VELOCITY_MODE)
        self.sdo_write(g4.RPDO_TIMEOUT_SCHEME, 0, c.rpdo_timeout_scheme)
        with self.sdo_lock:
            if c.pdo_mapping == "write":
                self._write_mapping()
            else:
                self.node.rpdo.read()
                self.node.tpdo.read()
        self._check_mapping()
        for pdo_map in self.node.tpdo.map.values():
            pdo_map.callbacks.clear()  # configured again after a reboot: one decode per frame, not one more each time
            if pdo_map.enabled:
                pdo_map.add_callback(functools.partial(self._on_tpdo, pdo_layout(pdo_map)))
        self._command_layout = pdo_layout(self.node.rpdo[1])
        outputs = self.node.rpdo[2]
        self.has_outputs = outputs.enabled and [(v.index, v.subindex) for v in outputs] == g4.RPDO2_MAP
        self._outputs_layout = pdo_layout(outputs) if self.has_outputs else None

    def _write_mapping(self) -> None:
        for pdos, layout in ((self.node.rpdo, [g4.RPDO1_MAP, g4.RPDO2_MAP]),
                             (self.node.tpdo, [g4.TPDO1_MAP, g4.TPDO2_MAP, g4.TPDO3_MAP])):
            pdos.read()
            for number, entries in enumerate(layout, start=1):
                pdo_map = pdos[number]
                pdo_map.clear()
                for index, sub in entries:
                    pdo_map.add_variable(index, sub)
                pdo_map.trans_type = 255
                pdo_map.enabled = bool(entries)
                if pdos is self.node.tpdo and entries:
                    periods = self.can_cfg.tpdo_periods_ms  # TPDO1 feedback, then power (robot config can:)
                    pdo_map.event_timer = periods[min(number, len(periods)) - 1]
            pdos.save()

    def _check_mapping(self) -> None:
        rpdo = self.node.rpdo[1]
        mapped = [(v.index, v.subindex) for v in rpdo]
        if not rpdo.enabled or mapped != g4.RPDO1_MAP:
            raise BringUpError(f"{self.name}: RPDO1 maps {mapped}, expected controlword + target velocity")
        feedback = {(v.index, v.subindex) for m in self.node.tpdo.map.values() if m.enabled for v in m}
        missing = [f"0x{i:04X}:{s}" for i, s in g4.TPDO1_MAP if (i, s) not in feedback]
        if missing:
            raise BringUpError(f"{self.name}: no TPDO carries {', '.join(missing)}")

    # -- the tick ------------------------------------------------------------------------------
    def check_watchdog(self, now: float) -> None:
        if not self.watching:
            return
        consumer = self.can_cfg.heartbeat_consumer_ms / 1000.0
        # frames are seen only when the tick pumps the bus, up to one period after they arrived:
        # trip one period early so that the silence since the real last heartbeat stays ≤ consumer
        if self.last_heartbeat is None or now - self.last_heartbeat >= consumer - self.tick_period - 1e-6:
            if self.nmt.state != nmt.LOST:
                self.nmt.heartbeat_timeout()
            self._fault(FaultKind.HEARTBEAT_LOSS, f"no heartbeat for {consumer * 1000:.0f} ms")
        if self.last_feedback is None or now - self.last_feedback > self.can_cfg.feedback_timeout_ms / 1000.0:
            self._fault(FaultKind.FEEDBACK_LOSS, "velocity feedback (TPDO1) stopped")
        if self.wants_enabled and self.power.state != cia402.ENABLED:
            if self._enable_asked_at is None:
                self._enable_asked_at = now
            elif now - self._enable_asked_at > self.can_cfg.enable_timeout_s:
                self._enable_asked_at = None
                self._fault(FaultKind.DRIVE_STATE, f"did not reach Operation Enabled within {self.can_cfg.enable_timeout_s:g} s "
                                                   f"(stays {self.power.state})")
        else:
            self._enable_asked_at = None

    @property
    def healthy(self) -> bool:
        """No cause of a fault persists right now (the latch is the executive's business)."""
        if not self.watching:
            return False
        now = self.now
        heartbeat_ok = self.last_heartbeat is not None and \
            now - self.last_heartbeat < self.can_cfg.heartbeat_consumer_ms / 1000.0 - self.tick_period - 1e-6
        feedback_ok = self.last_feedback is not None and \
            now - self.last_feedback <= self.can_cfg.feedback_timeout_ms / 1000.0
        return (heartbeat_ok and feedback_ok and self.nmt.state == nmt.OPERATIONAL
                and self.active_emcy is None and self.power.state not in (cia402.FAULT, cia402.FAULT_REACTION))

    def rearm(self) -> None:
        """Allow each fault kind to be reported again once its cause has gone."""
        if self.healthy:
            self._raised.clear()

    def command_frame(self, enable: bool, rpm: float) -> tuple[int, int]:
        """(controlword, target rpm): toward Operation Enabled when ``enable``; the target only
        once there (the drive passes rpm 0 until every node is)."""
        self.wants_enabled = enable and self.power.state != cia402.FAULT
        if self.power.state == cia402.FAULT:  # a fault stays until acknowledged
            if self.reset_requested:  # one rising edge of bit 7 per acknowledge
                self.reset_requested = False
                return cia402.CONTROLWORD["fault_reset"], 0
            return cia402.CONTROLWORD["disable_voltage"], 0
        self.reset_requested = False
        controlword = self.power.command_toward(enable)
        if controlword is None:  # arrived (or waiting for the device): hold where it is
            controlword = cia402.CONTROLWORD["enable_operation" if self.power.state == cia402.ENABLED
                                             else "disable_voltage"]
        target = int(round(rpm)) if enable and self.power.state == cia402.ENABLED else 0
        return controlword, target

    def send_outputs(self, outputs: dict[int, bool]) -> None:
        """RPDO2: the contactor outputs 2 and 3 (output 1, the line contactor, is never ours)."""
        if not self.has_outputs:
            return
        rpdo = self.node.rpdo[2]
        values = [g4.CONTACTOR_ON if outputs.get(sub, False) else 0 for _index, sub in g4.RPDO2_MAP]
        self._send(rpdo, self._outputs_layout, values)

    def send_command(self, controlword: int, target_rpm: int) -> None:
        rpdo = self.node.rpdo[1]
        if len(rpdo.map) != len(g4.RPDO1_MAP):
            return  # not configured (bring-up did not finish): nothing to send it with
        self._send(rpdo, self._command_layout, [controlword, target_rpm])

    @staticmethod
    def _send(rpdo, layout, values: list[int]) -> None:
        if layout is not None:
            rpdo.data = layout.pack(*values)
        else:
            for var, value in zip(rpdo, values):
                var.raw = value
        rpdo.transmit()
