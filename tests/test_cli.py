import pytest
"""The command line end to end (hardware in the loop over an slcan pty: test_sim_hw.py)."""
import json
from pathlib import Path

from missionbot.cli.main import main

ROOT = Path(__file__).resolve().parent.parent


def run_cli(tmp_path, *args):
    summary = tmp_path / f"s{len(list(tmp_path.glob('s*.json')))}.json"
    code = main(["run", *args, "--summary", str(summary), "--db", str(tmp_path / "journal.db")])
    return code, json.loads(summary.read_text())


@pytest.mark.sim
def test_run_demo_completes_and_writes_summary(tmp_path, capsys):
    code, data = run_cli(tmp_path, str(ROOT / "missions/demo.yaml"))
    assert code == 0
    assert data["mission"] == "demo" and data["outcome"] == "completed"
    assert data["can"]["frames_tx"] > 100 and data["can"]["errors"] == 0
    assert [w["id"] for w in data["waypoints"]] == ["plot-1", "plot-2"]
    for wp in data["waypoints"]:
        assert wp["arrived"] and wp["measured"]
        assert wp["park_error_true_m"] <= 0.05 and wp["park_error_true_deg"] <= 2.0
    assert data["estimator"]["position_rmse_m"] < 0.05 and data["estimator"]["gps_accepted"] > 100


@pytest.mark.sim
def test_run_with_heartbeat_loss_records_the_fault(tmp_path):
    scenario = tmp_path / "sc.yaml"
    scenario.write_text("faults:\n  - {at_s: 2.0, kind: heartbeat_loss, node: left, duration_s: 1.0}\n")
    pad = tmp_path / "pad.yaml"
    pad.write_text("- {at_s: 4.0, press: start}\n- {at_s: 4.5, press: a}\n")
    code, data = run_cli(tmp_path, str(ROOT / "missions/demo.yaml"), "--scenario", str(scenario), "--pad", str(pad))
    assert code == 0
    kinds = [(f["source"], f["kind"]) for f in data["faults"]]
    assert ("left", "heartbeat_loss") in kinds
    first = next(f for f in data["faults"] if f["kind"] == "heartbeat_loss")
    assert 2.0 < first["t_s"] <= 2.3


@pytest.mark.sim
def test_run_that_cannot_finish_is_aborted(tmp_path):
    scenario = tmp_path / "sc.yaml"
    scenario.write_text("faults:\n  - {at_s: 1.0, kind: heartbeat_loss, node: right}\n")
    code, data = run_cli(tmp_path, str(ROOT / "missions/demo.yaml"), "--scenario", str(scenario),
                         "--max-sim-s", "20")
    assert code == 1 and data["outcome"] == "aborted"


def test_validate_reports_file_line_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nwaypoints:\n  - {id: a, x: 1, y: 2, heading_deg: north}\n")
    assert main(["validate", str(ROOT / "missions/demo.yaml"), str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3: waypoints[0].heading_deg: must be a number" in err


def _unused_scenario_kind_not_yet_simulated_is_refused(tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("faults:\n  - {at_s: 1.0, kind: gps_jump, dx_m: 5.0}\n")
    assert main(["run", str(ROOT / "missions/demo.yaml"), "--scenario", str(scenario)]) == 2
    assert f"{scenario}:2: faults[0].kind: gps_jump cannot be injected yet" in capsys.readouterr().err


def test_bad_can_spec_is_a_clear_error(capsys):
    assert main(["can", "--can", "nonsense", "probe"]) == 2
    assert "expected 'sim' or INTERFACE:CHANNEL" in capsys.readouterr().err


@pytest.mark.sim
def test_can_commands_on_the_simulated_robot(capsys):
    assert main(["can", "--can", "sim", "probe", "left"]) == 0
    out = capsys.readouterr().out
    assert "device type 0xFFFF0192 (CiA 402 drive)" in out and "NMT PreOperational" in out
    assert main(["can", "--can", "sim", "sdo", "read", "right", "0x1000"]) == 0
    assert "0xFFFF0192" in capsys.readouterr().out
    assert main(["can", "--can", "sim", "sdo", "write", "left", "0x6C11:1", "1"]) == 1
    assert "SDO abort 0x08000021" in capsys.readouterr().err
    assert main(["can", "--can", "sim", "faults"]) == 0
    assert "no active faults" in capsys.readouterr().out
    assert main(["can", "--can", "sim", "dump", "--seconds", "1.2"]) == 0
    assert "heartbeat node 1" in capsys.readouterr().out


def test_diagram_prints_mermaid(capsys):
    assert main(["diagram", "node"]) == 0
    assert "stateDiagram" in capsys.readouterr().out


