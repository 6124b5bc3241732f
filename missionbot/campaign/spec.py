"""The campaign file: missions, scenario generators, seeds and robot-config parameter grids, checked
like a mission (``file:line: field: message``), and the deterministic draw of each run from its seed."""
from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import random
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from shapely.geometry import Point

from missionbot.config.field_shape import boundary_polygon, covers_point, prepared
from missionbot.config.robot import load_robot
from missionbot.config.scenario import FaultName
from missionbot.config.yamlsource import ConfigError, LocatedDict, LocatedList, bind, load_yaml

logger = logging.getLogger(__name__)

GPS_MODELS = ("standalone", "dgps", "rtk_float", "rtk_fixed", "perfect")
SCENARIO_KEYS = ("gps_model", "compass_offset_deg", "slip", "gas_flux", "faults")
# every fault kind a scenario knows a campaign may draw, but a pad lost (nobody would drive on);
# by default all but the test-only one
FAULT_KINDS = tuple(k for k in typing.get_args(FaultName) if k != "pad_loss")
DEFAULT_FAULT_KINDS = [k for k in FAULT_KINDS if not k.startswith("test_")]
LATCHING = {"heartbeat_loss", "master_loss", "emcy", "feedback_loss", "drive_disable", "controller_reboot",
            "bus_off"}  # an operator acknowledges these: the drawn pad script does


@dataclass(frozen=True)
class RandomPlots:
    n: int = 4
    boundary: list[dict[str, float]] = field(default_factory=lambda: [{"x": -2, "y": -2}, {"x": 20, "y": -2},
                                                          {"x": 20, "y": 20}, {"x": -2, "y": 20}])
    measure_s: float = 10.0
    min_spacing_m: float = 3.0
    margin_m: float = 1.0  # plots at least this far inside the boundary (the planner finds the room to park)
    keep_outs: int = 2  # small rectangles (a tree, a station) the robot must keep off

    def validate(self):
        if not 1 <= self.n <= 50:
            return "n", "must be within 1..50"
        if len(self.boundary) < 3 or any(set(p) != {"x", "y"} for p in self.boundary):
            return "boundary", "a polygon of at least three {x, y} points"
        if self.measure_s <= 0:
            return "measure_s", "must be positive"
        return None


@dataclass(frozen=True)
class CampaignSpec:
    missions: list[Any]
    runs: Optional[int] = None
    seeds: Optional[list[int]] = None
    scenario: dict[str, Any] = field(default_factory=dict)
    params: dict[str, list[Any]] = field(default_factory=dict)
    robot: Optional[str] = None
    max_sim_s: float = 1800.0
    stuck_s: Optional[float] = 300.0  # no phase change, no distance this long (simulated): outcome stuck
    source: str = ""

    @property
    def seed_list(self) -> list[int]:
        return list(self.seeds) if self.seeds is not None else list(range(self.runs or 0))


@dataclass(frozen=True)
class RunTask:
    run: int
    seed: int
    mission_index: int
    params: tuple[tuple[str, Any], ...]


