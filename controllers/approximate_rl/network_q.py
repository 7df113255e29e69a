"""A torch network's Q-function over M discrete actions (DQN, Mnih et al. 2015): one Adam step on
the mean (importance-weighted) Huber loss of a batch's TD errors
    delta_b = r_b + gamma c_b max_j' Q(x'_b, u_j'; theta^-) - Q(x_b, u_j_b; theta),
the same interface as `qfunctions.LinearQ`. With `double` the bootstrap is double Q-learning's
(van Hasselt et al. 2016): the online network picks the next action, the target network values it,
    delta_b = r_b + gamma c_b Q(x'_b, argmax_j' Q(x'_b, u_j'; theta); theta^-) - Q(x_b, u_j_b; theta),
which curbs the max operator's overestimation. With `advantage` kappa the target is advantage
learning's, as `qfunctions.LinearQ`'s: less kappa (max_j Q(x_b, u_j; theta^-) - Q(x_b, u_j_b; theta^-)).
With `components` the network's Q(x, u) is a sum of one output per value of each action
dimension (`QNetwork`: action branching). With `keep_average` an exponential (Polyak) average
of the online network's parameters is kept beside it (`update_average`; `values(states,
averaged=True)` reads it), as `qfunctions.LinearQ`'s. Its own module, since it loads torch: a learner
imports it only when its approximator is a network.
"""
from __future__ import annotations

import copy
from typing import Any, Mapping

import numpy as np
import torch

from controllers.approximate_rl.qfunctions import action_gaps
from controllers.approximators import NetworkConfig
from controllers.approximators.base import Box
from controllers.approximators.network import QNetwork


class NetworkQ:
    """Q(x, .) = an MLP's outputs, trained by Adam on the Huber loss of TD errors (DQN)."""

    def __init__(self, box: Box, n_actions: int, config: NetworkConfig, seed: int, learning_rate: float,
                 huber_delta: float = 1.0, double: bool = False, advantage: float = 0.0,
                 components: np.ndarray | None = None):
        if not 0.0 <= advantage < 1.0:
            raise ValueError(f"advantage: kappa must lie in [0, 1), got {advantage!r}")
        self.net = config.build(box, n_actions, seed, components)
        self.target_net: QNetwork | None = None
        self.average_net: QNetwork | None = None
        self.huber_delta = float(huber_delta)
        self.double = bool(double)
        self.advantage = float(advantage)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=learning_rate)

    def values(self, states: np.ndarray, averaged: bool = False) -> np.ndarray:
        """Q(x, .) of a batch of states (N, M): of the online network, or with `averaged` of its average."""
        return (self.average_net if averaged else self.net).values(states)

    def finite(self) -> bool:
        """Whether every network parameter is finite (no inf/NaN)."""
        with torch.no_grad():
            return all(bool(torch.isfinite(p).all()) for p in self.net.parameters())

    def changed_finite(self) -> bool:
        """Whether the parameters the last step changed are finite: an Adam step changes all."""
        return self.finite()

    def keep_target(self) -> None:
        self.target_net = copy.deepcopy(self.net)

    def sync_target(self) -> None:
        if self.target_net is not None:
            self.target_net.load_state_dict(self.net.state_dict())

    def keep_average(self) -> None:
        """Keep an average of the online network's parameters from now on, starting at them."""
        self.average_net = copy.deepcopy(self.net)

    def update_average(self, weight: float) -> None:
        """Each averaged parameter p_bar <- p_bar + weight (p - p_bar), weight in (0, 1]."""
        with torch.no_grad():
            for averaged, learned in zip(self.average_net.parameters(), self.net.parameters()):
                averaged.lerp_(learned, weight)

    def step(self, states, actions, rewards, next_states, continues, gamma: float, learning_rate: float,
             weights: np.ndarray | None = None) -> np.ndarray:
        """One Adam step on the TD errors of the batch; returns them (before the step)."""
        with torch.no_grad():
            bootstrap = self.net if self.target_net is None else self.target_net
            encoded = bootstrap.encode(next_states)
            next_values = bootstrap(encoded)
            if self.double:
                chosen = self.net(encoded).argmax(dim=1, keepdim=True)
                best_next = next_values.gather(1, chosen)[:, 0].double().numpy()
            else:
                best_next = next_values.max(dim=1).values.double().numpy()
            targets = rewards + gamma * continues * best_next
            if self.advantage:
                values = bootstrap(bootstrap.encode(states)).double().numpy()
                targets = targets - self.advantage * action_gaps(values, actions)
        return self.regress(states, actions, targets, learning_rate, weights)

    def regress(self, states, actions, targets, learning_rate: float, weights: np.ndarray | None = None) -> np.ndarray:
        """One Adam step moving Q(x_b, u_j_b) towards targets_b (mean, optionally weighted, Huber
        loss); returns targets - Q before the step."""
        for group in self.optimizer.param_groups:
            group["lr"] = learning_rate
        dtype = self.net.dtype
        target = torch.as_tensor(targets, dtype=dtype)
        q_taken = self.net(self.net.encode(states)).gather(1, torch.as_tensor(actions, dtype=torch.int64)[:, None])[:, 0]
        loss = torch.nn.functional.huber_loss(q_taken, target, reduction="none", delta=self.huber_delta)
        if weights is not None:
            loss = loss * torch.as_tensor(weights, dtype=dtype)
        self.optimizer.zero_grad()
        loss.mean().backward()
        self.optimizer.step()
        return (target - q_taken).detach().double().numpy()

    def state_dict(self) -> dict[str, Any]:
        return {"kind": "network", "net": self.net.checkpoint(),
                "target": None if self.target_net is None else self.target_net.weights(),
                "average": None if self.average_net is None else self.average_net.weights(),
                "optimizer": copy.deepcopy(self.optimizer.state_dict())}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.net.load_weights(state["net"]["weights"])
        if state["target"] is not None:
            self.keep_target()
            self.target_net.load_weights(state["target"])
        average = state.get("average")           # checkpoints from before policy averaging: none
        self.average_net = None
        if average is not None:
            self.keep_average()
            self.average_net.load_weights(average)
        self.optimizer.load_state_dict(state["optimizer"])
