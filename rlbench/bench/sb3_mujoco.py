"""Stable-Baselines3 on an experiment's own task, judged by the experiment's own criterion, for
the time-to-learn tables (`rlbench.bench.time_to_learn`, `rlbench.bench.experiment_seeds`).

SB3 trains on the experiment's task through `rlbench.gym` (`env_id(domain, task)` with the
experiment's task kwargs): SAC and PPO on the continuous action (the task's Box: volts for the
DC motors, N m for the spring arm), DQN on the experiment's own discrete actions (its
controller's `actions`, the same `controllers.actions.ActionSet` its learner uses, e.g. the DC
swing-up's {-3, -0.72, 0, 0.72, 3} V) through `DiscreteActions`. After every `check_every`-th
finished training episode the model's deterministic policy is judged exactly as
`experiment_time_to_learn` judges the experiment's learner: `rlbench.run.experiment.evaluate`
(greedy episodes through `rlbench.run.episode.run_episode` on `make_env(config, seed_for(seed,
EVAL_ENV, k), evaluation=True)`, the criterion's hold steps), k counting the checks. Wall
seconds are those of `model.learn` (acting, stepping, SB3's updates) less the checks. A run
that does not meet the criterion within its budget is censored (None). The model that met it
can be saved (`save_to`); `replay` judges a saved model again and films it:

    python -m rlbench.bench.sb3_mujoco sac experiments/walker_walk_er_q_learning.yaml \
        DIR/walker_walk_er_q_learning_sb3-sac_seed0.zip --seed 0 --video sac_walker.mp4
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from controllers.actions import ActionGridConfig, ActionSet
from rlbench.bench.sb3_settings import SETTINGS, SLUGS, TASK_GAMMA

EXPERIMENT = "experiments/dcsc_pendulum_swingup_er_q_learning.yaml"
BUDGET_STEPS = 30_000   # 50 training episodes of 600 steps (3 s at Ts 5 ms); the ER experiment has 40


def applies(setting: str, config) -> bool:
    """Whether `setting` can train on experiment `config`'s task: DQN where the actions are
    discrete (a Discrete action space, or the controller's own `actions` over a continuous one),
    SAC and PPO on a continuous (Box) action space; the observation must be a vector (Box)."""
    from rlbench.run.assembly import make_env
    from rlbench import gym as rlbench_gym
    from rlbench.problem import describe
    problem = describe(make_env(config, 0))
    if not isinstance(rlbench_gym.space_of(problem.observation_spec), spaces.Box):
        return False
    continuous = isinstance(rlbench_gym.space_of(problem.action_spec), spaces.Box)
    if SETTINGS[setting][0] == "DQN":
        return not continuous or "actions" in config.controller.params
    return continuous

class DiscreteActions(gymnasium.ActionWrapper):
    """A continuous-action env seen through `actions`: `Discrete(len(actions))`, index j -> the
    environment action `actions.values[j]` (the spec's units, e.g. volts)."""

    def __init__(self, env: gymnasium.Env, actions: ActionSet):
        super().__init__(env)
        self.actions = actions
        self.action_space = spaces.Discrete(len(actions))

    def action(self, action):
        return self.actions.action(int(action))


class GreedyActor:
    """An SB3 model's deterministic policy as an rlbench controller (`begin_episode`, `act`,
    `end_episode`) for `evaluate`; `actions` maps DQN's indices to the task's actions. It holds no state of
    its own, so `evaluate`'s deepcopy returns it unchanged (not a copy of the model and its
    replay buffer)."""

    learns = False

    def __init__(self, model, actions: ActionSet | None = None):
        self.model, self.actions = model, actions

    def begin_episode(self) -> None:
        pass

    def act(self, observation, explore: bool = False):
        action = self.model.predict(np.asarray(observation, dtype=np.float64), deterministic=True)[0]
        return action if self.actions is None else self.actions.action(int(action))

    def end_episode(self) -> dict[str, float]:
        return {}

    def __deepcopy__(self, memo) -> "GreedyActor":
        return self


def experiment_actions(config) -> ActionSet:
    """The experiment's discrete actions (its controller's `actions`) over the task's action spec."""
    from rlbench.run.assembly import make_env
    from rlbench.problem import describe
    spec = describe(make_env(config, 0)).action_spec
    return ActionSet.for_spec(spec, ActionGridConfig(**config.controller.params["actions"]))


def training_env(algorithm: str, config) -> tuple[gymnasium.Env, ActionSet | None]:
    """The gymnasium env `algorithm` trains on for experiment `config` (its task and task kwargs),
    and the experiment's discrete actions when DQN sees a continuous task through them (else None)."""
    from rlbench import gym as rlbench_gym
    env = gymnasium.make(rlbench_gym.env_id(config.task.domain, config.task.name), task_kwargs=config.task.kwargs)
    if algorithm == "DQN" and isinstance(env.action_space, spaces.Box):
        actions = experiment_actions(config)
        return DiscreteActions(env, actions), actions
    return env, None


def sb3_time_to_learn(setting: str, seed: int, budget_steps: int | None = BUDGET_STEPS, path: str = EXPERIMENT,
                      overrides: tuple[str, ...] = (), metrics: list[float] | None = None,
                      extra: dict[str, Any] | None = None, check_every: int = 1,
                      budget_episodes: int | None = None, steps: list[int] | None = None,
                      walls: list[float] | None = None, save_to: str | Path | None = None) -> tuple[int, float] | None:
    """(env steps, training wall s) until SB3 with `SETTINGS[setting]` (seeded `seed`: torch, the
    training env's reset) meets experiment `path`'s success criterion, or None within the budget.

    Budget: `budget_steps` env steps, or with `budget_episodes` that many training episodes
    (judged after the last one too, as the runner does), `model.learn` then told `budget_steps`
    (None: episodes x the task's step limit, the most they can take; DQN's exploration schedule
    is a fraction of it). `overrides`: config overrides (e.g. "success.threshold=-1e9").
    `metrics`: each check's criterion metric is appended to it (how close a censored run came);
    `steps`: each check's env steps so far (an episode budget's steps depend on how long the
    episodes last); `walls`: each check's training wall s so far (the checks not counted).
    `extra`: SB3 arguments over the setting's (e.g. a late `learning_starts` for a quick test).
    `check_every`: judge after every k-th finished episode (an experiment's own eval_every, where
    judging every episode would cost more than the training).
    `save_to`: where the model that met the criterion is saved (`model.save`, a .zip that
    `stable_baselines3.<algorithm>.load` reads; `sb3_actor` makes it a controller again),
    nothing saved when it is not met."""
    import torch
    import stable_baselines3
    from stable_baselines3.common.callbacks import BaseCallback

    from rlbench.run import config as config_lib
    from rlbench.run.assembly import EVAL_ENV, hold_steps_of, seed_for
    from rlbench.run.evaluation import evaluate
    from rlbench.problem import describe

    torch.set_num_threads(1)
    config = config_lib.load(path, [f"seed={seed}", *overrides])
    if not applies(setting, config):
        raise ValueError(f"{setting} does not apply to {path}'s actions (see `applies`)")
    algorithm, kwargs = SETTINGS[setting]
    env, actions = training_env(algorithm, config)
    dm_env = env.unwrapped.dm_env
    hold_steps, criterion, discount = hold_steps_of(config, dm_env), config.success, describe(dm_env).discount
    kwargs = {key: discount if value == TASK_GAMMA else value for key, value in kwargs.items()}
    if budget_steps is None:
        budget_steps = int(budget_episodes * dm_env._step_limit)

    class Check(BaseCallback):
        """After every `check_every`-th finished episode (and the budget's last): `evaluate` the
        greedy policy; stop once it meets the criterion or the budget is spent."""

        def __init__(self):
            super().__init__()
            self.reached, self.checks, self.check_s, self.episodes = None, 0, 0.0, 0
            self.started = time.perf_counter()

        def _on_step(self) -> bool:
            if self.num_timesteps > budget_steps:  # PPO collects whole rollouts past the budget
                return False
            if not self.locals["dones"][0]:
                return True
            self.episodes += 1
            last = budget_episodes is not None and self.episodes >= budget_episodes
            if self.episodes % check_every and not last:
                return True
            start = time.perf_counter()
            if walls is not None:
                walls.append(start - self.started - self.check_s)
            figures, _ = evaluate(config, GreedyActor(self.model, actions), config.evaluation.episodes,
                                  seed_for(seed, EVAL_ENV, self.checks), hold_steps, discount)
            self.checks += 1
            self.check_s += time.perf_counter() - start
            if metrics is not None:
                metrics.append(figures[criterion.metric])
            if steps is not None:
                steps.append(self.num_timesteps)
            if figures[criterion.metric] >= criterion.threshold:
                self.reached = self.num_timesteps
                if save_to is not None:
                    self.model.save(save_to)
            return self.reached is None and not last

    model = getattr(stable_baselines3, algorithm)("MlpPolicy", env, seed=seed, device="cpu",
                                                  **{**kwargs, **(extra or {})})
    check = Check()
    model.learn(total_timesteps=budget_steps, callback=check)
    wall = time.perf_counter() - check.started - check.check_s
    env.close()
    return None if check.reached is None else (check.reached, wall)


def sb3_actor(setting: str, path: str, model_file: str | Path) -> GreedyActor:
    """The greedy policy of the `setting` model that `sb3_time_to_learn` saved (`save_to`) on
    experiment `path`, as an rlbench controller (DQN's indices mapped to the experiment's actions)."""
    import stable_baselines3

    from rlbench.run import config as config_lib
    algorithm = SETTINGS[setting][0]
    env, actions = training_env(algorithm, config_lib.load(path))
    env.close()
    return GreedyActor(getattr(stable_baselines3, algorithm).load(model_file, device="cpu"), actions)


def replay(setting: str, path: str, model_file: str | Path, seed: int = 0,
           video: str | Path | None = None) -> dict[str, Any]:
    """Judge a saved model (`sb3_actor`) as the experiment judges its learner (`evaluate`: the
    YAML's evaluation episodes, criterion hold steps, `seed`'s first evaluation seed). Returns
    {"evaluation": its figures, "episodes": each episode's length, return, success and figures
    (the task's own, e.g. the walker's distance, mean speed and footsteps)}; `video`: also
    render the YAML's video episodes of it there (mp4)."""
    from rlbench.run import artifacts
    from rlbench.run import config as config_lib
    from rlbench.run.assembly import EVAL_ENV, hold_steps_of, make_env, seed_for
    from rlbench.run.evaluation import evaluate
    from rlbench.problem import describe

    config = config_lib.load(path, [f"seed={seed}"])
    actor = sb3_actor(setting, path, model_file)
    env = make_env(config, seed_for(seed, EVAL_ENV, 0), evaluation=True)
    problem, hold_steps = describe(env), hold_steps_of(config, env)
    figures, episodes = evaluate(config, actor, config.evaluation.episodes, seed_for(seed, EVAL_ENV, 0), hold_steps,
                                 problem.discount)
    if video is not None:
        artifacts.render_video(Path(video), actor, env, problem, config.video, hold_steps)
    return {"evaluation": figures, "episodes": [{"length": e.length, "return": e.episode_return,
                                                 "success": e.success, **e.figures} for e in episodes]}


def sb3_swingup_rows(seeds: int, budget_steps: int = BUDGET_STEPS) -> dict[str, list[tuple[int, float] | None]]:
    """{setting: [result of seed 0, 1, ...]} for every setting of `SETTINGS` on the DC swing-up
    (`EXPERIMENT`), checked after every episode."""
    return {setting: [sb3_time_to_learn(setting, seed, budget_steps) for seed in range(seeds)] for setting in SETTINGS}


def main(argv: list[str] | None = None) -> int:
    import argparse
    import json
    parser = argparse.ArgumentParser(prog="python -m rlbench.bench.sb3_mujoco",
                                     description="Judge (and film) an SB3 model that met an experiment's criterion: "
                                                 "the .zip the time-to-learn sweep saves next to its result file.")
    parser.add_argument("setting", choices=sorted(SLUGS), metavar="SETTING",
                        help=f"the model's setting, by its short name as in --sb3 ({', '.join(sorted(SLUGS))})")
    parser.add_argument("experiment", metavar="YAML", help="the experiment it was trained on")
    parser.add_argument("model", metavar="MODEL.zip", help="the saved model")
    parser.add_argument("--seed", type=int, default=0, help="the run's seed: its first evaluation seed (default 0)")
    parser.add_argument("--video", metavar="OUT.mp4", help="also render the YAML's video episodes of it")
    args = parser.parse_args(argv)
    print(json.dumps(replay(SLUGS[args.setting], args.experiment, args.model, args.seed, args.video), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
