"""The Jacobi-style grouped update the batched tabular learners share (their batches are
`controllers.base.TransitionBatch`es: one transition per environment copy).

`grouped_targets` collects the
targets of a batch per (x, u) pair; `move_toward_targets` then moves every pair in the batch
at once from the Q before the batch (a Jacobi sweep): a pair that occurs k times moves k
updates toward the mean of its targets, Q <- T + (1 - alpha)^k (Q - T), and a pair that occurs
once gets exactly the one-step update Q <- Q + alpha (T - Q), so a batch of one transition
equals the learner's single `update` bit for bit.
"""
from __future__ import annotations

import numpy as np


def grouped_targets(keys: np.ndarray, targets: np.ndarray, size: int) -> tuple[np.ndarray, ...]:
    """(pairs, repeats, mean target) of the flat pair indices `keys` (N,) with `targets` (N,):
    each distinct pair once, how often it occurs, the mean of its targets."""
    counts = np.bincount(keys, minlength=size)
    sums = np.bincount(keys, weights=targets, minlength=size)
    pairs = np.flatnonzero(counts)
    return pairs, counts[pairs], sums[pairs] / counts[pairs]


def move_toward_targets(q: np.ndarray, states: np.ndarray, actions: np.ndarray, targets: np.ndarray,
                        alpha_of_pairs) -> None:
    """The grouped update of the module docstring, in place on `q` (n_states, n_actions);
    `alpha_of_pairs(pairs)` gives the learning rate of flat pair indices."""
    pairs, repeats, mean_target = grouped_targets(states * q.shape[1] + actions, targets, q.size)
    flat = q.reshape(-1)                              # a view: writes go to q
    alpha = np.broadcast_to(alpha_of_pairs(pairs), pairs.shape)
    once = repeats == 1
    flat[pairs[once]] += alpha[once] * (mean_target[once] - flat[pairs[once]])
    more = pairs[~once]
    flat[more] = mean_target[~once] + (1.0 - alpha[~once]) ** repeats[~once] * (flat[more] - mean_target[~once])
