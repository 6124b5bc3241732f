"""The mission runner's restart from the journal: the interrupted phase taken as paused, the
measurement a kill left open closed at the time it had measured, and what earlier runs of the
resume chain did carried over (the mission runner's, split out by phase)."""
from __future__ import annotations

import logging

from missionbot.fsm import mission as m
from missionbot.record.journal import FluxFields, Progress
from missionbot.executive.results import earlier_results

logger = logging.getLogger("missionbot.executive.mission_runner")  # the runner's log, as before the split


def restore(runner, p: Progress) -> None:
    """A restart: the interrupted phase is taken as paused (a pause's own phase, as it was
    paused from); the chamber state is not known. What earlier runs did is carried over."""
    runner.index, runner.task_index, runner.attempt = p.waypoint_index, p.task_index, p.attempt
    runner.measure_done_s = p.measure_done_s
    runner.operator_shift = p.operator_shift
    waypoints = runner.mission.waypoints
    for result in runner.results[:runner.index]:
        result.arrived = True
    runner.left_from = waypoints[runner.index - 1].id if runner.index > 0 else None
    earlier_results(runner.results, runner.journal.measurements_of_runs(
        runner.mission.name, runner.journal.run_chain(p.run_id)))
    if p.phase in (m.DONE, m.ABORTED, m.FAILED) or runner.index >= len(waypoints):
        runner.index = len(waypoints)
        return
    phase = p.paused_from if p.phase in (m.PAUSED, m.RESUMING) else p.phase
    runner.paused_phase = phase if phase not in (None, m.PAUSED, m.RESUMING, m.READY) else m.NAVIGATE
    interrupted = runner.journal.open_measurement_of(runner.mission.name, runner.waypoint.id)
    if interrupted is not None:  # killed while measuring: closed now, at the time it had measured
        measurement_id, runner.measure_done_s = interrupted
        with runner.journal.transaction():
            runner.journal.close_crashed(measurement_id, runner.measure_done_s)
            runner.journal.set_flux(measurement_id, FluxFields(None, None, None, 0, None, ("interrupted", "restart"),
                                                               closure_s=runner.measure_done_s,
                                                               stop_reason="interrupted"))
    runner.machine.machine.set_state(m.PAUSED)
    runner.pause_reason = "restart"
