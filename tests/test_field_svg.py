"""The field map's robot arrow points along the compass heading (north up, east right)."""
import re
from types import SimpleNamespace

import pytest

from missionbot.console.field_svg import field_svg
from missionbot.snapshot import PoseView


def _arrow_tip(heading_deg: float) -> tuple[float, float, float, float]:
    snap = SimpleNamespace(plots=[], boundary=((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)), keep_outs=[],
                           driven_path=[], planned_path=[], true_pose=None,
                           pose=PoseView(5.0, 5.0, heading_deg, 0.01, 0.03, (0.03, 0.02, 0.0)))
    svg = field_svg(snap)
    cx, cy = map(float, re.search(r'<ellipse cx="([\d.]+)" cy="([\d.]+)"', svg).groups())
    tip = re.search(r'data-testid="robot" points="([\d.]+),([\d.]+) ', svg).groups()
    return cx, cy, float(tip[0]), float(tip[1])


@pytest.mark.parametrize("heading, dx, dy", [(0.0, 0, -14), (90.0, 14, 0), (180.0, 0, 14), (270.0, -14, 0)])
def test_the_arrow_points_along_the_compass_heading(heading, dx, dy):
    cx, cy, x, y = _arrow_tip(heading)
    assert (x - cx, y - cy) == pytest.approx((dx, dy), abs=0.11)  # SVG y grows downward
