"""Approximate Q-learning with experience replay (Adam, Busoniu & Babuska 2012; the lectures).

After every environment step the transition joins a bounded database (oldest overwritten), and
the learner applies the gradient Q-learning update (`controllers.approximate_rl.qfunctions`) to a
batch of the new transition plus `replays_per_step` stored ones drawn uniformly or by priority.
The batch is updated at once from the same parameters: the lectures' n sequential replays as one
vectorised step. With `update_every: K` the learner collects K real transitions (and at the
end of every episode, however many it holds) and updates them with K x `replays_per_step`
replayed ones in one such step: one sparse step per K real transitions instead of per
transition, the per-step numpy overhead shared by K (`overlap: compounded` keeps a crowded
parameter's step what sequential steps would take). A linear basis' features of the database
are computed once per stored transition (`replay.FeatureCache`). With `n_step: n` a replayed
transition's target is its n-step return from the database (`ReplayBuffer.n_step`); with `double_q` it
bootstraps from the target parameters at the action the current ones choose; with
`advantage_learning: kappa` the target is advantage learning's, which widens the gaps between
the actions' values by 1 / (1 - kappa) and keeps the greedy policy (`qfunctions`). With
`factored_actions` a Q-function over a grid of several action dimensions is a sum of one
column per value of each dimension (`qfunctions.FactoredLinearQ`; a network's outputs likewise,
`network.QNetwork`): the walker's 343 voltage triples share 21 columns. With a linear basis
(triangular, RBF, tiles) this is approximate Q-learning with ER; with `approximator: {kind:
network}` and a target network it is DQN (Mnih et al. 2015). `act_batch` and `update_batch`
take N environment copies in lockstep (`rlbench.vector`): their N new transitions and N x n
replays in one step. A TD error far beyond any discounted return
(`DIVERGENCE_FACTOR`) raises `LearnerDiverged` before Q overflows. `inputs` and `teacher` are
`linear_sarsa_lambda`'s (`controllers.approximate_rl.teaching.Teaching`): a teacher's demonstrations
fill the database first and are replayed off-policy like the learner's own transitions. With
`mirror` (the signs of the state's entries under a mirror symmetry of the task) every transition
is also learned as its mirror image (signs x, -u, r, signs x'): a true transition where the
dynamics and the reward are symmetric, as online LSPI's `mirror` is for odd dynamics. With
`policy_average: tau` the greedy policy (evaluations, the delivered policy, the pictures) is
greedy in an exponential (Polyak) average of the learned parameters, moved by 1 - (1 - tau)^k
after every TD step that learns k real transitions (so an average over about 1/tau transitions,
whatever `update_every`), while exploring acts follow the learned parameters themselves.

Acting: epsilon-greedy (or softmax) over the discrete actions, the rate constant or scheduled
per step or per trial (`controllers.exploration`, `controllers.schedules`). `reward_scale`
multiplies the rewards before learning (a network learns Q-values of order 1 better than of
order 1e3); `q_values` reports Q in the task's reward units.
"""
from __future__ import annotations

from typing import Any, Literal, Mapping

import numpy as np
from pydantic import Field, model_validator

from controllers.approximate_rl.discrete_q import ApproximateParams, DiscreteQController
from controllers.approximate_rl.teaching import TeacherConfig, Teaching, inputs_problem
from controllers.approximate_rl.qfunctions import FactoredLinearQ, LinearQ
from controllers.approximate_rl.replay import FeatureCache, ReplayBuffer
from controllers.approximators import NetworkConfig, QApproximatorConfig
from controllers.base import LearnerDiverged, Transition, TransitionBatch
from controllers.exploration import EpsilonGreedy, Exploration
from controllers.registry import register
from controllers.schedules import Schedule, scalar_value

DIVERGENCE_FACTOR = 10.0   # TD errors beyond this many times max|r| / (1 - gamma) mean divergence
FEATURE_CACHE_BYTES = 256 * 2**20   # a linear basis' features of the database are cached up to this size
HELD = ("observations", "actions", "rewards", "next_observations", "terminals")   # transitions not yet learned


