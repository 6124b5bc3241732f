"""Runs a mission through its machine: the behaviour of each phase, the chamber, the journal.

Every phase change is committed to the journal before the machine moves, so a restart resumes
at the right phase. Pausing (override, fault, localisation, lost pad) raises the chamber first
and interrupts a measurement; resuming goes back to the waypoint and redoes or continues the
measurement by the mission's rule."""
from __future__ import annotations

import logging
from dataclasses import dataclass

from missionbot.behaviors.approach import GracefulApproach
from missionbot.behaviors.goto import approach_config, park_config
from missionbot.behaviors.base import Goal, Status
from missionbot.behaviors.chamber import AdaptiveMeasurement, ChamberMove, Measurement
from missionbot.behaviors.measure import Sample, running_flux, sample_of
from missionbot.behaviors.graceful import MotionLimits
from missionbot.behaviors.park import PrecisionPark
from missionbot.config.robot import RobotConfig
from missionbot.messages import DriveCommand, Pose
from missionbot.config.mission import Mission
from missionbot.geodesy import yaw_to_compass_deg
from missionbot.record.journal import FluxFields, Journal, Progress
from missionbot.fsm import mission as m
from missionbot.executive.measurement_close import close_measurement
from missionbot.executive.pause_resume import pause_runner, resuming
from missionbot.executive.holds import AtDeadline
from missionbot.executive.leg_search import Found, LegSearch
from missionbot.executive.navigation import Navigation, axle_goal, chamber_at
from missionbot.executive.plot_integrity import PlotIntegrity
from missionbot.executive.results import WaypointResult, earlier_results

logger = logging.getLogger(__name__)

MOTION = (m.NAVIGATE, m.PARK)
CHAMBER_MAY_BE_DOWN = (m.LOWER, m.MEASURE, m.RAISE)


@dataclass
class Transition:
    t: float
    machine: str
    source: str
    dest: str
    cause: str


@dataclass
class Chamber:
    state: str = "unknown"  # up | down | lowering | raising | unknown
    move: ChamberMove | None = None


