"""`missionbot campaign SPEC.yaml [--workers N] [--scheduler local|tcp://H:P] --out DIR` and
`missionbot campaign report DIR`."""
from __future__ import annotations

import sys
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("campaign", help="many randomised simulated missions, invariants checked on every run")
    p.add_argument("spec", help="the campaign file, or 'report' to summarise DIR")
    p.add_argument("dir", nargs="?", help="with report: the campaign's folder")
    p.add_argument("--out", default=None, help="the folder for the tables, the runs and the violations")
    p.add_argument("--workers", type=int, default=None, help="processes (default: every core)")
    p.add_argument("--scheduler", default=None,
                   help="a Dask scheduler tcp://HOST:PORT, or local for a LocalCluster on 127.0.0.1")
    p.add_argument("--limit", type=int, default=None, help="stop after this many runs (continue later)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--retry-failed", action="store_true",
                   help="run again the runs that did not finish by themselves (an exception, a lost worker)")
    p.add_argument("--force-new", action="store_true",
                   help="DIR holds another spec's or other code's campaign: set it aside and start anew")


def run(args) -> int:
    if args.spec == "report":
        from missionbot.campaign.report import report

        if not args.dir or not (Path(args.dir) / "runs.parquet").exists():
            print(f"{args.dir}: no finished campaign here (runs.parquet is missing)", file=sys.stderr)
            return 2
        text, pngs = report(Path(args.dir))
        print(text)
        for png in pngs:
            print(f"wrote {png}")
        return 0
    from missionbot.campaign.engine import run_campaign
    from missionbot.campaign.spec import load_campaign
    from missionbot.campaign.version import CampaignError

    if not args.out:
        print("campaign: --out DIR is needed", file=sys.stderr)
        return 2
    spec = load_campaign(args.spec)
    from missionbot.console.progress import campaign_progress

    progress = campaign_progress(args.quiet)
    try:
        result = run_campaign(spec, Path(args.out), args.workers, args.scheduler, progress=progress,
                              limit=args.limit, retry_failed=args.retry_failed, force_new=args.force_new)
    except CampaignError as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ncampaign: interrupted; what was queued is cancelled, the stored runs are kept "
              "(run the same command to continue)", file=sys.stderr)
        return 130
    finally:
        if hasattr(progress, "close"):
            progress.close()
    state = "complete" if result["complete"] else f"stopped after {result['done']} of {result['runs']}"
    print(f"campaign {state}: {result['ran_now']} runs now in {result['wall_s']:.1f} s, "
          f"{result['violations']} with invariant violations; tables in {args.out}")
    return 1 if result["violations"] else 0
