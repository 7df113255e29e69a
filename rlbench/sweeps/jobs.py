"""Running a sweep's jobs: one job is one ordinary run, trained by `rlbench.run.experiment.Run`.

`run_job` is what a worker does with a job; it never raises for a failing run (it returns the
failure, with the error, and writes it to `failure.json` in the run directory), so one bad run
cannot stop the others. Backends:

- `run_local`: a process pool of `workers` processes (spawned, so no parent state such as
  threads or open files is inherited), or this process when `workers` is 1;
- `run_ray`: Ray tasks, one CPU each, on the cluster at `address` (`ray.init(address=...)`;
  None starts a local Ray instance with `workers` CPUs, every server bound to 127.0.0.1 when
  the sweep is the first to import Ray in its process). The sweep directory must be on a file
  system every node sees: workers write their run directories there directly. A task whose
  worker process or node dies is run again (up to `LOST_WORKER_RETRIES` times, on any node),
  and continues its run from the last checkpoint, so the sweep's results are those of a run
  nothing interrupted.

A run whose `summary.json` says `completed` or `diverged` is finished (divergence is the
learner's result, not a fault) and is never redone; a run interrupted after a checkpoint is
continued from it (`Run.open`), one interrupted before its first checkpoint is started over.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from rlbench.run import stopping

FAILURE_FILE = "failure.json"
FINISHED = ("completed", "diverged")
LOST_WORKER_RETRIES = 3   # Ray: times a job is run again after its worker process or node died


@dataclass(frozen=True)
class Job:
    """One (setting, seed) of a sweep: the raw experiment config (overrides applied, seed set)
    and the absolute run directory it trains into."""

    label: str
    seed: int
    run_dir: str
    config: dict[str, Any]


Report = Callable[[dict[str, Any]], None]   # called with each job's result as it finishes


def finished_status(run_dir: Path) -> str | None:
    """`completed` or `diverged` when the run in `run_dir` is finished, else None."""
    path = Path(run_dir) / "summary.json"
    if not path.is_file():
        return None
    status = json.loads(path.read_text()).get("status")
    return status if status in FINISHED else None


def run_job(job: Job) -> dict[str, Any]:
    """Train `job` into its run directory (continuing it when interrupted); returns its result:
    label, seed, run_dir, status (completed / diverged / failed), success, wall_s, error."""
    from rlbench.run import config as config_lib
    from rlbench.run.episode import SimulationDiverged
    from rlbench.run.experiment import CHECKPOINT, LATEST, Run

    run_dir = Path(job.run_dir)
    result: dict[str, Any] = {"label": job.label, "seed": job.seed, "run_dir": job.run_dir, "success": False,
                              "error": None}
    started = time.perf_counter()
    if stopping.requested():     # the sweep is stopping: leave the run as it is
        return {**result, "status": "interrupted", "wall_s": 0.0}
    (run_dir / FAILURE_FILE).unlink(missing_ok=True)
    try:
        if (run_dir / CHECKPOINT / LATEST).is_file():
            run = Run.open(run_dir, quiet=True)
        else:  # never checkpointed: whatever an interrupted first attempt left is not resumable
            shutil.rmtree(run_dir, ignore_errors=True)
            run = Run.create(config_lib.validate(job.config), run_dir, run_dir.parent, quiet=True)
        summary = run.train()
        result.update(status=summary["status"], success=summary["success"])
    except SimulationDiverged as err:
        result.update(status="diverged", error=str(err))
    except Exception as err:  # any fault of one run is reported, the sweep goes on
        result.update(status="failed", error=f"{type(err).__name__}: {err}")
        record_failure(run_dir, result["error"], traceback.format_exc())
    result["wall_s"] = round(time.perf_counter() - started, 3)
    return result


def record_failure(run_dir: Path, error: str, trace: str) -> None:
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / FAILURE_FILE).write_text(json.dumps({"error": error, "traceback": trace}, indent=2) + "\n")


def _lost(job: Job, err: BaseException, stopping_sweep: bool) -> dict[str, Any]:
    """The result of a job whose worker died: a failure (a crash no `except` in the worker could
    catch), or, once the sweep is stopping, an interrupted run (a worker still starting up when
    the sweep's SIGTERM came), which leaves its run directory as it was."""
    result = {"label": job.label, "seed": job.seed, "run_dir": job.run_dir, "status": "interrupted",
              "success": False, "error": None, "wall_s": None}
    if not stopping_sweep:
        result.update(status="failed", error=f"worker lost: {type(err).__name__}: {err}")
        record_failure(Path(job.run_dir), result["error"], "")
    return result


def _worker_start() -> None:
    """Pool worker start-up: parallelism comes from the processes, so no library spawns threads;
    the worker stops on the sweep's SIGTERM, and on the sweep process's death (`stopping.worker_handles`)."""
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    stopping.worker_handles()


def _run_in_worker(job: Job) -> dict[str, Any]:
    """`run_job` in a pool worker, which exits after it when the sweep process has died."""
    with stopping.worker_job():
        return run_job(job)


def run_local(jobs: Iterable[Job], workers: int, report: Report) -> None:
    """Run `jobs` on a pool of `workers` processes (in this process when `workers` is 1).

    A requested stop (`rlbench.run.stopping`) starts no further job; the running ones get SIGTERM
    and stop after their episode (status "interrupted", resumable). A second signal kills the
    workers at once (KeyboardInterrupt here)."""
    jobs = list(jobs)
    if workers == 1:
        for job in jobs:
            if stopping.requested():
                return
            report(run_job(job))
        return
    import multiprocessing

    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_start)
    futures = {pool.submit(_run_in_worker, job): job for job in jobs}
    pending, forwarded = set(futures), False
    try:
        while pending:
            done, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
            if stopping.requested() and not forwarded:   # first, so a worker the stop took down is not a failure
                forwarded = True
                for future in pending:
                    future.cancel()
                _signal_workers(pool, signal.SIGTERM)
            for future in done:
                if future.cancelled():
                    continue
                try:
                    report(future.result())
                except Exception as err:  # BrokenProcessPool: a worker died
                    report(_lost(futures[future], err, stopping_sweep=forwarded))
    except BaseException:
        _signal_workers(pool, signal.SIGKILL)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _signal_workers(pool: ProcessPoolExecutor, number: int) -> None:
    for process in list((pool._processes or {}).values()):   # the pool's worker processes
        try:
            os.kill(process.pid, number)
        except ProcessLookupError:
            pass


