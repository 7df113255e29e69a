"""Time to learn for every experiment in experiments/: each YAML over seeds, to its own success
criterion, in parallel processes and resumable, for `rlbench bench --experiments`.

- An online learner (training.episodes > 0): `time_to_learn.experiment_time_to_learn`, one
  environment, evaluated at the experiment's own period (training.eval_every): the table's
  resolution in episodes. Env steps and training wall s (prepare, acting, stepping, learning;
  not the evaluations) at the first evaluation meeting the criterion; None within the
  experiment's training episodes.
- An offline or fixed controller (training.episodes 0): `time_to_learn.runner_experiment`,
  evaluated once after `prepare`: the model transitions its prepare drew (0 for a controller
  that does not learn from data: LQR, the gait, the planners on an MDP's tables) and the whole
  run's wall s.
- Stable-Baselines3 next to an online experiment (`sb3`: settings of
  `rlbench.bench.sb3_settings.SETTINGS` by their short names, e.g. "ppo", "dqn-tuned"):
  `sb3_mujoco.sb3_time_to_learn` on the experiment's task, with its criterion, its training
  episodes as the budget and its eval_every as the check period; a setting that does not apply
  to the experiment's actions (`sb3_mujoco.applies`: DQN needs discrete actions, SAC and PPO
  continuous ones) is left out. `sb3_steps` caps SB3's budget at the whole episodes that reach
  that many env steps, on the experiments that train more (SAC on the Furuta's 600 episodes
  takes about 1.5 CPU hours a seed): a run not met within the cap has its first success, if
  any, beyond it, which bounds its median and worst seed from below.

A run that diverges (`SimulationDiverged`, `LearnerDiverged`) counts as not met, its message
kept in the result's "error". An online result keeps every check's criterion metric ("checks"),
env steps ("check_steps") and training wall s ("check_walls"); for SB3 the model that met the
criterion is saved beside it (same name, .zip; `python -m rlbench.bench.sb3_mujoco` judges and
films it). Each (experiment, learner, seed) result is one JSON file in `results_dir`, written
as soon as it finishes; a later call with the same directory reuses those files, so an
interrupted sweep loses only the runs that were in flight. Each run sets torch to one thread.

    python -m rlbench.bench.experiment_seeds experiments/spring_arm_move_er_q_learning.yaml --sb3 ppo dqn
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Sequence

from rlbench.bench import sb3_settings, time_to_learn
from rlbench.cli_types import positive_int

EXPERIMENTS_DIR = Path("experiments")


def all_experiments(directory: Path = EXPERIMENTS_DIR) -> list[str]:
    """Every experiment YAML directly in `directory` (the sweeps' grids below it are not experiments)."""
    return [str(path) for path in sorted(directory.glob("*.yaml"))]


EXPERIMENT = "experiment"   # the learner of a result: the experiment's own controller, or an SB3 setting


def result_path(results_dir: Path, path: str, seed: int, learner: str = EXPERIMENT,
                budget_episodes: int | None = None) -> Path:
    """The JSON file of one result; an SB3 result under a capped budget (`budget_episodes`
    below the experiment's) is named by it too, so a later call with another cap does not reuse it."""
    tag = "" if learner == EXPERIMENT else f"_sb3-{sb3_settings.slug(learner)}"
    cap = "" if budget_episodes is None else f"_of{budget_episodes}"
    return results_dir / f"{Path(path).stem}{tag}{cap}_seed{seed}.json"


def sb3_budget(config, sb3_steps: int | None) -> int | None:
    """SB3's budget in episodes on an experiment when capped at `sb3_steps` env steps: the
    fewest whole episodes of the task's step limit that reach the cap, or None (the
    experiment's own training episodes) unless that is fewer than the experiment's."""
    if sb3_steps is None:
        return None
    from rlbench.run.assembly import make_env
    episodes = math.ceil(sb3_steps / make_env(config, config.seed)._step_limit)
    return episodes if episodes < config.training.episodes else None


def run_one(path: str, seed: int, results_dir: Path, learner: str = EXPERIMENT,
            sb3_steps: int | None = None) -> dict[str, Any]:
    """Time to learn of experiment `path` with `seed` (module docstring) by `learner` (the
    experiment's controller, or an SB3 setting, its budget capped at `sb3_steps` env steps), saved to
    its JSON file."""
    import torch
    from controllers.base import LearnerDiverged
    from rlbench.run import config as config_lib
    from rlbench.run.episode import SimulationDiverged

    torch.set_num_threads(1)
    config = config_lib.load(path)
    wall, cpu = time.perf_counter(), time.process_time()
    error, checks, check_steps, check_walls = None, [], [], []
    online = config.training.episodes > 0
    cap = sb3_budget(config, sb3_steps) if learner != EXPERIMENT else None
    budget = config.training.episodes if cap is None else cap
    mode = f"online, evaluated every {config.training.eval_every} episodes" if online else \
        "offline or fixed (model transitions)"
    try:
        if learner != EXPERIMENT:
            from rlbench.bench import sb3_mujoco
            result = sb3_mujoco.sb3_time_to_learn(learner, seed, None, path, metrics=checks, steps=check_steps,
                                                  walls=check_walls,
                                                  check_every=config.training.eval_every,
                                                  budget_episodes=budget,
                                                  save_to=result_path(results_dir, path, seed, learner, cap).with_suffix(".zip"))
        elif online:
            result = time_to_learn.experiment_time_to_learn(path, seed, eval_every=config.training.eval_every,
                                                            metrics=checks, steps_at=check_steps,
                                                            walls_at=check_walls)
        else:
            runs = results_dir / "runs" / f"{Path(path).stem}_seed{seed}"
            shutil.rmtree(runs, ignore_errors=True)  # what an interrupted call left: its result was never saved
            result = time_to_learn.runner_experiment(path, seed, runs)
    except (SimulationDiverged, LearnerDiverged) as err:  # a run that diverges has not met the criterion
        result, error = None, f"{type(err).__name__}: {err}"
    row = {"path": path, "learner": learner, "seed": seed, "mode": mode, "result": None if result is None else list(result),
           "criterion": f"{config.success.metric} >= {config.success.threshold}",
           "budget_episodes": budget, "total_wall_s": time.perf_counter() - wall,
           "cpu_s": time.process_time() - cpu, **({"error": error} if error else {}),
           **({"checks": checks, "check_steps": check_steps, "check_walls": check_walls} if online else {})}
    target = result_path(results_dir, path, seed, learner, cap)
    temporary = target.with_suffix(".tmp")
    temporary.write_text(json.dumps(row, indent=1))
    temporary.replace(target)
    return row


def learners(path: str, sb3: Sequence[str] = ()) -> list[str]:
    """The learners timed on experiment `path`: its own controller, then each SB3 setting of
    `sb3` (short names) that applies to it, for an online experiment."""
    from rlbench.run import config as config_lib
    config = config_lib.load(path)
    out = [EXPERIMENT]
    if sb3 and config.training.episodes > 0:
        from rlbench.bench import sb3_mujoco
        out += [sb3_settings.SLUGS[name] for name in sb3 if sb3_mujoco.applies(sb3_settings.SLUGS[name], config)]
    return out


def sweep(paths: Sequence[str], seeds: int, results_dir: Path, jobs: int = 1, quiet: bool = False,
          sb3: Sequence[str] = (), sb3_steps: int | None = None) -> list[dict[str, Any]]:
    """Every (path, learner, seed < seeds) result (`learners`), computing the missing ones in
    `jobs` processes, in the order of `paths` (put the quick experiments first: the slow ones
    then finish last); SB3's budgets capped at `sb3_steps` env steps (`sb3_budget`; None: the
    experiments' own)."""
    from tqdm import tqdm

    from rlbench.run import config as config_lib

    unknown = sorted(set(sb3) - set(sb3_settings.SLUGS))
    if unknown:
        raise config_lib.ConfigError(f"sb3: unknown setting(s) {unknown}; allowed: {sorted(sb3_settings.SLUGS)}")
    if sb3_steps is not None and sb3_steps < 1:
        raise config_lib.ConfigError(f"sb3_steps: {sb3_steps}; allowed: an integer >= 1")
    configs = {path: config_lib.load(path) for path in paths}  # an invalid YAML stops the sweep here, before any run
    results_dir.mkdir(parents=True, exist_ok=True)
    runs = [(path, learner, seed) for path in paths for learner in learners(path, sb3) for seed in range(seeds)]
    capped = {path for path, learner, _ in runs if learner != EXPERIMENT}   # one env built per experiment
    caps = {path: sb3_budget(configs[path], sb3_steps) for path in capped}
    rows, todo = {}, []
    for run in runs:
        cap = None if run[1] == EXPERIMENT else caps[run[0]]
        saved = result_path(results_dir, run[0], run[2], run[1], cap)
        if saved.is_file():
            rows[run] = json.loads(saved.read_text())
        else:
            todo.append(run)
    if todo:
        with ProcessPoolExecutor(max_workers=jobs) as pool, \
                tqdm(total=len(todo), desc="time to learn", unit="run", disable=quiet) as bar:
            futures = {pool.submit(run_one, path, seed, results_dir, learner, sb3_steps): (path, learner, seed)
                       for path, learner, seed in todo}
            for future in as_completed(futures):
                run = futures[future]
                rows[run] = future.result()
                bar.update(1)
                bar.set_postfix_str(f"{Path(run[0]).stem} {'' if run[1] == EXPERIMENT else run[1] + ' '}seed {run[2]}")
    return [rows[run] for run in runs]


MEASURES = {"steps": (0, "check_steps"), "wall": (1, "check_walls")}   # result index, the checks' record


def lower_bound(row: dict[str, Any], measure: str = "steps") -> tuple[float, bool] | None:
    """(value, censored) of one result's env steps or training wall s (`measure`): the value at
    which it met the criterion (censored False), or for an online run not met what it spent,
    beyond which its first success would lie (True); None for an offline run not met (or a
    result saved before its checks' walls were kept)."""
    index, record = MEASURES[measure]
    if row["result"] is not None:
        return float(row["result"][index]), False
    spent = row.get(record)
    return (float(spent[-1]), True) if spent else None


def _steps(value: float) -> str:
    return f"{value:,.0f}"


def median_and_worst(bounds: Sequence[tuple[float, bool] | None], cell_of=_steps) -> tuple[str, str]:
    """Cells of the median and the worst run's value over all runs, met or not (`lower_bound`s,
    each written by `cell_of`): "N" where it is known, "> N" or ">= N" where runs not met bound it from
    below, "-" where a run gives no bound. The median of an even count is the upper middle run."""
    if not bounds or any(b is None for b in bounds):
        return "-", "-"
    ordered = sorted(bounds)
    censored_below = lambda value: any(c and v < value for v, c in ordered)

    def cell(value: float, censored: bool) -> str:
        if censored:
            return f"> {cell_of(value)}"
        return f"{'>= ' if censored_below(value) else ''}{cell_of(value)}"

    return cell(*ordered[len(ordered) // 2]), cell(*ordered[-1])


def table(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """{experiment path, or "path · SB3 setting": summary (`time_to_learn.summary`) plus its
    mode, criterion, budget and the median and worst run's env steps and training wall s over
    all runs (`median_and_worst`)}."""
    grouped: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        learner = row.get("learner", EXPERIMENT)  # results saved before SB3 joined the sweep have none
        grouped.setdefault(row["path"] if learner == EXPERIMENT else f"{row['path']} · {learner}", []).append(row)
    out = {}
    for key, runs in grouped.items():
        summary = time_to_learn.summary([None if r["result"] is None else tuple(r["result"]) for r in runs])
        out[key] = {**summary, "mode": runs[0]["mode"], "criterion": runs[0]["criterion"],
                    "budget_episodes": runs[0]["budget_episodes"],
                    "steps_median_all_runs_and_worst": median_and_worst([lower_bound(r) for r in runs]),
                    "wall_median_all_runs_and_worst": median_and_worst([lower_bound(r, "wall") for r in runs],
                                                                       _seconds),
                    "cpu_s_total": sum(r["cpu_s"] for r in runs)}
    return out


def _seconds(value: float) -> str:
    """Wall seconds to three significant digits (the tabular runs take milliseconds)."""
    return f"{value:,.0f}" if value >= 100 else f"{value:.3g}"


def format_table(summaries: dict[str, dict[str, Any]]) -> str:
    lines = ["| experiment | mode | criterion | met / runs | env steps, median [IQR] | wall s, median [IQR] "
             "| env steps of all runs: median, worst | wall s of all runs: median, worst |",
             "|---|---|---|---:|---:|---:|---:|---:|"]
    for key, row in summaries.items():
        path, _, learner = key.partition(" · ")
        steps, wall = time_to_learn.summary_cells(row, _seconds)
        budget = f" (of {row['budget_episodes']} episodes)" if row["budget_episodes"] else ""
        lines.append(f"| {Path(path).stem}{' · ' + learner if learner else ''} | {row['mode']}{budget} | {row['criterion']} | "
                     f"{row['met']} / {row['runs']} | {steps} | {wall} | {', '.join(row['steps_median_all_runs_and_worst'])} | "
                     f"{', '.join(row['wall_median_all_runs_and_worst'])} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rlbench.bench.experiment_seeds", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("experiments", nargs="+", metavar="YAML", help="experiment YAMLs ('all': every one in experiments/)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds per learner (default 5)")
    parser.add_argument("--jobs", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--results", type=Path, default=Path("runs/time_to_learn"),
                        help="each run's result file; a rerun reuses them (default: runs/time_to_learn)")
    sb3_settings.add_option(parser, "also Stable-Baselines3 next to each online experiment")
    parser.add_argument("--sb3-steps", type=positive_int, metavar="N",
                        help="cap SB3's budget at the whole episodes that reach N env steps, where the experiment "
                             "trains more (default: the experiment's own); a run not met within it counts as beyond "
                             "the env steps and training wall it used")
    args = parser.parse_args(argv)
    paths = all_experiments() if args.experiments == ["all"] else args.experiments
    rows = sweep(paths, args.seeds, args.results, args.jobs, sb3=sb3_settings.chosen(args.sb3),
                 sb3_steps=args.sb3_steps)
    print(format_table(table(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
