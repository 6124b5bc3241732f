"""Flux figures: error against the simulated true flux per method and flux size over simulated
chambers, the detection limit, the time per fit, and `missionbot flux` on a thousand series.

Each chamber is the whole chain a field measurement goes through: the simulated LI-7820 writing
its records from the HMR headspace, the analyzer driver reading them, the mission's flux
computation (dead band, ppb → µg N m⁻³, linear, robust, HMR, kappa.max). Prints figures; not a test."""
from __future__ import annotations

import argparse
import logging
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from missionbot.behaviors.measure import compute_flux, sample_of
from missionbot.config import load_robot
from missionbot.drivers.licor import GasAnalyzer
from missionbot.scenario import GasSpec
from missionbot.sim.gas import SimGasAnalyzer
from missionbot.sim.serial_pair import serial_pair

logging.basicConfig(level=logging.ERROR)

FLUXES = (0.0, 5.0, 20.0, 100.0, 500.0)  # µg N2O-N m⁻² h⁻¹: none, small, typical, fertilised, a hot spot
KAPPAS = (0.5, 2.0, 8.0)  # per hour: a tight chamber to a leaky one
METHODS = ("linear", "robust linear", "HMR", "selected")


def chamber(flux: float, kappa: float, closure_s: float, seed: int, robot) -> tuple[dict, float]:
    host, device = serial_pair()
    c = robot.chamber
    spec = GasSpec(fluxes={"p": flux}, kappa_per_h=kappa)
    sim = SimGasAnalyzer.for_chamber(device, spec, random.Random(seed), [("p", 0.0, 0.0)], c)
    analyzer = GasAnalyzer(host, model="LI-7820")
    samples = []
    for k in range(int(closure_s) + 1):
        sim.tick(float(k), True, 0.0, 0.0)
        samples += [sample_of(r, "N2O") for r in analyzer.poll(float(k))]
    started = time.perf_counter()
    result = compute_flux(samples, 0.0, c, robot.gas, f"p{seed}")
    return result, time.perf_counter() - started


def _stats(errors: list[float]) -> str:
    if not errors:
        return f"{'—':>15s}"
    return f"{statistics.fmean(errors):+7.2f} ±{statistics.pstdev(errors):6.2f}"


def simulated_chambers(per_cell: int, closures: tuple[float, ...]) -> None:
    robot = load_robot()
    fit_times, n = [], 0
    for closure_s in closures:
        print(f"\nclosure {closure_s:.0f} s at 1 Hz (dead band {robot.chamber.dead_band_s:.0f} s), "
              f"V/A {robot.chamber.volume_m3 / robot.chamber.area_m2:.2f} m, noise 0.4 ppb; "
              f"error = estimate − true, mean ± SD (µg N m⁻² h⁻¹)")
        print(f"{'true flux':>9s} {'chambers':>8s} " + " ".join(f"{m:>15s}" for m in METHODS) +
              f" {'HMR chosen':>10s} {'f_detect':>8s}")
        for flux in FLUXES:
            errors = {m: [] for m in METHODS}
            chosen_hmr, detects = 0, []
            for i in range(per_cell):
                kappa = KAPPAS[i % len(KAPPAS)]
                result, seconds = chamber(flux, kappa, closure_s, seed=n, robot=robot)
                n += 1
                fit_times.append(seconds)
                record = result.record
                for method, key in (("linear", "linear_f0"), ("robust linear", "robust_f0"), ("HMR", "hmr_f0")):
                    if record[key] is not None:
                        errors[method].append(record[key] - flux)
                if record["flux"] is not None:
                    errors["selected"].append(record["flux"] - flux)
                chosen_hmr += record["method"] == "HMR"
                detects.append(record["f_detect"])
            print(f"{flux:9.1f} {per_cell:8d} " + " ".join(f"{_stats(errors[m]):>15s}" for m in METHODS) +
                  f" {chosen_hmr / per_cell:10.0%} {statistics.fmean(detects):8.2f}")
    fit_times.sort()
    print(f"\n{n} chambers; flux computation per chamber (three fits and the selection): "
          f"median {statistics.median(fit_times) * 1e3:.1f} ms, p95 {fit_times[int(0.95 * len(fit_times))] * 1e3:.1f} ms")


def thousand_series(count: int = 1000) -> None:
    """`missionbot flux` on a data set of ``count`` four-point series (the gasfluxes layout)."""
    rng = random.Random(7)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "series.csv"
        rows = ["ID;V;A;time;C"]
        for i in range(count):
            f0, volume = rng.uniform(-0.02, 0.2), rng.uniform(0.4, 0.6)
            for t in (0.0, 1 / 3, 2 / 3, 1.0):
                rows.append(f"ID{i};{volume:.4f};1;{t:.6f};{0.4 + f0 / volume * t + rng.gauss(0, 0.01):.6f}")
        path.write_text("\n".join(rows) + "\n")
        started = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "missionbot.cli", "flux", str(path), "--json"],
                             capture_output=True, text=True, check=True)
        wall = time.perf_counter() - started
    print(f"\nmissionbot flux on {count} series: {wall:.1f} s wall (the process, imports included); "
          f"summary {out.stdout.splitlines()[-1]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--per-cell", type=int, default=45, help="chambers per flux size and closure time")
    args = parser.parse_args()
    simulated_chambers(args.per_cell, (60.0, 300.0))
    thousand_series()


if __name__ == "__main__":
    main()
