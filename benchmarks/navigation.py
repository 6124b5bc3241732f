"""Navigation set on the simulated robot (prints figures and writes a PNG; not a test).

Graceful (Park & Kuipers + precision parking), graceful with Nav2's initial rotation for goals
behind, and the baseline (rotate, drive straight, rotate), side by side, with perfect, RTK-grade
and standalone localisation. Per case and in total: parking error against the estimate and the
truth, time, path length, largest curvature and the angle turned on the spot."""
from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

from missionbot.config.robot import load_robot
from missionbot.trials import nav_set
from missionbot.trials.nav_set import START

logging.basicConfig(level=logging.ERROR)
def run_set(localisation: str, png: Path | None = None, quiet: bool = False) -> dict:
    results = nav_set.run_set(load_robot(), localisation)
    if not quiet:
        print(f"\n== localisation: {localisation} ==")
        print(f"{'case':38s} {'controller':13s} {'status':8s} {'est cm':>7s} {'est °':>6s} {'true cm':>7s} "
              f"{'true °':>6s} {'time s':>7s} {'path m':>7s} {'κmax':>5s} {'pivot °':>8s}")
        for i, (case, _target) in enumerate(nav_set.cases()):
            for name in results:
                r = results[name][i][2]
                print(f"{case[:38]:38s} {name:13s} {r.status:8s} {r.est_error_m * 100:7.1f} {r.est_error_deg:6.2f} "
                      f"{r.true_error_m * 100:7.1f} {r.true_error_deg:6.2f} {r.time_s:7.1f} {r.path_m:7.1f} "
                      f"{r.max_curvature:5.2f} {math.degrees(r.pivot_rad):8.0f}")
    summary = nav_set.summarise(results)
    if not quiet:
        base = summary["baseline"]
        print(f"\n{'controller':13s} {'failed':>6s} {'time s':>8s} {'×base':>6s} {'pivot °':>8s} {'×base':>6s} "
              f"{'pivot excl. initial':>20s} {'p95 est cm/°':>14s} {'p95 true cm/°':>14s} {'path m':>7s}")
        for name, s in summary.items():
            print(f"{name:13s} {s['failed']:6d} {s['time_s']:8.1f} {s['time_s'] / base['time_s']:6.2f} "
                  f"{s['pivot_deg']:8.0f} {s['pivot_deg'] / base['pivot_deg']:6.2f} "
                  f"{s['pivot_after_initial_deg']:13.0f} ({s['pivot_after_initial_deg'] / base['pivot_deg']:.2f}×) "
                  f"{s['p95_est_m'] * 100:7.1f}/{s['p95_est_deg']:5.2f} {s['p95_true_m'] * 100:7.1f}/"
                  f"{s['p95_true_deg']:5.2f} {s['path_m']:7.1f}")
    if png is not None:
        plot(results, png, localisation)
    return summary


def plot(results, png: Path, localisation: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    n = len(results[names[0]])
    cols = 5
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(4 * cols, 4 * ((n + cols - 1) // cols)))
    colours = {"graceful": "tab:red", "graceful+rot": "tab:orange", "baseline": "tab:blue"}
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.axis("off")
            continue
        case, target = results[names[0]][i][0], results[names[0]][i][1]
        for name in names:
            xs, ys = zip(*results[name][i][2].truth)
            ax.plot(xs, ys, color=colours[name], label=name, lw=1.2)
        for pose, colour in ((START, "k"), (target, "g")):
            ax.arrow(pose.x, pose.y, 0.8 * math.cos(pose.yaw), 0.8 * math.sin(pose.yaw), color=colour, width=0.05)
        ax.set_title(case, fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"Trajectories (true), localisation: {localisation}")
    fig.tight_layout()
    fig.savefig(png, dpi=80)
    plt.close(fig)
    print(f"wrote {png}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--png", default="runs/navigation.png")
    parser.add_argument("--modes", default="perfect,rtk_fixed,standalone")
    args = parser.parse_args()
    Path(args.png).parent.mkdir(parents=True, exist_ok=True)
    for i, mode in enumerate(args.modes.split(",")):
        png = Path(args.png) if i == 0 else Path(args.png).with_name(f"{Path(args.png).stem}-{mode}.png")
        run_set(mode, png)


if __name__ == "__main__":
    main()
