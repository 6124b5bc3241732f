"""missions/demo-short.yaml is the demo but for its measurements' lengths: the fault tests that use
it run over the same plots, poses, speeds, tolerances and tasks as the demo users see."""
import dataclasses

from runs import DEMO, DEMO_SHORT

from missionbot.config.mission import load_mission


def _measuring(mission) -> float:
    return sum(t.duration_s for w in mission.waypoints for t in w.tasks if t.kind == "measure")


def _unmeasured(mission):
    return [dataclasses.replace(w, tasks=[dataclasses.replace(t, duration_s=0.0) if t.kind == "measure" else t
                                          for t in w.tasks]) for w in mission.waypoints]


def test_the_short_demo_is_the_demo_with_shorter_measurements():
    demo, short = load_mission(DEMO), load_mission(DEMO_SHORT)
    assert demo.name == short.name and _unmeasured(demo) == _unmeasured(short)
    assert 0 < _measuring(short) <= _measuring(demo) / 5
