"""`missionbot run`: one mission on the simulated robot (default) or the real one.

Wires the session (clock, CAN drive, GPS, IMU, localiser), the pad, the journal and the
executive into the tick loop, and writes the run summary."""
from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from missionbot.behaviors.goto import motion_limits
from missionbot.config.robot import RobotConfig
from missionbot.drivers.gamepad import Gamepad
from missionbot.executive.executive import Executive, ExecutiveInputs
from missionbot.executive.mission_runner import MissionRunner
from missionbot.config.mission import Mission
from missionbot.runtime.realtime import BACKGROUND_START_S, start_background_worker
from missionbot.record.journal import Journal
from missionbot.record.viewer import VIEWER_PORT
from missionbot.config.scenario import Scenario
from missionbot.wiring.session import open_session, uses_wall_clock
from missionbot.wiring.stuck import StuckWatcher

logger = logging.getLogger(__name__)


class NothingToResume(ValueError):
    pass


class RecordingUnavailable(ValueError):
    pass


@dataclass
class RunOptions:
    can_spec: str | None = None
    gps_device: str | None = None
    imu_device: str | None = None
    gas_device: str | None = None
    seed: int = 1
    realtime: bool = False
    scenario: Scenario | None = None
    pad_script: list | None = None
    can_log: str | None = None
    max_sim_s: float = 3600.0
    db: str = "runs/missionbot.db"
    resume: bool = False
    wait_for_pad: bool = False
    observer: object = None  # observer(now, session, executive) after each control tick (tests, tools)
    record: bool = True
    record_path: str | None = None  # default runs/<mission>-<run id>.rrd
    view: bool = False  # also stream the recording live to a viewer
    viewer_port: int = VIEWER_PORT  # of the viewer on 127.0.0.1 that --view streams to
    stuck_after_s: float | None = None  # no phase change, no distance this long (simulated): outcome stuck
    truth_observer: object = None  # truth_observer(now, true_pose, runner) after every physics step (simulation)
    flux_pool: object = None  # an executor for the flux fits off the tick; None: a worker process in real time
    snapshots: object = None  # a snapshot.SnapshotBus: the tick publishes one Snapshot to it (console, status)
    operator_inputs: object = None  # a queue.SimpleQueue of (source, action, pad button): the console's pad-equivalent presses


def _stop_background(pool) -> None:
    if pool is not None:
        pool.shutdown(wait=False, cancel_futures=True)


