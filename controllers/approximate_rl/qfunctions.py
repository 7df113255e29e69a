"""Q-functions over M discrete actions linear in a basis, with the (semi-)gradient TD step of
approximate Q-learning on a batch of transitions (the torch network's: `network_q.NetworkQ`).

For a batch (x_b, j_b, r_b, x'_b, c_b) the TD errors are
    delta_b = r_b + gamma c_b max_j' Q(x'_b, u_j'; theta^-) - Q(x_b, u_j_b; theta),
theta^- the target parameters (equal to theta unless a target copy is kept). With `double` (double
Q-learning, van Hasselt, Guez & Silver 2016) the bootstrap is Q(x'_b, u_j*; theta^-) at the action
j* = argmax_j' Q(x'_b, u_j'; theta) the current parameters choose: the max over noisy estimates
no longer picks the one most overestimated (without a target copy it is the plain max). With
`advantage` kappa in [0, 1) the target is advantage learning's (Baird 1999; Bellemare, Ostrovski,
Guez, Thomas & Munos 2016, "Increasing the action gap"):
    delta_b = r_b + gamma c_b max_j' Q(x'_b, u_j'; theta^-) - kappa (max_j Q(x_b, u_j; theta^-)
              - Q(x_b, u_j_b; theta^-)) - Q(x_b, u_j_b; theta).
Its fixed point keeps V* = max_j Q and the greedy policy and widens every action gap by 1 / (1 -
kappa): Q_AL = V* + (Q* - V*) / (1 - kappa). Where a short control period makes the actions'
values differ by little (the Furuta pendulum's arm near upright), approximation errors then
flip fewer greedy choices.

Linear Q: sample b proposes the step alpha w_b delta_b d_b on the parameters of action j_b, with
d_b = phi(x_b) (the gradient of Q(x_b, u_j_b)) or, with `normalised_step`, d_b = phi(x_b) /
||phi(x_b)||^2 (normalised LMS: Q(x_b, u_j_b) itself moves by exactly alpha delta_b, whatever the
basis; w_b: importance weights, 1 for uniform replay). Where several samples of the batch share
a parameter, `overlap` decides what it takes (a plain summed step diverges once alpha times the
overlap exceeds 2):
- "mean": the sum of the proposals of the n_ij samples that activate parameter (i, j), divided
  by max(1, n_ij): the mean of their proposals.
- "compounded": what sequential steps would do. One step on sample b removes the fraction
  G_b = alpha w_b phi(x_b)' d_b of its TD error (alpha w_b with `normalised_step`), moving every
  parameter it activates in proportion to its proposal; n such steps remove 1 - (1 - G_b)^n.
  Parameter (i, j) takes
      sum_b proposal_bij * (1 - prod_b (1 - G_b)) / sum_b G_b
  over the samples b that activate it: exactly n sequential steps for n copies of one sample
  (anywhere, on any basis), the proposal itself for a sample alone on its parameters, and at
  most the Jacobi-preconditioned full step towards the samples' targets for a crowd (no
  overshoot). A big batch (many transitions' replays at once) then learns about as much per
  sample as a small one, where "mean" shrinks a crowded parameter's step.
Both are exactly the sequential update where no two samples share a parameter. Bincounts over
the parameters the batch touches (never a pass over all of theta), no Python loop.

Policy averaging (`keep_average`, `update_average`): an exponential (Polyak) average of theta,
    theta_bar <- theta_bar + w (theta - theta_bar),
kept beside the learned parameters; `values(states, averaged=True)` reads it. The greedy policy
of the average changes slowly where the learned parameters jitter from step to step.
"""
from __future__ import annotations

from typing import Any, Literal, Mapping

import numpy as np

from controllers.actions import component_columns
from controllers.approximators import LinearBasis, SparseFeatures, basis_from_state_dict