class ERQLearningParams(ApproximateParams):
    """approximator: a linear basis or a network. learning_rate: alpha of the gradient step
    (the Adam step size for a network), constant or a Schedule. replays_per_step: stored
    transitions replayed per step (n). buffer_size: the database bound. sampling: uniform or
    prioritized (priority_exponent a, importance_exponent b). target_update_every: steps between
    copies of the target parameters (0: bootstrap from the current ones). warmup_steps: steps
    before replay starts. update_every: real transitions collected before one batched step learns
    them and their replays (1: after every step; pending ones are also learned when an episode
    ends). overlap: how a linear Q-function's parameter shared by several samples of one batch
    steps ("mean" of their proposals, or "compounded" as sequential steps would;
    `controllers.approximate_rl.qfunctions`). n_step: each replayed transition's target sums
    the rewards of up to n stored steps and bootstraps from the state n steps on
    (`ReplayBuffer.n_step`; 1: the one-step target). double_q: bootstrap by double Q-learning,
    the target copy's value at the action the current parameters choose (a linear basis,
    `LinearQ`, or a network, `network_q.NetworkQ`); needs a target copy. advantage_learning:
    kappa in [0, 1), advantage learning's target (0: Q-learning's; Bellemare et al. use 0.9).
    factored_actions: Q(x, u) as the sum over the action's dimensions of a column per value
    (a linear basis: `FactoredLinearQ`; a network: one output per value, `QNetwork`'s
    components; needs a grid over two or more action dimensions). huber_delta: the
    network loss' quadratic region (scaled reward units). mirror: one sign (+1 or -1) per entry of
    the learner's state, in its order, under a mirror symmetry that also flips the action's sign
    (the goalkeeper about its centre line: ball_y, ball_vy and the keeper's angle and rate flip);
    every transition then joins the database with its mirror image right after it, each with its
    replays (None: off). Needs actions symmetric about 0.
    inputs: the observation entries (by name) that form the learner's state (default: all; `box`
    and `snapshot_axes` refer to them). teacher: a controller followed in the first training
    episodes (its transitions fill the database), as in `linear_sarsa_lambda`. policy_average:
    tau, the weight per real transition of the exponential average of the parameters that the
    greedy policy reads (None: the greedy policy reads the learned parameters)."""

    approximator: QApproximatorConfig
    learning_rate: float | Schedule = 0.1
    exploration: Exploration = EpsilonGreedy(epsilon=0.1)
    replays_per_step: int = Field(10, ge=0)
    buffer_size: int = Field(50_000, ge=1)
    sampling: Literal["uniform", "prioritized"] = "uniform"
    priority_exponent: float = Field(0.6, ge=0.0)
    importance_exponent: float = Field(0.4, ge=0.0, le=1.0)
    target_update_every: int = Field(0, ge=0)
    warmup_steps: int = Field(0, ge=0)
    update_every: int = Field(1, ge=1)
    n_step: int = Field(1, ge=1)
    overlap: Literal["mean", "compounded"] = "mean"
    double_q: bool = False
    advantage_learning: float = Field(0.0, ge=0.0, lt=1.0)
    factored_actions: bool = False
    reward_scale: float = Field(1.0, gt=0.0)
    huber_delta: float = Field(1.0, gt=0.0)
    normalised_step: bool = False
    mirror: list[float] | None = None
    inputs: list[str] | None = None
    teacher: TeacherConfig | None = None
    policy_average: float | None = Field(None, gt=0.0, le=1.0)

    @model_validator(mode="after")
    def _positive_rate(self):
        start = self.learning_rate.start if isinstance(self.learning_rate, Schedule) else self.learning_rate
        if not 0.0 < start <= 1.0:
            raise ValueError(f"learning_rate must lie in (0, 1], got {start}")
        if self.overlap != "mean" and isinstance(self.approximator, NetworkConfig):
            raise ValueError("overlap: a network's Adam step has no shared-parameter rule; only linear bases take "
                             f"overlap {self.overlap!r}")
        if self.double_q and not self.target_update_every:
            raise ValueError("double_q: needs a target copy (target_update_every >= 1)")
        if self.mirror is not None and any(sign not in (-1.0, 1.0) for sign in self.mirror):
            raise ValueError(f"mirror: each sign must be +1 or -1, got {self.mirror}")
        return self