def load_campaign(path: str | Path) -> CampaignSpec:
    path = Path(path)
    data = load_yaml(path)
    spec = bind(CampaignSpec, data, path)
    line = data.line_of
    if (spec.runs is None) == (spec.seeds is None):
        raise ConfigError(path, line("runs") if "runs" in data else 1, "runs", "give runs: N or seeds: [...]")
    if spec.runs is not None and spec.runs <= 0:
        raise ConfigError(path, line("runs"), "runs", "must be positive")
    if not spec.missions:
        raise ConfigError(path, line("missions"), "missions", "at least one mission file or {random_plots: ...}")
    missions = data["missions"]
    for i, item in enumerate(spec.missions):
        where, at = f"missions[{i}]", missions.line_of(i) if isinstance(missions, LocatedList) else line("missions")
        if isinstance(item, str):
            if mission_file(path, item) is None:
                raise ConfigError(path, at, where, f"no such mission file: {item}")
        elif isinstance(item, dict) and set(item) == {"random_plots"}:
            if not isinstance(item["random_plots"], dict):
                raise ConfigError(path, at, f"{where}.random_plots", "{n, boundary, measure_s, min_spacing_m, "
                                  "margin_m} (give at least one, e.g. {n: 4})")
            _check_plots_fit(bind(RandomPlots, item["random_plots"], path, f"{where}.random_plots", at), path, at,
                             f"{where}.random_plots")
        else:
            raise ConfigError(path, at, where, "a mission file, or {random_plots: {n, boundary, measure_s}}")
    _check_runs(spec, data, path)
    scenario = data.get("scenario") or LocatedDict()
    for key, value in spec.scenario.items():
        at = scenario.line_of(key) if isinstance(scenario, LocatedDict) else line("scenario")
        _check_choice(path, at, f"scenario.{key}", key, value)
    robot = load_robot(spec.robot)
    for key, values in spec.params.items():
        at = data["params"].line_of(key)
        if not isinstance(values, list) or not values:
            raise ConfigError(path, at, f"params.{key}", "a list of values to sweep")
        section, _, name = key.partition(".")
        part = getattr(robot, section, None)
        if not name or part is None or not dataclasses.is_dataclass(part) or not hasattr(part, name):
            raise ConfigError(path, at, f"params.{key}", "not a robot-config key (e.g. navigation.k1, "
                              "navigation.settle_s, chamber.dead_band_s)")
        for value in values:
            try:
                apply_params(robot, ((key, value),))
            except (TypeError, ValueError) as exc:
                raise ConfigError(path, at, f"params.{key}", f"{value!r}: {exc}") from None
    return dataclasses.replace(spec, source=str(path))


SCENARIO_RANGES = {"slip": (0.0, 0.49), "compass_offset_deg": (-90.0, 90.0)}  # what the simulator accepts
FIT_TRIALS = 5  # random_plots: every one of this many draws must place all n plots
MISSION_TRIES = 10  # random_plots: draws until the plan from the start fits every leg


def _check_runs(spec: CampaignSpec, data, path) -> None:
    line = data.line_of
    for key in ("max_sim_s", "stuck_s"):
        value = getattr(spec, key)
        if value is not None and not value > 0:
            raise ConfigError(path, line(key) if key in data else 1, key, "must be positive")
    if spec.seeds is not None:
        seen = set()
        for i, seed in enumerate(spec.seeds):
            at = data["seeds"].line_of(i) if isinstance(data["seeds"], LocatedList) else line("seeds")
            if seed in seen:
                raise ConfigError(path, at, f"seeds[{i}]", f"seed {seed} twice: the same run would run twice")
            seen.add(seed)
    longest = _longest_task_s(spec, path)
    if spec.stuck_s is not None and spec.stuck_s < longest + STUCK_MARGIN_S:
        raise ConfigError(path, line("stuck_s") if "stuck_s" in data else 1, "stuck_s",
                          f"{spec.stuck_s:g} s would call a robot stuck during its longest task ({longest:g} s): "
                          f"give at least {longest + STUCK_MARGIN_S:g}, or null for no limit")
    runs = len(spec.seed_list)
    if runs < len(spec.missions):
        raise ConfigError(path, line("seeds" if spec.seeds is not None else "runs"),
                          "seeds" if spec.seeds is not None else "runs",
                          f"{runs} runs for {len(spec.missions)} missions: missions[{runs}] would never run "
                          "(runs take the missions in turn)")


STUCK_MARGIN_S = 30.0  # stuck_s must exceed the longest measurement or wait by this much


def _longest_task_s(spec: CampaignSpec, path) -> float:
    from missionbot.config.mission import load_mission

    longest = 0.0
    for item in spec.missions:
        if isinstance(item, str):
            mission = load_mission(mission_file(path, item))
            longest = max([longest] + [t.duration_s for wp in mission.waypoints for t in wp.tasks])
        else:
            longest = max(longest, RandomPlots(**item["random_plots"]).measure_s)
    return longest


def _check_plots_fit(cfg: RandomPlots, path, at, where) -> None:
    """A random_plots mission that cannot hold its n plots is refused, not silently drawn short."""
    import re

    counts = [len(re.findall(r"^  - \{id: ", random_plots_yaml(cfg, random.Random(trial), "fit", whole_plan=False), re.M))
              for trial in range(FIT_TRIALS)]
    if min(counts) == 0:
        raise ConfigError(path, at, f"{where}.margin_m", f"no plot fits inside the boundary {cfg.margin_m:g} m "
                          "from its edges: a smaller margin_m or a larger boundary")
    if min(counts) < cfg.n:
        raise ConfigError(path, at, f"{where}.n", f"only {min(counts)} of {cfg.n} plots fit (min_spacing_m "
                          f"{cfg.min_spacing_m:g}, margin_m {cfg.margin_m:g}): fewer plots, or a larger boundary")


