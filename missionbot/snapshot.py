"""The one typed snapshot the tick publishes (DESIGN principle 6).

A frozen dataclass tree — pose and σ, phase, drive and node states, holds, the closure's series
and its running fit, the plots so far — built once per control tick by ``SnapshotBuilder`` (the
only code here that looks into the session, the executive and the runner) and handed over to
readers through ``SnapshotBus``: one reference swapped atomically, so the terminal status, the web
console and any other observer read a consistent picture from their own threads, and none of them
reaches into the session, the drive or its nodes."""
from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from dataclasses import asdict, dataclass, field

logger = logging.getLogger(__name__)

RADIUS95_PER_SIGMA = 2.4477  # √χ²₂(0.95): a circular 2-D normal's 95 % radius per 1σ
FIT_EVERY_S = 1.0  # the running fit of the closure's series
PATH_EVERY_S = 0.5  # the driven path's spacing
PATH_POINTS = 4000  # the driven path kept (33 min at 2 Hz); older points are dropped
SERIES_POINTS = 2000  # the closure's series kept for readers


@dataclass(frozen=True)
class PoseView:
    x: float
    y: float
    heading_deg: float  # compass: 0 = north, clockwise
    sigma_m: float  # 1σ horizontal (the estimator's)
    radius95_m: float
    ellipse: tuple[float, float, float]  # 95 % semi-axes (m) and the major axis' ENU angle (rad)


@dataclass(frozen=True)
class Localisation:
    initialised: bool
    healthy: bool
    consistent: bool
    fix_quality: str | None  # NMEA GGA quality by name, as last received
    time_since_gps_s: float | None


@dataclass(frozen=True)
class NodeView:
    name: str
    nmt: str
    cia402: str
    rpm: float | None
    battery_voltage: float | None


@dataclass(frozen=True)
class DriveView:
    mode: str  # Idle, Manual, Auto, Fault, EStop
    healthy: bool
    nodes: tuple[NodeView, ...]

    @property
    def battery_voltage(self) -> float | None:
        volts = [n.battery_voltage for n in self.nodes if n.battery_voltage is not None]
        return min(volts) if volts else None


@dataclass(frozen=True)
class Hold:
    """What the mission waits for: its reason, since when, until when, and the way out."""

    reason: str
    since_s: float
    deadline_s: float | None  # None: no deadline of its own (the operator decides)
    key: str  # what to press (pad button, the console's button of the same name)
    kind: str = "hold"  # hold (resumes by itself) | paused (waits for the operator) | fault


@dataclass(frozen=True)
class FaultView:
    t_s: float
    source: str
    kind: str
    text: str


@dataclass(frozen=True)
class RunningFit:
    """The linear fit of the series so far (after the dead band), once a second."""

    n: int
    slope_ppb_per_s: float
    intercept_ppb: float  # at closure
    flux: float  # µg N2O-N m⁻² h⁻¹
    flux_se: float
    method: str = "linear"


@dataclass(frozen=True)
class Closure:
    waypoint_id: str
    closure_t_s: float
    elapsed_s: float
    duration_s: float
    remaining_s: float
    last_ppb: float | None
    t_s: tuple[float, ...]  # since closure
    ppb: tuple[float, ...]
    fit: RunningFit | None


@dataclass(frozen=True)
class PlotView:
    id: str
    x: float
    y: float
    state: str  # pending | current | arrived | measured | failed
    flux: float | None = None
    flux_se: float | None = None
    method: str | None = None
    flags: tuple[str, ...] = ()


@dataclass(frozen=True)
class Snapshot:
    seq: int
    t_s: float  # the run's clock
    wall_utc: float  # time.time() when it was built
    mission: str
    run_id: int
    waypoint_index: int  # 0-based; == len(plots) when all are done
    waypoint_id: str | None
    phase: str
    paused_from: str | None
    chamber: str
    eta_s: float | None  # until the mission is done, at the mission's speeds
    pose: PoseView | None
    localisation: Localisation
    drive: DriveView
    holds: tuple[Hold, ...]
    faults: tuple[FaultView, ...]
    closure: Closure | None
    plots: tuple[PlotView, ...]
    boundary: tuple[tuple[float, float], ...] = ()
    keep_outs: tuple[tuple[tuple[float, float], ...], ...] = ()
    planned_path: tuple[tuple[float, float], ...] = ()  # the plan's legs, where a planner made one
    driven_path: tuple[tuple[float, float], ...] = ()
    true_pose: tuple[float, float, float] | None = None  # simulation only: x, y, ENU yaw
    true_speed_mps: float | None = None  # simulation only
    true_chamber: str | None = None  # simulation only: up | down | moving, as the simulated chamber is
    finished: bool = False
    outcome: str | None = None  # set on the last snapshot of a run

    def as_json(self) -> dict:
        return asdict(self)


class SnapshotBus:
    """Latest-value hand-over: the tick publishes, readers take ``latest`` from any thread.

    A reference assignment is atomic in CPython; the lock only orders the callbacks' list."""

    def __init__(self):
        self._latest: Snapshot | None = None
        self._lock = threading.Lock()
        self._callbacks: list = []
        self.changed = threading.Condition()

    @property
    def latest(self) -> Snapshot | None:
        return self._latest

    def subscribe(self, callback) -> None:
        """``callback(snapshot)`` in the tick's thread after each publish: it must be cheap."""
        with self._lock:
            self._callbacks = [*self._callbacks, callback]

    def publish(self, snapshot: Snapshot) -> None:
        self._latest = snapshot
        for callback in self._callbacks:
            try:
                callback(snapshot)
            except Exception:  # an observer never stops the robot
                logger.exception("snapshot observer failed")

    def wait(self, after_seq: int, timeout: float) -> Snapshot | None:
        """The first snapshot newer than ``after_seq`` (polling: the tick never waits on a reader)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            snap = self._latest
            if snap is not None and snap.seq > after_seq:
                return snap
            time.sleep(0.01)
        return self._latest


def radius95(sigma: float) -> float:
    return RADIUS95_PER_SIGMA * sigma


def ellipse95(cov_xx: float, cov_xy: float, cov_yy: float) -> tuple[float, float, float]:
    """Semi-axes of the 95 % ellipse of a 2-D normal and the major axis' angle."""
    mean, diff = (cov_xx + cov_yy) / 2.0, math.hypot((cov_xx - cov_yy) / 2.0, cov_xy)
    major, minor = max(mean + diff, 0.0), max(mean - diff, 0.0)
    angle = 0.5 * math.atan2(2.0 * cov_xy, cov_xx - cov_yy)
    return RADIUS95_PER_SIGMA * math.sqrt(major), RADIUS95_PER_SIGMA * math.sqrt(minor), angle


def compass_deg(yaw: float) -> float:
    return (90.0 - math.degrees(yaw)) % 360.0


def _finite(value) -> float | None:
    return float(value) if value is not None and math.isfinite(value) else None


@dataclass
class _Series:
    closure_t: float | None = None
    t: deque = field(default_factory=lambda: deque(maxlen=SERIES_POINTS))
    ppb: deque = field(default_factory=lambda: deque(maxlen=SERIES_POINTS))
    seen: int = 0
    fit: RunningFit | None = None
    fit_at: float = -math.inf
    frozen: tuple = ((), ())
