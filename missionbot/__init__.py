"""missionbot: a mission executive for a differential-drive field robot."""

__version__ = "0.1.0"
