"""From an Environment to what a controller may know of it (`controllers.Problem`).

Two kinds of environment run through the same loop: dm_control `control.Environment`s of the
MuJoCo robots (their Task carries the rlbench extras of `rlbench.suite.base.Task`) and the
discrete MDPs of `rlbench.mdp`, which describe themselves (`env.problem()`, `env.success()`).
"""
from __future__ import annotations

import numpy as np
from dm_env import specs

from controllers import Problem


def flat_observation_spec(env) -> specs.Array:
    """The spec of the flattened observation: float64 vector, or the MDP's DiscreteArray."""
    spec = env.observation_spec()
    if isinstance(spec, specs.Array):
        return spec
    size = sum(int(np.prod(s.shape)) for s in spec.values())
    return specs.Array(shape=(size,), dtype=np.float64, name="observation")


def flatten(observation) -> np.ndarray | int:
    """A dm_control observation dict as one float64 vector (an MDP state index passes through)."""
    if isinstance(observation, dict):
        return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in observation.values()])
    return int(observation)


def describe(env) -> Problem:
    """The `Problem` of `env`."""
    if hasattr(env, "problem"):
        return env.problem()
    task, physics = env.task, env.physics
    return Problem(
        observation_spec=flat_observation_spec(env),
        action_spec=env.action_spec(),
        discount=float(task.discount),
        control_timestep=float(env.control_timestep()),
        observation_names=tuple(task.observation_names(physics)),
        parameters=dict(task.parameters(physics)),
        model=task.transition_model(physics),
    )


def in_success_region(env, margin: float = 1.0) -> bool:
    """Whether the environment's current state is in its task's success region; with `margin`
    below 1, in that region shrunk about its centre to `margin` of its size on every bound
    (`Task.success_within`; `supports_margin` says which environments have it)."""
    if margin != 1.0:
        return bool(env.task.success_within(env.physics, margin))
    if hasattr(env, "success"):
        return bool(env.success())
    return bool(env.task.success(env.physics))


def supports_margin(env) -> bool:
    """Whether `in_success_region` takes a margin below 1 on this environment (a MuJoCo task
    whose success region is a box on the state)."""
    return getattr(getattr(env, "task", None), "success_within", None) is not None


def control_timestep(env) -> float:
    """Seconds per control step (1.0 for discrete MDPs)."""
    if hasattr(env, "problem"):
        return 1.0
    return float(env.control_timestep())


def _random(env):
    """The environment's random generator: a dm_control Task's RandomState, or an MDP's Generator."""
    return env.task.random if hasattr(env, "task") else env.random


def random_state(env):
    """A snapshot of the environment's random generator: data only (a dict of ints, or RandomState's tuple holding an array)."""
    rng = _random(env)
    return rng.get_state() if isinstance(rng, np.random.RandomState) else rng.bit_generator.state


def set_random_state(env, state) -> None:
    """Restore a snapshot taken with `random_state`."""
    rng = _random(env)
    if isinstance(rng, np.random.RandomState):
        rng.set_state(state)
    else:
        rng.bit_generator.state = state
