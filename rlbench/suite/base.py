"""What every rlbench task adds to dm_control's `base.Task`.

The runner relies on these, for MuJoCo tasks and discrete MDPs alike:

- `discount`: the task's discount factor gamma (the source's, e.g. 0.98 for the DC pendulum);
- `action_unit`: the unit of the actions, "V" for the robots whose actuators take a DC motor's
  voltage, "N m" for the spring arm's torque;
- `observation_names(physics)`: one name per entry of the flattened observation, in order;
- `success(physics)`: whether the current state is in the task's success region;
- `success_within(physics, margin)`: whether it is in that region shrunk about its centre to
  `margin` (0 < margin <= 1) of its size on every bound, for tasks whose region is a box on the
  state; None on the others;
- `success_bounds()`: the bounds that region puts on single observation entries, for figures:
  `{name: (low, high)}` in the entry's units, or `{name: (low, high, about)}` for a region that
  moves with another entry (a goal, a reference): bounds on `name - about` (wrapped to
  [-pi, pi) for angles); empty where the region is not such a box;
- `parameters(physics)`: the robot's physical parameters (SI units) read from the model;
- `transition_model(physics)`: a `controllers.TransitionModel` (batched, exact) or None.
"""
from __future__ import annotations

from typing import Mapping, Union

from dm_control.suite import base

Bounds = Union[tuple[float, float], tuple[float, float, str]]   # (low, high) or (low, high, about): module docstring


class Task(base.Task):
    """dm_control Task plus the rlbench extras listed in the module docstring."""

    discount: float = 0.99
    action_unit: str = "V"

    def observation_names(self, physics) -> tuple[str, ...]:
        raise NotImplementedError

    def success(self, physics) -> bool:
        raise NotImplementedError

    success_within = None   # (physics, margin) -> bool where the region is a box on the state

    def success_bounds(self) -> Mapping[str, Bounds]:
        return {}

    def parameters(self, physics) -> Mapping[str, float]:
        return {}

    def transition_model(self, physics):
        return None
