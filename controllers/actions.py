"""Action discretisation: a finite set u_1..u_M of actions over an action spec's bounds.

Per action dimension (bounds [low, high] of the spec, in its units, e.g. volts):
- `equidistant`: `count` points from low to high inclusive ({-3, -1.5, 0, 1.5, 3} for 5 over
  [-3, 3]);
- `log`: `count` (odd) points logarithmically spaced around 0, symmetric, including 0 and the
  bounds: magnitudes b (10^s - 1) / 9 for s = 0, 1/(k-1), ..., 1 with k = (count + 1) / 2, as
  the ApproxRL toolbox's `symloggrid` ({-3, -0.72, 0, 0.72, 3} for 5 over [-3, 3]); fine steps
  near 0 for balancing, full force for swinging. The negative side scales with |low|, the
  positive side with high, so asymmetric bounds keep their own ends;
- `values`: the given values (each within the bounds).
Several action dimensions combine as the Cartesian product (first dimension varying slowest).

A discrete action spec (`DiscreteArray`) needs no discretisation: its indices are the actions.
"""
from __future__ import annotations

from typing import Literal

import numpy as np
from dm_env import specs
from pydantic import Field, model_validator

from controllers.approximators.base import log_points
from controllers.base import Params


class ActionGridConfig(Params):
    """How to discretise a continuous action spec (see the module docstring)."""

    kind: Literal["equidistant", "log", "values"] = "equidistant"
    count: int = Field(5, ge=2)
    values: list[float] | None = None

    @model_validator(mode="after")
    def _consistent(self):
        if self.kind == "values" and not self.values:
            raise ValueError("actions.values: kind 'values' needs a non-empty list of action values")
        if self.kind != "values" and self.values is not None:
            raise ValueError(f"actions.values: only allowed with kind 'values', not {self.kind!r}")
        if self.kind == "log" and self.count % 2 == 0:
            raise ValueError(f"actions.count: a log grid is symmetric around 0 and needs an odd count, got {self.count}")
        return self


def equidistant_grid(low: float, high: float, count: int) -> np.ndarray:
    """`count` equidistant values from low to high inclusive."""
    return np.linspace(low, high, count)


def log_grid(low: float, high: float, count: int) -> np.ndarray:
    """`count` (odd) values logarithmically spaced around 0 (toolbox `symloggrid`), 0 included."""
    if not low < 0 < high:
        raise ValueError(f"log grid: the bounds must enclose 0, got [{low}, {high}]")
    return log_points(low, 0.0, high, count)


def component_columns(components: np.ndarray) -> tuple[np.ndarray, int]:
    """The columns (M, D) of a factored action value, one per value of each action dimension
    laid side by side (dimension d's values after those of dimensions 0 .. d-1), and their
    number sum_d m_d, for the actions' per-dimension indices `components` (M, D)."""
    components = np.asarray(components, dtype=np.int64)
    counts = components.max(axis=0) + 1
    return components + np.concatenate([[0], np.cumsum(counts)[:-1]])[None, :], int(counts.sum())


class ActionSet:
    """The M discrete actions of a problem: `values` (M, action_dim) in the spec's units.

    `action(j)` is what the controller returns to the environment for index j: the vector
    `values[j]` for a continuous spec, the int j for a discrete spec. `components` (M, D): for
    a grid over D action dimensions, the index of action j's value in each dimension's list
    (None for a set given as values).
    """

    def __init__(self, values: np.ndarray, discrete: bool = False, components: np.ndarray | None = None):
        self.values = np.asarray(values, dtype=np.float64)
        self.discrete = discrete
        self.components = components

    @classmethod
    def for_spec(cls, spec: specs.Array, config: ActionGridConfig) -> "ActionSet":
        if isinstance(spec, specs.DiscreteArray):
            return cls(np.arange(spec.num_values, dtype=np.float64)[:, None], discrete=True)
        if not isinstance(spec, specs.BoundedArray):
            raise ValueError("actions: a continuous action spec must be bounded to be discretised")
        low = np.broadcast_to(spec.minimum, spec.shape).ravel().astype(np.float64)
        high = np.broadcast_to(spec.maximum, spec.shape).ravel().astype(np.float64)
        per_dim = []
        for d in range(low.size):
            if config.kind == "equidistant":
                per_dim.append(equidistant_grid(low[d], high[d], config.count))
            elif config.kind == "log":
                per_dim.append(log_grid(low[d], high[d], config.count))
            else:
                values = np.asarray(config.values, dtype=np.float64)
                if np.any(values < low[d]) or np.any(values > high[d]):
                    raise ValueError(f"actions.values: {config.values} outside the action bounds [{low[d]}, {high[d]}]")
                per_dim.append(values)
        mesh = np.meshgrid(*per_dim, indexing="ij")
        counts = [len(values) for values in per_dim]
        components = np.stack(np.unravel_index(np.arange(int(np.prod(counts))), counts), axis=1)
        return cls(np.stack([m.ravel() for m in mesh], axis=1), components=components)

    def __len__(self) -> int:
        return self.values.shape[0]

    def action(self, index: int) -> np.ndarray | int:
        """The environment action of discrete action `index`."""
        if self.discrete:
            return int(index)
        return self.values[int(index)].copy()

    def actions_at(self, indices: np.ndarray) -> np.ndarray:
        """The environment actions of (N,) discrete indices: (N,) ints for a discrete spec, else
        (N, action_dim) values."""
        indices = np.asarray(indices, dtype=np.int64)
        return indices.copy() if self.discrete else self.values[indices]

    def index_of(self, action) -> int:
        """The discrete index of an environment action (the nearest of the set)."""
        return int(self.indices_of(np.asarray(action)[None, ...])[0])

    def indices_of(self, actions) -> np.ndarray:
        """(N,) discrete indices of N environment actions ((N,) indices or (N, action_dim) values),
        each the nearest of the set."""
        if self.discrete:
            return np.asarray(actions, dtype=np.int64).reshape(-1)
        actions = np.asarray(actions, dtype=np.float64).reshape(len(actions), -1)
        return np.argmin(np.abs(self.values[None, :, :] - actions[:, None, :]).sum(axis=2), axis=1)

    def mirrored(self) -> np.ndarray:
        """(M,) the index of -u_j for each action j, for learners that also learn a transition's
        mirror image; a ValueError unless the set is continuous and symmetric about 0."""
        indices = self.indices_of(-self.values)
        if self.discrete or not np.array_equal(self.values[indices], -self.values):
            raise ValueError(f"mirror: needs actions symmetric about 0, got {self.values.ravel().tolist()}")
        return indices

    def middle(self) -> int:
        """The index of the action closest to zero (u = 0 for a symmetric grid)."""
        return int(np.argmin(np.abs(self.values).sum(axis=1)))
