"""Both drive controllers on one CAN bus: bring-up, the per-tick command, the master heartbeat,
the watchdog and clean shutdown.

The bus is pumped from the tick (``network.notify``), which keeps a simulated run deterministic;
only the blocking bring-up runs python-can's Notifier for the SDO replies."""
from __future__ import annotations

import contextlib
import logging
import time

import can
import canopen
from canopen.network import MessageListener

from ..config import RobotConfig
from ..fsm import cia402, nmt
from ..kinematics import body_to_wheels, saturate, wheel_speed_to_motor_rpm
from ..messages import DriveCommand, Fault, FaultKind, Side
from .can_link import CanLink
from .gen4_node import BringUpError, DriveNode

logger = logging.getLogger(__name__)

NMT_START, NMT_PRE_OPERATIONAL, NMT_RESET_COMMUNICATION = 0x01, 0x80, 0x82
RX_THREAD_POLL_S = 0.002


class CanopenDrive:
    def __init__(self, link: CanLink, robot: RobotConfig):
        self.link = link
        self.robot = robot
        self.cfg = robot.can
        self.network = canopen.Network(link)
        self.nodes = {side: DriveNode(self.network, side, self.cfg.node(side), self.cfg, str(robot.eds_path),
                                      robot.geometry) for side in Side}
        self.command = DriveCommand.stop()
        self.enable = False
        self.now = 0.0
        self.faults: list[Fault] = []  # every fault seen, in order
        self.new_faults: list[Fault] = []  # since the last tick, for the runtime
        self._next_heartbeat = 0.0
        self.last_sent: dict[Side, tuple[int, int]] = {}
        self.zero_forced_ticks = 0
        self.rpm_override: dict[Side, float] | None = None  # commissioning: motor rpm per node
        self.outputs: dict[Side, dict[int, bool]] = {side: {} for side in Side}  # contactor outputs 2, 3
        link.on_error = self._on_link_error

    # -- bring-up and shutdown (blocking) ----------------------------------------------------
    @contextlib.contextmanager
    def background_rx(self):
        """python-can's Notifier delivers frames while a blocking SDO exchange waits. Its receive
        timeout is short because stopping it waits for the receive in progress to time out."""
        notifier = can.Notifier(self.link, [MessageListener(self.network)], timeout=RX_THREAD_POLL_S)
        try:
            yield
        finally:
            notifier.stop()

    def send_nmt(self, command: int, node_id: int = 0) -> None:
        self.network.send_message(0x000, bytes([command, node_id]))

    def bring_up(self, now: float) -> None:
        self.now = now
        with self.background_rx():
            for node in self.nodes.values():
                node.watching = False
                node.now = now
                node.booted.clear()
                node.nmt.reset_sent()
                self.send_nmt(NMT_RESET_COMMUNICATION, node.cfg.node_id)
            deadline = time.monotonic() + self.cfg.bootup_timeout_s
            for node in self.nodes.values():
                # subscribed before the reset went out, so a boot-up followed at once by a heartbeat
                # is not missed; a heartbeat alone also proves the node alive after the timeout
                if not node.booted.wait(max(0.0, deadline - time.monotonic())):
                    if node.last_heartbeat is None:
                        raise BringUpError(f"{node.name} (node {node.cfg.node_id}): no boot-up within "
                                           f"{self.cfg.bootup_timeout_s} s")
            for node in self.nodes.values():
                try:
                    node.configure()
                except canopen.SdoCommunicationError as exc:
                    raise BringUpError(f"{node.name} (node {node.cfg.node_id}): SDO: {exc}") from exc
                except canopen.SdoAbortedError as exc:
                    raise BringUpError(f"{node.name} (node {node.cfg.node_id}): SDO abort: {exc}") from exc
            self._send_master_heartbeat()
            for node in self.nodes.values():
                self.send_nmt(NMT_START, node.cfg.node_id)
        for node in self.nodes.values():
            node.last_heartbeat = now
            node.last_feedback = now
            node.watching = True
        self._next_heartbeat = now
        logger.info("drive up: %s", ", ".join(f"{n.name}={n.cfg.node_id}" for n in self.nodes.values()))

    def shutdown(self) -> None:
        """Zero speed, disable, pre-operational. Safe to call more than once."""
        for node in self.nodes.values():
            node.watching = False
            for controlword in (cia402.CONTROLWORD["disable_operation"], cia402.CONTROLWORD["disable_voltage"]):
                with contextlib.suppress(can.CanError):
                    node.send_command(controlword, 0)
        with contextlib.suppress(can.CanError):
            for node in self.nodes.values():
                self.send_nmt(NMT_PRE_OPERATIONAL, node.cfg.node_id)

    # -- the tick ---------------------------------------------------------------------------
    def _on_link_error(self, text: str) -> None:
        self._record(Fault(self.now, "can", FaultKind.CAN_ERROR, text))

    def _record(self, fault: Fault) -> None:
        self.faults.append(fault)
        self.new_faults.append(fault)

    def pump(self, now: float) -> None:
        self.now = now
        for node in self.nodes.values():
            node.now = now
        while True:
            msg = self.link.recv(0.0)
            if msg is None:
                return
            if not msg.is_remote_frame:
                self.network.notify(msg.arbitration_id, msg.data, msg.timestamp)

    def _send_master_heartbeat(self) -> None:
        self.network.send_message(0x700 + self.cfg.master_node_id, b"\x05")

    @property
    def healthy(self) -> bool:
        return all(node.healthy for node in self.nodes.values())

    def set_command(self, command: DriveCommand, enable: bool) -> None:
        self.command = command
        self.enable = enable

    def tick(self, now: float) -> None:
        """Pump the bus, watch, then send both nodes' command frames in this same tick."""
        self.pump(now)
        for node in self.nodes.values():
            node.check_watchdog(now)
            for fault in node.faults:
                self._record(fault)
            node.faults.clear()
        healthy = self.healthy
        enable = self.enable and healthy
        command = saturate(self.command, self.robot.geometry, self.robot.limits) if enable else DriveCommand.stop()
        if self.enable and not healthy:
            self.zero_forced_ticks += 1
        wheels = body_to_wheels(command, self.robot.geometry)
        try:
            if now >= self._next_heartbeat:
                self._next_heartbeat = max(self._next_heartbeat + self.cfg.master_heartbeat_ms / 1000.0, now)
                self._send_master_heartbeat()
            for side, node in self.nodes.items():
                speed = wheels.left if side is Side.LEFT else wheels.right
                rpm = wheel_speed_to_motor_rpm(speed, self.robot.geometry, node.cfg.motor_direction)
                if self.rpm_override is not None:
                    rpm = self.rpm_override.get(side, 0.0) if enable else 0.0
                # a silent node may still be listening: it gets its zero too
                if node.nmt.state in (nmt.OPERATIONAL, nmt.LOST):
                    frame = node.command_frame(enable, rpm)
                    node.send_command(*frame)
                    self.last_sent[side] = frame
                    if self.outputs[side]:
                        node.send_outputs(self.outputs[side])
        except can.CanError:
            pass  # counted and reported by the link, which reopens the adapter
        for node in self.nodes.values():
            node.rearm()

    def set_output(self, side: Side, output: int, on: bool) -> None:
        if output == 1:
            raise ValueError("output 1 drives the line contactor and is never commanded")
        self.outputs[side][output] = on

    def outputs_available(self, side: Side) -> bool:
        return self.nodes[side].has_outputs

    def acknowledge(self) -> None:
        """The operator's acknowledge: controllers in Fault get a fault reset with the next command."""
        for node in self.nodes.values():
            node.reset_requested = True
            node.active_emcy = None
