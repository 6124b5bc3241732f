"""Time from the instrument: a serial stall and an analyzer clock that is off or drifting change
nothing in the flux, because samples are timed by the analyzer's own SECONDS/NANOSECONDS mapped
onto the loop clock by the least latency seen (the simulated analyzer, an independent writer)."""
import random
import sqlite3

import pytest

from missionbot.drivers.licor import GasAnalyzer, InstrumentClock
from missionbot.config.scenario import GasSpec
from missionbot.sim.gas import SimGasAnalyzer
from missionbot.sim.serial_pair import serial_pair
from test_measurement_flux import _run


def test_the_least_latency_offset_ignores_stalls_and_bursts():
    clock = InstrumentClock(window_s=600)
    mapped = [clock.update(arrival, instrument) for arrival, instrument in
              [(100.2, 40.0), (101.2, 41.0), (105.0, 42.0), (105.0, 43.0), (105.0, 44.0), (105.2, 45.0)]]
    assert mapped == pytest.approx([100.2, 101.2, 102.2, 103.2, 104.2, 105.2])
    assert clock.offset == pytest.approx(60.2)


def test_a_stall_through_the_driver_keeps_the_spacing():
    host, device = serial_pair()
    sim = SimGasAnalyzer(device, GasSpec(clock_offset_s=60.0), random.Random(0), [], 0.2, 288.15, 101325.0)
    analyzer = GasAnalyzer(host, model="LI-7820")
    readings = []
    for k in range(0, 600):  # 60 s at 10 Hz; a 3 s stall from 20 s
        t = k * 0.1
        sim.stall_until = 23.0 if 20.0 <= t < 23.0 else -1.0
        sim.tick(t, False, 0.0, 0.0)
        readings += analyzer.poll(t)
    times = [r.t for r in readings]
    assert len(readings) == 60
    steps = [b - a for a, b in zip(times, times[1:])]
    assert min(steps) == pytest.approx(1.0, abs=1e-6) and max(steps) == pytest.approx(1.0, abs=1e-6)
    assert times[0] == pytest.approx(0.0, abs=0.11)  # 60 s of clock offset removed


def _flux(tmp_path, name, extra):
    (tmp_path / name).mkdir()
    summary = _run(tmp_path / name, "gas: {fluxes: {plot-1: 100, plot-2: 40}" + extra)
    assert summary["outcome"] == "completed"
    return summary


@pytest.mark.sim
def test_a_3s_stall_and_a_60s_clock_offset_give_the_flux_without_them(tmp_path):
    base = _flux(tmp_path, "base", "}\n")
    assert [wp["flux"]["stop_reason"] for wp in base["waypoints"]] == ["fixed", "fixed"]
    assert base["waypoints"][1]["flux"]["closure_s"] == pytest.approx(45.0, abs=0.1)
    # both at once (the driver-level test above has the stall alone): a stall during each closure
    faulty = _flux(tmp_path, "faulty", ", clock_offset_s: 60, clock_drift_ppm: 50}\n"
                   "faults: [{at_s: 40, kind: gas_stall, duration_s: 3}, {at_s: 100, kind: gas_stall, duration_s: 3}]\n")
    assert faulty["sensors"]["gas"]["accepted"] >= base["sensors"]["gas"]["accepted"] - 2
    for wp, ref in zip(faulty["waypoints"], base["waypoints"]):
        assert wp["flux"]["value"] is not None, wp
        assert abs(wp["flux"]["value"] - ref["flux"]["value"]) < ref["flux"]["se"], (wp["id"], wp["flux"])
        assert wp["flux"]["n"] >= ref["flux"]["n"] - 1
    with sqlite3.connect(tmp_path / "faulty" / "journal.db") as db:  # both clocks are kept
        lag = db.execute("SELECT MIN(instrument_time - t), MAX(instrument_time - t) FROM samples").fetchone()
    assert 1780300800 + 59 < lag[0] <= lag[1] < 1780300800 + 61
