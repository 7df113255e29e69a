"""Time to learn for every experiment in experiments/: each YAML over seeds, to its own success
criterion, in parallel processes and resumable, for `rlbench bench --learning --experiments`.

- An online learner (training.episodes > 0): `time_to_learn.experiment_time_to_learn`, one
  environment, evaluated at the experiment's own period (training.eval_every): the table's
  resolution in episodes. Env steps and training wall s (prepare, acting, stepping, learning;
  not the evaluations) at the first evaluation meeting the criterion; None within the
  experiment's training episodes.
- An offline or fixed controller (training.episodes 0): `time_to_learn.runner_experiment`,
  evaluated once after `prepare`: the model transitions its prepare drew (0 for a controller
  that does not learn from data: LQR, the gait, the planners on an MDP's tables) and the whole
  run's wall s.

A run that diverges (`SimulationDiverged`, `LearnerDiverged`) counts as not met, its message
kept in the result's "error". Each (experiment, seed) result is one JSON file in `results_dir`,
written as soon as it finishes; a later call with the same directory reuses those files, so an interrupted sweep
loses only the runs that were in flight. Each run sets torch to one thread.
"""
from __future__ import annotations

import json
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Sequence

from rlbench.studies import time_to_learn

EXPERIMENTS_DIR = Path("experiments")


def all_experiments(directory: Path = EXPERIMENTS_DIR) -> list[str]:
    """Every experiment YAML directly in `directory` (the sweeps' grids below it are not experiments)."""
    return [str(path) for path in sorted(directory.glob("*.yaml"))]


def result_path(results_dir: Path, path: str, seed: int) -> Path:
    return results_dir / f"{Path(path).stem}_seed{seed}.json"


def run_one(path: str, seed: int, results_dir: Path) -> dict[str, Any]:
    """Time to learn of experiment `path` with `seed` (module docstring), saved to its JSON file."""
    import torch
    from controllers.base import LearnerDiverged
    from rlbench import config as config_lib
    from rlbench.episode import SimulationDiverged

    torch.set_num_threads(1)
    config = config_lib.load(path)
    wall, cpu = time.perf_counter(), time.process_time()
    error = None
    online = config.training.episodes > 0
    mode = f"online, evaluated every {config.training.eval_every} episodes" if online else \
        "offline or fixed (model transitions)"
    try:
        if online:
            result = time_to_learn.experiment_time_to_learn(path, seed, eval_every=config.training.eval_every)
        else:
            runs = results_dir / "runs" / f"{Path(path).stem}_seed{seed}"
            shutil.rmtree(runs, ignore_errors=True)  # what an interrupted call left: its result was never saved
            result = time_to_learn.runner_experiment(path, seed, runs)
    except (SimulationDiverged, LearnerDiverged) as err:  # a run that diverges has not met the criterion
        result, error = None, f"{type(err).__name__}: {err}"
    row = {"path": path, "seed": seed, "mode": mode, "result": None if result is None else list(result),
           "criterion": f"{config.success.metric} >= {config.success.threshold}",
           "budget_episodes": config.training.episodes, "total_wall_s": time.perf_counter() - wall,
           "cpu_s": time.process_time() - cpu, **({"error": error} if error else {})}
    target = result_path(results_dir, path, seed)
    temporary = target.with_suffix(".tmp")
    temporary.write_text(json.dumps(row, indent=1))
    temporary.replace(target)
    return row


def sweep(paths: Sequence[str], seeds: int, results_dir: Path, jobs: int = 1, quiet: bool = False) -> list[dict[str, Any]]:
    """Every (path, seed < seeds) result, computing the missing ones in `jobs` processes, in the
    order of `paths` (put the quick experiments first: the slow ones then finish last)."""
    from tqdm import tqdm

    from rlbench import config as config_lib

    for path in paths:  # an invalid YAML stops the sweep here, naming its key, before any run
        config_lib.load(path)
    results_dir.mkdir(parents=True, exist_ok=True)
    rows = {}
    todo = []
    for path in paths:
        for seed in range(seeds):
            saved = result_path(results_dir, path, seed)
            if saved.is_file():
                rows[path, seed] = json.loads(saved.read_text())
            else:
                todo.append((path, seed))
    if todo:
        with ProcessPoolExecutor(max_workers=jobs) as pool, \
                tqdm(total=len(todo), desc="time to learn", unit="run", disable=quiet) as bar:
            futures = {pool.submit(run_one, path, seed, results_dir): (path, seed) for path, seed in todo}
            for future in as_completed(futures):
                rows[futures[future]] = future.result()
                bar.update(1)
                bar.set_postfix_str(f"{Path(futures[future][0]).stem} seed {futures[future][1]}")
    return [rows[path, seed] for path in paths for seed in range(seeds)]


def table(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """{experiment path: summary (`time_to_learn.summary`) plus its mode and criterion}."""
    grouped: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        grouped.setdefault(row["path"], []).append(row)
    out = {}
    for path, runs in grouped.items():
        summary = time_to_learn.summary([None if r["result"] is None else tuple(r["result"]) for r in runs])
        out[path] = {**summary, "mode": runs[0]["mode"], "criterion": runs[0]["criterion"],
                     "budget_episodes": runs[0]["budget_episodes"],
                     "cpu_s_total": sum(r["cpu_s"] for r in runs)}
    return out


def _seconds(value: float) -> str:
    """Wall seconds to three significant digits (the tabular runs take milliseconds)."""
    return f"{value:,.0f}" if value >= 100 else f"{value:.3g}"


def format_table(summaries: dict[str, dict[str, Any]]) -> str:
    lines = ["| experiment | mode | criterion | met / runs | env steps, median [IQR] | wall s, median [IQR] |",
             "|---|---|---|---:|---:|---:|"]
    for path, row in summaries.items():
        steps, wall = time_to_learn.summary_cells(row, _seconds)
        budget = f" (of {row['budget_episodes']} episodes)" if row["budget_episodes"] else ""
        lines.append(f"| {Path(path).stem} | {row['mode']}{budget} | {row['criterion']} | "
                     f"{row['met']} / {row['runs']} | {steps} | {wall} |")
    return "\n".join(lines)