def run_ray(jobs: Iterable[Job], workers: int | None, address: str | None, report: Report) -> None:
    """Run `jobs` as Ray tasks (1 CPU each), at most `workers` at a time (None: as many as the cluster takes).

    A job whose worker died (killed, out of memory, its node lost) is retried by Ray up to
    LOST_WORKER_RETRIES times; `run_job` continues the run from its checkpoint. A requested stop (`rlbench.run.stopping`) starts no further task and cancels the running ones
    (`ray.cancel`: a KeyboardInterrupt in the task; its run keeps its last checkpoint and
    resumes); a second signal force-cancels them (their worker processes are killed)."""
    if address is None:   # a local instance: every Ray server on 127.0.0.1, read when Ray is first imported
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        from controllers import ConfigError

        raise ConfigError("--backend ray needs Ray, the optional extra: pip install 'rlbench[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        local = {} if address is not None else {"num_cpus": workers, "_node_ip_address": "127.0.0.1"}
        ray.init(address=address, include_dashboard=False, log_to_driver=False, logging_level="WARNING", **local)
    task = ray.remote(num_cpus=1, max_retries=LOST_WORKER_RETRIES)(run_job)   # cancelled tasks are never retried
    waiting, running, cancelled = list(jobs), {}, False
    try:
        while waiting or running:
            if stopping.requested() and not cancelled:
                cancelled = True
                waiting.clear()
                for ref in running:
                    ray.cancel(ref)
            while waiting and (workers is None or len(running) < workers):
                job = waiting.pop(0)
                running[task.remote(job)] = job
            done, _ = ray.wait(list(running), num_returns=1, timeout=0.1)
            for ref in done:
                job = running.pop(ref)
                try:
                    report(ray.get(ref))
                except Exception as err:  # cancelled by the stop, or the worker process or node died
                    report(_lost(job, err, stopping_sweep=cancelled))
    except BaseException:
        for ref in running:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()
