"""The navigation set: fixed, seeded start/goal pairs (the thesis' two scenarios, goals behind,
goals 1 m away at 90°, long legs, random ones), run with the graceful controller (with and
without an initial rotation) and the baseline, for benchmarks and `missionbot bench`."""
from __future__ import annotations

import math
import random

from missionbot.behaviors.base import Goal
from missionbot.behaviors.baseline import RotateDriveRotate
from missionbot.behaviors.goto import GracefulGoTo, approach_config, motion_limits, park_config
from missionbot.config.robot import RobotConfig
from missionbot.messages import Pose
from missionbot.trials.nav_trial import run_trial

START = Pose(0.0, 0.0, 0.0)  # facing east


def cases(seed: int = 7) -> list[tuple[str, Pose]]:
    fixed = [
        ("thesis-1: 12 m behind, same heading", Pose(-12.0, 0.0, 0.0)),
        ("thesis-2: north-east, heading east", Pose(8.0, 6.0, 0.0)),
        ("directly behind, facing away", Pose(-6.0, 0.0, math.pi)),
        ("directly behind, close", Pose(-3.0, 0.0, 0.0)),
        ("1 m left, same heading", Pose(0.0, 1.0, 0.0)),
        ("1 m ahead, turned 90°", Pose(1.0, 0.0, math.pi / 2)),
        ("long leg east", Pose(40.0, 10.0, 0.0)),
        ("long leg south-east", Pose(30.0, -30.0, -math.pi / 2)),
        ("beside, reversed", Pose(5.0, -5.0, math.pi)),
    ]
    rng = random.Random(seed)
    for k in range(4):
        bearing, distance = rng.uniform(-math.pi, math.pi), rng.uniform(3.0, 15.0)
        fixed.append((f"random {k + 1}", Pose(distance * math.cos(bearing), distance * math.sin(bearing),
                                              rng.uniform(-math.pi, math.pi))))
    return fixed


def controllers(robot):
    lim, park = motion_limits(robot), park_config(robot)
    return {
        "graceful": lambda goal: GracefulGoTo(goal, lim, approach_config(robot, initial_rotation=False), park),
        "graceful+rot": lambda goal: GracefulGoTo(goal, lim, approach_config(robot, initial_rotation=True), park),
        "baseline": lambda goal: RotateDriveRotate(goal, lim, park),
    }


def p95(values):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, math.ceil(0.95 * len(ordered)) - 1)]


def run_set(robot: RobotConfig, localisation: str, names=None) -> dict:
    """{controller: [(case, target, TrialResult)]}"""
    makers = controllers(robot)
    results = {name: [] for name in (names or makers)}
    for case, target in cases():
        goal = Goal(target, 0.05, math.radians(2.0), 1.0)
        for name in results:
            results[name].append((case, target, run_trial(robot, makers[name], START, goal, localisation, seed=11)))
    return results


def summarise(results: dict) -> dict:
    summary = {}
    for name, rows in results.items():
        trials = [r for _, _, r in rows]
        summary[name] = {
            "failed": sum(r.status != "success" for r in trials),
            "time_s": sum(r.time_s for r in trials),
            "pivot_deg": math.degrees(sum(r.pivot_rad for r in trials)),
            "pivot_after_initial_deg": math.degrees(sum(r.pivot_rad - r.initial_pivot_rad for r in trials)),
            "path_m": sum(r.path_m for r in trials),
            "p95_est_m": p95([r.est_error_m for r in trials]), "p95_est_deg": p95([r.est_error_deg for r in trials]),
            "p95_true_m": p95([r.true_error_m for r in trials]),
            "p95_true_deg": p95([r.true_error_deg for r in trials]),
            "max_curvature": max(r.max_curvature for r in trials),
        }
    return summary
