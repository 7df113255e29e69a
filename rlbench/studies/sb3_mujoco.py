"""Stable-Baselines3 on the DC-motor pendulum swing-up with the ER experiment's own criterion,
for the time-to-learn table (`rlbench.studies.time_to_learn`).

SB3 trains on `rlbench/dcsc_pendulum-swingup-v0` (`rlbench.gym`): SAC and PPO on the continuous
voltage (Box [-3, 3] V), DQN on the experiment's 5 log-spaced actions ({-3, -0.72, 0, 0.72, 3} V, the
same `controllers.actions.ActionSet` the ER learner uses) through `DiscreteActions`. After every
finished training episode the model's deterministic policy is judged exactly as
`experiment_time_to_learn` judges the ER learner: `rlbench.experiment.evaluate` (greedy
episodes through `rlbench.episode.run_episode` on `make_env(config, seed_for(seed, EVAL_ENV, k),
evaluation=True)`, the criterion's hold steps), k counting the checks. Wall seconds are those of
`model.learn` (acting, stepping, SB3's updates) less the checks. A run that does not meet the
criterion within its step budget is censored (None).
"""
from __future__ import annotations

import time
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from controllers.actions import ActionGridConfig, ActionSet

EXPERIMENT = "experiments/dcsc_pendulum_swingup_er_q_learning.yaml"
BUDGET_STEPS = 30_000   # 50 training episodes of 600 steps (3 s at Ts 5 ms); the ER experiment has 40

SETTINGS: dict[str, tuple[str, dict[str, Any]]] = {
    # SB3's defaults, gamma 0.99 included: the criterion is an undiscounted return over the
    # episode, not defined at the task's discount, so the defaults stay untouched.
    "SB3 SAC defaults (continuous V)": ("SAC", {}),
    # rl-baselines3-zoo's Pendulum-v1 rate, and the task's (and the ER learner's) gamma 0.98.
    "SB3 SAC tuned (continuous V)": ("SAC", {"learning_rate": 1e-3, "gamma": 0.98}),
    "SB3 DQN defaults (5 actions)": ("DQN", {}),
    # About the ER learner's update rate (one update per step) with target updates every
    # 1000 steps instead of 10 000 (17 episodes), a faster rate, the task's gamma.
    "SB3 DQN tuned (5 actions)": ("DQN", {"learning_rate": 1e-3, "gamma": 0.98, "train_freq": 1,
                                          "batch_size": 64, "target_update_interval": 1000,
                                          "learning_starts": 1000}),
    "SB3 PPO defaults (continuous V)": ("PPO", {}),
    # rl-baselines3-zoo's Pendulum-v1 PPO (its 4 envs x 1024 steps as one env's 1024-step
    # rollouts, no VecNormalize), with the task's gamma 0.98 in place of the zoo's 0.9 (Ts 50 ms).
    "SB3 PPO tuned (continuous V)": ("PPO", {"n_steps": 1024, "gae_lambda": 0.95, "gamma": 0.98, "n_epochs": 10,
                                             "learning_rate": 1e-3, "use_sde": True, "sde_sample_freq": 4}),
}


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
    `end_episode`) for `evaluate`; `actions` maps DQN's indices to volts. It holds no state of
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
    """The ER experiment's discrete actions over the task's action spec."""
    from rlbench.experiment import make_env
    from rlbench.problem import describe
    spec = describe(make_env(config, 0)).action_spec
    return ActionSet.for_spec(spec, ActionGridConfig(**config.controller.params["actions"]))


def sb3_swingup(setting: str, seed: int, budget_steps: int = BUDGET_STEPS, path: str = EXPERIMENT,
                overrides: tuple[str, ...] = (), metrics: list[float] | None = None,
                extra: dict[str, Any] | None = None, check_every: int = 1) -> tuple[int, float] | None:
    """(env steps, training wall s) until SB3 with `SETTINGS[setting]` (seeded `seed`: torch, the
    training env's reset) meets experiment `path`'s success criterion, or None within
    `budget_steps`. `overrides`: config overrides (e.g. "success.threshold=-1e9"). `metrics`:
    each check's criterion metric is appended to it (how close a censored run came). `extra`:
    SB3 arguments over the setting's (e.g. a late `learning_starts` for a quick test).
    `check_every`: judge after every k-th finished episode (an experiment's own eval_every, where
    judging every episode would cost more than the training)."""
    import torch
    import stable_baselines3
    from stable_baselines3.common.callbacks import BaseCallback

    from rlbench import config as config_lib
    from rlbench import gym as rlbench_gym
    from rlbench.experiment import EVAL_ENV, evaluate, hold_steps_of, seed_for
    from rlbench.problem import describe

    torch.set_num_threads(1)
    config = config_lib.load(path, [f"seed={seed}", *overrides])
    algorithm, kwargs = SETTINGS[setting]
    env = gymnasium.make(rlbench_gym.env_id(config.task.domain, config.task.name), task_kwargs=config.task.kwargs)
    actions = None
    if algorithm == "DQN":
        actions = experiment_actions(config)
        env = DiscreteActions(env, actions)
    dm_env = env.unwrapped.dm_env
    hold_steps, criterion, discount = hold_steps_of(config, dm_env), config.success, describe(dm_env).discount

    class Check(BaseCallback):
        """After every `check_every`-th finished episode: `evaluate` the greedy policy; stop once it
        meets the criterion."""

        def __init__(self):
            super().__init__()
            self.reached, self.checks, self.check_s, self.episodes = None, 0, 0.0, 0

        def _on_step(self) -> bool:
            if self.num_timesteps > budget_steps:  # PPO collects whole rollouts past the budget
                return False
            if not self.locals["dones"][0]:
                return True
            self.episodes += 1
            if self.episodes % check_every:
                return True
            start = time.perf_counter()
            figures, _ = evaluate(config, GreedyActor(self.model, actions), config.evaluation.episodes,
                                  seed_for(seed, EVAL_ENV, self.checks), hold_steps, discount)
            self.checks += 1
            self.check_s += time.perf_counter() - start
            if metrics is not None:
                metrics.append(figures[criterion.metric])
            if figures[criterion.metric] >= criterion.threshold:
                self.reached = self.num_timesteps
            return self.reached is None

    model = getattr(stable_baselines3, algorithm)("MlpPolicy", env, seed=seed, device="cpu",
                                                  **{**kwargs, **(extra or {})})
    check = Check()
    start = time.perf_counter()
    model.learn(total_timesteps=budget_steps, callback=check)
    wall = time.perf_counter() - start - check.check_s
    env.close()
    return None if check.reached is None else (check.reached, wall)


def sb3_swingup_rows(seeds: int, budget_steps: int = BUDGET_STEPS) -> dict[str, list[tuple[int, float] | None]]:
    """{setting: [result of seed 0, 1, ...]} for every setting of `SETTINGS`."""
    return {setting: [sb3_swingup(setting, seed, budget_steps) for seed in range(seeds)] for setting in SETTINGS}
