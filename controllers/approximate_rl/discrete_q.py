"""The base of the approximate learners: a greedy Q-controller over a discrete action set
(`controllers.actions`) and a state box, with the Q-slice and policy pictures.

Every learner here acts on M discrete actions and keeps Q(x, u_j) for j = 1..M; `act` returns
the spec's action of argmax_j Q(x, u_j) (explored when asked). Observations are the task's flat
state vectors (the `TransitionModel` state, fully observed tasks).
"""
from __future__ import annotations

from typing import Any, ClassVar, Mapping

import numpy as np
from pydantic import Field, model_validator

from controllers.actions import ActionGridConfig, ActionSet
from controllers.approximators import Box
from controllers.base import LearnerDiverged, Params, Problem, Snapshot
from controllers.exploration import greedy
from controllers.greedy_q import GreedyQController


class BoxConfig(Params):
    """An explicit state box (default: the task model's `state_low/high/periodic`)."""

    low: list[float]
    high: list[float]
    periodic: list[bool]


class ApproximateParams(Params):
    """Settings every approximate learner has.

    gamma: the discount, None = the task's. actions: the discretisation of the action spec.
    box: the state region the approximator covers, None = the task model's box.
    snapshot_axes: the two observation names drawn in the Q-slice and policy pictures (the other
    state entries are held at 0); None = the first two state dimensions.
    """

    gamma: float | None = Field(None, ge=0.0, lt=1.0)
    actions: ActionGridConfig = ActionGridConfig()
    box: BoxConfig | None = None
    snapshot_axes: tuple[str, str] | None = None

    @model_validator(mode="after")
    def _distinct_axes(self):
        if self.snapshot_axes is not None and self.snapshot_axes[0] == self.snapshot_axes[1]:
            raise ValueError(f"snapshot_axes: need two different observation names, got {self.snapshot_axes}")
        return self


def resolve_box(params: ApproximateParams, problem: Problem) -> Box:
    """params.box, else the problem model's state box; a clear error when neither exists."""
    if params.box is not None:
        return Box(params.box.low, params.box.high, params.box.periodic)
    if problem.model is None or not hasattr(problem.model, "state_low"):
        raise ValueError("box: the task has no transition model with a state box; give controller.params.box "
                         "{low: [...], high: [...], periodic: [...]}")
    return Box.of_model(problem.model)