def mission_file(spec_path: str | Path, name: str) -> Path | None:
    """A mission named in a campaign: beside the campaign file, from here, or in the package."""
    from missionbot.config.robot import PACKAGE_ROOT

    for candidate in (Path(spec_path).parent / name, Path(name), PACKAGE_ROOT / name):
        if candidate.is_file():
            return candidate.resolve()
    return None


def _check_choice(path, at, where, key, value) -> None:
    if key not in SCENARIO_KEYS:
        raise ConfigError(path, at, where, f"unknown key (known: {', '.join(SCENARIO_KEYS)})")
    if key == "faults":
        random_spec = value.get("random") if isinstance(value, dict) else None
        if not isinstance(random_spec, dict):
            raise ConfigError(path, at, where, "{random: {count: [lo, hi], kinds: [...]}}")
        count, kinds = random_spec.get("count", [0, 2]), random_spec.get("kinds", DEFAULT_FAULT_KINDS)
        if not (isinstance(count, list) and len(count) == 2 and all(isinstance(c, int) for c in count)
                and 0 <= count[0] <= count[1] <= 10):
            raise ConfigError(path, at, f"{where}.random.count", "[lo, hi] with 0 <= lo <= hi <= 10")
        unknown = [k for k in kinds if k not in FAULT_KINDS]
        if unknown or not kinds:
            raise ConfigError(path, at, f"{where}.random.kinds", f"unknown fault kinds {unknown} "
                              f"(known: {', '.join(FAULT_KINDS)})")
        return
    options = value if isinstance(value, list) else [value]
    if isinstance(value, dict):
        bounds = value.get("uniform")
        if set(value) != {"uniform"} or not (isinstance(bounds, list) and len(bounds) == 2
                                             and all(isinstance(b, (int, float)) for b in bounds)
                                             and bounds[0] <= bounds[1]):
            raise ConfigError(path, at, where, "a value, a list to choose from, or {uniform: [lo, hi]}")
        options = bounds
    if key == "gps_model" and any(o not in GPS_MODELS for o in options):
        raise ConfigError(path, at, where, f"GPS models are {', '.join(GPS_MODELS)}")
    if key != "gps_model" and not all(isinstance(o, (int, float)) and not isinstance(o, bool) for o in options):
        raise ConfigError(path, at, where, "numbers")
    low, high = SCENARIO_RANGES.get(key, (-math.inf, math.inf))
    if key != "gps_model" and not all(low <= o <= high for o in options):
        raise ConfigError(path, at, where, f"{key} must lie within {low:g}..{high:g} (the simulator refuses more)")


def tasks(spec: CampaignSpec) -> list[RunTask]:
    """Every run: each seed with each mission (in turn) and each combination of the parameter grid."""
    grid = [tuple(zip(spec.params, combo)) for combo in itertools.product(*spec.params.values())] or [()]
    out, run = [], 0
    for params in grid:
        for i, seed in enumerate(spec.seed_list):  # the missions in turn (seeds 0..N-1: seed mod missions)
            out.append(RunTask(run, seed, i % len(spec.missions), params))
            run += 1
    return out


def apply_params(robot, params):
    for key, value in params:
        section, _, name = key.partition(".")
        part = getattr(robot, section)
        current = getattr(part, name)
        if isinstance(current, bool) or not isinstance(value, type(current)) and \
                not (isinstance(current, float) and isinstance(value, int)):
            raise TypeError(f"{key} wants {type(current).__name__}")
        part = dataclasses.replace(part, **{name: type(current)(value)})
        problem = part.validate() if hasattr(part, "validate") else None
        if problem:
            raise ValueError(f"{problem[0]}: {problem[1]}")
        robot = dataclasses.replace(robot, **{section: part})
    return robot


# -- drawing a run --------------------------------------------------------------------------------
def _draw(rng: random.Random, value):
    if isinstance(value, dict):
        lo, hi = value["uniform"]
        return rng.uniform(lo, hi)
    if isinstance(value, list):
        return rng.choice(value)
    return value