class MissionRunner:
    def __init__(self, mission: Mission, robot: RobotConfig, limits: MotionLimits, journal: Journal, run_id: int,
                 set_chamber, chamber_live, truth=None, progress: Progress | None = None,
                 gas_present: bool = False, gas_truth=None, planner=None):
        """``gas_present``: an analyzer is read (its records come through ``on_gas``); without one
        a measurement is a timer and its record says so. ``gas_truth()``: the simulated soil's
        true flux under the chamber."""
        self.mission, self.robot, self.limits = mission, robot, limits
        self.journal, self.run_id = journal, run_id
        self.set_chamber, self.chamber_live, self.truth = set_chamber, chamber_live, truth
        self.machine = m.MissionState()
        self.results = [WaypointResult(wp.id) for wp in mission.waypoints]
        self.transitions: list[Transition] = []
        self.index, self.task_index, self.attempt = 0, 0, 0
        self.measure_done_s = 0.0
        self.measurement_id: int | None = None
        self.behaviour = None
        self.chamber = Chamber("up" if progress is None else "unknown")
        self.paused_phase: str | None = None
        self.pause_reason = ""
        self._resume_task: int | None = None
        self._pending_start = False
        self.chamber_fault: str | None = None  # taken by the executive as a latching fault
        self.gas_present, self.gas_truth = gas_present, gas_truth
        self.closure_t: float | None = None  # the chamber's last confirmed down
        self.samples: list[Sample] = []
        self.localisation_consistent = True  # set by the executive each tick
        self.position_sigma: float | None = None
        self.measure_flags: set[str] = set()  # what happened while the chamber was down at this plot
        self.operator_shift = False  # the operator moved the estimate onto a GPS step: every later plot says so
        # the 2-D 95 % radius of a body point (forward, left), m: the estimator's (set by the wiring);
        # the point is where parking errors are measured (the axle centre unless set)
        self.radius95_of = None
        self.settle_resolution_of = None  # the estimator's: the least tolerance its estimate holds still to
        self.measure_point: tuple[float, float] = tuple(robot.chamber.offset_m)  # the chamber: where a plot is measured
        self.plots = PlotIntegrity(self.results, journal)
        self.now = 0.0
        self.chamber_down_input = None  # the chamber-down switch's reader, where chamber.down_input names one
        self.flux_pool = None  # an executor for the flux fits off the tick (real-time runs); None: fitted in the tick
        self.pending_flux = None  # a measurement ended, its flux being fitted (measurement_close.PendingFlux)
        self.nav = Navigation(self, planner)  # the planned legs (planning.plan.MissionPlanner), or none
        self.left_from: str | None = None  # the plot the robot leaves from (last_parked_id)
        if progress is not None:
            self._restore(progress)

    # -- state ---------------------------------------------------------------------------------
    @property
    def state(self) -> str:
        return self.machine.state

    @property
    def waypoint(self):
        return self.mission.waypoints[min(self.index, len(self.mission.waypoints) - 1)]

    @property
    def finished(self) -> bool:
        return self.state in (m.DONE, m.ABORTED, m.FAILED)

    @property
    def in_motion_phase(self) -> bool:
        return self.state in MOTION

    @property
    def chamber_up(self) -> bool:
        return self.chamber.state == "up"

    def _restore(self, p: Progress) -> None:
        """A restart: the interrupted phase is taken as paused (a pause's own phase, as it was
        paused from); the chamber state is not known. What earlier runs did is carried over."""
        self.index, self.task_index, self.attempt = p.waypoint_index, p.task_index, p.attempt
        self.measure_done_s = p.measure_done_s
        self.operator_shift = p.operator_shift
        for result in self.results[:self.index]:
            result.arrived = True
        self.left_from = self.mission.waypoints[self.index - 1].id if self.index > 0 else None
        earlier_results(self.results, self.journal.measurements_of_runs(
            self.mission.name, self.journal.run_chain(p.run_id)))
        if p.phase in (m.DONE, m.ABORTED, m.FAILED) or self.index >= len(self.mission.waypoints):
            self.index = len(self.mission.waypoints)
            return
        phase = p.paused_from if p.phase in (m.PAUSED, m.RESUMING) else p.phase
        self.paused_phase = phase if phase not in (None, m.PAUSED, m.RESUMING, m.READY) else m.NAVIGATE
        interrupted = self.journal.open_measurement_of(self.mission.name, self.waypoint.id)
        if interrupted is not None:  # killed while measuring: closed now, at the time it had measured
            measurement_id, self.measure_done_s = interrupted
            with self.journal.transaction():
                self.journal.close_crashed(measurement_id, self.measure_done_s)
                self.journal.set_flux(measurement_id, FluxFields(None, None, None, 0, None, ("interrupted", "restart"),
                                                                 closure_s=self.measure_done_s,
                                                                 stop_reason="interrupted"))
        self.machine.machine.set_state(m.PAUSED)
        self.pause_reason = "restart"

    def _commit(self, phase: str, cause: str) -> None:
        """Write progress first, then move the machine: a kill between the two resumes at ``phase``."""
        self._save_progress(phase)
        self.transitions.append(Transition(self.now, "mission", self.state, phase, cause))

    def _save_progress(self, phase: str) -> None:
        self.journal.save_progress(Progress(
            self.mission.name, self.run_id, self.index, self.waypoint.id if self.index < len(self.mission.waypoints)
            else None, phase, self.task_index, self.attempt, self.chamber.state, self.measure_done_s,
            self.paused_phase if phase in (m.PAUSED, m.RESUMING) else None, self.operator_shift))

    def mark_operator_shift(self) -> None:
        """The operator accepted a GPS step: every later plot says so, across a restart too (the
        progress row is written again at once)."""
        self.operator_shift = True
        if self.state not in (m.READY, m.DONE, m.ABORTED, m.FAILED):
            self._save_progress(self.state)

    def _fire(self, trigger: str, dest: str, cause: str) -> None:
        self._commit(dest, cause)
        self.machine.fire(trigger)
        logger.info("mission: %s (%s)", self.state, cause)

    def flag_measured_since(self, since: float, flag: str) -> list[str]:
        """Every measurement of this run under way at or after ``since`` gets ``flag`` (record and
        summary); the one under way now keeps it too. Returns the waypoints flagged."""
        return self.plots.flag_since(since, flag, self.measurement_id, self.measure_flags)

    # -- lifecycle -----------------------------------------------------------------------------
    def start(self, now: float, pose: Pose) -> None:
        self.now = now
        if self.state == m.READY:
            if self.index >= len(self.mission.waypoints):  # a crash between the last commit and the end
                self._fire("start", m.NAVIGATE, "start")
                self._fire("skip", m.NEXT, "nothing left to do")
                self._fire_finish()
                return
            self._fire("start", m.NAVIGATE, "start")
            self._begin_navigate(now, pose)
        elif self.state == m.PAUSED:
            self._fire("resume", m.RESUMING, "resume")

    def pause(self, now: float, reason: str) -> None:
        pause_runner(self, now, reason)

    def abort(self, now: float, reason: str) -> None:
        self.now = now
        if not self.finished:
            self.nav.stop_search(now)
            self._fire("abort", m.ABORTED, reason)

    # -- the tick ------------------------------------------------------------------------------
    def tick_chamber(self, now: float) -> None:
        move = self.chamber.move
        if move is None:
            return
        status = move.tick(now)
        if status is Status.SUCCESS:
            self.chamber.state = "down" if move.down else "up"
            self.chamber.move = None
            self.closure_t = now if move.down else None
        elif status is Status.FAILURE:
            self.chamber.move = None
            self.chamber.state = "unknown"
            self.chamber_fault = (f"chamber did not confirm {'down' if move.down else 'up'} "
                                  f"within {self.robot.chamber.timeout_s:.0f} s")

    def _move_chamber(self, now: float, down: bool) -> None:
        self.chamber.state = "lowering" if down else "raising"
        self.chamber.move = ChamberMove(self.robot.chamber, down, self.set_chamber, self.chamber_live,
                                        self.chamber_down_input if self.robot.chamber.down_input else None)
        self.chamber.move.start(now)

    def tick(self, now: float, pose: Pose | None) -> DriveCommand:
        """One step of the active phase (only while the drive mode is Auto)."""
        self.now = now
        self.tick_chamber(now)
        state = self.state
        if state == m.RESUMING:
            return self._resuming(now, pose)
        if state in MOTION:
            if not self.chamber_up or pose is None:
                return DriveCommand.stop()
            if self._pending_start:
                self.behaviour.start(now, pose)
                self._pending_start = False
            if isinstance(self.behaviour, PrecisionPark):
                self.behaviour.trusted = self.localisation_consistent
            drift = self.nav.drifting(now, pose)
            if drift:  # toward the margin, or a grown doubt: a new leg from here, no fault
                self._fire("retry", m.NAVIGATE, f"replanned toward {self.waypoint.id}: {drift}")
                self._begin_navigate(now, pose)
                if not self.in_motion_phase or self.behaviour is None:
                    return DriveCommand.stop()
            out = self.behaviour.tick(now, pose)
            if isinstance(self.behaviour, LegSearch) and out.status is not Status.RUNNING:
                if out.status is Status.FAILURE:
                    self._search_failed(now, pose, self.behaviour)
                    return DriveCommand.stop()
                self.behaviour = self.nav.approach()
                self.behaviour.start(now, pose)
                out = self.behaviour.tick(now, pose)
            out.command = self.nav.slow_near_edge(pose, out.command)
            if out.status is Status.SUCCESS:
                self._motion_done(now, pose)
            elif out.status is Status.FAILURE:
                self._motion_failed(now, pose)
            return out.command if out.status is Status.RUNNING else DriveCommand.stop()
        if state in (m.LOWER, m.MEASURE, m.RAISE, m.WAIT):
            if self.truth is not None and self.radius95_of is not None:
                self.plots.sample_parked(now, self.index, pose, self.truth, self.radius95_of, self.measure_point)
        if state in (m.LOWER, m.MEASURE) and not self.localisation_consistent:
            self.measure_flags.add("gps_inconsistent")  # under way: kept, and flagged
        if state in (m.LOWER, m.RAISE):
            if self.chamber.move is None and self.chamber.state == ("down" if state == m.LOWER else "up"):
                self.task_done(now, pose)
            # a timeout is a fault for the executive (chamber_fault): it pauses, an operator acknowledges
        elif state == m.MEASURE and self.pending_flux is not None:
            self._measurement_done(now, pose)  # the closure has ended: its flux is being fitted off the tick
        elif state in (m.MEASURE, m.WAIT):
            before = self.behaviour.done_s
            if self.behaviour.tick(now) is Status.SUCCESS:
                if state == m.MEASURE:
                    self._measurement_done(now, pose)
                else:
                    self.task_done(now, pose)
            elif state == m.MEASURE and int(self.behaviour.done_s) != int(before):
                self.journal.measured_so_far(self.measurement_id, self.behaviour.done_s)  # each second
        elif state == m.NEXT:
            self._next_waypoint(now, pose)
        return DriveCommand.stop()

    def on_gas(self, readings) -> None:
        """The analyzer's records of this tick: kept (and journaled) while a measurement runs."""
        if self.state != m.MEASURE or self.measurement_id is None or not readings or self.pending_flux is not None:
            return
        fresh = [sample_of(r, self.robot.gas.gas) for r in readings
                 if self.closure_t is not None and r.t >= self.closure_t]
        if fresh:
            self.samples.extend(fresh)
            self.journal.add_samples(self.measurement_id, fresh)

    def _running_flux(self) -> tuple[float, float] | None:
        if not self.gas_present or self.closure_t is None or not self.samples:
            return None
        return running_flux(self.samples, self.closure_t, self.robot.chamber)

    def _measurement_done(self, now: float, pose: Pose | None) -> None:
        close_measurement(self, now, pose)

    # -- phases --------------------------------------------------------------------------------
    def _goal(self) -> Goal:
        """The axle-centre pose that puts the chamber on the waypoint."""
        wp = self.waypoint
        return Goal(axle_goal(self.robot, wp), self.parking_tolerance_m(), wp.tolerance_rad, wp.speed_mps, wp.reverse)

    def parking_tolerance_m(self) -> float:
        """A poor sky moves the estimate more from fix to fix than the tolerance: parking settles to
        what it can resolve (and the plot is flagged low_accuracy by its radius), not for ever."""
        resolution = self.settle_resolution_of() if self.settle_resolution_of else 0.0
        return max(self.waypoint.tolerance_m, resolution)

    def _begin_navigate(self, now: float, pose: Pose | None) -> None:
        if self.nav.planner is not None:  # the leg is searched for first (standing still)
            self.behaviour = self.nav.begin(now)
        else:
            self.behaviour = GracefulApproach(self._goal(), self.limits, approach_config(self.robot))
        if pose is not None:
            self.behaviour.start(now, pose)
        self._pending_start = pose is None

    def _motion_done(self, now: float, pose: Pose) -> None:
        if self.state == m.NAVIGATE:
            previous = self.behaviour.previous
            self._fire("arrived", m.PARK, "within the handover radius")
            self.behaviour = self.nav.park() or PrecisionPark(self._goal(), self.limits, park_config(self.robot))
            self.behaviour.start(now, pose, previous)
            return
        wp, result = self.waypoint, self.results[self.index]
        result.arrived, result.time_s, result.attempts = True, now, self.attempt + 1
        self.left_from = wp.id
        true = self.truth() if self.truth is not None else None
        result.take_parking(wp, self._goal().pose, chamber_at(self.robot, pose), pose,
                            true, None if true is None else chamber_at(self.robot, true))
        result.position_sigma_m = self.position_sigma
        result.radius95_m = self.radius95_of(*self.measure_point) if self.radius95_of is not None else None
        self.measure_flags = {"gps_operator_shift"} if self.operator_shift else set()
        uncertain = result.radius95_m if result.radius95_m is not None else self.position_sigma
        if uncertain is not None and uncertain > wp.tolerance_m:
            self.measure_flags.add("low_accuracy")  # parked on an estimate less certain than the tolerance
        self.task_index = self._resume_task if self._resume_task is not None else 0
        self._resume_task = None
        self._start_task(now, pose, "parked")

    def _motion_failed(self, now: float, pose: Pose, planned: bool = True) -> None:
        wp = self.waypoint
        if self.attempt < wp.retries:
            self.attempt += 1
            self._fire("retry", m.NAVIGATE, f"attempt {self.attempt + 1} at {wp.id}"
                                            + ("" if planned else ": no leg fitted"))
            self._begin_navigate(now, pose)
        elif wp.on_exhausted == "skip":
            if planned:  # it drove there and failed to park: it leaves from near that plot
                self.left_from = wp.id
            self._fire("skip", m.NEXT, f"{wp.id} skipped after {self.attempt + 1} attempts")
        else:
            self._fire("abort", m.ABORTED, f"{wp.id} not reached after {self.attempt + 1} attempts")

    def last_parked_id(self) -> str | None:
        """The plot the robot leaves from: the one it last parked on, or whose attempts ran out
        near it; a plot skipped for the doubt was never driven to (the robot leaves from the one
        before). A resumed run: the last one its earlier runs reached."""
        return self.left_from

    def _search_failed(self, now: float, pose: Pose, search: LegSearch) -> None:
        """No leg at all: the approach's failure rule. No room for the doubt by the hold's deadline:
        the plot is skipped (never driven on a radius that would put the true footprint out)."""
        wp = self.waypoint
        if search.failure is Found.NO_LEG:
            self._motion_failed(now, pose, planned=False)
        elif search.at_deadline is AtDeadline.ABORT:
            self._fire("abort", m.ABORTED, search.reason)
        else:
            self.results[self.index].skipped = search.reason
            self._fire("skip", m.NEXT, f"{wp.id} skipped: {search.reason}")

    def _start_task(self, now: float, pose: Pose | None, cause: str) -> None:
        tasks = self.waypoint.tasks
        if self.task_index >= len(tasks):
            self._fire("tasks_done", m.NEXT, cause)
            return
        task = tasks[self.task_index]
        dest = m.TASK_STATES[task.kind]
        trigger = {m.LOWER: "do_lower", m.MEASURE: "do_measure", m.RAISE: "do_raise", m.WAIT: "do_wait"}[dest]
        self._fire(trigger, dest, cause)
        if dest == m.LOWER:
            self._move_chamber(now, down=True)
        elif dest == m.RAISE:
            self._move_chamber(now, down=False)
        elif dest == m.MEASURE:
            carried = self.measure_done_s if self.mission.measure_interrupted == "continue" else 0.0
            if carried > 0 and self.gas_present:
                # the chamber was raised, its headspace vented: one flux cannot span two closures,
                # so 'continue' starts a fresh one in full (the interrupted record keeps its series)
                carried = 0.0
                self.measure_flags.add("fresh_closure")
                logger.info("%s: continue after an interruption: a fresh closure", self.waypoint.id)
            if task.adaptive:
                self.behaviour = AdaptiveMeasurement(task.min_s, task.duration_s, task.until_se, task.until_rel_se,
                                                     self._running_flux, carried)
            else:
                self.behaviour = Measurement(task.duration_s, carried)
            self.behaviour.start(now)
            p = pose or Pose(float("nan"), float("nan"), 0.0)
            result = self.results[self.index]
            self.samples = []
            self.measurement_id = self.journal.open_measurement(
                self.run_id, self.mission.name, self.waypoint.id, now, task.duration_s,
                (p.x, p.y, yaw_to_compass_deg(p.yaw)), (result.park_error_est_m, result.park_error_est_deg),
                self.closure_t, self.robot.gas.gas if self.gas_present else None)
            self.plots.opened(self.index, self.measurement_id, now)
        else:
            self.behaviour = Measurement(task.duration_s)
            self.behaviour.start(now)

    def task_done(self, now: float, pose: Pose | None) -> None:
        self.task_index += 1
        self._start_task(now, pose, f"{self.waypoint.tasks[self.task_index - 1].kind} done")

    def _next_waypoint(self, now: float, pose: Pose | None) -> None:
        self.index += 1
        self.task_index, self.attempt, self.measure_done_s = 0, 0, 0.0
        if self.index >= len(self.mission.waypoints):
            self._fire_finish()
            return
        self._fire("advance", m.NAVIGATE, f"to {self.waypoint.id}")
        self._begin_navigate(now, pose)

    def _fire_finish(self) -> None:
        self._fire("finish", m.DONE, "all waypoints done")
        self.journal.clear_progress(self.mission.name)

    def _resuming(self, now: float, pose: Pose | None) -> DriveCommand:
        return resuming(self, now, pose)
