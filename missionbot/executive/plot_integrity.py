"""What the mission runner keeps of each plot's integrity: the measurements' time spans (so a GPS
shift accepted later flags every plot measured since the step) and, in simulation, whether the
estimate's true error while parked lay inside the 95 % radius the estimator reported then."""
from __future__ import annotations

import math

from missionbot.messages import Pose

SAMPLE_EVERY_S = 0.5


def body_point(pose: Pose, point: tuple[float, float]) -> tuple[float, float]:
    """A point (forward, left of the axle centre) in the local frame."""
    forward, left = point
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return pose.x + c * forward - s * left, pose.y + s * forward + c * left


class PlotIntegrity:
    def __init__(self, results, journal):
        self.results, self.journal = results, journal
        self.spans: list[tuple[int, int, float, float | None]] = []  # (waypoint, record, start, end)
        self._parked: dict[int, list[int]] = {}  # waypoint → [inside, all]
        self._next_sample = 0.0

    def opened(self, index: int, record: int, now: float) -> None:
        self.spans.append((index, record, now, None))

    def closed(self, record: int | None, now: float) -> None:
        self.spans = [(i, r, start, now if r == record and end is None else end) for i, r, start, end in self.spans]

    def flag_since(self, since: float, flag: str, open_record: int | None, open_flags: set) -> list[str]:
        """Every measurement under way at or after ``since`` gets ``flag``: a closed record in the
        journal, the one under way in ``open_flags`` (its record takes them when it closes)."""
        flagged = []
        for index, record, _start, end in self.spans:
            if end is None or end >= since:
                if end is None and record == open_record:
                    open_flags.add(flag)
                else:
                    self.journal.add_flags(record, (flag,))
                result = self.results[index]
                result.flags = sorted(set(result.flags) | {flag})
                flagged.append(result.id)
        return sorted(set(flagged))

    def sample_parked(self, now: float, index: int, pose: Pose | None, truth, radius_of,
                      point: tuple[float, float]) -> None:
        """Simulation: the estimate's true error at the measured point (``truth()`` the true pose)
        against the radius reported now (``radius_of(forward, left)``), twice a second while parked."""
        if pose is None or now < self._next_sample:
            return
        self._next_sample = now + SAMPLE_EVERY_S
        (ex, ey), (tx, ty) = body_point(pose, point), body_point(truth(), point)
        counts = self._parked.setdefault(index, [0, 0])
        counts[0] += int(math.hypot(ex - tx, ey - ty) <= radius_of(*point))
        counts[1] += 1
        self.results[index].inside_radius95 = counts[0] / counts[1]
