"""Bringing a controller back while the others run: reset communication, boot-up, configure, start.

Off the tick: on a real adapter (the link's receive thread) it runs on a worker with the node's
own SDO lock, its SDO replies handed straight to the SDO client by the receive thread, while the
tick goes on sending zero to every node and the master heartbeat each period. In a lockstep
simulation it runs after the tick's frames went out (the simulated controllers answer at once,
and simulated time stands still meanwhile, so the run stays deterministic). A recovery that keeps
failing is tried again after a growing pause."""
from __future__ import annotations

import logging
import threading
from dataclasses import dataclass

import can
import canopen

from missionbot.fsm import cia402
from missionbot.drivers.gen4_node import BringUpError, DriveNode

logger = logging.getLogger(__name__)

NMT_START, NMT_RESET_COMMUNICATION = 0x01, 0x82
RETRY_FIRST_S, RETRY_MAX_S = 1.0, 30.0


@dataclass
class Recovery:
    node: DriveNode
    attempt: int = 0
    due: float = 0.0  # loop time of the next attempt
    worker: threading.Thread | None = None
    error: str | None = None
    done: bool = False
    reset_at: float | None = None  # loop time the reset went out (the boot-up is waited for on the loop's clock)


class NodeRecovery:
    """One per drive: which nodes are being brought back, and how it goes."""

    def __init__(self, drive):
        self.drive = drive
        self.active: dict[str, Recovery] = {}
        self.completed = 0
        self.failed = 0

    def request(self, node: DriveNode, now: float) -> None:
        if node.name not in self.active:
            node.watching = False
            self.active[node.name] = Recovery(node, due=now)

    def busy(self, node: DriveNode) -> bool:
        return node.name in self.active

    def step(self, now: float) -> None:
        """From the tick, after its frames went out: reset, wait for the boot-up (on the loop's
        clock), then configure and start (a worker on a real adapter, at once in lockstep)."""
        for name, rec in list(self.active.items()):
            node, drive = rec.node, self.drive
            if rec.worker is not None:
                if not rec.worker.is_alive():
                    rec.worker = None
                    self._finish(rec, now)
                continue
            if rec.reset_at is None:
                if now < rec.due:
                    continue
                rec.attempt += 1
                rec.error, rec.done = None, False
                node.booted.clear()
                node.nmt.reset_sent()
                node.reset_sent_at = drive.link.now()  # a boot-up stamped earlier is stale
                rec.reset_at = now
                try:
                    drive.send_nmt(NMT_RESET_COMMUNICATION, node.cfg.node_id)
                except can.CanError as exc:
                    rec.error = f"reset not sent: {exc}"
                    self._finish(rec, now)
                continue
            heard = node.last_heartbeat is not None and node.last_heartbeat >= node.reset_sent_at
            if not (node.booted.is_set() or heard):
                if now - rec.reset_at > drive.cfg.bootup_timeout_s:
                    rec.error = f"no boot-up within {drive.cfg.bootup_timeout_s} s of the reset"
                    self._finish(rec, now)
                continue
            if drive.link.threaded:
                rec.worker = threading.Thread(target=self._configure, args=(rec,), name=f"recover {name}", daemon=True)
                rec.worker.start()
            else:
                self._configure(rec)
                self._finish(rec, now)

    def _configure(self, rec: Recovery) -> None:
        node, drive = rec.node, self.drive
        try:
            drive.configure_node(node)
            node.started_at = drive.link.now()
            drive.send_nmt(NMT_START, node.cfg.node_id)
            rec.done = True
        except (BringUpError, canopen.SdoCommunicationError, canopen.SdoAbortedError, can.CanError) as exc:
            rec.error = str(exc)
        except Exception as exc:  # a bug must not leave the node out for ever: told, retried
            logger.exception("%s: recovery failed", node.name)
            rec.error = f"{type(exc).__name__}: {exc}"

    def _finish(self, rec: Recovery, now: float) -> None:
        node = rec.node
        if rec.done:
            del self.active[node.name]
            self.completed += 1
            logger.warning("%s: brought back (reset communication, configured, started)", node.name)
            node.needs_configure = False
            node.power.machine.set_state(cia402.NOT_READY)
            started = self.drive.link.now()
            node.last_heartbeat = started
            node.start_watching(started)
            return
        self.failed += 1
        rec.reset_at = None
        pause = min(RETRY_MAX_S, RETRY_FIRST_S * 2 ** (rec.attempt - 1))
        rec.due = now + pause
        logger.warning("%s: recovery attempt %d failed (%s): again in %.0f s", node.name, rec.attempt, rec.error, pause)
