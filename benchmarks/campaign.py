"""Campaign figures (prints; not a test): runs per minute on this machine with the process pool,
the same campaign on a Dask LocalCluster with as many workers (its overhead against the pool),
and a large randomised campaign (campaigns/random.yaml): invariant violations with their seeds, and
the p95/p99 parking and flux errors.

    python benchmarks/campaign.py [--runs 1000] [--workers 2]"""
from __future__ import annotations

import argparse
import dataclasses
import logging
import tempfile
import time
from pathlib import Path

from missionbot.campaign.engine import run_campaign
from missionbot.campaign.report import report
from missionbot.campaign.spec import load_campaign

logging.basicConfig(level=logging.ERROR)
ROOT = Path(__file__).resolve().parent.parent


def throughput(workers: int, runs: int = 40) -> None:
    spec = dataclasses.replace(load_campaign(ROOT / "campaigns" / "random.yaml"), runs=runs)
    timings = {}
    for engine in (None, "local"):
        with tempfile.TemporaryDirectory() as out:
            started = time.perf_counter()
            run_campaign(spec, Path(out), workers=workers, scheduler=engine, progress=False)
            timings[engine] = time.perf_counter() - started
    pool, cluster = timings[None], timings["local"]
    print(f"{runs} runs of campaigns/random.yaml, {workers} workers:")
    print(f"  process pool:        {pool:6.1f} s  = {runs / pool * 60:5.1f} runs/min")
    print(f"  Dask LocalCluster:   {cluster:6.1f} s  = {runs / cluster * 60:5.1f} runs/min "
          f"({cluster / pool:.2f}× the pool's time)")


def large(workers: int, runs: int, out: Path) -> None:
    spec = dataclasses.replace(load_campaign(ROOT / "campaigns" / "random.yaml"), runs=runs)
    started = time.perf_counter()
    result = run_campaign(spec, out, workers=workers, progress=True)
    wall = time.perf_counter() - started
    print(f"\n{runs}-run randomised campaign in {wall / 60:.1f} min ({runs / wall * 60:.1f} runs/min): "
          f"{result['violations']} runs with violations")
    text, _ = report(out)
    print(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="keep the large campaign here (default: a temporary folder)")
    args = parser.parse_args()
    throughput(args.workers)
    if args.out:
        large(args.workers, args.runs, Path(args.out))
    else:
        with tempfile.TemporaryDirectory() as out:
            large(args.workers, args.runs, Path(out))


if __name__ == "__main__":
    main()
