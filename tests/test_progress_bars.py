"""The campaign's progress on a terminal is a rich bar fed by the engine's callback; piped, the
engine's plain line; --quiet, nothing."""
import io

from missionbot.console import progress


def test_campaign_progress_is_a_bar_on_a_terminal_a_line_when_piped_and_nothing_when_quiet(monkeypatch):
    monkeypatch.setattr(progress, "_terminal", lambda: False)
    assert progress.campaign_progress(quiet=False) is True
    assert progress.campaign_progress(quiet=True) is False
    monkeypatch.setattr(progress, "_terminal", lambda: True)
    bar = progress.campaign_progress(quiet=False)
    assert isinstance(bar, progress.RunsBar)


def test_the_runs_bar_counts_runs_and_violations(monkeypatch):
    from rich.console import Console

    out = io.StringIO()
    monkeypatch.setattr(progress, "_console", lambda: Console(file=out, force_terminal=True, width=100))
    bar = progress.RunsBar()
    bar({"violations": []}, 1, 3)
    bar({"violations": ["outcome: aborted: plot-1 not reached"]}, 2, 3)
    bar({"violations": []}, 3, 3)
    bar.close()
    text = out.getvalue()
    assert bar.violations == 1
    assert "3/3" in text and "1 with violations" in text
