"""The end of a measurement at a plot: the flux from its series, then the record's close and the
next phase in one transaction (the mission runner's, split out for size)."""
from __future__ import annotations

from ..behaviors.measure import compute_flux
from ..messages import Pose
from ..record.journal import FluxFields


def close_measurement(runner, now: float, pose: Pose | None) -> None:
    """The flux, then the record's close and the next phase in one transaction: a kill leaves
    either the measurement open (and the phase Measure) or both done."""
    result, wp_result = None, runner.results[runner.index]
    true_flux = runner.gas_truth() if runner.gas_truth is not None else None
    place = tuple(sorted(runner.measure_flags))
    closure_s = runner.behaviour.done_s
    stop_reason = getattr(runner.behaviour, "stop_reason", None) or "fixed"
    if runner.gas_present:
        result = compute_flux(runner.samples, runner.closure_t if runner.closure_t is not None else now,
                              runner.robot.chamber, runner.robot.gas, f"{runner.mission.name}/{runner.waypoint.id}",
                              runner.robot.gas.selection)
        fields = FluxFields(result.value, result.se, result.method, result.n, result.r, result.flags + place,
                            true_flux, closure_s, stop_reason, result.dead_band_s, result.mdf, result.f_detect)
    else:
        fields = FluxFields(None, None, None, 0, None, ("no_analyzer",) + place, true_flux, closure_s, stop_reason)
    with runner.journal.transaction():
        runner.journal.close_measurement(runner.measurement_id, now, runner.behaviour.done_s, "completed")
        runner.journal.set_flux(runner.measurement_id, fields)
        runner.plots.closed(runner.measurement_id, now)
        runner.measurement_id = None
        runner.measure_done_s = 0.0
        wp_result.measured = True
        if result is not None:
            wp_result.take_flux(result, true_flux, closure_s, stop_reason)
        wp_result.flags = sorted(set(wp_result.flags) | set(fields.flags))
        runner.task_done(now, pose)