class DiscreteQController(GreedyQController):
    """A controller greedy in Q(x, u_j) over a discrete action set, with Q pictures.

    Subclasses set `self.q`, a Q-function (`controllers.approximate_rl.qfunctions`: `values(states)
    -> (N, M)`, `state_dict`, `load_state_dict`), and may set `exploration` (a
    `controllers.exploration` config) for exploring acts; `steps`/`trials` count learning steps
    and finished training episodes for the schedules.
    """

    Params: ClassVar[type[Params]] = ApproximateParams
    _inputs: np.ndarray | None = None   # positions of the learner's state in the observation (`inputs_problem`)

    def __init__(self, params: ApproximateParams, problem: Problem, rng: np.random.Generator):
        super().__init__(params, problem, rng)
        self.box = resolve_box(params, problem)
        self.actions = ActionSet.for_spec(problem.action_spec, params.actions)
        self.exploration = None
        self.steps = 0
        self.trials = 0

    def state_of(self, observations) -> np.ndarray:
        """The learner's state x of an observation (d,) or of a batch (N, d): its `inputs`
        entries, or all of it."""
        observations = np.asarray(observations, dtype=np.float64)
        return observations if self._inputs is None else observations[..., self._inputs]

    def q_values(self, states: np.ndarray) -> np.ndarray:
        """Q(x, u_j) for a batch of states, shape (N, M), in the task's reward units: the
        greedy policy's."""
        return self.q.values(states)

    def behaviour_q_values(self, states: np.ndarray) -> np.ndarray:
        """The Q-values the exploring (behaviour) policy acts on: `q_values`, unless the greedy
        policy is an average of the learned parameters (`ERQLearning`'s `policy_average`)."""
        return self.q_values(states)

    def action_of(self, index: int):
        return self.actions.action(index)

    def policy_values(self, states: np.ndarray) -> np.ndarray:
        """The (greedy) policy's actions for a batch of states, (N, action_dim) in the spec's units."""
        return self.actions.values[self.greedy_indices(states)]

    def check_finite(self, when: str, changed_only: bool = False) -> None:
        """Raise `LearnerDiverged` when any parameter of the Q-function is inf or NaN; with
        `changed_only`, check only those its last step changed (`LinearQ.changed_finite`: the
        same answer when every step is checked, as an online learner's are)."""
        if not (self.q.changed_finite() if changed_only else self.q.finite()):
            raise LearnerDiverged(f"{type(self).__name__}: the Q-function's parameters became non-finite {when} "
                                  f"(learning step {self.steps}, trial {self.trials}): learning diverged; "
                                  f"lower the learning rate or check the TD update")

    def finite_q_values(self, states: np.ndarray, behaviour: bool = False) -> np.ndarray:
        """`q_values` (with `behaviour`: `behaviour_q_values`) of learner states (N, d), or
        `LearnerDiverged` when any is inf or NaN."""
        q = self.behaviour_q_values(states) if behaviour else self.q_values(states)
        if not np.isfinite(q).all():
            raise LearnerDiverged(f"{type(self).__name__}: non-finite Q-values at states {states.tolist()} "
                                  f"(learning step {self.steps}): learning diverged")
        return q

    def action_index(self, state, explore: bool) -> int:
        """The action index at one learner state: greedy, or the exploration policy's."""
        states = np.asarray(state, dtype=np.float64)[None, :]
        if explore and self.exploration is not None:
            q = self.finite_q_values(states, behaviour=True)[0]
            return int(self.exploration.select(q, self.steps, self.trials, self.rng))
        return int(greedy(self.finite_q_values(states)[0]))

    def act(self, observation, explore: bool):
        return self.action_of(self.action_index(self.state_of(observation), explore))

    def end_episode(self) -> dict[str, float]:
        self.trials += 1
        if self.exploration is None:
            return {}
        return {self.exploration.rate_name: self.exploration.rate(self.steps, self.trials)}

    # --- pictures ---------------------------------------------------------------------------
    def snapshot_axes(self) -> tuple[int, int]:
        names = self.params.snapshot_axes
        if names is None:
            return 0, 1
        return self.problem.index(names[0]), self.problem.index(names[1])

    def snapshots(self, resolution: int = 81) -> dict[str, Snapshot]:
        """Q(x, u_mid) and the greedy policy over the two snapshot axes, other entries at 0."""
        ix, iy = self.snapshot_axes()
        xs = np.linspace(self.box.low[ix], self.box.high[ix], resolution)
        ys = np.linspace(self.box.low[iy], self.box.high[iy], resolution)
        grid_y, grid_x = np.meshgrid(ys, xs, indexing="ij")
        states = np.zeros((grid_x.size, self.box.dim))
        states[:, ix], states[:, iy] = grid_x.ravel(), grid_y.ravel()
        q = self.q_values(self.box.fold(states))
        middle = self.actions.middle()
        names = self.problem.observation_names or tuple(f"x{d}" for d in range(self.box.dim))
        u_mid = ", ".join(f"{u:.3g}" for u in np.atleast_1d(self.actions.values[middle]))
        policy = self.policy_values(self.box.fold(states))[:, 0].reshape(resolution, resolution)
        common = dict(x_axis=xs, y_axis=ys, x_label=names[ix], y_label=names[iy])
        held = "other state entries held at 0" if self.box.dim > 2 else "the whole state"
        return {
            "q_slice": Snapshot(values=q[:, middle].reshape(resolution, resolution),
                                title=f"Q(state, u = {u_mid}), {held}", kind="value", **common),
            "policy": Snapshot(values=policy, title=f"greedy action h(state), {held}", kind="policy", **common),
        }

    # --- persistence ------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "steps": self.steps, "trials": self.trials, "q": self.q.state_dict()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        super().load_state_dict(state)
        self.steps, self.trials = int(state["steps"]), int(state["trials"])
        self.q.load_state_dict(state["q"])
