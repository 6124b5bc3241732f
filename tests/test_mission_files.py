"""Malformed missions, each refused with the right file:line:field before anything moves."""
from pathlib import Path

import pytest

from missionbot.cli.main import main
from missionbot.config.mission import load_mission
from missionbot.config.yamlsource import ConfigError

GOOD_WP = "{id: a, x: 1, y: 2, heading_deg: 90}"

# (mission text, field, line, words in the message)
CASES = [
    ("name: m\nwaypoints:\n  - {id: a, x: 1, heading_deg: 0}\n", "waypoints[0].y", 3, "missing"),
    ("name: m\nwaypoints:\n  - {id: a, lat: 59.1, lon: 10.1, heading_deg: 0}\n", "waypoints[0].lat", 3, "datum"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 400}\n", "waypoints[0].heading_deg", 3, "0..360"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: north}\n", "waypoints[0].heading_deg", 3, "number"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, tasks: [dig]}\n", "waypoints[0].tasks[0]", 3,
     "unknown task"),
    (f"name: m\nwaypoints:\n  - {GOOD_WP}\n  - {GOOD_WP}\n", "waypoints[1].id", 4, "duplicate"),
    ("name: m\nwaypoints: []\n", "waypoints", 2, "at least one"),
    (f"name: m\nspeed: 3\nwaypoints:\n  - {GOOD_WP}\n", "speed", 2, "unknown key"),
    (f"waypoints:\n  - {GOOD_WP}\n", "name", 1, "missing key"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, lat: 59.0, lon: 10.0, heading_deg: 0}\n", "waypoints[0].lat",
     3, "either"),
    ("name: m\nwaypoints:\n  - {id: a, heading_deg: 0}\n", "waypoints[0].x", 3, "missing position"),
    (f"name: m\ndatum: {{lat: 95.0, lon: 10.0}}\nwaypoints:\n  - {GOOD_WP}\n", "datum.lat", 2, "-90..90"),
    ("name: m\ndatum: {lat: 59.0, lon: 10.0}\nwaypoints:\n  - {id: a, lat: 91.5, lon: 10.0, heading_deg: 0}\n",
     "waypoints[0].lat", 4, "-90..90"),
    ("name: m\ndatum: {lat: 59.0, lon: 10.0}\nwaypoints:\n  - {id: a, lat: 59.0, lon: 190.0, heading_deg: 0}\n",
     "waypoints[0].lon", 4, "-180..180"),
    (f"name: m\ndefaults: {{speed_mps: -1}}\nwaypoints:\n  - {GOOD_WP}\n", "defaults.speed_mps", 2, "positive"),
    (f"name: m\ndefaults: {{speed_mps: 9}}\nwaypoints:\n  - {GOOD_WP}\n", "defaults.speed_mps", 2, "at most"),
    (f"name: m\ndefaults: {{tolerance_m: 0}}\nwaypoints:\n  - {GOOD_WP}\n", "defaults.tolerance_m", 2, "positive"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, tasks: [{measure_s: -5}]}\n",
     "waypoints[0].tasks[0].measure_s", 3, "positive"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, tasks: [measure]}\n", "waypoints[0].tasks", 3,
     "lower_chamber before"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, tasks: [lower_chamber, measure]}\n",
     "waypoints[0].tasks", 3, "left down"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, tasks: [raise_chamber]}\n", "waypoints[0].tasks",
     3, "without lower_chamber"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, tasks: [wait]}\n", "waypoints[0].tasks[0]", 3,
     "duration"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, on_failure: sometimes}\n",
     "waypoints[0].on_failure", 3, "skip, abort"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, on_failure: {retry: 99}}\n",
     "waypoints[0].on_failure", 3, "0..10"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0, reverse: maybe}\n", "waypoints[0].reverse", 3,
     "true or false"),
    (f"name: m\ndefaults: {{measure_interrupted: pause}}\nwaypoints:\n  - {GOOD_WP}\n",
     "defaults.measure_interrupted", 2, "redo"),
    ("name: m\nboundary: [{x: 0, y: 0}, {x: 10, y: 0}, {x: 10, y: 10}]\nwaypoints:\n"
     "  - {id: a, x: 9, y: 1, heading_deg: 0}\n  - {id: b, x: 20, y: 2, heading_deg: 0}\n", "waypoints[1]", 5,
     "outside the field boundary"),
    (f"name: m\nboundary: [{{x: 0, y: 0}}, {{x: 10, y: 0}}]\nwaypoints:\n  - {GOOD_WP}\n", "boundary", 2,
     "at least 3"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0}\n  - {id: b, x: 1, y: 2}\n",
     "waypoints[1].heading_deg", 4, "missing key"),
    ("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 0\n", "yaml", 4, ""),
    ("name: m\nname: n\nwaypoints: []\n", "name", 2, "duplicate key"),
    ("name: m\nwaypoints: plot-1\n", "waypoints", 2, "must be a list, not a string"),
    ("name: m\nwaypoints:\n  - [1, 2, 90]\n", "waypoints[0]", 3, "must be a mapping, not a list"),
]


