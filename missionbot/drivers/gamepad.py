"""The Xbox 360 pad on evdev → typed pad state and teleop commands (teleop_twist_joy conventions).

Backends by configuration: a real ``/dev/input/eventN`` through python-evdev, or any event
source with the same ``read_events()`` (the simulated, scripted pad). A lost pad shows as a read
error or a vanished device; the driver then reports ``connected = False`` at once."""
from __future__ import annotations

import errno
import logging
from dataclasses import dataclass, field

from missionbot.config.robot import PadConfig
from missionbot.messages import DriveCommand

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

    def rumble(self, strength: float, duration_s: float) -> bool:
        """Force feedback (EV_FF, FF_RUMBLE) where the device has it: uploaded, then played once."""
        from evdev import ecodes, ff  # noqa: PLC0415

        if ecodes.EV_FF not in self.device.capabilities():
            return False
        magnitude = int(max(0.0, min(1.0, strength)) * 0xFFFF)
        effect = ff.Effect(ecodes.FF_RUMBLE, -1, 0, ff.Trigger(0, 0), ff.Replay(int(duration_s * 1000), 0),
                           ff.EffectType(ff_rumble_effect=ff.Rumble(strong_magnitude=magnitude,
                                                                     weak_magnitude=magnitude)))
        try:
            if getattr(self, "_effect_id", None) is not None:
                self.device.erase_effect(self._effect_id)
            self._effect_id = self.device.upload_effect(effect)
            self.device.write(ecodes.EV_FF, self._effect_id, 1)
        except OSError as exc:
            logger.warning("pad rumble failed: %s", exc)
            return False
        return True


class Gamepad:
    def __init__(self, cfg: PadConfig, source=None):
        self.cfg = cfg
        self.source = source
        self.state = PadState(connected=source is not None)
        self._button_names = {code: name for name, code in cfg.buttons.items()}
        self._axis_names = {code: name for name, code in cfg.axes.items()}
        self.errors = 0
        self.rumbles = 0  # how often the operator was called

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

    def rumble(self, strength: float = 1.0, duration_s: float = 1.0) -> bool:
        """Call the operator: the pad shakes where the device supports it (False where not)."""
        rumble = getattr(self.source, "rumble", None)
        if rumble is None or not self.state.connected:
            return False
        self.rumbles += 1
        return bool(rumble(strength, duration_s))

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
