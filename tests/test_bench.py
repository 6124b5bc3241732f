"""The benchmark's own inputs: its one-hour mission is a valid mission, its memory probe reads /proc."""
import os

import pytest

from missionbot.trials import bench
from missionbot.config.mission import load_mission


def test_hour_mission_is_a_valid_mission_of_about_an_hour(tmp_path):
    path = tmp_path / "hour.yaml"
    path.write_text(bench.hour_mission_text(hours=1.0))
    mission = load_mission(path)
    assert len(mission.waypoints) == int(3600 / 95)
    assert all(wp.tasks for wp in mission.waypoints)
    assert {(wp.x, wp.y) for wp in mission.waypoints} == {(20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0)}


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs Linux /proc")
def test_memory_probe_reads_resident_and_anonymous_memory():
    rss, anon = bench._memory_mb(os.getpid())
    assert 0.0 < anon < rss
    assert bench._memory_mb(2 ** 22 + 12345) is None  # no such process
