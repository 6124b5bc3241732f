"""Progress bars (rich, on stderr) for long commands: only on a terminal, and only for enough work
to be worth one, so piped output and logs stay as they are."""
from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator


def _terminal() -> bool:
    return sys.stderr.isatty()


def track(items, description: str, min_items: int = 50) -> Iterator:
    """Iterate ``items`` with a bar on stderr when it is a terminal and there are at least
    ``min_items`` of them."""
    items = list(items) if not isinstance(items, list) else items
    if len(items) < min_items or not _terminal():
        yield from items
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  transient=True, console=_console()) as bar:
        task = bar.add_task(description, total=len(items))
        for item in items:
            yield item
            bar.advance(task)


class StepBar:
    """``bar(name)`` before each of ``total`` named steps; ``bar.close()`` at the end. A plain
    "… name" line where stderr is no terminal."""

    def __init__(self, total: int, description: str = ""):
        self.total, self.description = total, description
        self._progress = None
        self._task = None
        self._started = 0

    def __call__(self, name: str) -> None:
        if not _terminal():
            print(f"… {name}", file=sys.stderr, flush=True)
            return
        if self._progress is None:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self._progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                      TimeElapsedColumn(), console=_console())
            self._progress.start()
            self._task = self._progress.add_task(name, total=self.total)
        else:
            self._progress.advance(self._task)
        self._progress.update(self._task, description=f"{self.description}{name}")

    def close(self) -> None:
        if self._progress is not None:
            self._progress.advance(self._task)
            self._progress.stop()


class RunsBar:
    """A campaign's bar on a terminal: ``bar(result, done, total)`` per stored run (the campaign
    engine's progress callback), the runs with violations counted beside it; ``bar.close()``."""

    def __init__(self):
        self._progress = None
        self._task = None
        self.violations = 0

    def __call__(self, result: dict, done: int, total: int) -> None:
        self.violations += bool(result.get("violations"))
        if self._progress is None:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self._progress = Progress(TextColumn("runs"), BarColumn(), MofNCompleteColumn(),
                                      TextColumn("{task.fields[violations]} with violations"),
                                      TimeRemainingColumn(), console=_console())
            self._progress.start()
            self._task = self._progress.add_task("runs", total=total, violations=0)
        self._progress.update(self._task, completed=done, total=total, violations=self.violations)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()


def campaign_progress(quiet: bool):
    """What ``missionbot campaign`` reports as runs come in: a bar on a terminal, else the engine's
    plain line (True), or nothing."""
    if quiet:
        return False
    return RunsBar() if _terminal() else True


def _console():
    from rich.console import Console

    return Console(file=sys.stderr)


__all__ = ["track", "StepBar", "RunsBar", "campaign_progress", "Iterable"]
