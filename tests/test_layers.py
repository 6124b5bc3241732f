"""DESIGN's layers and its "never" list as an import-linter contract (pyproject.toml), and proof
that each contract fails on the import it forbids (function-level imports included)."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"]


def _lint(root: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(root))
    return subprocess.run(LINT + ["--config", str(root / "pyproject.toml"), "--no-cache"], cwd=root, env=env,
                          capture_output=True, text=True, timeout=120)


def _verdicts(out: str) -> dict[str, str]:
    text = re.sub(r"\s*\n\s*", " ", out.split("Contracts\n---------", 1)[-1])
    names = re.findall(r'^name = "(.*)"$', (ROOT / "pyproject.toml").read_text().split("[tool.importlinter]", 1)[1], re.M)
    return {n: ("BROKEN" if f"{n} BROKEN" in text else "KEPT" if f"{n} KEPT" in text else "?") for n in names}


def test_the_tree_keeps_every_contract():
    done = _lint(ROOT)
    verdicts = _verdicts(done.stdout)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert len(verdicts) >= 8 and set(verdicts.values()) == {"KEPT"}, verdicts


# (module that gains the import, the import, the contract that must catch it)
BREAKS = [
    ("sim/gps.py", "missionbot.drivers.nmea", "the simulator is a second implementation"),
    ("sim/gen4.py", "missionbot.fsm.cia402", "the simulator is a second implementation"),
    ("drivers/emcy.py", "missionbot.sim.world", "layers:"),
    ("messages.py", "missionbot.runtime.clock", "layers:"),
    ("planning/order.py", "missionbot.fsm.modes", "planning is pure geometry"),
    ("flux/units.py", "missionbot.messages", "flux is pure numerics"),
    ("console/format.py", "missionbot.runtime.clock", "the console reads snapshots"),
    ("executive/holds.py", "missionbot.sim.world", "the executive decides"),
    ("campaign/tables.py", "missionbot.drivers.emcy", "campaigns reach the drivers"),
    ("sim/soil.py", "missionbot.config.scenario", "the independent soil"),
]


@pytest.mark.parametrize("where,what,contract", BREAKS, ids=[f"{w}->{i}" for w, i, _ in BREAKS])
def test_each_contract_catches_the_import_it_forbids(tmp_path, where, what, contract):
    shutil.copytree(ROOT / "missionbot", tmp_path / "missionbot", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    with open(tmp_path / "missionbot" / where, "a") as f:
        f.write(f"\n\ndef _injected():\n    import {what}  # noqa: F401\n")
    done = _lint(tmp_path)
    broken = [n for n, v in _verdicts(done.stdout).items() if v == "BROKEN"]
    assert done.returncode != 0 and any(n.startswith(contract) for n in broken), (broken, done.stdout[-2000:])
