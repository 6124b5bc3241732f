"""Estimator figures on the simulated robot (prints; not a test):
heading RMSE with a ±7° heading-dependent compass offset after 60 s of driving, position RMSE
with standalone GPS against the raw fixes' RMSE on the same runs, RTK-grade position RMSE, and
the cost of an EKF predict + update and of parsing one sentence / packet."""
from __future__ import annotations

import collections
import logging
import statistics
import time
from pathlib import Path

from missionbot.trials.bench import ekf_update_us
from missionbot.config.robot import load_robot
from missionbot.drivers import imu_3dmgx3 as gx3
from missionbot.drivers.nmea import NmeaFramer, NmeaParser
from missionbot.config.scenario import GpsSpec, ImuSpec, Scenario
from missionbot.trials.drive_pattern import run_pattern

logging.basicConfig(level=logging.ERROR)
SEEDS = (1, 2, 3, 4, 5)
NMEA_LOG = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "nmea" / "nmea-rtk.log"


def runs(model: str, offset_deg: float, seconds: float, learn: bool = True):
    robot = load_robot()
    scenario = Scenario(gps=GpsSpec(model=model, rate_hz=5.0), imu=ImuSpec(compass_offset_deg=offset_deg))
    return [run_pattern(robot, scenario, seconds, seed=seed, learn_compass_offset=learn) for seed in SEEDS]


def nmea_cost() -> tuple[float, int]:
    data = NMEA_LOG.read_bytes() if NMEA_LOG.exists() else b""
    counts = collections.Counter()
    framer, parser = NmeaFramer(counts), NmeaParser(counts)
    start = time.perf_counter()
    lines = 0
    for _ in range(20):
        for line in framer.feed(data):
            parser.parse(line)
            lines += 1
    return (time.perf_counter() - start) / max(lines, 1) * 1e6, lines


def packet_cost(n: int = 20000) -> float:
    packet = gx3.build_packet(gx3.REPLY_FORMATS[gx3.CMD_EULER_RATES], gx3.CMD_EULER_RATES, 0.0, 0.0, 1.0,
                              0.0, 0.0, 0.1, 1234)
    imu = gx3.Imu3dmGx3(None)
    data = packet * n
    start = time.perf_counter()
    imu.feed(data, 0.0)
    return (time.perf_counter() - start) / n * 1e6


def main() -> None:
    offset = runs("rtk_fixed", 7.0, 120.0)
    fixed = runs("rtk_fixed", 7.0, 120.0, learn=False)
    print("heading RMSE, ±7° compass offset, after 60 s of driving (5 seeds, RTK GPS):")
    print(f"  learned offset:       {statistics.mean(r.heading_rmse_deg for r in offset):6.2f}° "
          f"(worst seed {max(r.heading_rmse_deg for r in offset):.2f}°)")
    print(f"  compass as it reads:  {statistics.mean(r.heading_rmse_deg for r in fixed):6.2f}°")
    standalone = runs("standalone", 7.0, 240.0)
    est = statistics.mean(r.position_rmse for r in standalone)
    raw = statistics.mean(r.raw_gps_rmse for r in standalone)
    print("standalone GPS, 240 s runs (5 seeds):")
    for r, seed in zip(standalone, SEEDS):
        print(f"  seed {seed}: estimate {r.position_rmse:5.2f} m, raw fixes {r.raw_gps_rmse:5.2f} m, "
              f"ratio {r.position_rmse / r.raw_gps_rmse:4.2f}")
    print(f"  mean: estimate {est:.2f} m / raw {raw:.2f} m = {est / raw:.2f}×")
    print(f"RTK fixed: position RMSE {statistics.mean(r.position_rmse for r in offset) * 100:.1f} cm "
          f"(raw fixes {statistics.mean(r.raw_gps_rmse for r in offset) * 100:.1f} cm)")
    per_sentence, lines = nmea_cost()
    print(f"EKF predict + update: {ekf_update_us():.0f} µs")
    print(f"NMEA: {per_sentence:.1f} µs per sentence ({lines} sentences)")
    print(f"3DM-GX3 packet decode: {packet_cost():.1f} µs per packet")
    print(f"simulated seconds per wall second with all sensors: "
          f"{statistics.mean(120.0 / r.wall_s for r in offset):.0f}×")


if __name__ == "__main__":
    main()
