"""`missionbot campaign report DIR`: invariant violations first (with the command that replays
each), then percentiles of parking error, heading RMSE, mission time and flux error per GPS grade
and per parameter value, and PNG plots of the parameter sweeps."""
from __future__ import annotations

import logging
from pathlib import Path

logger = logging.getLogger(__name__)

QUANTILES = (0.5, 0.95, 0.99)


def _line(name: str, values) -> str:
    import numpy as np

    values = np.asarray([v for v in values if v is not None and v == v], dtype=float)
    if not len(values):
        return f"  {name:26s} —"
    q = np.quantile(values, QUANTILES)
    return f"  {name:26s} n={len(values):5d}  p50 {q[0]:9.3f}  p95 {q[1]:9.3f}  p99 {q[2]:9.3f}  max {values.max():9.3f}"


def _block(runs, waypoints, title: str) -> list[str]:
    measured = waypoints[waypoints["measured"]] if len(waypoints) else waypoints
    return [title,
            _line("parking error true (cm)", (waypoints["park_error_true_m"] * 100).tolist() if len(waypoints) else []),
            _line("heading RMSE (°)", runs["heading_rmse_deg"].tolist()),
            _line("mission time (s)", runs["sim_time_s"].tolist()),
            _line("|flux error| (µg N m⁻² h⁻¹)", measured["flux_error"].abs().tolist() if len(measured) else [])]


def report(out: Path) -> tuple[str, list[Path]]:
    import pandas as pd

    runs = pd.read_parquet(out / "runs.parquet")
    waypoints = pd.read_parquet(out / "waypoints.parquet")
    lines = [f"campaign {out}: {len(runs)} runs, {len(waypoints)} waypoint visits"]
    bad = runs[runs["violations"].map(len) > 0]
    lines.append(f"invariant violations: {len(bad)} runs" + ("" if len(bad) else " — every invariant held"))
    for _, row in bad.iterrows():
        replay = out / "violations" / f"run-{row['run']}" / "replay.txt"
        lines.append(f"  run {row['run']} (seed {row['seed']}, {row['mission']}): " + "; ".join(row["violations"]))
        if replay.exists():
            lines.append(f"    replay: {replay.read_text().splitlines()[0]}")
    lines += _block(runs, waypoints, "all runs:")
    grade = "scenario.gps_model"
    if grade in runs:
        for value, group in runs.groupby(grade):
            lines += _block(group, waypoints[waypoints["run"].isin(group["run"])], f"GPS {value}:")
    pngs = []
    for column in [c for c in runs.columns if c.startswith("param.")]:
        for value, group in runs.groupby(column):
            lines += _block(group, waypoints[waypoints["run"].isin(group["run"])], f"{column[6:]} = {value}:")
        pngs.append(_sweep_png(out, column, runs, waypoints))
    return "\n".join(lines), pngs


def _sweep_png(out: Path, column: str, runs, waypoints) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    values = sorted(runs[column].unique())
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    series = [("parking error true (cm)", lambda g: (waypoints[waypoints["run"].isin(g["run"])]["park_error_true_m"]
                                                     * 100).dropna()),
              ("mission time (s)", lambda g: g["sim_time_s"].dropna()),
              ("|flux error|", lambda g: waypoints[waypoints["run"].isin(g["run"])]["flux_error"].abs().dropna())]
    for ax, (title, pick) in zip(axes, series):
        ax.boxplot([pick(runs[runs[column] == v]).tolist() or [float("nan")] for v in values],
                   tick_labels=[str(v) for v in values])
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(column[6:], fontsize=8)
    fig.tight_layout()
    path = out / f"sweep-{column[6:]}.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path

