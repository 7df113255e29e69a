"""One episode of a controller on an environment: the loop every run, evaluation and video shares."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from dm_control.rl import control

from controllers import Controller, Transition
from controllers.base import LearnerDiverged
from rlbench.problem import flatten, in_success_region


class SimulationDiverged(RuntimeError):
    """The physics went unstable (MuJoCo warning or a non-finite state/reward), or the learner did
    (`controllers.base.LearnerDiverged`: its parameters became non-finite)."""


@dataclass
class Trajectory:
    """What a recorded episode logged, step by step (time in seconds from the episode start)."""

    times: list[float] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    body_positions: list[np.ndarray] = field(default_factory=list)     # (nbody, 3) per step
    body_quaternions: list[np.ndarray] = field(default_factory=list)   # (nbody, 4) wxyz per step
    camera_images: list[dict[str, np.ndarray]] = field(default_factory=list)  # the task's sensing cameras
    in_success: list[bool] = field(default_factory=list)   # the state is in the task's success region


@dataclass
class EpisodeResult:
    episode_return: float
    discounted_return: float
    length: int
    success: bool
    figures: dict[str, float]
    trajectory: Trajectory | None = None


def _physics(env):
    return getattr(env, "physics", None)


def _check_finite(episode_step: int, observation, reward: float) -> None:
    if not math.isfinite(reward) or (not isinstance(observation, int)
                                     and not np.all(np.isfinite(np.asarray(observation, dtype=float)))):
        raise SimulationDiverged(
            f"simulation diverged at step {episode_step}: non-finite observation or reward "
            f"(observation={observation!r}, reward={reward!r})")


def run_episode(env, controller: Controller, *, explore: bool, learn: bool, discount: float,
                hold_steps: int, record: bool = False, margin: float = 1.0,
                on_step: Callable[[object], None] | None = None) -> EpisodeResult:
    """Run one episode; learn from it when `learn`.

    The episode succeeds when the task's success region (with `margin` below 1: that region
    shrunk to `margin` of its size, `in_success_region`) held for each of its last `hold_steps`
    steps. `on_step(env)` is called after reset and after every step (e.g. to render a frame).
    Raises SimulationDiverged (also when the learner raises LearnerDiverged), never returns NaN figures.
    """
    try:
        return _run_episode(env, controller, explore=explore, learn=learn, discount=discount,
                            hold_steps=hold_steps, record=record, margin=margin, on_step=on_step)
    except LearnerDiverged as err:
        raise SimulationDiverged(f"learner diverged: {err}") from err


def _run_episode(env, controller: Controller, *, explore: bool, learn: bool, discount: float,
                 hold_steps: int, record: bool, margin: float,
                 on_step: Callable[[object], None] | None) -> EpisodeResult:
    timestep = env.reset()
    controller.begin_episode()
    observation = flatten(timestep.observation)
    physics = _physics(env)
    trajectory = Trajectory() if record else None
    cameras = camera_images_of(env)
    if on_step:
        on_step(env)
    total, discounted, weight, length, tail_success = 0.0, 0.0, 1.0, 0, 0
    sums: dict[str, float] = {}
    ts = _control_timestep(env)
    while True:
        action = controller.act(observation, explore)
        if trajectory is not None:  # state x_k, action u_k and reward r_{k+1} at time k * Ts
            trajectory.times.append(length * ts)
            trajectory.states.append(np.atleast_1d(np.asarray(observation, dtype=float)))
            trajectory.actions.append(np.atleast_1d(np.asarray(action, dtype=float)))
            trajectory.in_success.append(in_success_region(env))
            if physics is not None:
                trajectory.body_positions.append(physics.data.xpos.copy())
                trajectory.body_quaternions.append(physics.data.xquat.copy())
                if cameras is not None:
                    trajectory.camera_images.append(cameras(physics))
        try:
            timestep = env.step(action)
        except control.PhysicsError as err:  # dm_control's check_invalid_state
            raise SimulationDiverged(f"simulation diverged at step {length}: {err}") from err
        reward = float(timestep.reward or 0.0)
        next_observation = flatten(timestep.observation)
        _check_finite(length, next_observation, reward)
        terminal = timestep.last() and timestep.discount == 0.0
        if learn:
            for key, value in controller.update(
                    Transition(observation, action, reward, next_observation, terminal)).items():
                sums[key] = sums.get(key, 0.0) + float(value)
        total += reward
        discounted += weight * reward
        weight *= discount
        length += 1
        tail_success = tail_success + 1 if in_success_region(env, margin) else 0
        if trajectory is not None:
            trajectory.rewards.append(reward)
        if on_step:
            on_step(env)
        observation = next_observation
        if timestep.last():
            break
    figures = {f"mean_{k}": v / length for k, v in sums.items()}
    figures.update(controller.end_episode())
    if hasattr(getattr(env, "task", None), "episode_figures"):   # the task's own per-episode figures
        figures.update(env.task.episode_figures(physics))
    return EpisodeResult(total, discounted, length, tail_success >= max(hold_steps, 1) and length >= hold_steps,
                         figures, trajectory)


def camera_images_of(env) -> Callable | None:
    """The task's optional `camera_images(physics) -> {name: (H, W, 3) uint8}` (its sensing cameras,
    with detections drawn), or None."""
    task = getattr(env, "task", None)
    return getattr(task, "camera_images", None)


def _control_timestep(env) -> float:
    return float(env.control_timestep()) if hasattr(env, "control_timestep") else 1.0
