"""The web console in a real browser (Debian's headless Chromium, driven by Playwright): a
simulated real-time run, its page; the plot table fills in; Pause stops the robot and raises the
chamber (the simulator's truth says so), Resume finishes the mission; every press is journaled."""
from __future__ import annotations

import json
import os
import re
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from missionbot.console.status import status_of, status_text

pytestmark = pytest.mark.wallclock

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
MISSION = """name: browser
defaults: {speed_mps: 0.8, tolerance_m: 0.10, tolerance_deg: 5.0}
boundary: [{x: -2, y: -2}, {x: 5, y: -2}, {x: 5, y: 2}, {x: -2, y: 2}]
waypoints:
  - {id: plot-a, x: 1.2, y: 0.1, heading_deg: 90, tasks: [lower_chamber, {measure_s: 5}, raise_chamber]}
"""
SHOTS = os.environ.get("MISSIONBOT_SCREENSHOTS")  # a folder: the page is saved there as it is seen


def _browser_or_skip():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install -e '.[test]')")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no {CHROMIUM}: apt-get install -y chromium (the CI script does)")
    return sync_playwright


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _snapshot(port: int) -> dict:
    import urllib.request

    with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/snapshot", timeout=5) as r:
        return json.loads(r.read())


def test_pause_and_resume_from_the_page(tmp_path, fast_chamber_robot):
    sync_playwright = _browser_or_skip()
    (tmp_path / "m.yaml").write_text(MISSION)
    robot, port, db = fast_chamber_robot, _port(), tmp_path / "j.db"
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    run = subprocess.Popen([sys.executable, "-m", "missionbot.cli", "run", str(tmp_path / "m.yaml"), "--robot",
                            str(robot), "--realtime", "--no-record", "--db", str(db), "--console",
                            f"127.0.0.1:{port}", "--console-control"],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
            page = browser.new_page(viewport={"width": 1300, "height": 1000})
            for _ in range(150):  # the run starts its console before the first tick
                try:
                    page.goto(f"http://127.0.0.1:{port}/", timeout=5000)
                    break
                except Exception:
                    time.sleep(0.2)
            started = time.monotonic()
            where = page.get_by_test_id("where")
            truth = page.get_by_test_id("truth")
            page.wait_for_function("document.querySelector('[data-testid=where]')?.innerText.includes('phase Measure')",
                                   timeout=25000)
            time.sleep(0.5)
            page.get_by_test_id("btn-pause").click()
            page.wait_for_function("document.querySelector('[data-testid=where]')?.innerText.includes('phase Paused')",
                                   timeout=5000)
            page.wait_for_function("document.querySelector('[data-testid=truth]')?.innerText.includes('chamber up')",
                                   timeout=6000)
            assert "mode Manual" in where.inner_text() and "speed 0.00" in truth.inner_text()
            snap = _snapshot(port)  # the simulator's truth, beside the page
            assert snap["phase"] == "Paused" and snap["true_chamber"] == "up" and abs(snap["true_speed_mps"]) < 0.01
            assert "manual override" in page.get_by_test_id("alarms").inner_text()
            if SHOTS:
                page.screenshot(path=str(Path(SHOTS) / "console-paused.png"), full_page=True)
            text = status_text(status_of(str(db)))  # `missionbot status` of the running mission
            assert ": running" in text and "phase Paused" in text
            page.get_by_test_id("btn-resume").click()
            page.wait_for_function(
                "[...document.querySelectorAll('[data-testid=plots] td')].some(td => td.innerText == 'measured')",
                timeout=30000)
            row = page.get_by_test_id("plots").inner_text()
            flux = re.search(r"measured\s+(-?[0-9.]+)", row)
            assert flux is not None, row
            page.wait_for_function("document.querySelector('[data-testid=where]')?.innerText.includes('outcome')",
                                   timeout=10000)
            assert "outcome completed" in where.inner_text()
            print(f"page seen from load to the end: {time.monotonic() - started:.1f} s")
            if SHOTS:
                page.screenshot(path=str(Path(SHOTS) / "console.png"), full_page=True)
            browser.close()
        assert run.wait(timeout=20) == 0, run.stderr
    finally:
        if run.poll() is None:
            run.terminate()
            run.wait(timeout=10)
            print("the run's own lines:\n" + run.stderr.read()[-4000:])  # shown when the test fails
    actions = sqlite3.connect(db).execute("SELECT source, action FROM operator_actions ORDER BY t").fetchall()
    assert actions == [("web:127.0.0.1", "pause"), ("web:127.0.0.1", "resume")]