def random_plots_yaml(cfg: RandomPlots, rng: random.Random, name: str, whole_plan: bool = True) -> str:
    """N plots inside the boundary polygon, at least min_spacing_m apart, each with a heading; with
    ``whole_plan``, drawn again (a few times) until every leg of the plan from the start fits."""
    poly = [(p["x"], p["y"]) for p in cfg.boundary]
    outline = prepared(boundary_polygon(poly))
    xs, ys = [p[0] for p in poly], [p[1] for p in poly]

    def inside(x: float, y: float, edge_m: float) -> bool:
        """In the field and at least ``edge_m`` from its boundary line."""
        return covers_point(outline, x, y) and outline.boundary.distance(Point(x, y)) >= edge_m

    keep_outs = []
    for _ in range(cfg.keep_outs * 50):
        if len(keep_outs) == cfg.keep_outs:
            break
        x, y, w, h = rng.uniform(min(xs), max(xs)), rng.uniform(min(ys), max(ys)), rng.uniform(0.5, 2), rng.uniform(0.5, 2)
        clear_of_start = x > 2.5 or y > 2.5 or x + w < -2.5 or y + h < -2.5  # the robot starts at (0, 0)
        if clear_of_start and all(inside(cx, cy, 2.0) for cx, cy in ((x, y), (x + w, y + h))):
            keep_outs.append((x, y, w, h))
    plot_fits, plan_fits = _plot_checkers(cfg, poly, keep_outs)
    for _ in range(MISSION_TRIES if whole_plan else 1):  # a leg that fits nowhere in its plan: drawn again
        plots = []
        for _ in range(cfg.n * 200):
            if len(plots) == cfg.n:
                break
            x, y = rng.uniform(min(xs), max(xs)), rng.uniform(min(ys), max(ys))
            heading = rng.uniform(0, 360)  # facing any way, out of the field too
            if inside(x, y, cfg.margin_m) and math.hypot(x, y) >= 2.5 \
                    and all(math.hypot(x - px, y - py) >= cfg.min_spacing_m for px, py, _ in plots) \
                    and all(not (kx - 1.5 <= x <= kx + w + 1.5 and ky - 1.5 <= y <= ky + h + 1.5)
                            for kx, ky, w, h in keep_outs) and plot_fits(x, y, heading):
                plots.append((x, y, heading))
        if not whole_plan or plan_fits(plots):
            break
    lines = [f"name: {name}", f"defaults: {{speed_mps: 1.0, tolerance_m: 0.05, tolerance_deg: 2.0, "
             f"measure_s: {cfg.measure_s}}}", "boundary: [" + ", ".join(f"{{x: {x}, y: {y}}}" for x, y in poly) + "]",
             "waypoints:"]
    if keep_outs:
        lines.insert(3, "keep_out: [" + ", ".join(
            f"[{{x: {x:.2f}, y: {y:.2f}}}, {{x: {x + w:.2f}, y: {y:.2f}}}, {{x: {x + w:.2f}, y: {y + h:.2f}}}, "
            f"{{x: {x:.2f}, y: {y + h:.2f}}}]" for x, y, w, h in keep_outs) + "]")
    for i, (x, y, heading) in enumerate(plots):
        lines.append(f"  - {{id: plot-{i + 1}, x: {x:.3f}, y: {y:.3f}, heading_deg: {heading % 360:.1f}, "
                     f"tasks: [lower_chamber, measure, raise_chamber]}}")
    return "\n".join(lines) + "\n"


def _plot_checkers(cfg: RandomPlots, poly, keep_outs):
    """(plot_fits(x, y, heading_deg): the default robot can park there and approach it, plan_fits(plots):
    every leg of their plan from the start fits), the planner's checks."""
    from missionbot.behaviors.controllers import planner_for
    from missionbot.config.mission import Mission, Task, Waypoint
    from missionbot.geodesy import compass_deg_to_yaw
    from missionbot.config.scenario import Scenario

    robot = load_robot()
    rects = tuple(((x, y), (x + w, y), (x + w, y + h), (x, y + h)) for x, y, w, h in keep_outs)

    def waypoint(i: int, x: float, y: float, heading: float):
        return Waypoint(f"plot-{i + 1}", x, y, compass_deg_to_yaw(heading), 1.0, 0.05, math.radians(2.0),
                        (Task("lower_chamber"), Task("measure", 1.0), Task("raise_chamber")))

    def fits(x: float, y: float, heading: float) -> bool:
        mission = Mission("check", "", (waypoint(0, x, y, heading),), None, tuple(poly), keep_outs=rects)
        return not planner_for(mission, robot).problems()

    def whole(plots) -> bool:
        """Every leg of the plan from the start, in order, fits (as `run` asks)."""
        mission = Mission("check", "", tuple(waypoint(i, *p) for i, p in enumerate(plots)), None, tuple(poly),
                          keep_outs=rects)
        return not planner_for(mission, robot).plan(Scenario().start.pose).problems

    return fits, whole


