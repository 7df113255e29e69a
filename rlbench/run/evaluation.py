"""Evaluation: greedy episodes of a copy of a controller on a fresh evaluation environment."""
from __future__ import annotations

import copy

import numpy as np

import controllers
from rlbench.run import config as config_lib, stopping
from rlbench.run.assembly import make_env
from rlbench.run.episode import EpisodeResult, run_episode


def evaluate(config: config_lib.ExperimentConfig, controller: controllers.Controller, episodes: int, seed: int,
             hold_steps: int, discount: float, recorded: int = 1,
             margin: float = 1.0) -> tuple[dict[str, float], list[EpisodeResult]]:
    """Greedy episodes on a fresh evaluation environment seeded with `seed`, by a copy of the
    controller (so the learner's counters, schedules and generator are untouched); the first
    `recorded` are recorded; an episode succeeds inside the task's success region shrunk to
    `margin` (`run_episode`); a requested stop raises `stopping.Stopped` between episodes.
    Returns the figures (mean/std return, mean discounted return, success rate) and the episodes."""
    env = make_env(config, seed, evaluation=True)
    judged = copy.deepcopy(controller)
    results = []
    for i in range(episodes):
        stopping.check()
        results.append(run_episode(env, judged, explore=False, learn=False, discount=discount,
                                   hold_steps=hold_steps, record=(i < recorded), margin=margin))
    returns = np.array([r.episode_return for r in results])
    figures = {"mean_return": float(returns.mean()), "std_return": float(returns.std()),
               "mean_discounted_return": float(np.mean([r.discounted_return for r in results])),
               "success_rate": float(np.mean([r.success for r in results]))}
    return figures, results
