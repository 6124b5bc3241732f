"""Where the runs run: a local process pool, or a Dask distributed cluster. Both keep at most
about twice the workers' threads in flight, yield each result as it arrives (the engine stores it,
then the future is released), record a run whose process died as that run's violation
`worker_lost` and go on, and on Ctrl-C cancel what is queued and return at once."""
from __future__ import annotations

import concurrent.futures
import logging
import os
from concurrent.futures.process import BrokenProcessPool
from typing import Iterable, Iterator

from missionbot.campaign.execute import RunJob, execute
from missionbot.campaign.version import CampaignError, VersionMismatch, worker_probe

logger = logging.getLogger(__name__)

TEST_KILL_ENV = "MISSIONBOT_CAMPAIGN_TEST_KILL_SEEDS"  # test only: runs of these seeds kill their process
IN_FLIGHT_PER_THREAD = 2


def run_job(job: RunJob) -> dict:
    """``execute`` in a worker: the simulated robot's warnings are the result's business, not the log's."""
    logging.getLogger("missionbot").setLevel(logging.ERROR)
    logging.getLogger().setLevel(logging.ERROR)
    if str(job.seed) in os.environ.get(TEST_KILL_ENV, "").split(","):
        os._exit(70)  # a run that takes its process with it (a segfault, the OOM killer)
    return execute(job)


def worker_lost(job: RunJob, why: str) -> dict:
    return {"run": job.run, "seed": job.seed, "mission": job.label, "scenario": job.drawn,
            "params": dict(job.params), "outcome": "worker_lost", "sim_time_s": None, "waypoints": [],
            "error": why, "violations": [f"worker_lost: {why}"], "code_version": job.code_version}


# -- the local process pool -----------------------------------------------------------------------
def pool_results(jobs: Iterable[RunJob], workers: int) -> Iterator[dict]:
    jobs = iter(jobs)
    suspects: list[RunJob] = []  # in flight when a process died: each runs again alone
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers)
    flight: dict = {}
    try:
        while True:
            while len(flight) < IN_FLIGHT_PER_THREAD * workers:
                job = next(jobs, None)
                if job is None:
                    break
                flight[pool.submit(run_job, job)] = job
            if not flight:
                break
            done, _ = concurrent.futures.wait(flight, return_when=concurrent.futures.FIRST_COMPLETED)
            broken = False
            for future in done:
                job = flight.pop(future)
                try:
                    yield future.result()
                except BrokenProcessPool:
                    suspects.append(job)
                    broken = True
            if broken:  # every run in flight failed with it; which one killed the process is found alone
                suspects += flight.values()
                flight.clear()
                pool.shutdown(wait=True, cancel_futures=True)
                for job in sorted(suspects, key=lambda j: j.run):
                    yield _alone(job)
                suspects.clear()
                pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers)
    except (KeyboardInterrupt, GeneratorExit):
        _abandon(pool)
        raise
    pool.shutdown(wait=True)


def _alone(job: RunJob) -> dict:
    with concurrent.futures.ProcessPoolExecutor(max_workers=1) as pool:
        try:
            return pool.submit(run_job, job).result()
        except BrokenProcessPool:
            logger.error("run %d (seed %d) killed its process", job.run, job.seed)
            return worker_lost(job, "the run's process died (run alone: it is the run, not its neighbours)")


def _abandon(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Ctrl-C: nothing more starts, and the runs under way stop now (they run again next time)."""
    pool.shutdown(wait=False, cancel_futures=True)
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.join(timeout=5)


# -- Dask ----------------------------------------------------------------------------------------
def dask_results(jobs: Iterable[RunJob], scheduler: str, workers: int | None, campaign_key: str,
                 code_version: str) -> Iterator[dict]:
    import dask
    from dask.distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    cluster = None
    with dask.config.set({"distributed.scheduler.allowed-failures": 2}):  # as the README's scheduler
        if scheduler == "local":  # a try-out cluster on this machine, listening on loopback only
            cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout="20s")
    flight: dict = {}
    try:
        check_workers(client, code_version)
        threads = max(1, sum(client.nthreads().values()))
        jobs = iter(jobs)
        queue = as_completed()

        def submit() -> bool:
            job = next(jobs, None)
            if job is None:
                return False
            future = client.submit(run_job, job, key=f"missionbot-{campaign_key}-run-{job.run}", pure=False,
                                   retries=0)
            flight[future.key] = (job, future)
            queue.add(future)
            return True

        for _ in range(IN_FLIGHT_PER_THREAD * threads):
            if not submit():
                break
        for future in queue:
            job, _ = flight.pop(future.key)
            try:
                result = future.result()
            except KilledWorker as exc:
                result = worker_lost(job, f"its worker died ({exc})")
            except VersionMismatch:
                raise
            except (ImportError, AttributeError) as exc:
                raise CampaignError(f"a worker cannot run missionbot ({type(exc).__name__}: {exc}): "
                                    "install the package on every worker (see the README)") from None
            future.release()
            yield result
            submit()
    except (KeyboardInterrupt, GeneratorExit):
        client.cancel([future for _, future in flight.values()], force=True)
        raise
    finally:
        client.close(timeout=5)
        if cluster is not None:
            cluster.close(timeout=5)


def check_workers(client, code_version: str) -> None:
    """Every worker must have missionbot, and this very code: else a clear error, nothing run."""
    client.wait_for_workers(1, timeout=60)
    found = client.run(worker_probe())
    missing = {w: v for w, v in found.items() if v.startswith("missing")}
    other = {w: v for w, v in found.items() if not v.startswith("missing") and v != code_version}
    if missing:
        raise CampaignError("workers without missionbot: " + "; ".join(f"{w}: {v}" for w, v in missing.items())
                            + " — pip install it on each worker, or upload the wheel (see the README)")
    if other:
        raise CampaignError(f"workers with another missionbot than this client's {code_version}: "
                            + "; ".join(f"{w}: {v}" for w, v in other.items()))