@register("er_q_learning_approx")
class ERQLearning(Teaching, DiscreteQController):
    Params = ERQLearningParams
    learns = True

    def __init__(self, params: ERQLearningParams, problem, rng):
        learner_problem, self._inputs = inputs_problem(problem, params.inputs)
        super().__init__(params, learner_problem, rng)
        if self.box.dim != learner_problem.observation_spec.shape[0]:
            raise ValueError(f"box: {self.box.dim} dimensions, but the learner's state has "
                             f"{learner_problem.observation_spec.shape[0]} entries {list(learner_problem.observation_names)}")
        self.build_teacher(params.teacher, problem, rng)   # the whole observation
        self.exploration = params.exploration
        m = len(self.actions)
        components = None
        if params.factored_actions:
            components = self.actions.components
            if components is None or components.shape[1] < 2:
                raise ValueError("factored_actions: needs the actions as a grid over two or more action dimensions, "
                                 f"got {m} actions of {self.actions.values.shape[1]} dimension(s)")
        if isinstance(params.approximator, NetworkConfig):
            # torch, loaded only for a network
            from controllers.approximate_rl.network_q import NetworkQ

            self.q = NetworkQ(self.box, m, params.approximator, int(rng.integers(2**31)),
                              scalar_value(params.learning_rate, 0, 0), params.huber_delta,
                              params.double_q, params.advantage_learning, components)
        elif components is not None:
            self.q = FactoredLinearQ(params.approximator.build(self.box), components, params.normalised_step,
                                     params.overlap, params.double_q, params.advantage_learning)
        else:
            self.q = LinearQ(params.approximator.build(self.box), m, params.normalised_step, params.overlap,
                             params.double_q, params.advantage_learning)
        if params.target_update_every:
            self.q.keep_target()
        if params.policy_average is not None:
            self.q.keep_average()
        self.buffer = ReplayBuffer(params.buffer_size, self.box.dim)
        self._mirror = self._mirror_signs(params.mirror, problem)
        self.cache = self._feature_cache()
        self.reward_bound = 0.0      # max |r| seen (scaled), for the divergence check
        self._pending: list[tuple] = []   # (observations, actions, rewards, next_observations, terminals) not yet learned
        self._pending_count = 0
        self._stride = 1                  # transitions per arrival: N copies in lockstep store N per step
        self._figures: dict[str, float] = {}

    def q_values(self, states: np.ndarray) -> np.ndarray:
        return self.q.values(states, averaged=self.params.policy_average is not None) / self.params.reward_scale

    def behaviour_q_values(self, states: np.ndarray) -> np.ndarray:
        return self.q.values(states) / self.params.reward_scale

    def act(self, observation, explore: bool):
        """The teacher's action while teaching (exploring episodes only), else greedy or exploring in Q."""
        if explore and self.teaching():
            return self.actions.action(self.teacher_index(observation))
        return super().act(observation, explore)

    def act_batch(self, observations: np.ndarray, explore: bool) -> np.ndarray:
        """The actions for N copies' observations (N, d): greedy, or the exploration policy's
        (drawn for the whole batch at once); (N, action_dim) values ((N,) indices for a discrete spec)."""
        if explore and self.teaching():
            raise ValueError("act_batch: a teacher acts on one environment at a time; teach with a single env")
        states = self.state_of(observations)
        if explore:
            indices = self.exploration.select(self.finite_q_values(states, behaviour=True), self.steps, self.trials,
                                              self.rng)
        else:
            indices = np.argmax(self.finite_q_values(states), axis=1)
        return self.actions.actions_at(np.atleast_1d(indices))

    def update(self, transition: Transition) -> dict[str, float]:
        """Learn from one transition: `update_batch` of a batch of one."""
        return self._collect((np.asarray(transition.observation, dtype=np.float64)[None, :],
                              np.asarray(transition.action)[None, ...], np.array([transition.reward]),
                              np.asarray(transition.next_observation, dtype=np.float64)[None, :],
                              np.array([transition.terminal])))

    def update_batch(self, batch: TransitionBatch) -> dict[str, float]:
        """Learn from N transitions at once (N environment copies in lockstep): all join the
        database, and one TD step updates them together with N x `replays_per_step` replayed
        ones, so the replays per collected transition stay as configured. The step and target
        counters advance by N. A batch of one is the single-environment update, bit for bit.
        With `update_every` K > 1 the transitions wait until K have arrived (or the episode
        ends) and are learned together. Returns the mean |TD error| of the newest transitions
        of the latest learned batch (task reward units; {} before the first)."""
        return self._collect((batch.observations, batch.actions, batch.rewards, batch.next_observations,
                              batch.terminals))

    def _mirror_signs(self, mirror: list[float] | None, problem) -> np.ndarray | None:
        """The whole observation's signs under `mirror` (1 where the learner does not read it), or None."""
        if mirror is None:
            return None
        if len(mirror) != self.box.dim:
            raise ValueError(f"mirror: {len(mirror)} signs, but the learner's state has {self.box.dim} entries")
        self.actions.mirrored()   # raises unless the actions are symmetric about 0
        signs = np.ones(problem.observation_spec.shape[0])
        signs[slice(None) if self._inputs is None else self._inputs] = mirror
        return signs

    def _collect(self, arrays: tuple) -> dict[str, float]:
        """Hold a batch of transitions (with their mirror images after them, with `mirror`);
        learn what is held once `update_every` real ones have arrived."""
        real = len(arrays[2])
        if self._mirror is not None:
            observations, actions, rewards, next_observations, terminals = arrays
            images = (observations * self._mirror, -np.asarray(actions), rewards, next_observations * self._mirror,
                      terminals)
            arrays = tuple(np.concatenate([np.asarray(a), np.asarray(b)]) for a, b in zip(arrays, images))
        self._pending.append(arrays)
        self._stride = len(arrays[2])       # a copy's next transition (or its image's) this many slots on
        self._pending_count += real
        if self._pending_count >= self.params.update_every:
            self._learn_pending()
        return self._figures

    def _learn_pending(self) -> None:
        """The held transitions join the database and take one TD step with their replays."""
        if not self._pending:
            return
        observations, actions, rewards, next_observations, terminals = self._held()
        self._pending, self._pending_count = [], 0
        p = self.params
        n = len(rewards)
        real = n if self._mirror is None else n // 2
        rewards = p.reward_scale * np.asarray(rewards, dtype=np.float64)
        self.reward_bound = max(self.reward_bound, float(np.abs(rewards).max()))
        newest = self.buffer.add(self.state_of(observations), self.actions.indices_of(actions),
                                 rewards, self.state_of(next_observations), terminals)
        self._cache_features(newest)
        slots, weights = self._draw(newest)
        states, actions = self.buffer.states[slots], self.buffer.actions[slots]
        returns, last, discounts = self.buffer.n_step(slots, p.n_step, self.gamma, self._stride)
        alpha = scalar_value(p.learning_rate, self.steps, self.trials)
        # the discount is in `discounts` (gamma^m c per sample), hence gamma 1 below: bitwise the
        # one-step update when n_step is 1
        if self.cache is None:
            delta = self.q.step(states, actions, returns, self.buffer.next_states[last], discounts, 1.0, alpha, weights)
        else:
            phi, phi_next = self.cache.take(slots, last)
            delta = self.q.step_features(phi, actions, returns, phi_next, discounts, 1.0, alpha, weights)
        self.check_finite("after a replay update", changed_only=True)
        self._check_bounded(delta)
        if p.sampling == "prioritized":
            self.buffer.set_priorities(slots, delta)
        if p.policy_average is not None:
            self.q.update_average(1.0 - (1.0 - p.policy_average) ** real)
        before, self.steps = self.steps, self.steps + real
        if p.target_update_every and self.steps // p.target_update_every > before // p.target_update_every:
            self.q.sync_target()
        self._figures = {"td_error": float(np.abs(delta[:n]).mean()) / p.reward_scale}

    def _feature_cache(self) -> FeatureCache | None:
        """A cache of the database's features for a linear basis, unless it would exceed
        FEATURE_CACHE_BYTES (a dense basis such as RBFs activates every feature); None for a
        network. Cached or not, every step is bitwise the same."""
        if not isinstance(self.q, LinearQ):
            return None
        width = self.q.basis.features(self.box.low[None, :]).indices.shape[1]
        if FeatureCache.nbytes(self.params.buffer_size, width) > FEATURE_CACHE_BYTES:
            return None
        return FeatureCache(self.params.buffer_size, width, self.q.basis.n_features)

    def _cache_features(self, slots: np.ndarray) -> None:
        """Cache the features of the stored transitions in `slots` (when there is a cache)."""
        if self.cache is not None and len(slots):
            self.cache.store(slots, self.q.basis.features(
                np.concatenate([self.buffer.states[slots], self.buffer.next_states[slots]])))

    def _held(self) -> tuple:
        """The held transitions as five arrays with a leading axis (observations, actions,
        rewards, next observations, terminals)."""
        parts = self._pending
        return parts[0] if len(parts) == 1 else tuple(np.concatenate(column) for column in zip(*parts))

    def _check_bounded(self, delta: np.ndarray) -> None:
        """Raise `LearnerDiverged` when a TD error exceeds DIVERGENCE_FACTOR x max|r| / (1 - gamma)
        (max|r|: the largest reward seen). Every discounted return is within max|r| / (1 - gamma),
        so TD errors far beyond it mean Q is running away, as off-policy bootstrapping with a
        linear basis can, long before it overflows to inf. Before any nonzero reward (the
        goalkeeper's shots pay only at their end) there is no scale yet: a network's initial
        Q-values give nonzero TD errors that mean nothing, and the check waits."""
        if self.reward_bound == 0.0:
            return
        limit = DIVERGENCE_FACTOR * self.reward_bound / (1.0 - self.gamma)
        largest = float(np.abs(delta).max())
        if largest > limit:
            raise LearnerDiverged(
                f"{type(self).__name__}: a TD error of {largest:.3g} exceeds {DIVERGENCE_FACTOR:g} x max|r| / "
                f"(1 - gamma) = {limit:.3g} (learning step {self.steps}, trial {self.trials}): Q is running away; "
                "use a target network (target_update_every) or a lower learning rate")

    def _draw(self, newest: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The batch: the newest transitions, then `replays_per_step` stored ones per newest one
        (after warm-up)."""
        p = self.params
        if p.replays_per_step == 0 or len(self.buffer) < max(p.warmup_steps, 1):
            return newest, None
        count = p.replays_per_step * len(newest)
        if p.sampling == "uniform":
            return np.concatenate([newest, self.buffer.sample_uniform(count, self.rng)]), None
        replayed, weights = self.buffer.sample_prioritized(count, self.rng, p.priority_exponent, p.importance_exponent)
        return np.concatenate([newest, replayed]), np.concatenate([np.ones(len(newest)), weights])

    def begin_episode(self) -> None:
        self.begin_teaching_episode()

    def end_episode(self) -> dict[str, float]:
        """Learns the held transitions (`update_every`), then closes the trial."""
        self._learn_pending()
        return {**super().end_episode(), **self.teaching_figures()}

    def state_dict(self) -> dict[str, Any]:
        held = dict(zip(HELD, self._held())) if self._pending else None
        return {**super().state_dict(), "buffer": self.buffer.state_dict(), "reward_bound": self.reward_bound,
                "held": held, **self.teacher_state()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        super().load_state_dict(state)
        self.load_teacher_state(state)
        self.buffer.load_state_dict(state["buffer"])
        self._cache_features(np.arange(len(self.buffer)))
        held = state.get("held")     # checkpoints from before update_every: none held
        self._pending = [] if held is None else [tuple(np.asarray(held[name]) for name in HELD)]
        self._pending_count = 0 if held is None else len(self._pending[0][2]) // (1 if self._mirror is None else 2)
        # checkpoints from before the divergence check: the largest reward still in the database
        self.reward_bound = float(state.get("reward_bound", np.abs(self.buffer.rewards[:len(self.buffer)]).max(initial=0.0)))
