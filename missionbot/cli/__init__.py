"""The command line: `missionbot` (main.py) and one module per command group."""
from missionbot.cli.main import main

__all__ = ["main"]
