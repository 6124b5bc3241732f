"""Flux figures on the independent soil (sim/soil.py), not on the model the code fits.

Each chamber is the whole chain a field measurement goes through: a soil column of its own
(diffusivity, porosity, production depth and seal leak drawn per chamber), the headspace warming
and gaining water vapour, ebullition steps, the tubing lag and the analyzer cell's mixing, AR(1)
noise, the simulated LI-7820 writing its records, the analyzer driver reading them and the
mission's flux computation. One 600 s closure per chamber; the fixed closures of 60/180/300 s are
its first seconds (the soil does not know when the robot will stop), and the adaptive closure
stops where the mission's stopping rule would. Prints figures; not a test.

    PYTHONPATH=. python benchmarks/flux.py --chambers 150
"""
from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import random
import statistics
import time

import numpy as np

from missionbot.behaviors.measure import compute_flux, running_flux, sample_of
from missionbot.config.robot import load_robot
from missionbot.drivers.licor import GasAnalyzer
from missionbot.config.scenario import DiffusionSoilSpec, GasSpec
from missionbot.sim.gas import SimGasAnalyzer
from missionbot.sim.serial_pair import serial_pair

logging.basicConfig(level=logging.ERROR)

CLOSE_AT = 10.0  # s: the chamber comes down (ambient air before)
LONGEST = 600.0
FIXED = (60.0, 180.0, 300.0)
ADAPTIVE = {"se": 2.0, "rel_se": 0.05, "min_s": 90.0, "max_s": 600.0}  # the example
TIGHT = {"se": 0.5, "rel_se": 0.01, "min_s": 90.0, "max_s": 600.0}
RULES = ("kappa.max", "best.flux")
METHODS = ("linear", "robust linear", "HMR")


def draw_flux(rng: random.Random) -> float:
    """−5…500 µg N2O-N m⁻² h⁻¹: a fifth near zero (uptake to small emission), the rest log-uniform 5–500."""
    if rng.random() < 0.2:
        return rng.uniform(-5.0, 5.0)
    return math.exp(rng.uniform(math.log(5.0), math.log(500.0)))


def draw_soil(rng: random.Random) -> DiffusionSoilSpec:
    return DiffusionSoilSpec(diffusivity_m2_s=math.exp(rng.uniform(math.log(5e-7), math.log(5e-6))),
                             air_porosity=rng.uniform(0.08, 0.35), production_depth_m=rng.uniform(0.02, 0.12),
                             leak_per_s=rng.uniform(0.0, 3e-4), warming_k=rng.uniform(2.0, 5.0),
                             tubing_lag_s=8.0, soil_spread=0.0)


def closure_samples(flux: float, soil: DiffusionSoilSpec | None, seed: int, robot, stall_at: float | None = None,
                    clock_offset_s: float = 0.0, drift_ppm: float = 0.0):
    """The driver's samples of one chamber from CLOSE_AT to CLOSE_AT + LONGEST, and the true flux."""
    host, device = serial_pair()
    spec = GasSpec(fluxes={"p": flux}, soil="hmr" if soil is None else "diffusion",
                   diffusion=soil or DiffusionSoilSpec(), clock_offset_s=clock_offset_s, clock_drift_ppm=drift_ppm)
    sim = SimGasAnalyzer.for_chamber(device, spec, random.Random(seed), [("p", 0.0, 0.0)], robot.chamber)
    analyzer = GasAnalyzer(host, model="LI-7820")
    samples = []
    for k in range(int((CLOSE_AT + LONGEST) * 2) + 1):  # the loop at 2 Hz, the analyzer at 1 Hz
        now = k * 0.5
        if stall_at is not None:
            sim.stall_until = stall_at + 3.0 if stall_at <= now < stall_at + 3.0 else -1.0
        sim.tick(now, now >= CLOSE_AT, 0.0, 0.0)
        samples += [sample_of(r, "N2O") for r in analyzer.poll(now) if r.t >= CLOSE_AT]
    return samples, sim.true_flux


def upto(samples, seconds: float):
    return [s for s in samples if s.t <= CLOSE_AT + seconds + 1e-6]


