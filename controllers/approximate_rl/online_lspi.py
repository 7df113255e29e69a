"""Online least-squares policy iteration (Busoniu, Ernst, De Schutter & Babuska, ACC 2010).

While interacting, every transition (x, u, r, x') updates the LSTD-Q statistics with the policy
greedy in the current parameters:
    A <- A + phi(x, u) [phi(x, u) - gamma c phi(x', h(x'))]',   b <- b + phi(x, u) r,
starting from A = ridge I (which keeps A invertible early on), and every `update_every`
transitions the parameters are re-solved, theta = A^-1 b: an optimistic policy improvement after
only a few samples. Exploration decays over time (epsilon-greedy with a per-step Schedule; the
toolbox decays it once per simulated second).

A^-1 is kept directly, by the Sherman-Morrison formula for the rank-one update A + p q' with
p = phi(x, u), q = phi(x, u) - gamma c phi(x', h(x')) (the toolbox's 'recinv' mode, starting
from (ridge I)^-1): O(n^2) numpy work per transition using p's sparsity, and theta = A^-1 b is a
matrix-vector product, so no factorisation ever runs while interacting (on a loaded 2-core
machine a multi-threaded LAPACK solve can stall for tens of milliseconds). A^-1 is dense,
(n_features M)^2: for small bases such as the lectures' 11x11 RBFs with 3 actions (363 unknowns).

`mirror: true` learns every transition twice: as it came and as its mirror image
(-x, -u, r, -x'), each with its own greedy next action. The mirror image is a true transition of
a system whose dynamics are odd and whose reward is even, f(-x, -u) = -f(x, u) and
rho(-x, -u) = rho(x, u) (a pendulum about upright with a symmetric cost), so the statistics are
those of twice the interaction, balanced between the two directions, and Q(-x, -u) and Q(x, u)
are estimated from the same samples; it needs an action set symmetric about 0.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from pydantic import Field

from controllers.approximate_rl.discrete_q import ApproximateParams, DiscreteQController
from controllers.approximate_rl.lspi import DENSE_LIMIT
from controllers.approximate_rl.qfunctions import LinearQ
from controllers.approximators import LinearBasisConfig, RBFConfig
from controllers.base import Transition
from controllers.exploration import EpsilonGreedy, Exploration
from controllers.registry import register
from controllers.schedules import Schedule


class OnlineLSPIParams(ApproximateParams):
    """approximator: the linear basis (11x11 RBFs in the lectures); update_every: transitions
    between policy improvements (K_theta); ridge: A's initial diagonal; exploration: decaying;
    mirror: also learn each transition's mirror image (module docstring)."""

    approximator: LinearBasisConfig = RBFConfig(centres=[11, 11])
    update_every: int = Field(10, ge=1)
    ridge: float = Field(1e-3, gt=0.0)
    exploration: Exploration = EpsilonGreedy(epsilon=Schedule(start=1.0, decay=0.99995, per="step"))
    mirror: bool = False


@register("online_lspi")
class OnlineLSPI(DiscreteQController):
    Params = OnlineLSPIParams
    learns = True

    def __init__(self, params: OnlineLSPIParams, problem, rng):
        super().__init__(params, problem, rng)
        self.exploration = params.exploration
        self.q = LinearQ(params.approximator.build(self.box), len(self.actions))
        unknowns = self.q.theta.size
        if unknowns > DENSE_LIMIT:
            raise ValueError(f"approximator: online LSPI keeps a dense A with (features x actions)^2 entries; "
                             f"{unknowns} unknowns exceed the limit of {DENSE_LIMIT}: use a smaller basis")
        self.a_inverse = np.eye(unknowns) / params.ridge
        self.b = np.zeros(unknowns)
        self.mirrored_action = self.actions.mirrored() if params.mirror else None   # the index of -u_j, per j

    def update(self, transition: Transition) -> dict[str, float]:
        x = np.asarray(transition.observation, dtype=np.float64)
        x_next = np.asarray(transition.next_observation, dtype=np.float64)
        action = self.actions.index_of(transition.action)
        pairs = [(x, action, x_next)]
        if self.params.mirror:
            pairs.append((-x, int(self.mirrored_action[action]), -x_next))
        for state, action_index, next_state in pairs:
            self._learn(state, action_index, transition.reward, next_state, transition.terminal)
        self.steps += 1
        figures = {}
        if self.steps % self.params.update_every == 0:
            new_theta = np.einsum("ij,j->i", self.a_inverse, self.b).reshape(self.q.theta.shape)
            figures["theta_change"] = float(np.linalg.norm(new_theta - self.q.theta))
            self.q.theta = new_theta
            self.check_finite("after a policy improvement")
        return figures

    def _learn(self, state: np.ndarray, action: int, reward: float, next_state: np.ndarray, terminal: bool) -> None:
        """A^-1 and b after the sample (x, u_action, r, x') with the greedy next action h(x')."""
        m = len(self.actions)
        features = self.q.basis.features(np.stack([state, next_state]))
        next_action = int(np.argmax(features.take([1]).dot(self.q.theta)[0]))
        rows = features.indices[0] * m + action
        next_columns = features.indices[1] * m + next_action
        weights = features.weights[0]
        next_weights = (0.0 if terminal else self.gamma) * features.weights[1]
        self._rank_one_update(rows, weights, next_columns, next_weights)
        np.add.at(self.b, rows, weights * reward)

    def _rank_one_update(self, rows, weights, next_columns, next_weights) -> None:
        """A^-1 <- (A + p q')^-1, p = sum weights e_rows, q = p - sum next_weights e_next_columns."""
        inv = self.a_inverse
        inv_p = np.einsum("ik,k->i", inv[:, rows], weights)                                # A^-1 p
        q_inv = (np.einsum("k,kj->j", weights, inv[rows, :])
                 - np.einsum("k,kj->j", next_weights, inv[next_columns, :]))              # q' A^-1
        denominator = 1.0 + float(np.dot(q_inv[rows], weights))                           # 1 + q' A^-1 p
        inv -= np.multiply.outer(inv_p, q_inv / denominator)

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "a_inverse": self.a_inverse.copy(), "b": self.b.copy()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        super().load_state_dict(state)
        self.a_inverse, self.b = np.array(state["a_inverse"]), np.array(state["b"])
