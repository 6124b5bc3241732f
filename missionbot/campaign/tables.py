"""The campaign's results as tables (Parquet): one row per run, one row per run and waypoint,
sorted by run so that the same spec gives the same tables on any engine."""
from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from missionbot.campaign.invariants import kind_of, reported_radius95

logger = logging.getLogger(__name__)


def run_rows(results: list[dict]) -> list[dict]:
    rows = []
    for r in results:
        est = r.get("estimator") or {}
        row = {"run": r["run"], "seed": r["seed"], "mission": r["mission"]}
        row.update({f"scenario.{k}": v for k, v in sorted(r["scenario"].items())})
        row.update({f"param.{k}": v for k, v in sorted(r["params"].items())})
        row.update(outcome=r["outcome"], sim_time_s=r["sim_time_s"], violations=list(r["violations"]),
                   heading_rmse_deg=est.get("heading_rmse_deg"), position_rmse_m=est.get("position_rmse_m"),
                   gps_rejected=est.get("gps_rejected"), error=r.get("error"),
                   violation_kinds=sorted({kind_of(v) for v in r["violations"]}),
                   stuck_cause=(r.get("stuck") or {}).get("cause"),
                   end_x=(r.get("end_xy") or [None, None])[0], end_y=(r.get("end_xy") or [None, None])[1])  # no wall time: equal tables on any engine
        rows.append(row)
    return rows


def waypoint_rows(results: list[dict]) -> list[dict]:
    rows = []
    for r in results:
        for wp in r.get("waypoints") or []:
            flux = wp.get("flux") or {}
            row = {"run": r["run"], "seed": r["seed"], "waypoint": wp["id"],
                   "scenario.gps_model": r["scenario"].get("gps_model")}
            row.update({f"param.{k}": v for k, v in sorted(r["params"].items())})
            row.update({k: v for k, v in wp.items() if k not in ("flux", "flags", "id")})
            row["flags"] = ",".join(wp.get("flags") or [])
            row["radius95_reported_m"] = reported_radius95(wp)
            for key in ("value", "se", "method", "n", "true"):
                row[f"flux_{key}"] = flux.get(key)
            value, true = flux.get("value"), flux.get("true")
            row["flux_error"] = None if value is None or true is None else value - true
            rows.append(row)
    return rows


def write_tables(out: Path, results: list[dict]) -> None:
    import pandas as pd

    _atomic(out / "runs.parquet", lambda p: pd.DataFrame(run_rows(results)).to_parquet(p, index=False))
    _atomic(out / "waypoints.parquet", lambda p: pd.DataFrame(waypoint_rows(results)).to_parquet(p, index=False))
    text = json.dumps([{"run": r["run"], "seed": r["seed"], "violations": r["violations"]}
                       for r in results if r["violations"]], indent=2) + "\n"
    _atomic(out / "violations.json", lambda p: p.write_text(text))


def _atomic(path: Path, write) -> None:
    """Written whole or not at all: a temporary file beside it, then renamed over it."""
    part = path.with_name(path.name + ".part")
    write(part)
    os.replace(part, path)