def run_mission(mission: Mission, robot: RobotConfig, opts: RunOptions) -> dict:
    scenario = opts.scenario or Scenario()
    from missionbot.behaviors.controllers import planner_for
    from missionbot.planning.plan import ordered, refuse_unplanned, refuse_unreachable

    planner = refuse_unreachable(mission, planner_for(mission, robot))  # an unreachable plot: refused before anything moves
    as_filed = mission
    mission, _ = ordered(mission, planner, scenario.start.pose)
    planner.mission = mission
    plan = refuse_unplanned(as_filed, planner.plan(scenario.start.pose, list(range(len(mission.waypoints)))))
    plan_json = plan.as_json()  # once: the summary is written at every phase change
    # a flux's fits and a leg's planning take longer than the controllers' watch on our heartbeat:
    # in real time they run in a worker process (a thread would hold the GIL against the tick),
    # spawned and its imports done before the drive is brought up
    background = start_background_worker() if uses_wall_clock(robot, opts.can_spec, opts.realtime) else None
    legs_worker = None
    if background is not None:  # its planners built there before the drive comes up (else the tick plans)
        from missionbot.executive.leg_search import ProcessLegs

        legs_worker = ProcessLegs(mission, robot, background)
        legs_worker.wait_ready(BACKGROUND_START_S)
    try:
        session = open_session(robot, opts.can_spec, realtime=opts.realtime, seed=opts.seed, can_log=opts.can_log,
                               scenario=scenario, sensors=True, frame=mission.frame, gps_device=opts.gps_device,
                               imu_device=opts.imu_device, gas_device=opts.gas_device,
                               plots=[(wp.id, wp.x, wp.y) for wp in mission.waypoints])
    except BaseException:
        _stop_background(background)
        raise
    journal = Journal(opts.db, durable=session.sim is None)  # a real robot's journal survives power loss
    progress = journal.load_progress(mission.name) if opts.resume else None
    if opts.resume and progress is None:
        journal.close()
        session.close()
        _stop_background(background)
        raise NothingToResume(f"{mission.source}: nothing to resume for mission {mission.name!r} in {opts.db}")
    if not opts.resume:
        journal.clear_progress(mission.name)
    run_id = journal.start_run(mission.name, mission.source, robot.name, opts.seed,
                               progress.run_id if progress else None)
    drive, sim, localiser, gas = session.drive, session.sim, session.localiser, session.gas
    chamber = robot.chamber
    runner = MissionRunner(
        mission, robot, motion_limits(robot), journal, run_id,
        set_chamber=lambda on: drive.set_output(chamber.node, chamber.output, on),
        chamber_live=lambda: drive.healthy and drive.outputs_available(chamber.node),
        truth=(lambda: sim.true_pose) if sim is not None else None, progress=progress,
        gas_present=gas is not None,
        gas_truth=(lambda: sim.gas.true_flux) if sim is not None and sim.gas is not None else None,
        planner=planner)
    pad = _open_pad(robot, opts, session)
    executive = Executive(runner, pad, auto_start=not opts.wait_for_pad)
    executive.acknowledge_hook = drive.acknowledge
    executive.accept_gps_hook = localiser.ekf.accept_gps_solution
    runner.radius95_of = localiser.ekf.radius95
    runner.flux_pool = opts.flux_pool or (background if gas is not None else None)
    if legs_worker is not None:  # a leg's planning too, in the same worker (the tick's planners its fallback)
        legs_worker.fallback, runner.nav.legs = runner.nav.legs, legs_worker
    runner.settle_resolution_of = localiser.ekf.settle_resolution
    recorder = None
    if opts.record:
        try:
            recorder = _open_recorder(mission, opts, run_id)
        except ValueError:  # nothing has moved: the run ends before it starts
            session.close()
            _stop_background(background)
            journal.end_run(run_id, "not started")
            journal.close()
            raise
    injector = None
    if sim is not None and scenario.faults:
        from missionbot.sim.faults import FaultInjector

        injector = FaultInjector(sim, scenario.faults)
        session.runtime.add("faults", 100.0, injector.tick)
    stuck = StuckWatcher(opts.stuck_after_s) if opts.stuck_after_s else None
    if sim is not None and opts.truth_observer is not None:
        from missionbot.sim.robot import PHYSICS_RATE_HZ

        session.runtime.add("truth", PHYSICS_RATE_HZ, lambda now: opts.truth_observer(now, sim.true_pose, runner))

    def control(now: float) -> None:
        nonlocal reported
        if injector is not None and injector.master_silent:
            return  # the PC has hung: no heartbeat, no commands
        ekf = localiser.ekf
        if gas is not None:
            runner.on_gas(gas.poll(now))
        inputs = ExecutiveInputs(ekf.pose if ekf.initialised else None, localiser.healthy, drive.healthy,
                                 list(drive.new_faults), gas is None or gas.healthy(now), localiser.consistent,
                                 ekf.health.position_sigma if ekf.initialised else None,
                                 ekf.gps_integrity.step_onset)
        drive.new_faults.clear()
        if opts.operator_inputs is not None:
            _take_operator_inputs(now, opts.operator_inputs, executive, journal, run_id)
        command, enable = executive.tick(now, inputs)
        drive.set_command(command, enable)
        drive.tick(now)
        if recorder is not None:
            recorder.observe(now, session, executive)
            progress_now = (runner.index, runner.state, len(executive.faults))
            if progress_now != reported:  # a phase changed, a fault
                reported = progress_now
                _write_summary(recorder, summary_of(RUNNING))
        if snapshots is not None:
            opts.snapshots.publish(snapshots.build(now))
        if opts.observer is not None:
            opts.observer(now, session, executive)
        if stuck is not None and stuck.tick(now, (runner.index, runner.state, executive.mode.state),
                                            _position(sim, ekf)):
            session.runtime.stop()

    def summary_of(outcome: str) -> dict:
        return {
            "mission": mission.name, "seed": opts.seed, "outcome": outcome,
            "sim_time_s": round(session.clock.now(), 3), "wall_time_s": round(time.monotonic() - wall_start, 3),
            "estimator": estimator_summary(session),
            "waypoints": [r.as_json() for r in runner.results],
            "faults": [f.as_json() for f in executive.faults],
            "can": session.link.counters.as_json(),
            "realtime": session.realtime.as_json(),
            "plan": plan_json | {"replans": sum(1 for t in runner.transitions if "replanned" in t.cause)},
            "drive_notes": list(drive.notes),
            "holds": [h.as_json() for h in executive.holds],
            "events": sorted([e.as_json() for e in localiser.ekf.events] + executive.events, key=lambda e: e["t_s"]),
            "sensors": {"gps": dict(localiser.gps.counts) if localiser.gps else None,
                        "imu": dict(localiser.imu.counts) if localiser.imu else None,
                        "gas": dict(gas.counts) if gas is not None else None},
            "run_id": run_id, "resumed": progress is not None, "mission_state": runner.state,
            "transitions": [{"t_s": round(t.t, 3), "machine": t.machine, "from": t.source, "to": t.dest,
                             "cause": t.cause} for t in executive.transitions],
        } | ({"recording": str(recorder.path)} if recorder is not None else {}) | \
            ({"stuck": stuck.as_json()} if stuck is not None and stuck.cause else {})

    reported = None  # (waypoint, phase, faults) of the summary last written beside the recording
    snapshots = None
    if opts.snapshots is not None:
        from missionbot.wiring.snapshot_builder import SnapshotBuilder

        planned = [tuple(point) for leg in plan_json["legs"] for point in leg["path"]]
        snapshots = SnapshotBuilder(mission, robot, session, executive, runner, run_id, planned_path=planned)
    wall_start = time.monotonic()
    outcome, error = "failed", None
    stopped_by: list[int] = []

    def on_signal(signum, _frame) -> None:  # SIGTERM, SIGINT: stop at the end of this tick, cleanly
        stopped_by.append(signum)
        session.runtime.stop()

    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        drive.bring_up(session.clock.now())
        session.runtime.add("localiser", robot.can.command_rate_hz, localiser.tick)
        session.runtime.add("control", robot.can.command_rate_hz, control)
        if not stopped_by:  # a signal from here on is seen at the next tick, even before run() starts
            session.runtime.run(until=lambda now: runner.finished or bool(stopped_by), duration=opts.max_sim_s)
        outcome = {"Done": "completed", "Failed": "failed"}.get(runner.state, "aborted")
        if stuck is not None and stuck.cause and not runner.finished:
            outcome = "stuck"
        if stopped_by and not runner.finished:
            outcome = "interrupted"
            logger.warning("stopped by %s: zero, disable, pre-operational", signal.Signals(stopped_by[0]).name)
    except Exception as exc:  # bring-up failure and the like: reported, nothing driven
        logger.error("run failed: %s", exc)
        error = str(exc)
    finally:
        if previous:  # stopping now: a second Ctrl-C must not cut the disarm short
            for sig in previous:
                signal.signal(sig, _stopping_already)
        try:
            drive.set_command(drive.command.stop(), False)
            with contextlib.suppress(Exception):  # the zero goes out before the controllers are stood down
                drive.tick(session.clock.now())
            session.close()
        finally:
            _stop_background(background)
            if runner.flux_pool is not None and runner.flux_pool is not background:
                runner.flux_pool.shutdown(wait=False, cancel_futures=True)
            try:
                journal.end_run(run_id, outcome)
                journal.close()
            finally:  # Ctrl-C works again after the run, whatever the journal did
                for sig, handler in previous.items():
                    signal.signal(sig, handler)
    summary = summary_of(outcome)
    if error:
        summary["error"] = error
    if snapshots is not None:
        opts.snapshots.publish(snapshots.build(session.clock.now(), outcome))
    if recorder is not None:
        recorder.finish(session.clock.now(), summary, mission)
        _write_summary(recorder, summary)
    return summary


