"""Time to learn: env steps and wall seconds until a learner's greedy policy is optimal, one
environment against N copies in lockstep (`rlbench.vector.VectorEnv` + the learners'
`update_batch`), for `rlbench bench --learning`.

The criterion is the tabular study's "policy optimal": following the greedy policy from every
start state earns V* (exact evaluation on the MDP's tables), checked after every episode with
one environment and after every lockstep step with N copies. Wall seconds count acting,
stepping and learning, not the checks. Runs that do not meet the criterion within the budget
are reported as censored (None).
"""
from __future__ import annotations

import csv
import importlib.util
import json
import tempfile
import time
from pathlib import Path
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

import controllers
from controllers.base import TransitionBatch
from rlbench import suite
from rlbench.mdp.optimal import optimal_from_starts, optimal_q
from rlbench.run.episode import run_episode
from rlbench.vector import VectorEnv


@dataclass(frozen=True)
class Case:
    """A learner on an MDP with the parameters of its experiment in experiments/."""

    label: str
    domain: str
    task_kwargs: dict[str, Any]
    controller: str
    params: dict[str, Any]
    budget_steps: int


CASES = (
    Case("gridworld q_learning (experiments/gridworld_q_learning.yaml)", "gridworld",
         {"discount": 0.95, "time_limit": 500}, "q_learning",
         {"alpha": 0.5, "exploration": {"epsilon": {"start": 0.9, "decay": 0.95, "per": "trial"}}}, 200_000),
    Case("cleaning_robot er_q_learning (experiments/cleaning_robot_er_q_learning.yaml)", "cleaning_robot",
         {"discount": 0.5, "start_states": [2, 3], "time_limit": 100}, "er_q_learning",
         {"alpha": 0.2, "replays": 10, "exploration": {"epsilon": 0.3}}, 20_000),
    Case("cleaning_robot q_learning (experiments/cleaning_robot_q_learning.yaml)", "cleaning_robot",
         {"discount": 0.5, "start_states": [2, 3], "time_limit": 100}, "q_learning",
         {"alpha": 0.2, "exploration": {"epsilon": 0.3}}, 20_000),
)


# The MuJoCo experiments that learn within a couple of minutes, run through the runner.
RUNNER_EXPERIMENTS = ("experiments/dcsc_pendulum_swingup_er_q_learning.yaml",
                      "experiments/dcsc_pendulum_swingup_fuzzy_q_iteration.yaml",
                      "experiments/spring_arm_move_fitted_q_iteration.yaml")


def first_met(run_dir: Path, metric: str, threshold: float) -> tuple[int, float] | None:
    """(env steps, training wall s) at a run's first evaluation whose `metric` >= `threshold`
    (its experiment's success criterion), or None. An offline run (no training episodes) is
    evaluated once after `prepare`: its steps are the model transitions `prepare` drew and its
    wall s is the whole run's."""
    with open(run_dir / "eval.csv") as f:
        evals = list(csv.DictReader(f))
    with open(run_dir / "metrics.csv") as f:
        wall = {int(row["env_steps"]): float(row["wall_s"]) for row in csv.DictReader(f)}
    for row in evals:
        if float(row[metric]) >= threshold:
            steps = int(row["env_steps"])
            if steps == 0:
                run = json.loads((run_dir / "summary.json").read_text())
                # fuzzy Q-iteration counts "transitions", fitted Q-iteration "samples"; a controller
                # that does not learn (LQR, the gait, the planners on an MDP's tables) draws none
                drawn = run.get("prepare") or {}
                return int(drawn.get("transitions", drawn.get("samples", 0))), float(run["wall_s"])
            return steps, wall[steps]
    return None


def runner_experiment(path: str, seed: int, root: Path, eval_every: int = 1,
                      overrides: tuple[str, ...] = ()) -> tuple[int, float] | None:
    """Trains experiment `path` with `seed` (evaluating after every `eval_every` episodes; no
    recording or video; config `overrides` last) in a run under `root`, then `first_met` on its
    criterion (for the offline learners)."""
    from rlbench.run import config as config_lib
    from rlbench.run.experiment import Run
    config = config_lib.load(path, [f"seed={seed}", f"training.eval_every={eval_every}", "recording.enabled=false",
                                    "video.enabled=false", *overrides])
    run = Run.create(config, root / f"{config.name}_seed{seed}", root, quiet=True)
    run.train()
    return first_met(run.run_dir, config.success.metric, config.success.threshold)


