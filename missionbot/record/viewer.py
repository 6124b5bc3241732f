"""The rerun viewer as missionbot starts it: bound to 127.0.0.1, with rerun's usage analytics
off (the robot's tools talk to nothing beyond loopback), and for a ``--view`` run found or
started before anything moves, so that a run never waits on a viewer that is not there."""
from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

logger = logging.getLogger(__name__)

VIEWER_HOST = "127.0.0.1"
VIEWER_PORT = 9876  # rerun's default: a `rerun` started by hand is found there
START_TIMEOUT_S = 5.0
STAY_UP_S = 1.0


class ViewerUnavailable(ValueError):
    pass


def executable() -> str:
    path = shutil.which("rerun")
    if path is None:
        raise ViewerUnavailable("the rerun viewer is not installed (pip install -e '.[record]')")
    return path


def grpc_url(port: int = VIEWER_PORT) -> str:
    return f"rerun+http://{VIEWER_HOST}:{port}/proxy"


def listening(port: int, timeout_s: float = 0.3) -> bool:
    try:
        with socket.create_connection((VIEWER_HOST, port), timeout=timeout_s):
            return True
    except OSError:
        return False


def analytics_off(viewer: str) -> None:
    """rerun's viewer sends usage analytics unless its user opted out; the opt-out it documents is
    `rerun analytics disable`, a setting in the user's rerun configuration."""
    try:
        config = subprocess.run([viewer, "analytics", "config"], capture_output=True, text=True, timeout=10)
        settings = json.loads(config.stdout)
        # rerun reports no settings (`null`) where it never sends analytics, e.g. with CI set
        if not isinstance(settings, dict) or not settings.get("analytics_enabled", True):
            return
        subprocess.run([viewer, "analytics", "disable"], capture_output=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError, ValueError) as exc:
        logger.warning("could not turn rerun's viewer analytics off (%s): `rerun analytics disable` does", exc)
        return
    logger.warning("turned rerun's viewer analytics off (missionbot talks only to 127.0.0.1); "
                   "`rerun analytics enable` turns them back on")


def review_command(recording: str | Path, web: bool) -> list[str]:
    viewer = executable()
    analytics_off(viewer)
    if web:
        return [viewer, "--web-viewer", "--bind", VIEWER_HOST, str(recording)]
    return [viewer, "--bind", VIEWER_HOST, str(recording)]


def _still_running(process: subprocess.Popen, seconds: float) -> bool:
    try:
        process.wait(timeout=seconds)
    except subprocess.TimeoutExpired:
        return True
    return False


def ensure_viewer(port: int = VIEWER_PORT) -> None:
    """A viewer listening on 127.0.0.1:port: the one already there, or a native viewer started
    now (it stays open after the run). Raises ViewerUnavailable when neither is possible."""
    if listening(port):
        return
    viewer = executable()
    analytics_off(viewer)
    log = Path(tempfile.gettempdir()) / f"missionbot-rerun-viewer-{port}.log"  # the viewer's own messages
    with log.open("w") as errors:
        process = subprocess.Popen([viewer, "--bind", VIEWER_HOST, "--port", str(port), "--expect-data-soon"],
                                   stdout=subprocess.DEVNULL, stderr=errors, start_new_session=True)
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline and process.poll() is None:
        # the viewer listens before it opens its window: only one that is still up a moment
        # later (it found a display) will take the stream
        if listening(port) and _still_running(process, STAY_UP_S):
            logger.info("started the rerun viewer on %s:%d (its messages: %s)", VIEWER_HOST, port, log)
            return
        time.sleep(0.1)
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGTERM)  # `rerun` is a launcher: its viewer is a child
        reason = f"it did not listen within {START_TIMEOUT_S:.0f} s"
    else:
        lines = [line.strip() for line in log.read_text(errors="replace").splitlines() if line.strip()]
        reason = lines[-1] if lines else f"it exited with status {process.returncode}"
    raise ViewerUnavailable(
        f"--view: no rerun viewer on {VIEWER_HOST}:{port} and none could be started here ({reason}); "
        f"start `rerun --bind {VIEWER_HOST} --port {port}` where it can open a window, or run without --view")
