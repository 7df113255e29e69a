"""Vectorised environments: N copies of one task stepped in lockstep, `VectorEnv`.

Copy i is the Environment `rlbench.suite.load(domain, task, {"random": seeds[i], **task_kwargs})`,
built inside `rlbench.suite.sharing.shared_models()`: the copies share one compiled MjModel,
each with its own MjData;
its randomness (start states, a task's per-episode draws) comes from its own seed, so copy i
of a `VectorEnv` and a separate Environment built with seed `seeds[i]` give identical
trajectories, bit for bit, resets included (tests/test_vector.py checks it for every task).

Two ways to step, chosen per task (`batched="auto"`):

- batched: the physics of all N copies runs in one `mujoco.rollout` call (threads across the
  cores), and observations, rewards, terminations and time limits are numpy arrays over the
  batch. The copies' own Environments then only serve resets: their physics is not advanced
  between resets (read states from the `VectorStep`s). A lockstep stepper does the stepping
  (`restart(i, observation)` after copy i's reset, `step(actions, steps)` for all copies;
  where every episode starts in the same state, its `next_start(i)` restarts an auto-reset copy
  from that state without resetting the copy's Environment):
  - a task's own, from its hook `lockstep(environments)`: the walker (full physics states,
    stance legs and foot positions carried per copy, `rlbench.suite.walker.WalkerLockstep`)
    and the goalkeeper (full physics states, its events found on the rollout's sub-step
    states, each copy's camera pipeline and its history carried by the copy's own task,
    `rlbench.suite.goalkeeper.GoalkeeperLockstep`);
  - otherwise, where the task has a batched transition model that is exact over its
    observation (`rlbench.suite.transition`), `TransitionLockstep`: the observations are the
    states. A task whose state entries follow the clock (the track's reference schedule: its
    `clock_entries(step)`) has them set per copy at that copy's own step count, as each
    copy's `after_step` would.
- per copy (the fallback): each copy's `Environment.step` in turn. Used for the discrete MDPs,
  and for a task with neither a lockstep hook nor a batched transition model.

Auto-reset, "same step": when a copy's episode ends (termination, discount 0, or the time limit,
a truncation with discount 1, as in dm_control where the time limit wins), the step that ended
it returns the episode's last observation in `next_observation` and the new episode's first
observation in `observation`; the next actions act on `observation`. Observations are flat
float64 vectors in the order of the task's `observation_names` (an MDP's: the int state index).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from rlbench import suite
from rlbench.problem import describe, flatten
from rlbench.suite.sharing import shared_models

BATCHED_MODES = ("auto", True, False)


@dataclass(frozen=True)
class VectorStep:
    """One lockstep step of N copies (arrays over the copies, fresh, not aliased).

    observation: (N, d) what the next actions act on: the new episode's first observation where
      `done`, else `next_observation`; (N,) int states for an MDP.
    next_observation: (N, d) x_{k+1} of this step's transition (the episode's last where `done`).
    reward: (N,) r_{k+1}. terminated: (N,) a true terminal state (discount 0). truncated: (N,)
      the time limit cut the episode (discount 1: a learner bootstraps).
    """

    observation: np.ndarray
    next_observation: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray

    @property
    def done(self) -> np.ndarray:
        """(N,) the copy's episode ended with this step (and was reset)."""
        return self.terminated | self.truncated