def _stopping_already(signum, _frame) -> None:
    logger.warning("%s: stopping already (zero, disarm, pre-operational); wait", signal.Signals(signum).name)


def _position(sim, ekf) -> tuple[float, float] | None:
    pose = sim.true_pose if sim is not None else (ekf.pose if ekf.initialised else None)
    return None if pose is None else (pose.x, pose.y)


def _take_operator_inputs(now: float, inputs, executive, journal, run_id: int) -> None:
    """The console's presses: journaled with their source, then given to the executive as the pad's."""
    import queue

    while True:
        try:
            source, action, button = inputs.get_nowait()
        except queue.Empty:
            return
        journal.log_action(run_id, now, source, action)
        executive.remote_pressed.add(button)


RUNNING = "running"  # the outcome in the summary a run keeps beside its recording until it ends


def _write_summary(recorder, summary: dict) -> None:
    """The summary beside the recording, for `missionbot report`; replaced whole, so that a run
    killed at any moment leaves the last one readable."""
    path = recorder.path.with_suffix(".json")
    partial = path.with_suffix(".json.part")
    partial.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(partial, path)


def _open_recorder(mission: Mission, opts: RunOptions, run_id: int):
    try:
        from missionbot.record.recorder import Recorder
    except ImportError as exc:
        raise RecordingUnavailable("recording needs rerun-sdk: pip install -e '.[record]', "
                                   f"or run with --no-record ({exc})") from None
    path = opts.record_path or str(Path(opts.db).parent / f"{mission.name}-{run_id}.rrd")
    return Recorder(path, f"{mission.name}-{run_id}", mission, live=opts.view, viewer_port=opts.viewer_port)


def _open_pad(robot: RobotConfig, opts: RunOptions, session) -> Gamepad | None:
    if session.sim is not None and robot.pad.device == "sim":
        from missionbot.sim.pad import SimPad

        session.sim.pad = SimPad(robot.pad, opts.pad_script or [], session.clock.now)
        return Gamepad(robot.pad, session.sim.pad)
    if robot.pad.device == "sim":
        return None  # real robot, no pad configured: the run is started and stopped from here
    return Gamepad.open(robot.pad)


def estimator_summary(session) -> dict:
    """Estimate against truth (where the truth is known: a simulated run) and the gate counts."""
    localiser = session.localiser
    health, score = localiser.ekf.health, localiser.score
    out = {"position_rmse_m": _round(score.position_rmse, 4), "heading_rmse_deg": _round(score.heading_rmse_deg, 3),
           "gps_raw_rmse_m": None, "gps_accepted": health.gps_accepted, "gps_rejected": health.gps_rejected}
    gps = session.sim.gps if session.sim is not None else None
    if gps is not None:
        out["gps_raw_rmse_m"] = _round(gps.raw_rmse, 4)
    return out


def _round(value, digits):
    return None if value is None else round(value, digits)


def default_db() -> Path:
    return Path("runs") / "missionbot.db"