@pytest.mark.parametrize("text,field,line,words", CASES, ids=[c[1] + ":" + c[3] for c in CASES])
def test_malformed_mission_is_refused(tmp_path, text, field, line, words, capsys):
    path = tmp_path / "mission.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_mission(path)
    err = info.value
    assert (err.field, err.line) == (field, line), str(err)
    assert words in err.message
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err.startswith(f"{path}:{line}: {field}: ")


def test_shipped_missions_validate(capsys):
    missions = sorted((Path(__file__).resolve().parent.parent / "missions").glob("*.yaml"))
    assert len(missions) >= 2
    assert main(["validate", *map(str, missions)]) == 0
    assert capsys.readouterr().out.count(": ok (mission)") == len(missions)


def test_boundary_and_failure_rules_load(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("name: m\ndefaults: {on_failure: skip, measure_interrupted: continue}\n"
                    "boundary: [{x: -5, y: -5}, {x: 20, y: -5}, {x: 20, y: 20}, {x: -5, y: 20}]\nwaypoints:\n"
                    "  - {id: a, x: 1, y: 2, heading_deg: 0, on_failure: {retry: 2}, reverse: true}\n"
                    "  - {id: b, x: 3, y: 2, heading_deg: 180, tasks: [{wait_s: 3}]}\n")
    mission = load_mission(path)
    a, b = mission.waypoints
    assert (a.retries, a.on_exhausted, a.reverse) == (2, "abort", True)
    assert (b.retries, b.on_exhausted) == (0, "skip") and b.tasks[0].kind == "wait"
    assert mission.measure_interrupted == "continue"
    assert mission.inside(0, 0) and not mission.inside(30, 0)


def test_a_misspelt_top_level_key_is_named_with_the_nearest_valid_one(tmp_path, capsys):
    path = tmp_path / "typo.yaml"
    path.write_text(f"name: m\ndefaults: {{speed_mps: 1.0}}\nwaypionts:\n  - {GOOD_WP}\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:3: waypionts: unknown key (did you mean 'waypoints'?" in err


def test_validate_warns_of_tolerances_below_the_robot_s_gps_grade(tmp_path, capsys):
    root = Path(__file__).resolve().parent.parent
    robot = (root / "robots" / "field.yaml").read_text().replace("grade: rtk_fixed ", "grade: standalone")
    robot = robot.replace("eds: gen4.eds", f"eds: {root / 'robots' / 'gen4.eds'}")
    (tmp_path / "standalone.yaml").write_text(robot)
    mission = tmp_path / "m.yaml"
    mission.write_text("name: m\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: 90, tolerance_m: 0.05}\n"
                       "  - {id: b, x: 3, y: 2, heading_deg: 90, tolerance_m: 2.0}\n")
    assert main(["validate", str(mission), "--robot", str(tmp_path / "standalone.yaml")]) == 0
    err = capsys.readouterr().err
    assert f"{mission}:3: waypoints[0].tolerance_m: warning: 0.05 m is below what a standalone receiver" in err
    assert "waypoints[1]" not in err
    assert main(["validate", str(mission)]) == 0 and "warning" not in capsys.readouterr().err  # RTK: fine
