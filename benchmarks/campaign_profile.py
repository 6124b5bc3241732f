"""cProfile of campaign runs (prints; not a test): the lockstep tick's top entries by own time,
for a few runs of campaigns/random.yaml drawn from their seeds.

    python benchmarks/campaign_profile.py [--seeds 0 1 2] [--top 25] [--sort tottime|cumulative]"""
from __future__ import annotations

import argparse
import cProfile
import io
import logging
import pstats
import time
from pathlib import Path

from missionbot.campaign.execute import execute, job_for
from missionbot.campaign.spec import load_campaign, tasks

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--sort", choices=["tottime", "cumulative"], default="tottime")
    args = parser.parse_args()
    logging.getLogger("missionbot").setLevel(logging.ERROR)
    spec = load_campaign(ROOT / "campaigns" / "random.yaml")
    by_seed = {t.seed: t for t in tasks(spec)}
    profile = cProfile.Profile()
    sim_s = cpu = 0.0
    for seed in args.seeds:
        job = job_for(spec, by_seed[seed])
        started = time.process_time()
        profile.enable()
        result = execute(job)
        profile.disable()
        cpu += time.process_time() - started
        sim_s += result["sim_time_s"] or 0.0
        print(f"seed {seed}: {result['outcome']} in {result['sim_time_s']} s simulated, "
              f"{time.process_time() - started:.2f} CPU-s")
    print(f"{len(args.seeds)} runs: {sim_s:.0f} s simulated in {cpu:.1f} CPU-s ({sim_s / cpu:.0f}× real time, "
          "under the profiler)")
    text = io.StringIO()
    pstats.Stats(profile, stream=text).sort_stats(args.sort).print_stats(args.top)
    print(text.getvalue())


if __name__ == "__main__":
    main()
