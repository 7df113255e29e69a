"""Torch networks: an MLP Q-network with one output per discrete action (CPU). Its config,
`network_config.NetworkConfig`, imports no torch; `NetworkConfig.build` loads this module.

Input encoding (fixed, from the state box): a periodic dimension (an angle) enters as
(cos x, sin x), so the network is continuous across the seam at +-pi; a non-periodic dimension is
clipped to the box and scaled to [-1, 1]. Outputs: Q(x, u_j) for the M discrete actions, in the
task's reward units times the learner's reward scale. With `components` (M, D), the actions'
per-dimension indices (`controllers.actions.ActionSet.components`), the last layer has one output
per value of each action dimension and Q(x, u_j) is the sum of u_j's D outputs (action branching,
Tavakoli, Pardo & Kormushev 2018, with the branches added: M = prod_d m_d actions share
sum_d m_d outputs).

Precision: float32 by default (the fast path on CPU; 24-bit mantissa, i.e. about 1e-7 relative,
ample for Q-values); `dtype: float64` for exact comparisons. Parameters are initialised from a
seed (torch's global generator is forked, never touched), so a seeded learner is reproducible.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import torch

from controllers.actions import component_columns
from controllers.approximators.base import Box
from controllers.approximators.network_config import NetworkConfig

_ACTIVATIONS = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}
_DTYPES = {"float32": torch.float32, "float64": torch.float64}


class QNetwork(torch.nn.Module):
    """MLP from encoded states to M Q-values (see the module docstring)."""

    def __init__(self, box: Box, n_outputs: int, config: NetworkConfig, seed: int,
                 components: np.ndarray | None = None):
        super().__init__()
        self.box = box
        self.n_outputs = int(n_outputs)
        self.network_config = config
        self.components = None if components is None else np.asarray(components, dtype=np.int64)
        n_last = self.n_outputs
        if self.components is not None:
            if self.components.ndim != 2 or self.components.shape[0] != self.n_outputs:
                raise ValueError(f"components: expected ({self.n_outputs}, D) action indices, got shape "
                                 f"{self.components.shape}")
            columns, n_last = component_columns(self.components)
            incidence = np.zeros((n_last, self.n_outputs))
            np.put_along_axis(incidence.T, columns, 1.0, axis=1)
        else:
            incidence = None
        self.dtype = _DTYPES[config.dtype]
        n_in = int(box.dim + box.periodic.sum())
        widths = [n_in, *config.hidden]
        layers: list[torch.nn.Module] = []
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(seed))
            for a, b in zip(widths[:-1], widths[1:]):
                layers += [torch.nn.Linear(a, b), _ACTIVATIONS[config.activation]()]
            layers.append(torch.nn.Linear(widths[-1], n_last))
            self.layers = torch.nn.Sequential(*layers).to(self.dtype)
        # (sum_d m_d, M): which branch outputs add up to each action's value; None: one output an action
        self.incidence = None if incidence is None else torch.as_tensor(incidence, dtype=self.dtype)

    def encode(self, states: np.ndarray) -> torch.Tensor:
        """Network inputs of a batch of states (N, state_dim) -> tensor (N, n_inputs)."""
        states = self.box.fold(states)
        scaled = 2.0 * (states - self.box.low) / self.box.span - 1.0
        angles = states[:, self.box.periodic]
        encoded = np.concatenate([scaled[:, ~self.box.periodic], np.cos(angles), np.sin(angles)], axis=1)
        return torch.as_tensor(encoded, dtype=self.dtype)

    def forward(self, encoded: torch.Tensor) -> torch.Tensor:
        outputs = self.layers(encoded)
        return outputs if self.incidence is None else outputs @ self.incidence

    def values(self, states: np.ndarray) -> np.ndarray:
        """Q-values (N, M) as float64 numpy, without gradients."""
        with torch.no_grad():
            return self(self.encode(states)).double().numpy()

    def weights(self) -> dict[str, np.ndarray]:
        """The parameters as numpy arrays (copies)."""
        return {k: v.detach().cpu().numpy().copy() for k, v in self.state_dict().items()}

    def load_weights(self, weights: Mapping[str, np.ndarray]) -> None:
        self.load_state_dict({k: torch.as_tensor(np.asarray(v), dtype=self.dtype) for k, v in weights.items()})

    def checkpoint(self) -> dict[str, Any]:
        return {"config": self.network_config.model_dump(), "box": self.box.state_dict(),
                "n_outputs": self.n_outputs, "weights": self.weights(),
                "components": None if self.components is None else self.components.tolist()}

    @classmethod
    def from_checkpoint(cls, state: Mapping[str, Any]) -> "QNetwork":
        components = state.get("components")      # checkpoints from before action branching: none
        net = cls(Box.from_state_dict(state["box"]), state["n_outputs"], NetworkConfig(**state["config"]), seed=0,
                  components=None if components is None else np.asarray(components))
        net.load_weights(state["weights"])
        return net