def action_gaps(values: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """max_j Q(x_b, u_j) - Q(x_b, u_j_b) (B,) of values (B, M): advantage learning's gap."""
    return values.max(axis=1) - values[np.arange(len(actions)), actions]


class LinearQ:
    """Q(x, u_j) = phi(x)' theta[:, j]; theta (n_features, M), optionally a target copy."""

    def __init__(self, basis: LinearBasis, n_actions: int, normalised_step: bool = False,
                 overlap: Literal["mean", "compounded"] = "mean", double: bool = False, advantage: float = 0.0):
        if not 0.0 <= advantage < 1.0:
            raise ValueError(f"advantage: kappa must lie in [0, 1), got {advantage!r}")
        if overlap not in ("mean", "compounded"):
            raise ValueError(f"overlap: {overlap!r} is not allowed; allowed: 'mean', 'compounded'")
        self.basis = basis
        self.theta = np.zeros((basis.n_features, n_actions))
        self.target_theta: np.ndarray | None = None
        self.average_theta: np.ndarray | None = None
        self.normalised_step = normalised_step
        self.overlap = overlap
        self.double = double
        self.advantage = advantage
        self._changed = np.zeros(0, dtype=np.int64)     # flat indices of theta the last step changed

    def values(self, states: np.ndarray, averaged: bool = False) -> np.ndarray:
        """Q(x, .) of a batch of states (N, M): of theta, or with `averaged` of its average."""
        return self._action_values(self.basis.features(states), self.average_theta if averaged else self.theta)

    def finite(self) -> bool:
        """Whether every parameter is finite (no inf/NaN)."""
        return bool(np.isfinite(self.theta).all())

    def changed_finite(self) -> bool:
        """Whether the parameters the last `step` changed are finite: with theta finite before
        the step this equals `finite()`, at the cost of the batch's active features instead of a
        pass over all n_features x M parameters (a hashed tile coding with many actions)."""
        return bool(np.isfinite(self.theta.flat[self._changed]).all())

    def keep_target(self) -> None:
        """Bootstrap from a frozen copy of theta from now on (refreshed by `sync_target`)."""
        self.target_theta = self.theta.copy()

    def sync_target(self) -> None:
        if self.target_theta is not None:
            self.target_theta[...] = self.theta

    def keep_average(self) -> None:
        """Keep an average of theta from now on, starting at theta (moved by `update_average`)."""
        self.average_theta = self.theta.copy()

    def update_average(self, weight: float) -> None:
        """theta_bar <- theta_bar + weight (theta - theta_bar), weight in (0, 1]."""
        self.average_theta += weight * (self.theta - self.average_theta)

    def td_errors(self, phi, actions, rewards, phi_next, continues, gamma) -> np.ndarray:
        q_taken = self._value_at(self.theta, phi, actions)
        bootstrap = self.theta if self.target_theta is None else self.target_theta
        if self.double and self.target_theta is not None:
            chosen = np.argmax(self._action_values(phi_next, self.theta), axis=1)
            best_next = self._value_at(bootstrap, phi_next, chosen)
        else:
            best_next = self._action_values(phi_next, bootstrap).max(axis=1)
        targets = rewards + gamma * continues * best_next
        if self.advantage:
            values = self._action_values(phi, bootstrap)
            targets = targets - self.advantage * action_gaps(values, actions)
        return targets - q_taken

    def _action_values(self, phi: SparseFeatures, theta: np.ndarray) -> np.ndarray:
        """Q(x_b, u_j) (B, M) of the featurised states under parameters `theta`."""
        return phi.dot(theta)

    def _value_at(self, theta: np.ndarray, phi: SparseFeatures, actions: np.ndarray) -> np.ndarray:
        """Q(x_b, u_j_b) (B,) under parameters `theta`."""
        return np.einsum("bk,bk->b", phi.weights, theta[phi.indices, actions[:, None]])

    def _gradient(self, phi: SparseFeatures, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The gradient of Q(x_b, u_j_b) in theta: its flat indices (B, E) and values (B, E)."""
        return phi.indices * self.theta.shape[1] + actions[:, None], phi.weights

    def step(self, states, actions, rewards, next_states, continues, gamma: float, learning_rate: float,
             weights: np.ndarray | None = None) -> np.ndarray:
        """One batched gradient TD step; returns the TD errors (before the step)."""
        n = states.shape[0]
        features = self.basis.features(np.concatenate([states, next_states]))
        return self.step_features(features.take(slice(0, n)), actions, rewards, features.take(slice(n, 2 * n)),
                                  continues, gamma, learning_rate, weights)

    def step_features(self, phi: SparseFeatures, actions, rewards, phi_next: SparseFeatures, continues,
                      gamma: float, learning_rate: float, weights: np.ndarray | None = None) -> np.ndarray:
        """`step` on the states' and next states' features (e.g. cached by the replay database)."""
        n = phi.n_states
        delta = self.td_errors(phi, actions, rewards, phi_next, continues, gamma)
        rates = learning_rate if weights is None else learning_rate * weights       # alpha w_b
        scaled = rates * delta
        indices, gradient = self._gradient(phi, actions)
        squared_norms = np.einsum("bk,bk->b", gradient, gradient)
        if self.normalised_step:
            scaled = scaled / squared_norms
        # sparse: only the parameters the batch activates (a hashed tile coding has ~1e6 of them)
        touched, slot = np.unique(indices.ravel(), return_inverse=True)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):    # a diverging step: the learner's check reports it
            proposals = np.bincount(slot, weights=(gradient * scaled[:, None]).ravel(), minlength=touched.size)
            if self.overlap == "mean":
                counts = np.bincount(slot, weights=(gradient != 0.0).ravel().astype(np.float64),
                                     minlength=touched.size)
                steps = proposals / np.maximum(counts, 1.0)
            else:
                gains = np.broadcast_to(rates if self.normalised_step else rates * squared_norms, (n,))   # G_b
                gains = np.repeat(gains, gradient.shape[1])                              # per active entry
                total = np.bincount(slot, weights=gains, minlength=touched.size)
                kept = np.exp(np.bincount(slot, weights=np.log1p(-gains), minlength=touched.size))
                steps = np.where(total > 0.0, proposals * (1.0 - kept) / np.where(total > 0.0, total, 1.0), 0.0)
            self.theta.flat[touched] += steps
        self._changed = touched
        return delta

    def state_dict(self) -> dict[str, Any]:
        return {"kind": "linear", "basis": self.basis.state_dict(), "theta": self.theta.copy(),
                "target_theta": None if self.target_theta is None else self.target_theta.copy(),
                "average_theta": None if self.average_theta is None else self.average_theta.copy()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.basis = basis_from_state_dict(state["basis"])
        self.theta = np.array(state["theta"], dtype=np.float64)
        self.target_theta = None if state["target_theta"] is None else np.array(state["target_theta"])
        average = state.get("average_theta")      # checkpoints from before policy averaging: none
        self.average_theta = None if average is None else np.array(average)


class FactoredLinearQ(LinearQ):
    """Q(x, u) = sum_d phi(x)' theta[:, c_d(u)]: one column per value of each action dimension d
    (the action's per-dimension indices `components` (M, D), as `controllers.actions.ActionSet`
    makes them), so M = prod_d m_d actions share sum_d m_d columns (action branching, Tavakoli,
    Pardo & Kormushev 2018, on a linear basis). A transition teaches every action that shares
    one of its components; the greedy action is the best value of each dimension on its own.
    The TD step is `LinearQ`'s on the gradient phi(x) in each of the D columns (squared norm D
    ||phi(x)||^2)."""

    def __init__(self, basis: LinearBasis, components: np.ndarray, normalised_step: bool = False,
                 overlap: Literal["mean", "compounded"] = "mean", double: bool = False, advantage: float = 0.0):
        self.columns, n_columns = component_columns(components)   # (M, D)
        super().__init__(basis, n_columns, normalised_step, overlap, double, advantage)

    def _action_values(self, phi: SparseFeatures, theta: np.ndarray) -> np.ndarray:
        return phi.dot(theta)[:, self.columns].sum(axis=2)

    def _value_at(self, theta: np.ndarray, phi: SparseFeatures, actions: np.ndarray) -> np.ndarray:
        return np.einsum("bk,bkd->b", phi.weights, theta[phi.indices[:, :, None], self.columns[actions][:, None, :]])

    def _gradient(self, phi: SparseFeatures, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        b, d = phi.indices.shape[0], self.columns.shape[1]
        indices = phi.indices[:, :, None] * self.theta.shape[1] + self.columns[actions][:, None, :]
        return indices.reshape(b, -1), np.repeat(phi.weights, d, axis=1).reshape(b, -1)