def policy_optimal(env) -> Callable[[Any], bool]:
    """The criterion on `env`'s MDP: the learner's greedy policy earns V* from every start."""
    v_star = optimal_q(env).max(axis=1)
    return lambda learner: optimal_from_starts(learner.greedy_policy(), env, v_star)


def single_env(case: Case, seed: int) -> tuple[int, float] | None:
    """(env steps, wall s) until the criterion holds, training on one environment, or None."""
    env = suite.load(case.domain, "default", {**case.task_kwargs, "random": seed})
    learner = controllers.build(case.controller, case.params, env.problem(), np.random.default_rng(seed))
    met, steps, wall = policy_optimal(env), 0, 0.0
    while steps < case.budget_steps:
        start = time.perf_counter()
        steps += run_episode(env, learner, explore=True, learn=True, discount=env.discount, hold_steps=0).length
        wall += time.perf_counter() - start
        if met(learner):
            return steps, wall
    return None


def vector_env(case: Case, seed: int, copies: int) -> tuple[int, float] | None:
    """(env steps summed over the copies, wall s) until the criterion holds, training on
    `copies` environments in lockstep with batched updates, or None."""
    vector = VectorEnv(case.domain, "default", [seed * 1000 + i for i in range(copies)], case.task_kwargs)
    learner = controllers.build(case.controller, case.params, vector.problem, np.random.default_rng(seed))
    met, steps, wall = policy_optimal(vector.envs[0]), 0, 0.0
    start = time.perf_counter()
    observations = vector.reset()
    while steps < case.budget_steps:
        observations, done = train_step(vector, learner, observations)
        steps += copies
        wall += time.perf_counter() - start
        if met(learner):
            return steps, wall
        start = time.perf_counter()
    return None


