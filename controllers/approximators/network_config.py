"""The config of an MLP Q-network (`controllers.approximators.network`), importable without
torch: validating an experiment, or importing `controllers`, loads no torch; building a network does."""
from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field

from controllers.approximators.base import Box
from controllers.base import Params

if TYPE_CHECKING:
    from controllers.approximators.network import QNetwork


class NetworkConfig(Params):
    """Config of an MLP Q-network: hidden layer widths, activation, floating-point precision."""

    kind: Literal["network"] = "network"
    hidden: list[int] = Field(default_factory=lambda: [64, 64])
    activation: Literal["relu", "tanh", "elu"] = "relu"
    dtype: Literal["float32", "float64"] = "float32"

    def build(self, box: Box, n_outputs: int, seed: int, components=None) -> QNetwork:
        """The network; `components` (n_outputs, D) sums one output per action component (`QNetwork`)."""
        # torch, loaded only when a network is built
        from controllers.approximators.network import QNetwork

        return QNetwork(box, n_outputs, self, seed, components)
