"""Localisation integrity figures, per GPS grade and for GPS steps (prints; not a test).

Per grade (standalone, DGPS, RTK float, RTK fixed; a ±7° heading-dependent compass offset): mission
time relative to RTK fixed, holds, heading RMSE, true parking error p50/p95, the share of
measurements flagged. For RTK-fixed steps of 1–2 m lasting up to 60 s, on the way and while
measuring: the largest true error of an unflagged measurement."""
from __future__ import annotations

import logging
import random
import statistics
import tempfile
from pathlib import Path

from missionbot.config import load_robot
from missionbot.mission import load_mission
from missionbot.run import RunOptions, run_mission
from missionbot.scenario import FaultSpec, GpsSpec, ImuSpec, Scenario

logging.basicConfig(level=logging.ERROR)
GRADES = ("standalone", "dgps", "rtk_float", "rtk_fixed")
SEEDS = (1, 2, 3)
MISSION = """name: six
defaults: {speed_mps: 1.0, tolerance_m: 0.05, tolerance_deg: 2.0, measure_s: 20}
waypoints:
  - {id: p1, x: 6.0, y: 0.0, heading_deg: 90, tasks: [lower_chamber, measure, raise_chamber]}
  - {id: p2, x: 12.0, y: 0.0, heading_deg: 90, tasks: [lower_chamber, measure, raise_chamber]}
  - {id: p3, x: 12.0, y: 6.0, heading_deg: 0, tasks: [lower_chamber, measure, raise_chamber]}
  - {id: p4, x: 6.0, y: 6.0, heading_deg: 270, tasks: [lower_chamber, measure, raise_chamber]}
  - {id: p5, x: 0.0, y: 6.0, heading_deg: 270, tasks: [lower_chamber, measure, raise_chamber]}
  - {id: p6, x: 0.0, y: 0.0, heading_deg: 180, tasks: [lower_chamber, measure, raise_chamber]}
"""


def _run(folder: Path, scenario: Scenario, seed: int) -> dict:
    path = folder / "six.yaml"
    path.write_text(MISSION)
    return run_mission(load_mission(path), load_robot(), RunOptions(db=str(folder / f"j{seed}.db"), seed=seed,
                                                                    scenario=scenario, record=False, max_sim_s=3000))


def _pct(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))] if values else float("nan")


def grades(folder: Path) -> None:
    print(f"{'grade':11s} {'time ×RTK':>9s} {'holds':>5s} {'heading°':>8s} {'park p50 cm':>11s} "
          f"{'p95 cm':>7s} {'flagged':>7s} outcomes")
    rtk_time = None
    rows = {}
    for grade in reversed(GRADES):
        summaries = [_run(folder, Scenario(gps=GpsSpec(model=grade), imu=ImuSpec(compass_offset_deg=7.0)), seed)
                     for seed in SEEDS]
        time_s = statistics.mean(s["sim_time_s"] for s in summaries)
        rtk_time = rtk_time or time_s
        parks = [w["park_error_true_m"] * 100 for s in summaries for w in s["waypoints"] if w["arrived"]]
        measured = [w for s in summaries for w in s["waypoints"] if w["measured"]]
        flagged = sum(bool(set(w["flags"]) - {"below_detection", "resumed"}) for w in measured)
        rows[grade] = (f"{grade:11s} {time_s / rtk_time:9.2f} "
                       f"{statistics.mean(sum(e['kind'] == 'hold' for e in s['events']) for s in summaries):5.1f} "
                       f"{statistics.mean(s['estimator']['heading_rmse_deg'] for s in summaries):8.2f} "
                       f"{_pct(parks, 0.5):11.1f} {_pct(parks, 0.95):7.1f} {flagged / max(1, len(measured)):7.0%} "
                       f"{sorted({s['outcome'] for s in summaries})}")
    for grade in GRADES:
        print(rows[grade])


def steps(folder: Path, cases: int = 12) -> None:
    rng = random.Random(5)
    worst, flagged, total, holds = 0.0, 0, 0, 0
    for case in range(cases):
        size = rng.uniform(1.0, 2.0)
        angle = rng.uniform(0, 6.283)
        at = rng.uniform(3.0, 150.0)  # on the way, parking or measuring
        duration = rng.uniform(5.0, 60.0)
        fault = FaultSpec(at_s=at, kind="gps_jump", dx_m=size * __import__("math").cos(angle),
                          dy_m=size * __import__("math").sin(angle), duration_s=duration)
        s = _run(folder, Scenario(gps=GpsSpec(model="rtk_fixed"), imu=ImuSpec(compass_offset_deg=7.0),
                                  faults=[fault]), case)
        holds += sum(e["kind"] == "hold" for e in s["events"])
        for w in s["waypoints"]:
            if not w["measured"]:
                continue
            total += 1
            if {"gps_inconsistent", "gps_operator_shift", "low_accuracy"} & set(w["flags"]):
                flagged += 1
            else:
                worst = max(worst, w["park_error_true_m"])
    print(f"\nRTK-fixed GPS steps of 1–2 m lasting 5–60 s at random times ({cases} runs of six plots): "
          f"{total} measurements, {flagged} flagged, {holds} holds; largest true error of an unflagged "
          f"measurement {worst * 100:.1f} cm (aim ≤ 10 cm)")


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        grades(Path(folder))
        steps(Path(folder))


if __name__ == "__main__":
    main()