def train_step(vector: VectorEnv, learner, observations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One lockstep step: act on every copy (exploring), step, learn from the batch, close the
    copies' finished episodes (`end_episode` once per finished episode). Returns the next
    observations and which copies finished."""
    actions = learner.act_batch(observations, explore=True)
    step = vector.step(actions)
    learner.update_batch(TransitionBatch(observations, actions, step.reward, step.next_observation, step.terminated))
    for _ in range(int(step.done.sum())):
        learner.end_episode()
    return step.observation, step.done


SB3_SETTINGS = {
    # Stable-Baselines3's DQN defaults, but gamma = the task's discount (the criterion's).
    "SB3 DQN defaults": {},
    # One tuned setting for small MDPs: frequent target updates and training, a faster rate.
    "SB3 DQN tuned": {"target_update_interval": 250, "train_freq": 1, "learning_rate": 1e-3,
                      "exploration_fraction": 0.2, "learning_starts": 50},
}


def sb3_dqn(case: Case, seed: int, settings: dict[str, Any], budget_steps: int) -> tuple[int, float] | None:
    """(env steps, wall s) until Stable-Baselines3's DQN (through `rlbench.gym`) has a greedy
    policy meeting the same criterion, checked every 100 steps, or None within the budget."""
    import torch
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    import gymnasium
    from rlbench import gym as rlbench_gym

    torch.set_num_threads(1)
    env = gymnasium.make(rlbench_gym.env_id(case.domain, "default"), task_kwargs=case.task_kwargs)
    met = policy_optimal(env.unwrapped.dm_env)
    states = np.arange(env.observation_space.n)

    class Greedy:
        def __init__(self, model):
            self.model = model

        def greedy_policy(self):
            return self.model.predict(states, deterministic=True)[0]

    class Stop(BaseCallback):
        def __init__(self):
            super().__init__()
            self.reached, self.check_s = None, 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps % 100:
                return True
            start = time.perf_counter()
            done = met(Greedy(self.model))
            self.check_s += time.perf_counter() - start
            if done:
                self.reached = self.num_timesteps
            return not done

    model = DQN("MlpPolicy", env, gamma=env.unwrapped.dm_env.discount, seed=seed, device="cpu", **settings)
    stop = Stop()
    start = time.perf_counter()
    model.learn(total_timesteps=budget_steps, callback=stop)
    wall = time.perf_counter() - start - stop.check_s
    return None if stop.reached is None else (stop.reached, wall)


def summary(results: list[tuple[int, float] | None]) -> dict[str, Any]:
    """Median and interquartile range of steps and wall s over the runs that met the criterion."""
    met = [r for r in results if r is not None]
    row: dict[str, Any] = {"runs": len(results), "met": len(met)}
    if met:
        steps, wall = np.array([r[0] for r in met]), np.array([r[1] for r in met])
        row.update({"steps_median": float(np.median(steps)),
                    "steps_iqr": [float(np.percentile(steps, 25)), float(np.percentile(steps, 75))],
                    "wall_s_median": float(np.median(wall)),
                    "wall_s_iqr": [float(np.percentile(wall, 25)), float(np.percentile(wall, 75))]})
    return row


def experiment_time_to_learn(path: str, seed: int, copies: int | None = None, eval_every: int = 1,
                             overrides: tuple[str, ...] = (), metrics: list[float] | None = None,
                             steps_at: list[int] | None = None,
                             walls_at: list[float] | None = None) -> tuple[int, float] | None:
    """(env steps over all copies, training wall s) until experiment `path` with `seed` meets
    its success criterion at an evaluation, or None within its training episodes.

    copies None: one Environment and the runner's episode loop (`rlbench.run.episode.run_episode`),
    evaluated after every `eval_every` episodes (and after the last). copies N: N copies in
    lockstep (`VectorEnv`, copy i seeded `seed_for(seed, TRAIN_ENV, i)`) through
    `act_batch`/`update_batch`, evaluated each time N more episodes have finished. The
    environment, controller and evaluation seeds are the runner's, so copies None reproduces
    `runner_experiment`'s steps. Wall s count the controller's `prepare`, acting, stepping and
    learning, not the evaluations. `overrides`: config overrides after the seed. `metrics`,
    `steps_at`, `walls_at`: each evaluation's criterion metric, env steps and training wall s so
    far are appended to them (how close a censored run came, and what it spent)."""
    from rlbench.run import config as config_lib
    from rlbench.run.assembly import CONTROLLER, EVAL_ENV, TRAIN_ENV, assemble, build_controller, hold_steps_of, seed_for
    from rlbench.run.evaluation import evaluate

    config = config_lib.load(path, [f"seed={seed}", *overrides])
    if copies is None:
        built = assemble(config)
        env, problem, learner = built.env, built.problem, built.controller
    else:
        vector = VectorEnv(config.task.domain, config.task.name, [seed_for(seed, TRAIN_ENV, i) for i in range(copies)],
                           config.task.kwargs)
        env, problem = vector.envs[0], vector.problem
        learner = build_controller(config, problem, seed_for(seed, CONTROLLER))
        observations = vector.reset()
    hold_steps, criterion = hold_steps_of(config, env), config.success
    episodes = steps = evaluations = 0
    start = time.perf_counter()
    learner.prepare()
    wall = time.perf_counter() - start
    while episodes < config.training.episodes:
        start = time.perf_counter()
        if copies is None:
            steps += run_episode(env, learner, explore=True, learn=True, discount=problem.discount,
                                        hold_steps=hold_steps).length
            episodes += 1
        else:
            finished = 0
            while finished < copies:
                observations, done = train_step(vector, learner, observations)
                steps, finished = steps + copies, finished + int(done.sum())
            episodes += finished
        wall += time.perf_counter() - start
        if copies is None and episodes % eval_every and episodes < config.training.episodes:
            continue
        figures, _ = evaluate(config, learner, config.evaluation.episodes, seed_for(seed, EVAL_ENV, evaluations),
                              hold_steps, problem.discount)
        evaluations += 1
        if metrics is not None:
            metrics.append(figures[criterion.metric])
        if steps_at is not None:
            steps_at.append(steps)
        if walls_at is not None:
            walls_at.append(wall)
        if figures[criterion.metric] >= criterion.threshold:
            return steps, wall
    return None


def experiment_label(path: str) -> str:
    """The table's label of experiment `path`: "domain/task controller (path)"."""
    from rlbench.run import config as config_lib
    config = config_lib.load(path)
    return f"{config.task.domain}/{config.task.name} {config.controller.name} ({path})"


def runner_time_to_learn(seeds: int = 5, copies: tuple[int, ...] = (8,)) -> dict[str, dict[str, Any]]:
    """{label: {setting: summary}} of `RUNNER_EXPERIMENTS` over `seeds` seeds (runs in a
    temporary directory). An online learner: "1 env" and "N=k vector" for each of `copies`
    (`experiment_time_to_learn`: env steps and training wall s to the first evaluation meeting
    its criterion). A model-based learner: "offline", evaluated once after `prepare`, its model
    transitions and the run's wall s."""
    from rlbench.run import config as config_lib
    table = {}
    with tempfile.TemporaryDirectory() as root:
        for path in RUNNER_EXPERIMENTS:
            config, label = config_lib.load(path), experiment_label(path)
            if not config.training.episodes:
                table[label] = {"offline (model transitions)": summary(
                    [runner_experiment(path, seed, Path(root)) for seed in range(seeds)])}
                continue
            table[label] = {"1 env": summary([experiment_time_to_learn(path, seed) for seed in range(seeds)])}
            for n in copies:
                table[label][f"N={n} vector"] = summary([experiment_time_to_learn(path, seed, n)
                                                         for seed in range(seeds)])
    return table


def time_to_learn(seeds: int = 5, copies: tuple[int, ...] = (8, 64), sb3: bool | None = None,
                  sb3_budget: dict[str, int] | None = None, runner: bool = True) -> dict[str, dict[str, Any]]:
    """{case label: {"1 env": summary, "N=8 vector": summary, ..., SB3 settings}} over `seeds`
    seeds. `sb3`: add Stable-Baselines3 (None: when it is installed): DQN on the q_learning
    cases, and with `runner` SAC and DQN on the DC pendulum swing-up next to its ER experiment
    (`rlbench.bench.sb3_mujoco`), with `sb3_budget[domain]` steps (default 30,000 gridworld,
    5,000 cleaning robot, 30,000 dcsc_pendulum). `runner`: add `runner_time_to_learn` (the
    MuJoCo experiments)."""
    if sb3 is None:
        sb3 = importlib.util.find_spec("stable_baselines3") is not None
    budget = {"gridworld": 30_000, "cleaning_robot": 5_000, "dcsc_pendulum": 30_000, **(sb3_budget or {})}
    table = {}
    for case in CASES:
        row = {"1 env": summary([single_env(case, seed) for seed in range(seeds)])}
        for n in copies:
            row[f"N={n} vector"] = summary([vector_env(case, seed, n) for seed in range(seeds)])
        if sb3 and case.controller == "q_learning":
            for name, settings in SB3_SETTINGS.items():
                row[name] = summary([sb3_dqn(case, seed, settings, budget[case.domain]) for seed in range(seeds)])
        table[case.label] = row
    if runner:
        table.update(runner_time_to_learn(seeds, copies[:1]))
        if sb3:
            from rlbench.bench import sb3_mujoco
            rows = sb3_mujoco.sb3_swingup_rows(seeds, budget["dcsc_pendulum"])
            table[experiment_label(sb3_mujoco.EXPERIMENT)].update({name: summary(runs) for name, runs in rows.items()})
    return table


def summary_cells(row: dict[str, Any], seconds: Callable[[float], str] = "{:.3f}".format) -> tuple[str, str]:
    """The table cells "median [IQR]" of a `summary`'s env steps and wall s ("-" when none met)."""
    if not row["met"]:
        return "-", "-"
    steps = f"{row['steps_median']:,.0f} [{row['steps_iqr'][0]:,.0f}, {row['steps_iqr'][1]:,.0f}]"
    wall = f"{seconds(row['wall_s_median'])} [{seconds(row['wall_s_iqr'][0])}, {seconds(row['wall_s_iqr'][1])}]"
    return steps, wall


def format_time_to_learn(table: dict[str, dict[str, Any]]) -> str:
    lines = ["| task and learner | setting | met / runs | env steps, median [IQR] | wall s, median [IQR] |",
             "|---|---|---:|---:|---:|"]
    for label, rows in table.items():
        for setting, row in rows.items():
            steps, wall = summary_cells(row)
            lines.append(f"| {label} | {setting} | {row['met']} / {row['runs']} | {steps} | {wall} |")
    return "\n".join(lines)