def draw_scenario(generators: dict, rng: random.Random, window_s: tuple[float, float] = (3.0, 120.0)):
    """(scenario dict, pad steps, drawn values): a scenario file's content, the operator's pad
    script acknowledging and resuming after each fault that latches, and what was drawn."""
    drawn = {key: _draw(rng, value) for key, value in generators.items() if key != "faults"}
    scenario: dict = {"gps": {"model": drawn.get("gps_model", "rtk_fixed"), "rate_hz": 5},
                      "imu": {"compass_offset_deg": round(float(drawn.get("compass_offset_deg", 0.0)), 4)},
                      "wheels": {"slip": round(float(drawn.get("slip", 0.0)), 4)}}
    if "gas_flux" in drawn:
        scenario["gas"] = {"default_flux": round(float(drawn["gas_flux"]), 3)}
    faults, pad = [], []
    if "faults" in generators:
        spec = generators["faults"]["random"]
        lo, hi = spec.get("count", [0, 2])
        for _ in range(rng.randint(lo, hi)):
            fault = _draw_fault(rng, rng.choice(spec.get("kinds", DEFAULT_FAULT_KINDS)), window_s)
            faults.append(fault)
            if fault["kind"] in LATCHING:
                end = fault["at_s"] + fault.get("duration_s", 0.0)
                for k in range(4):  # Start, then A; again a few times (another fault may still hold)
                    pad += [{"at_s": round(end + 2.0 + 5.0 * k, 3), "press": "start"},
                            {"at_s": round(end + 2.5 + 5.0 * k, 3), "press": "a"}]
    scenario["faults"] = sorted(faults, key=lambda f: f["at_s"])
    drawn["faults"] = ",".join(f["kind"] for f in scenario["faults"])
    return scenario, sorted(pad, key=lambda p: p["at_s"]), drawn


def _draw_fault(rng: random.Random, kind: str, window_s) -> dict:
    f = {"at_s": round(rng.uniform(*window_s), 3), "kind": kind}
    side = rng.choice(["left", "right"])
    if kind in ("heartbeat_loss", "feedback_loss", "drive_disable", "master_loss"):
        f["duration_s"] = round(rng.uniform(0.3, 2.0), 3)
    if kind in ("heartbeat_loss", "feedback_loss", "drive_disable", "controller_reboot", "emcy"):
        f["node"] = side
    if kind == "emcy":
        f["fault"] = "generic"
    elif kind == "gps_jump":
        size, angle = rng.uniform(1.0, 2.0), rng.uniform(0.0, 2 * math.pi)
        f.update(dx_m=round(size * math.cos(angle), 3), dy_m=round(size * math.sin(angle), 3),
                 duration_s=round(rng.uniform(3.0, 60.0), 3))
    elif kind == "gas_stall":
        f["duration_s"] = round(rng.uniform(1.0, 5.0), 3)
    elif kind in ("gps_dropout", "imu_stop", "gas_dropout", "gas_diag", "bus_off"):
        f["duration_s"] = round(rng.uniform(0.3, 1.5) if kind == "bus_off" else rng.uniform(2.0, 20.0), 3)
    elif kind == "gps_quality":
        f.update(quality=rng.choice(["dgps", "rtk_float"]), duration_s=round(rng.uniform(5.0, 30.0), 3))
    elif kind in ("nmea_corruption", "imu_corruption"):
        f.update(rate=0.01, duration_s=round(rng.uniform(5.0, 20.0), 3))
    elif kind == "can_garbage":
        f.update(rate=round(rng.uniform(50.0, 300.0), 1), duration_s=round(rng.uniform(5.0, 20.0), 3))
    elif kind == "test_truth_offset":  # test only: the simulated truth is shifted, so an invariant must fail
        f.update(at_s=1.0, dx_m=0.5, dy_m=0.0)
    return f
