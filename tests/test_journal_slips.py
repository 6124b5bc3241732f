"""Journal slips, each with a kill at the point it slipped: a plot with two measurements resumes
at the lowering of the second; a crashed measurement is closed with an end time; a pause during
a measurement is one commit; the operator's GPS shift is still on the plots after a restart."""
import pytest
from runs import lockstep

from missionbot.config.scenario import FaultSpec, GpsSpec, Scenario
from missionbot.record.journal import Journal
from missionbot.sim.pad import PadStep
from missionbot.wiring.controls import RunControls

pytestmark = pytest.mark.sim

TWO = """name: slips
defaults: {speed_mps: 1.0, tolerance_m: 0.05, tolerance_deg: 2.0, measure_s: 8}
waypoints:
  - {id: p1, x: 4.0, y: 0.0, heading_deg: 90,
     tasks: [lower_chamber, measure, raise_chamber, lower_chamber, measure, raise_chamber]}
  - {id: p2, x: 4.0, y: 3.0, heading_deg: 0, tasks: [lower_chamber, measure, raise_chamber]}
"""


class Killed(BaseException):
    """kill -9: nothing of the program runs on (an open transaction rolls back)."""


def _run(tmp_path, **options):
    path = tmp_path / "slips.yaml"
    path.write_text(TWO)
    return lockstep(tmp_path, path, max_sim_s=400, **options)


def _rows(tmp_path):
    journal = Journal(tmp_path / "j.db")
    try:
        return journal.measurements("slips"), journal.load_progress("slips")
    finally:
        journal.close()


def _measured_s(snapshot) -> float:
    return snapshot.closure.measured_s if snapshot.closure is not None else 0.0


def _kill_when(condition):
    def observer(snapshot, truth):
        if condition(snapshot):
            raise Killed(snapshot.phase)
    return observer


def test_a_plot_with_two_measurements_resumes_at_the_second_lowering(tmp_path):
    # killed while p1's second measurement runs
    with pytest.raises(Killed):
        _run(tmp_path, observer=_kill_when(lambda s: s.waypoint_index == 0 and s.task_index == 4
                                           and s.phase == "Measure" and _measured_s(s) > 3.0))
    summary = _run(tmp_path, resume=True)
    assert summary["outcome"] == "completed"
    rows, _ = _rows(tmp_path)
    completed = [r["waypoint_id"] for r in rows if r["status"] == "completed"]
    assert completed == ["p1", "p1", "p2"]  # p1's first measurement is not taken again
    lowered = [t for t in summary["transitions"] if t["to"] == "LowerChamber"]
    assert len(lowered) == 2  # p1's second lowering, then p2's


def test_a_crashed_measurement_is_closed_with_an_end_time(tmp_path):
    with pytest.raises(Killed):
        _run(tmp_path, observer=_kill_when(lambda s: s.phase == "Measure" and _measured_s(s) > 5.0))
    rows, _ = _rows(tmp_path)
    assert [r["status"] for r in rows] == ["started"] and rows[0]["end_t"] is None
    assert _run(tmp_path, resume=True)["outcome"] == "completed"
    rows, _ = _rows(tmp_path)
    crashed = rows[0]
    assert crashed["status"] == "interrupted" and crashed["end_t"] is not None
    assert crashed["end_t"] == pytest.approx(crashed["start_t"] + crashed["measured_s"])
    assert crashed["measured_s"] >= 5.0
    assert all(r["end_t"] is not None for r in rows)


def test_a_pause_during_a_measurement_is_one_commit(tmp_path, monkeypatch):
    original = Journal.save_progress
    saves = []

    def save_then_die(self, progress):
        original(self, progress)
        saves.append((progress.phase, self.db.in_transaction))
        if progress.phase == "Paused":
            raise Killed("paused")  # the record's close must roll back with it

    controls = RunControls()

    def pause_while_measuring(snapshot, truth):  # B: manual override, the measurement paused
        if snapshot.phase == "Measure" and _measured_s(snapshot) > 4.0:
            controls.press("b")

    monkeypatch.setattr(Journal, "save_progress", save_then_die)
    with pytest.raises(Killed):
        _run(tmp_path, observer=pause_while_measuring, controls=controls)
    monkeypatch.setattr(Journal, "save_progress", original)
    assert saves[-1] == ("Paused", True)  # inside the transaction that closes the record
    rows, progress = _rows(tmp_path)
    assert progress.phase == "Measure" and [r["status"] for r in rows] == ["started"]  # all or nothing
    assert _run(tmp_path, resume=True)["outcome"] == "completed"
    rows, _ = _rows(tmp_path)
    assert sorted(r["waypoint_id"] for r in rows if r["status"] == "completed") == ["p1", "p1", "p2"]


def test_the_operators_gps_shift_survives_a_restart(tmp_path):
    stays = Scenario(gps=GpsSpec(model="rtk_fixed"), faults=[FaultSpec(at_s=3.0, kind="gps_jump", dx_m=0.0, dy_m=1.2)])
    with pytest.raises(Killed):  # Y accepts the step; killed on the way to p2
        _run(tmp_path, scenario=stays, pad_script=[PadStep(at_s=10.0, press="y")],
             observer=_kill_when(lambda s: s.waypoint_index == 1 and s.phase == "Navigate"))
    _, progress = _rows(tmp_path)
    assert progress.operator_shift
    summary = _run(tmp_path, resume=True, scenario=Scenario(gps=GpsSpec(model="rtk_fixed")))
    assert summary["outcome"] == "completed"
    assert "gps_operator_shift" in summary["waypoints"][1]["flags"]
