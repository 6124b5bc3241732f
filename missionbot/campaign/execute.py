"""One campaign run: its mission, scenario and pad script drawn from its seed, the run itself on the
simulated robot, and the robot's invariants checked against the summary, the journal and the
simulated truth. A plain function of plain data: it runs the same in any process of any engine."""
from __future__ import annotations

import json
import logging
import random
import tempfile
import traceback
from dataclasses import dataclass
from pathlib import Path

import yaml

from .spec import CampaignSpec, RandomPlots, RunTask, apply_params, draw_scenario, mission_file, random_plots_yaml

logger = logging.getLogger(__name__)

MISPLACED_M = 0.10  # an unflagged measurement further than this from its plot is a violation
PLACE_FLAGS = {"gps_inconsistent", "gps_operator_shift", "low_accuracy"}  # flags that warn of the place


@dataclass(frozen=True)
class RunFiles:
    """What a run is made of, as files: `missionbot run MISSION --scenario S --robot R --seed N` replays it."""

    mission: str  # YAML text
    scenario: str
    pad: str
    robot_overrides: tuple


def prepare(spec: CampaignSpec, task: RunTask) -> tuple[RunFiles, dict, str]:
    """(files, drawn scenario values, mission label), deterministic from the task's seed."""
    rng = random.Random(task.seed)
    source = spec.missions[task.mission_index]
    if isinstance(source, str):
        mission_text, label = mission_file(spec.source, source).read_text(), source
    else:
        cfg = RandomPlots(**source["random_plots"])
        mission_text, label = random_plots_yaml(cfg, rng, f"random-{task.seed}"), f"random_plots:{cfg.n}"
    scenario, pad, drawn = draw_scenario(spec.scenario, rng)
    return RunFiles(mission_text, yaml.safe_dump(scenario, sort_keys=False), yaml.safe_dump(pad, sort_keys=False),
                    task.params), drawn, label


def write_files(files: RunFiles, folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = {"mission": folder / "mission.yaml", "scenario": folder / "scenario.yaml",
             "pad": folder / "scenario.pad.yaml"}
    paths["mission"].write_text(files.mission)
    paths["pad"].write_text(files.pad if files.pad.strip() not in ("[]", "") else "[]\n")
    text = files.scenario + ("pad: scenario.pad.yaml\n" if files.pad.strip() not in ("[]", "") else "")
    paths["scenario"].write_text(text)
    return paths


def execute(spec: CampaignSpec, task: RunTask, keep: Path | None = None) -> dict:
    """Run one task; ``keep``: a folder for its files and a recording (a violation's replay)."""
    from ..config import load_robot
    from ..mission import load_mission
    from ..run import RunOptions, run_mission
    from ..scenario import load_scenario
    from ..sim.pad import load_pad_script

    files, drawn, label = prepare(spec, task)
    one_wheel: list[str] = []

    def observer(now, session, executive):
        drive = session.drive
        for side, frame in drive.last_sent.items():
            if frame and frame[1] != 0:
                others = [s for s, node in drive.nodes.items() if s is not side and node.power.state != "OperationEnabled"]
                if others and len(one_wheel) < 5:
                    one_wheel.append(f"t={now:.2f}: {side.value} commanded {frame[1]} rpm while "
                                     f"{', '.join(s.value for s in others)} not enabled")

    result = {"run": task.run, "seed": task.seed, "mission": label, "scenario": drawn,
              "params": dict(task.params), "violations": [], "error": None}
    with tempfile.TemporaryDirectory() as tmp:
        folder = keep or Path(tmp)
        paths = write_files(files, folder)
        try:
            robot = apply_params(load_robot(spec.robot), task.params)
            scenario = load_scenario(paths["scenario"])
            pad = load_pad_script(scenario.pad, robot.pad) if scenario.pad else None
            mission = load_mission(paths["mission"])
            from ..trials.footprint import FootprintChecker

            truth = FootprintChecker.of(mission, robot)  # boundary, keep_out, plot_trampled: every physics step
            summary = run_mission(mission, robot, RunOptions(
                db=str(folder / "journal.db"), seed=task.seed, scenario=scenario, pad_script=pad,
                max_sim_s=spec.max_sim_s, record=keep is not None, record_path=str(folder / "run.rrd"),
                observer=observer, truth_observer=truth.observe))
            records = _records(folder / "journal.db")
        except Exception as exc:  # an uncaught exception is itself a violation: the run is kept
            result.update(outcome="failed", sim_time_s=None, error=f"{type(exc).__name__}: {exc}",
                          violations=[f"uncaught exception: {type(exc).__name__}: {exc}"], waypoints=[],
                          traceback=traceback.format_exc(limit=5))
            return result
    result.update(outcome=summary["outcome"], sim_time_s=summary["sim_time_s"],
                  estimator=summary["estimator"], waypoints=summary["waypoints"],
                  error=summary.get("error"), events=len(summary.get("events", [])))
    result["violations"] = violations(summary, records, one_wheel) + truth.violations()
    if keep is not None:
        (keep / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return result


def _why(summary: dict) -> str:
    """What a run that did not complete was doing when it ended: an error, its last fault, its last cause."""
    if summary.get("error"):
        return summary["error"]
    mission = [t for t in summary.get("transitions", []) if t["machine"] == "mission"]
    last = mission[-1] if mission else None
    faults = summary.get("faults") or []
    if last is not None and last["to"] in ("Aborted", "Failed"):
        return last["cause"]
    stuck = f"stuck in {summary.get('mission_state')} at {summary['sim_time_s']:.0f} s"
    return f"{stuck} after {faults[-1]['kind']}: {faults[-1]['text']}" if faults else stuck


def _records(db: Path) -> list[tuple]:
    import sqlite3

    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT waypoint_id, status FROM measurements ORDER BY id").fetchall()


def violations(summary: dict, records: list[tuple], one_wheel: list[str]) -> list[str]:
    out = []
    for wp in summary["waypoints"]:
        true = wp.get("park_error_true_m")
        if wp["measured"] and true is not None and true > MISPLACED_M and not PLACE_FLAGS & set(wp["flags"]):
            out.append(f"{wp['id']}: measured {true * 100:.1f} cm from its plot, unflagged")
    completed: dict[str, int] = {}
    for waypoint, status in records:
        if status == "completed":
            completed[waypoint] = completed.get(waypoint, 0) + 1
    out += [f"{w}: measured {n} times" for w, n in completed.items() if n > 1]
    out += [f"one wheel: {text}" for text in one_wheel]
    if summary["outcome"] != "completed":
        out.append(f"outcome {summary['outcome']}: {_why(summary)}")
    if summary.get("error"):
        out.append(f"error: {summary['error']}")
    return out