def adaptive_stop(samples, robot, target=ADAPTIVE) -> tuple[float, str]:
    """Where the mission's AdaptiveMeasurement would stop (checked once a second, as it does)."""
    for second in range(int(target["min_s"]), int(target["max_s"]) + 1):
        running = running_flux(upto(samples, second), CLOSE_AT, robot.chamber)
        if running is None:
            continue
        flux, se = running
        if se <= target["se"] or (flux != 0 and se <= target["rel_se"] * abs(flux)):
            return float(second), "target_se"
    return target["max_s"], "max_s"


def _row(label: str, errors: list[float], within: list[bool], extra: str = "") -> str:
    e = np.asarray(errors)
    if len(e) == 0:
        return f"{label:26s} {'—':>8s}"
    return (f"{label:26s} {len(e):5d} {e.mean():+8.2f} {np.median(e):+8.2f} {np.quantile(np.abs(e), 0.95):9.2f} "
            f"{np.mean(within):7.0%} {extra}")


def benchmark(chambers: int, seed: int) -> None:
    robot = load_robot()
    robot = dataclasses.replace(robot, chamber=dataclasses.replace(robot.chamber, tubing_lag_s=8.0))
    rng = random.Random(seed)
    cases = []  # (label, rule or method, error, within aim, closure)
    stop_reasons, tight_reasons, started = [], [], time.perf_counter()
    for i in range(chambers):
        flux, soil = draw_flux(rng), draw_soil(rng)
        samples, truth = closure_samples(flux, soil, seed * 10000 + i, robot)
        plans = [(f"fixed {c:.0f} s", c) for c in FIXED]
        stop_s, reason = adaptive_stop(samples, robot)
        stop_reasons.append(reason)
        plans.append(("adaptive", stop_s))
        tight_s, reason = adaptive_stop(samples, robot, TIGHT)
        tight_reasons.append(reason)
        plans.append(("adaptive tight", tight_s))
        for label, seconds in plans:
            part = upto(samples, seconds)
            for rule in RULES:
                result = compute_flux(part, CLOSE_AT, robot.chamber, robot.gas, f"c{i}", rule)
                if result.value is None:
                    continue
                aim = 0.1 * abs(truth) + result.mdf
                cases.append((label, rule, result.value - truth, abs(result.value - truth) <= aim, seconds,
                              result.method, truth, result.mdf))
                if rule == "kappa.max":
                    for method, key in zip(METHODS, ("linear_f0", "robust_f0", "hmr_f0")):
                        value = result.record[key]
                        if value is not None:
                            cases.append((label, method, value - truth, abs(value - truth) <= aim, seconds, method,
                                          truth, result.mdf))
    wall = time.perf_counter() - started
    print(f"{chambers} chambers, true fluxes −5…500 µg N2O-N m⁻² h⁻¹ (a fifth in −5…5, the rest log-uniform), "
          f"each its own soil (D_s 0.5–5e-6 m²/s, ε 0.08–0.35, production depth 2–12 cm, leak 0–3e-4 /s, "
          f"warming 2–5 K), tubing lag 8 s (robot: tubing_lag_s 8, dead band {robot.chamber.dead_band_s} s); "
          f"{wall:.0f} s")
    print("error = estimate − true (µg N m⁻² h⁻¹); aim: |error| ≤ 10 % of true + MDF")
    print(f"{'closure / rule or method':26s} {'n':>5s} {'bias':>8s} {'median':>8s} {'p95|err|':>9s} {'in aim':>7s}")
    for label in [f"fixed {c:.0f} s" for c in FIXED] + ["adaptive", "adaptive tight"]:
        for what in RULES + METHODS:
            rows = [c for c in cases if c[0] == label and c[1] == what]
            extra = ""
            if what in RULES:
                hmr = sum(r[5] == "HMR" for r in rows)
                extra = f"HMR chosen {hmr / max(1, len(rows)):.0%}"
            print(_row(f"{label} {what}", [r[2] for r in rows], [r[3] for r in rows], extra))
    print("\nby size of the true flux (p95 |error|, in aim; and for |true| < 5 the p95 |error| / MDF):")
    for label in [f"fixed {c:.0f} s" for c in FIXED] + ["adaptive", "adaptive tight"]:
        for rule in RULES:
            parts = []
            for lo, hi in ((-6, 5), (5, 50), (50, 501)):
                rows = [c for c in cases if c[0] == label and c[1] == rule and lo <= abs(c[6]) < hi]
                if not rows:
                    continue
                e = np.abs([r[2] for r in rows])
                text = f"|true| {lo if lo > 0 else 0}–{hi - 1 if hi > 500 else hi}: {np.quantile(e, 0.95):6.2f} " \
                       f"({np.mean([r[3] for r in rows]):4.0%})"
                if hi == 5:
                    text += f" ×MDF {np.quantile(e / np.array([r[7] for r in rows]), 0.95):4.1f}"
                else:
                    text += f" rel {np.quantile(e / np.abs([r[6] for r in rows]), 0.95):5.1%}"
                parts.append(text)
            print(f"  {label + ' ' + rule:24s} " + "; ".join(parts))
    closures = [c[4] for c in cases if c[0] == "adaptive" and c[1] == "kappa.max"]
    print(f"adaptive closure: mean {statistics.fmean(closures):.0f} s, median {statistics.median(closures):.0f} s, "
          f"p95 {np.quantile(closures, 0.95):.0f} s against fixed 300 s "
          f"({statistics.fmean(closures) / 300:.2f}×); stopped on target {stop_reasons.count('target_se')}, "
          f"at max_s {stop_reasons.count('max_s')} (until se {ADAPTIVE['se']}, rel_se {ADAPTIVE['rel_se']})")
    closures = [c[4] for c in cases if c[0] == "adaptive tight" and c[1] == "kappa.max"]
    print(f"adaptive tight: mean {statistics.fmean(closures):.0f} s, median {statistics.median(closures):.0f} s, "
          f"p95 {np.quantile(closures, 0.95):.0f} s ({statistics.fmean(closures) / 300:.2f}× fixed 300 s); "
          f"stopped on target {tight_reasons.count('target_se')}, at max_s {tight_reasons.count('max_s')} "
          f"(until se {TIGHT['se']}, rel_se {TIGHT['rel_se']})")


