"""One-step temporal-difference learners: Q-learning (off-policy) and SARSA (on-policy).

Both update Q(x_k, u_k) <- Q + alpha [r_{k+1} + gamma B - Q(x_k, u_k)], with the bootstrap
B = max_u' Q(x_{k+1}, u') (Q-learning) or B = Q(x_{k+1}, u_{k+1}) for the action SARSA takes
next; B = 0 when x_{k+1} is terminal (a time-limit cut is not terminal: it bootstraps).
"""
from __future__ import annotations

import numpy as np

from controllers.base import Transition, TransitionBatch
from controllers.registry import register
from controllers.tabular.batch import move_toward_targets
from controllers.tabular.online import GreedyBootstrap, OnlineLearner, OnPolicyBootstrap


class OneStepLearner(OnlineLearner):
    """The shared one-step update; a bootstrap mixin says what B is."""

    def update(self, transition: Transition) -> dict[str, float]:
        state, action, next_state = self.count_visit(transition)
        plan = self.needs_next_action and not transition.terminal
        next_action = self.plan_next_action(next_state) if plan else None
        delta = self.td_error(state, action, transition.reward, next_state, transition.terminal, next_action)
        self.q[state, action] += self.alpha(self.visits[state, action]) * delta
        return {"td_error": float(delta)}


@register("q_learning")
class QLearning(GreedyBootstrap, OneStepLearner):
    """Watkins' Q-learning: bootstrap on max_u' Q(x_{k+1}, u')."""

    def update_batch(self, batch: TransitionBatch) -> dict[str, float]:
        """N transitions at once (`controllers.tabular.batch`): every target from the Q before
        the batch, r + gamma max_u' Q(x', u') (r at a terminal x'), each pair moved by the
        grouped update with the learning rate of its visit count after the batch. Equals N
        sequential `update`s except through pairs repeated in the batch, or whose update
        changes another transition's max_u' Q(x', u'); a batch of one equals `update`."""
        states, actions = np.asarray(batch.observations, np.int64), np.asarray(batch.actions, np.int64)
        np.add.at(self.visits, (states, actions), 1)
        self.steps += len(batch)
        next_values = self.q[np.asarray(batch.next_observations, np.int64)].max(axis=1)
        targets = batch.rewards + self.gamma * np.where(batch.terminals, 0.0, next_values)
        deltas = targets - self.q[states, actions]
        move_toward_targets(self.q, states, actions, targets, lambda pairs: self.alpha(self.visits.reshape(-1)[pairs]))
        return {"td_error": float(np.mean(deltas))}


@register("sarsa")
class Sarsa(OnPolicyBootstrap, OneStepLearner):
    """SARSA: bootstrap on Q(x_{k+1}, u_{k+1}), u_{k+1} chosen by the exploration policy now."""
