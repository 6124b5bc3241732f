"""The Xbox 360 pad on evdev → typed pad state and teleop commands (teleop_twist_joy conventions).

Backends by configuration: a real ``/dev/input/eventN`` through python-evdev, or any event
source with the same ``read_events()`` (the simulated, scripted pad). A lost pad shows as a read
error or a vanished device; the driver then reports ``connected = False`` at once."""
from __future__ import annotations

import errno
import logging
from dataclasses import dataclass, field

from ..config import PadConfig
from ..messages import DriveCommand

logger = logging.getLogger(__name__)

EV_SYN, EV_KEY, EV_ABS = 0x00, 0x01, 0x03


@dataclass
class PadState:
    connected: bool = False
    axes: dict[str, float] = field(default_factory=dict)  # −1…1, up and right positive
    held: set[str] = field(default_factory=set)
    pressed: set[str] = field(default_factory=set)  # went down since the last poll


class EvdevSource:
    """A real pad (python-evdev, imported only when one is used)."""

    def __init__(self, path: str):
        import evdev  # noqa: PLC0415 - optional dependency, Linux only

        self.device = evdev.InputDevice(path)

    def read_events(self) -> list[tuple[int, int, int]]:
        try:
            return [(e.type, e.code, e.value) for e in self.device.read()]
        except BlockingIOError:
            return []


class Gamepad:
    def __init__(self, cfg: PadConfig, source=None):
        self.cfg = cfg
        self.source = source
        self.state = PadState(connected=source is not None)
        self._button_names = {code: name for name, code in cfg.buttons.items()}
        self._axis_names = {code: name for name, code in cfg.axes.items()}
        self.errors = 0

    @classmethod
    def open(cls, cfg: PadConfig, device: str | None = None) -> "Gamepad":
        path = device or cfg.device
        try:
            return cls(cfg, EvdevSource(path))
        except (OSError, ImportError) as exc:
            logger.warning("pad %s not available: %s", path, exc)
            return cls(cfg, None)

    def poll(self, now: float) -> PadState:
        state = self.state
        state.pressed = set()
        if self.source is None:
            state.connected = False
            return state
        try:
            events = self.source.read_events()
        except OSError as exc:
            if state.connected:
                logger.warning("pad lost: %s", errno.errorcode.get(exc.errno, exc))
            self.errors += 1
            state.connected = False
            state.held.clear()
            state.axes.clear()
            return state
        state.connected = True
        for kind, code, value in events:
            if kind == EV_KEY and code in self._button_names:
                name = self._button_names[code]
                if value:
                    if name not in state.held:
                        state.pressed.add(name)
                    state.held.add(name)
                else:
                    state.held.discard(name)
            elif kind == EV_ABS and code in self._axis_names:
                name = self._axis_names[code]
                scaled = max(-1.0, min(1.0, value / self.cfg.axis_range))
                # evdev's Y axes grow downwards; here up is positive
                state.axes[name] = -scaled if name.endswith("_y") else scaled
        return state

    def axis(self, name: str) -> float:
        value = self.state.axes.get(name, 0.0)
        dz = self.cfg.dead_zone
        if abs(value) <= dz:
            return 0.0
        return (abs(value) - dz) / (1.0 - dz) * (1.0 if value > 0 else -1.0)

    @property
    def sticks_neutral(self) -> bool:
        return all(self.axis(name) == 0.0 for name in self.cfg.axes)

    def teleop(self) -> tuple[bool, DriveCommand]:
        """(enable held, command): left stick up drives forward, right stick right turns right."""
        cfg, state = self.cfg, self.state
        if not state.connected or cfg.enable_button not in state.held:
            return False, DriveCommand.stop()
        turbo = cfg.turbo_button in state.held
        linear = cfg.linear_turbo if turbo else cfg.linear_scale
        angular = cfg.angular_turbo if turbo else cfg.angular_scale
        return True, DriveCommand(self.axis(cfg.linear_axis) * linear, -self.axis(cfg.angular_axis) * angular)
