"""A campaign's robot-config parameters (``params: {navigation.k1: [...]}``): each run's values put
into the robot config, each checked as the robot file's own would be."""
from __future__ import annotations

import dataclasses
import logging

logger = logging.getLogger(__name__)


def is_robot_key(robot, key: str) -> bool:
    """``section.name`` names a field of one of the robot config's sections."""
    section, _, name = key.partition(".")
    part = getattr(robot, section, None)
    return bool(name) and part is not None and dataclasses.is_dataclass(part) and hasattr(part, name)


def apply_params(robot, params):
    """The robot config with each ``(key, value)`` put in: TypeError for a value of the wrong type,
    ValueError for one its section refuses."""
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
