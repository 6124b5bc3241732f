"""The LI-COR analyzer driver on the real LI-7820 file, on a damaged copy of it, over a pyserial
URL, and against the simulated analyzer (an independent writer of the same records)."""
import collections
import json
import random
from pathlib import Path

import pytest
import serial

from missionbot.cli.main import main
from missionbot.drivers.licor import GasAnalyzer, LicorParser

REAL = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "gas" / "LI7820.data"
needs_data = pytest.mark.skipif(not REAL.is_file(), reason="../shared/data/gas is absent (a fresh clone has no shared data)")


def _watch(capsys, *argv):
    code = main(["gas", "watch", *argv, "--json"])
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    return code, lines[:-1], lines[-1]["summary"]


@needs_data
def test_gas_watch_reads_every_record_of_the_real_file(capsys):
    code, records, summary = _watch(capsys, str(REAL))
    assert code == 0 and summary == {"accepted": 4684}
    assert len(records) == 4684 and all(r["ok"] and r["diag"] == 0 for r in records)
    first = records[0]
    assert first["time"] == pytest.approx(1664358637.680, abs=1e-3)
    assert first["N2O"] == pytest.approx(347.88736) and first["H2O"] == pytest.approx(11842.367)
    assert 330 < min(r["N2O"] for r in records) and max(r["N2O"] for r in records) < 400  # ambient, small fluxes


@needs_data
def test_a_damaged_file_is_counted_by_reason_and_never_crashes(tmp_path, capsys):
    lines = REAL.read_bytes().split(b"\n")
    header, data = lines[:7], [line for line in lines[7:] if line]
    damaged = list(header) + data[:50]
    damaged.append(data[50][:40])  # cut mid-line (power loss)
    damaged.append(data[51].replace(b"\t0\t", b"\t4\t", 1)[:-3] + b"  0")  # DIAG 4, checksum recomputed below
    damaged.append(data[52].replace(b"347", b"nan", 1))  # nan, and so a wrong CHK
    damaged.append(b"\x00\xff garbage \x13")
    # a restart: the header again, columns in another order (H2O and N2O swapped)
    names = header[5].split(b"\t")
    i, j = names.index(b"H2O"), names.index(b"N2O")
    names[i], names[j] = names[j], names[i]
    damaged += header[:5] + [b"\t".join(names), header[6]]
    for line in data[60:70]:
        fields = line.split(b"\t")
        fields[i], fields[j] = fields[j], fields[i]
        body = b"\t".join(fields[:-1]) + b"\t"
        damaged.append(body + str(sum(body) % 256).encode())
    fixed = []
    for line in damaged:  # give the DIAG line a valid CHK, so it is counted as diag, not as checksum
        if line.startswith(b"DATA\t") and b"\t4\t" in line[:60]:
            body = line.rsplit(b"\t", 1)[0] + b"\t"
            line = body + str(sum(body) % 256).encode()
        fixed.append(line)
    path = tmp_path / "damaged.data"
    path.write_bytes(b"\n".join(fixed) + b"\n")
    code, records, summary = _watch(capsys, str(path))
    assert code == 0
    assert summary["accepted"] == 60 and summary["short"] == 1 and summary["diag"] == 1
    assert summary["checksum"] == 1 and summary["garbled"] == 1
    bad = [r for r in records if not r["ok"]]
    assert len(bad) == 1 and bad[0]["diag"] == 4
    after_restart = records[-10:]  # found by name, not position: still N2O near 347 ppb
    assert all(340 < r["N2O"] < 360 and r["H2O"] > 10000 for r in after_restart)


@needs_data
def test_records_over_a_serial_url_in_random_chunks():
    data = REAL.read_bytes()[:20000]
    port = serial.serial_for_url("loop://", timeout=0)
    analyzer = GasAnalyzer(port, timeout_s=3.0, model="LI-7820")
    rng, i, got, now = random.Random(1), 0, [], 0.0
    while i < len(data):
        n = rng.randint(1, 300)
        port.write(data[i:i + n])
        i += n
        now += 0.1
        got += analyzer.poll(now)
    assert len(got) == sum(1 for line in data.split(b"\n")[7:] if line.count(b"\t") == 20)
    assert analyzer.healthy(now) and not analyzer.healthy(now + 3.5)
    assert all(a.t <= b.t for a, b in zip(got, got[1:]))


@needs_data
def test_a_port_opened_mid_stream_uses_the_model_s_columns():
    lines = REAL.read_bytes().split(b"\n")[7:20]
    parser = LicorParser(collections.Counter(), model="LI-7820")
    out = parser.feed(b"\n".join(lines) + b"\n", 0.0)
    assert len(out) == 13 and out[0].values["N2O"] == pytest.approx(347.88736)
    assert LicorParser(collections.Counter()).feed(b"\n".join(lines) + b"\n", 0.0) == []


def test_the_simulated_analyzer_speaks_what_the_driver_reads():
    from missionbot.config.scenario import GasSpec
    from missionbot.sim.gas import SimGasAnalyzer
    from missionbot.sim.serial_pair import serial_pair

    host, device = serial_pair()
    sim = SimGasAnalyzer(device, GasSpec(fluxes={"p": 100.0}), random.Random(0), [("p", 0.0, 0.0)], 0.2,
                         288.15, 101325.0)
    analyzer = GasAnalyzer(host, model="LI-7820")
    readings = []
    for k in range(0, 1201):  # 120 s at 10 Hz, the chamber down from 10 s
        t = k * 0.1
        sim.tick(t, t >= 10.0, 0.1, 0.0)
        readings += analyzer.poll(t)
    assert analyzer.counts["accepted"] == 121 and len(readings) == 121
    assert sim.true_flux == 100.0
    before = [r.values["N2O"] for r in readings if r.t < 10.0]
    assert abs(sum(before) / len(before) - 335.0) < 0.5
    # 100 µg N m⁻² h⁻¹ into 0.2 m of headspace: 500 µg N m⁻³ h⁻¹ = 422 ppb/h, 11.7 ppb after 100 s
    assert readings[-1].values["N2O"] - 335.0 == pytest.approx(422 * 110 / 3600, abs=2.0)
    sim.restart()
    for k in range(1201, 1300):
        sim.tick(k * 0.1, True, 0.1, 0.0)
        readings += analyzer.poll(k * 0.1)
    assert analyzer.counts["header"] == 2 and readings[-1].values["N2O"] > 340