class TransitionLockstep:
    """The lockstep stepper of a task whose batched transition model is exact over its
    observation (module docstring): each copy's state is its observation."""

    def __init__(self, model, environments: Sequence[Any]):
        self._model, self._tasks = model, [env.task for env in environments]
        self._clocked = hasattr(self._tasks[0], "clock_entries")
        self._states = np.zeros((len(environments), model.state_dim))

    def restart(self, i: int, observation: np.ndarray) -> None:
        """Copy i starts an episode at `observation`."""
        self._states[i] = observation

    def step(self, actions: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(next observations (N, d), rewards (N,), terminal flags (N,)); `steps` (N,) is each
        copy's count of control steps in its episode after this one."""
        next_states, reward, terminal = self._model.step(self._states, actions)
        if self._clocked:
            for i, (task, step) in enumerate(zip(self._tasks, steps.tolist())):
                for column, value in task.clock_entries(step).items():
                    next_states[i, column] = value
        self._states = next_states.copy()
        return next_states, reward, terminal


class VectorEnv:
    """N copies of `domain/task` in lockstep (module docstring).

    Args:
      domain, task: as for `rlbench.suite.load`.
      seeds: one seed per copy (ints); N = len(seeds).
      task_kwargs: task options shared by every copy (not `random`: that is the seed).
      batched: "auto" (batched where possible), True (batched, or a ValueError saying why not),
        False (always per copy).
    """

    def __init__(self, domain: str, task: str, seeds: Sequence[int],
                 task_kwargs: Mapping[str, Any] | None = None, batched: bool | str = "auto"):
        if batched not in BATCHED_MODES:
            raise ValueError(f"batched: {batched!r} is not allowed; allowed: {list(BATCHED_MODES)}")
        options = dict(task_kwargs or {})
        if "random" in options:
            raise ValueError("task_kwargs: 'random' is not allowed; each copy's seed comes from seeds")
        self.domain, self.task_name, self._options, self._batched = domain, task, options, batched
        self.seed(seeds)

    def seed(self, seeds: Sequence[int]) -> None:
        """(Re)builds the copies, copy i from seeds[i]: everything restarts as if the VectorEnv
        had been built with these seeds (a task's episode counters too); call reset() next."""
        seeds = [int(s) for s in seeds]
        if not seeds:
            raise ValueError("seeds: give at least one seed (one copy per seed)")
        domain, task = self.domain, self.task_name
        self.seeds = tuple(seeds)
        with shared_models():   # one compiled model, one MjData per copy
            self.envs = [suite.load(domain, task, {**self._options, "random": seed}) for seed in seeds]
        self.problem = describe(self.envs[0])
        lockstep, why_not = self._lockstep() if self._batched else (None, None)
        if self._batched is True and lockstep is None:
            raise ValueError(f"batched: {domain}/{task} cannot be stepped batched: {why_not}")
        self._stepper = lockstep
        # dm_control's own time limit in control steps (a float; the episode ends at count >= limit)
        self._step_limit = self.envs[0]._step_limit if lockstep is not None else None
        self._steps = np.zeros(len(seeds), dtype=np.int64)
        self._observation: np.ndarray | None = None

    def _lockstep(self):
        """(the copies' lockstep stepper, None) when the batch can be stepped exactly, else (None, why)."""
        if not hasattr(self.envs[0], "physics"):
            return None, "a discrete MDP has no physics to batch"
        hook = getattr(self.envs[0].task, "lockstep", None)
        if hook is not None:
            return hook(self.envs), None
        if self.problem.model is None:
            return None, "the task has neither a lockstep stepper nor a batched transition model"
        return TransitionLockstep(self.problem.model, self.envs), None

    # --- properties ---------------------------------------------------------------------------
    @property
    def num_envs(self) -> int:
        return len(self.envs)

    @property
    def batched(self) -> bool:
        """Whether the physics runs batched (else each copy steps its own Environment)."""
        return self._stepper is not None

    def observation_spec(self):
        """The flat observation's spec of one copy (a DiscreteArray for an MDP)."""
        return self.problem.observation_spec

    def action_spec(self):
        """The action spec of one copy; `step` takes (N, *shape) actions."""
        return self.problem.action_spec

    # --- the loop -----------------------------------------------------------------------------
    def _reset_copy(self, i: int, auto: bool = False):
        """Copy i's new episode (its first observation); `auto`: an auto-reset inside `step`."""
        self._steps[i] = 0
        next_start = getattr(self._stepper, "next_start", None) if auto else None
        observation = next_start(i) if next_start is not None else None
        if observation is None:
            observation = flatten(self.envs[i].reset().observation)
            if self._stepper is not None:
                self._stepper.restart(i, observation)
        return observation

    def reset(self) -> np.ndarray:
        """Starts a new episode in every copy; their first observations (N, d) (or (N,) states)."""
        self._observation = np.array([self._reset_copy(i) for i in range(self.num_envs)])
        return self._observation.copy()

    def step(self, actions) -> VectorStep:
        """One control step of every copy under `actions` (N, *action shape); auto-resets the
        copies whose episode ends (module docstring). Raises dm_control's PhysicsError when
        MuJoCo flags a diverged simulation."""
        if self._observation is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions)
        shape = (self.num_envs, *self.action_spec().shape)
        if actions.shape != shape:
            raise ValueError(f"actions must have shape {shape} (one row per copy), got {actions.shape}")
        if self._stepper is not None:
            self._steps += 1
            next_observation, reward, terminal = self._stepper.step(actions, self._steps)
            truncated = self._steps >= self._step_limit
            terminated = terminal & ~truncated
        else:
            next_observation, reward, terminated, truncated = self._step_each(actions)
        observation = next_observation.copy()
        for i in np.flatnonzero(terminated | truncated):
            observation[i] = self._reset_copy(i, auto=True)
        self._observation = observation
        return VectorStep(observation.copy(), next_observation, reward, terminated, truncated)

    def _step_each(self, actions: np.ndarray) -> tuple[np.ndarray, ...]:
        """The per-copy fallback: each copy's own Environment.step."""
        steps = [env.step(action) for env, action in zip(self.envs, actions)]
        last = np.array([s.last() for s in steps])
        terminated = last & np.array([s.discount == 0.0 for s in steps])
        return (np.array([flatten(s.observation) for s in steps]),
                np.array([float(s.reward) for s in steps]), terminated, last & ~terminated)
