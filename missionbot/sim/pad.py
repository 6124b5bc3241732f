"""A simulated Xbox 360 pad playing a scripted timeline as evdev events (EV_KEY / EV_ABS codes
from the robot's pad config), and the pad script file (``--pad FILE``)."""
from __future__ import annotations

import errno
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from missionbot.config.robot import PadConfig
from missionbot.config.yamlsource import ConfigError, bind, load_yaml

EV_SYN, EV_KEY, EV_ABS = 0x00, 0x01, 0x03  # linux/input-event-codes.h

STICKS = ("left_x", "left_y", "right_x", "right_y")
PRESS_S = 0.1


@dataclass(frozen=True)
class PadStep:
    at_s: float
    press: Optional[str] = None
    hold: list[str] = field(default_factory=list)
    left_x: float = 0.0
    left_y: float = 0.0
    right_x: float = 0.0
    right_y: float = 0.0
    duration_s: float = 0.0
    disconnect: bool = False
    reconnect_s: Optional[float] = None  # with disconnect: the pad is back after this long

    def validate(self):
        if self.at_s < 0:
            return "at_s", "must not be negative"
        for stick in STICKS:
            if not -1.0 <= getattr(self, stick) <= 1.0:
                return stick, "must be within -1..1"
        if self.hold and self.duration_s <= 0:
            return "duration_s", "a hold needs a positive duration_s"
        if not (self.press or self.hold or self.disconnect or any(getattr(self, s) for s in STICKS)):
            return "press", "a step presses, holds, moves a stick or disconnects"
        return None


def load_pad_script(path: str | Path, cfg: PadConfig) -> list[PadStep]:
    data = load_yaml(path)
    steps = bind(list[PadStep], data, path, "")
    for i, step in enumerate(steps):
        for key, names in (("press", [step.press] if step.press else []), ("hold", step.hold)):
            for name in names:
                if name not in cfg.buttons:
                    raise ConfigError(path, data.line_of(i), f"[{i}].{key}", f"unknown button {name!r} "
                                      f"(known: {', '.join(cfg.buttons)})")
    return steps


class SimPad:
    """An event source: ``read_events()`` returns what the timeline did since the last read,
    and raises ENODEV while the pad is disconnected."""

    def __init__(self, cfg: PadConfig, steps: list[PadStep], clock_now):
        self.cfg = cfg
        self.now = clock_now
        self._timeline: list[tuple[float, str, object]] = []
        for step in steps:
            buttons = ([step.press] if step.press else []) + list(step.hold)
            release = step.at_s + (step.duration_s if step.hold else PRESS_S)
            for name in buttons:
                self._timeline += [(step.at_s, "down", name), (release, "up", name)]
            sticks = {s: getattr(step, s) for s in STICKS if getattr(step, s)}
            if sticks:
                end = step.at_s + max(step.duration_s, PRESS_S)
                self._timeline += [(step.at_s, "sticks", sticks), (end, "sticks", {s: 0.0 for s in sticks})]
            if step.disconnect:
                self._timeline.append((step.at_s, "lost", True))
                if step.reconnect_s is not None:
                    self._timeline.append((step.at_s + step.reconnect_s, "lost", False))
        self._timeline.sort(key=lambda e: e[0])
        self._lost = False
        self._forced_lost = False
        self.rumbles: list[tuple[float, float, float]] = []  # (t, strength, duration_s): force feedback played

    def rumble(self, strength: float, duration_s: float) -> bool:
        """The simulated pad has a rumble motor: what it was asked to play is recorded."""
        self.rumbles.append((self.now(), strength, duration_s))
        return True

    def force_lost(self, lost: bool) -> None:
        """Scenario fault injection: the pad vanishes (and comes back when ``lost`` is False)."""
        self._forced_lost = lost

    def read_events(self) -> list[tuple[int, int, int]]:
        now = self.now()
        events = []
        while self._timeline and self._timeline[0][0] <= now + 1e-9:
            _, kind, what = self._timeline.pop(0)
            if kind == "lost":
                self._lost = what
            elif kind in ("down", "up"):
                events.append((EV_KEY, self.cfg.buttons[what], 1 if kind == "down" else 0))
            else:
                for stick, value in what.items():
                    evdev_value = int(round(-value * self.cfg.axis_range if stick.endswith("_y")
                                            else value * self.cfg.axis_range))
                    events.append((EV_ABS, self.cfg.axes[stick], evdev_value))
        if self._lost or self._forced_lost:
            raise OSError(errno.ENODEV, "No such device")
        return events + [(EV_SYN, 0, 0)] if events else []