def hmr_arm(chambers: int, seed: int) -> None:
    """The sanity arm: the headspace is HMR's own formula (κ 1/h), where HMR must be unbiased."""
    robot = load_robot()
    rng = random.Random(seed)
    errors = {m: [] for m in METHODS}
    for i in range(chambers):
        flux = math.exp(rng.uniform(math.log(20.0), math.log(500.0)))
        samples, truth = closure_samples(flux, None, 50000 + i, robot)
        result = compute_flux(upto(samples, 300.0), CLOSE_AT, robot.chamber, robot.gas, f"h{i}")
        for method, key in zip(METHODS, ("linear_f0", "robust_f0", "hmr_f0")):
            if result.record[key] is not None:
                errors[method].append((result.record[key] - truth) / truth)
    print(f"\nsanity arm (soil: hmr, κ 1/h, 300 s, {chambers} chambers, fluxes 20–500): relative bias " +
          ", ".join(f"{m} {statistics.fmean(e):+.2%}" for m, e in errors.items() if e))


def stall_and_offset(seed: int) -> None:
    robot = load_robot()
    soil = DiffusionSoilSpec(soil_spread=0.0)
    print("\none chamber, 100 µg N m⁻² h⁻¹, diffusion soil, 180 s closure (kappa.max):")
    for label, kwargs in (("as is", {}), ("3 s serial stall at 60 s", {"stall_at": CLOSE_AT + 60.0}),
                          ("60 s clock offset, 50 ppm drift", {"clock_offset_s": 60.0, "drift_ppm": 50.0})):
        samples, truth = closure_samples(100.0, soil, seed, robot, **kwargs)
        r = compute_flux(upto(samples, 180.0), CLOSE_AT, robot.chamber, robot.gas, label)
        value = "no flux: " + str(r.error) if r.value is None else f"{r.value:8.3f} ± {r.se:.3f} ({r.method}, n {r.n})"
        print(f"  {label:34s} {value}   true {truth:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--chambers", type=int, default=150)
    parser.add_argument("--hmr-chambers", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    stall_and_offset(args.seed)
    benchmark(args.chambers, args.seed)
    hmr_arm(args.hmr_chambers, args.seed)


if __name__ == "__main__":
    main()
