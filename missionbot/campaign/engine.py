"""Running a campaign: a local process pool (the default), or a Dask distributed cluster
(``tcp://HOST:PORT``, or ``local`` for a LocalCluster on 127.0.0.1). Each run's result is written
to DIR/runs/<run>.json as it comes in, so a campaign stopped half-way continues where it stopped;
a violation's run is played again in DIR/violations/run-<n>/ with its files and a recording."""
from __future__ import annotations

import concurrent.futures
import json
import logging
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .execute import execute
from .spec import CampaignSpec, RunTask, tasks
from .tables import write_tables

logger = logging.getLogger(__name__)


def _quiet_execute(spec: CampaignSpec, task: RunTask) -> dict:
    """``execute`` in a worker: the simulated robot's warnings are the result's business, not the log's."""
    logging.getLogger("missionbot").setLevel(logging.ERROR)
    logging.getLogger().setLevel(logging.ERROR)
    return execute(spec, task)


@dataclass
class Progress:
    total: int
    done: int = 0
    failed: int = 0
    started: float = 0.0
    stream: object = sys.stderr

    def tick(self, result: dict) -> None:
        self.done += 1
        self.failed += bool(result["violations"])
        elapsed = time.monotonic() - self.started
        eta = elapsed / self.done * (self.total - self.done)
        print(f"\r{self.done}/{self.total} runs, {self.failed} with violations, "
              f"{elapsed:.0f} s, ETA {eta:.0f} s   ", end="", file=self.stream, flush=True)

    def close(self) -> None:
        print(file=self.stream, flush=True)


def _store(out: Path, result: dict) -> None:
    path = out / "runs" / f"{result['run']:06d}.json"
    part = path.with_suffix(".part")
    part.write_text(json.dumps(result) + "\n")
    os.replace(part, path)


def finished(out: Path) -> dict[int, dict]:
    results = {}
    for path in sorted((out / "runs").glob("*.json")):
        try:
            result = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):  # a run killed mid-write: it runs again
            continue
        results[result["run"]] = result
    return results


def run_campaign(spec: CampaignSpec, out: Path, workers: int | None = None, scheduler: str | None = None,
                 progress: bool = True, limit: int | None = None) -> dict:
    """Every task not yet in ``out``; then the tables. ``limit``: stop after this many new runs."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)
    (out / "spec.yaml").write_text(Path(spec.source).read_text()) if spec.source else None
    done = finished(out)
    todo = [t for t in tasks(spec) if t.run not in done]
    if limit is not None:
        todo = todo[:limit]
    bar = Progress(len(todo), started=time.monotonic()) if progress and todo else None
    wall = time.monotonic()
    for result in _engine(spec, todo, workers, scheduler):
        if result["outcome"] == "interrupted":  # Ctrl-C reached the worker too: it runs again next time
            continue
        _store(out, result)
        done[result["run"]] = result
        if bar is not None:
            bar.tick(result)
    if bar is not None:
        bar.close()
    wall = time.monotonic() - wall
    kept = [r for r in done.values() if r["violations"] and not (out / "violations" / f"run-{r['run']}").exists()]
    if kept:  # played again here, in parallel, with their files and a recording
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            list(pool.map(_keep_violation, [spec] * len(kept), [out] * len(kept), kept))
    all_runs = {t.run for t in tasks(spec)}
    complete = all_runs <= set(done)
    if complete:
        write_tables(out, [done[r] for r in sorted(all_runs)])
    return {"runs": len(all_runs), "ran_now": len(todo), "done": len(set(done) & all_runs), "complete": complete,
            "violations": sum(bool(done[r]["violations"]) for r in all_runs if r in done), "wall_s": wall}


def _engine(spec: CampaignSpec, todo: list[RunTask], workers: int | None, scheduler: str | None):
    if not todo:
        return
    if scheduler is None:
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            futures = [pool.submit(_quiet_execute, spec, task) for task in todo]
            for future in concurrent.futures.as_completed(futures):
                yield future.result()
        return
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler == "local":  # a try-out cluster on this machine, listening on loopback only
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = [client.submit(_quiet_execute, spec, task, key=f"missionbot-run-{task.run}-{task.seed}",
                                 pure=False, retries=3) for task in todo]
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _keep_violation(spec: CampaignSpec, out: Path, result: dict) -> None:
    """The run again, its files and a recording kept: `missionbot run` on them replays it exactly."""
    task = RunTask(result["run"], result["seed"], _mission_index(spec, result), tuple(result["params"].items()))
    folder = out / "violations" / f"run-{task.run}"
    logging.getLogger("missionbot").setLevel(logging.ERROR)
    replay = execute(spec, task, keep=folder)
    robot = _robot_file(spec, task, folder)
    command = (f"missionbot run {folder / 'mission.yaml'} --scenario {folder / 'scenario.yaml'} "
               f"--seed {task.seed}" + (f" --robot {robot}" if robot else "") + f" --db {folder / 'replay.db'}")
    (folder / "replay.txt").write_text(command + "\n" + "\n".join(replay["violations"]) + "\n")


def _mission_index(spec: CampaignSpec, result: dict) -> int:
    return result["seed"] % len(spec.missions)


def _robot_file(spec: CampaignSpec, task: RunTask, folder: Path) -> Path | None:
    """The robot with the run's parameters, as a robot file (None: the plain robot)."""
    if not task.params and not spec.robot:
        return None
    import yaml

    from ..config import robot_path

    data = yaml.safe_load(robot_path(spec.robot).read_text())
    data["can"]["eds"] = str((robot_path(spec.robot).parent / data["can"].get("eds", "gen4.eds")).resolve())
    for key, value in task.params:
        section, _, name = key.partition(".")
        data.setdefault(section, {})[name] = value
    path = folder / "robot.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
