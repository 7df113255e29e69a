"""Shared pieces of rlbench's joint-space MuJoCo tasks (the DC pendulum, the Furuta pendulum).

- `wrap_angle`: angles to [-pi, pi);
- `QuadraticCost`: the diagonal quadratic cost x'Qx + u'Ru that the sources' rewards negate;
- `JointStatePhysics`: a `fast_physics.InlineCheckedPhysics` whose state vector is the angles of named
  hinge joints followed by their rates, plus the readers of physical parameters from the
  compiled model (inertia about a hinge, centre-of-mass distance, torque per volt, numerics);
- `JointStateTask`: the rlbench `Task` over that state. It keeps the physics state identical to
  the observation (wrapping and velocity saturation are written back into the physics after
  every control step), evaluates the reward on the state at the start of the step and the
  applied (clipped) voltage, and supplies the vectorised hooks the batched transition model
  (`rlbench.suite.transition.MujocoTransitionModel`) shares with it, so both step identically;
- `configured_environment`: the Environment of a task on a model edited by its options.
"""
from __future__ import annotations

import collections
import functools
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control.rl import control

from rlbench.suite import base
from rlbench.suite.fast_physics import InlineCheckedPhysics
from rlbench.suite.sharing import physics_for
from rlbench.suite.transition import MujocoTransitionModel, control_bounds
from rlbench_models import model_path

TWO_PI = 2.0 * np.pi
_PI = float(np.pi)
_SMALL = 8  # arrays up to this size are range-checked in Python (faster than two numpy reductions)


def clip_floats(values: list[float], low: list[float], high: list[float]) -> list[float]:
    """`np.minimum(np.maximum(values, low), high)` on Python floats, bit for bit: numpy's
    maximum keeps a NaN and gives the bound on a tie (so +0.0 against a -0.0 bound gives the
    bound's -0.0), and likewise its minimum."""
    clipped = []
    for value, lower, upper in zip(values, low, high):
        # not max(lower, value) / min(upper, value): those drop a NaN and keep the value on ties
        value = lower if value <= lower else value  # noqa: FURB136
        clipped.append(upper if value >= upper else value)  # noqa: FURB136
    return clipped


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles (rad) mapped to [-pi, pi) (a new array); values already inside are returned
    unchanged, bit for bit."""
    angle = np.asarray(angle, dtype=np.float64)
    if angle.size <= _SMALL:  # a single state: a Python check beats numpy's per-call overhead
        inside_all = angle.size > 0 and all(-_PI <= a < _PI for a in angle.ravel().tolist())
    else:
        inside_all = angle.min() >= -np.pi and angle.max() < np.pi
    if inside_all:
        return angle.copy()  # the common case: a check instead of six array passes
    wrapped = np.mod(angle + np.pi, TWO_PI) - np.pi
    # np.mod of a tiny negative number rounds to 2 pi, which would give +pi: fold it back.
    wrapped = np.where(wrapped >= np.pi, wrapped - TWO_PI, wrapped)
    inside = (angle >= -np.pi) & (angle < np.pi)
    return np.where(inside, angle, wrapped)


@dataclass(frozen=True)
class QuadraticCost:
    """cost(x, u) = sum_i q_i x_i^2 + sum_j r_j u_j^2 (diagonal Q = diag(q), R = diag(r)).

    Evaluated column by column so that a batch of N rows and a single row give bit-identical
    values (the Environment scores one row, the transition model many). A single row is
    evaluated on Python floats: the same IEEE operations in the same order (x*x is numpy's
    square), so the same bits, without numpy's per-call overhead.
    """

    state_weights: tuple[float, ...]
    action_weights: tuple[float, ...]

    def __call__(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        if (states.shape == (1, len(self.state_weights)) and actions.shape == (1, len(self.action_weights))
                and states.dtype == actions.dtype == np.float64):
            return np.array([self.of_floats(states[0].tolist(), actions[0].tolist())])
        cost = np.zeros(states.shape[0])
        for i, q in enumerate(self.state_weights):
            cost += q * states[:, i] ** 2
        for j, r in enumerate(self.action_weights):
            cost += r * actions[:, j] ** 2
        return cost

    def single_row(self, state: np.ndarray, action: np.ndarray) -> float:
        """cost of one state (2n,) and action (nu,), float64: `self(state[None], action[None])[0]`
        bit for bit, as a Python float."""
        if (state.shape != (len(self.state_weights),) or action.shape != (len(self.action_weights),)
                or state.dtype != np.float64 or action.dtype != np.float64):
            return float(self(state[None], action[None])[0])
        return self.of_floats(state.tolist(), action.tolist())

    def of_floats(self, state: list[float], action: list[float]) -> float:
        """cost of one state and action given as Python floats (`single_row`'s bits)."""
        cost = 0.0
        for q, x in zip(self.state_weights, state):
            cost += q * (x * x)
        for r, u in zip(self.action_weights, action):
            cost += r * (u * u)
        return cost

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(Q, R) as matrices."""
        return np.diag(self.state_weights).astype(float), np.diag(self.action_weights).astype(float)


class JointStatePhysics(InlineCheckedPhysics):
    """Physics whose state vector is x = (angles of `state_joints`, their rates), rad and rad/s.

    Subclasses name their hinge joints in `state_joints`, which must be all the model's degrees
    of freedom, and the voltage-driven actuator `motor`.
    """

    state_joints: tuple[str, ...] = ()

    @functools.cached_property
    def state_indices(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos addresses, dof addresses) of `state_joints`, in order."""
        ids = [self.model.name2id(name, "joint") for name in self.state_joints]
        hinge = mujoco.mjtJoint.mjJNT_HINGE
        not_hinges = [n for n, j in zip(self.state_joints, ids) if self.model.jnt_type[j] != hinge]
        if not_hinges:
            raise ValueError(f"state_joints {not_hinges} are not hinge joints")
        return self.model.jnt_qposadr[ids].copy(), self.model.jnt_dofadr[ids].copy()

    @functools.cached_property
    def _state_is_whole_qpos_qvel(self) -> bool:
        """Whether x is exactly (qpos, qvel) in MuJoCo's order, so reading it needs no gather."""
        qpos_adr, dof_adr = self.state_indices
        return (np.array_equal(qpos_adr, np.arange(self.model.nq))
                and np.array_equal(dof_adr, np.arange(self.model.nv)))

    @functools.cached_property
    def _state_signature(self) -> tuple[int, int] | None:
        """(mjtState signature, size) with which one `mj_getState` call copies x out of mjData
        in order: (qpos, qvel), followed by the userdata where a `TaskEntriesInUserdata`
        physics appends its entries and they are the whole userdata; else None (x gathered)."""
        entries = getattr(self, "task_entries", 0)
        if not self._state_is_whole_qpos_qvel or (entries and self.model.ptr.nuserdata != entries):
            return None
        signature = mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL
        if entries:
            signature |= mujoco.mjtState.mjSTATE_USERDATA
        return int(signature), mujoco.mj_stateSize(self.model.ptr, int(signature))

    def joint_state(self) -> np.ndarray:
        """A fresh copy of x = (angles, rates)."""
        data = self.mj_data  # the raw mujoco.MjData: its arrays without dm_control's wrapper
        read = self._state_signature
        if read is not None:  # one copy in C: qpos, qvel (and what the signature adds) in order
            state = np.empty(read[1])
            mujoco.mj_getState(self.mj_model, data, state, read[0])
            return state
        qpos_adr, dof_adr = self.state_indices
        return np.concatenate((data.qpos[qpos_adr], data.qvel[dof_adr]))

    def set_joint_state(self, state: np.ndarray) -> None:
        """Writes x into qpos and qvel (`write_joint_state`), then recomputes the derived
        quantities (poses, sensors, and the velocity terms that dm_control's legacy split step
        reuses with Euler)."""
        self.write_joint_state(state)
        self.forward()

    def write_joint_state(self, state: np.ndarray) -> None:
        """Writes x into qpos and qvel, nothing recomputed (the caller runs `forward`)."""
        qpos_adr, dof_adr = self.state_indices
        data = self.mj_data
        if self._state_is_whole_qpos_qvel:  # slices of the raw arrays: the same writes, no gather
            data.qpos[:] = state[: len(qpos_adr)]
            data.qvel[:] = state[len(qpos_adr):]
        else:
            data.qpos[qpos_adr] = state[: len(qpos_adr)]
            data.qvel[dof_adr] = state[len(qpos_adr):]

    @functools.cached_property
    def _joint_addresses(self) -> dict[str, tuple[int, int]]:
        """joint name -> (qpos address, dof address), for the state's joints."""
        qpos_adr, dof_adr = self.state_indices
        return {name: (int(q), int(d)) for name, q, d in zip(self.state_joints, qpos_adr, dof_adr)}

    def _addresses(self, joint: str) -> tuple[int, int]:
        addresses = self._joint_addresses.get(joint)
        if addresses is None:  # any other hinge: dm_control's named lookup (clear error if unknown)
            joint_id = self.model.name2id(joint, "joint")
            addresses = int(self.model.jnt_qposadr[joint_id]), int(self.model.jnt_dofadr[joint_id])
        return addresses

    def joint_angle(self, joint: str) -> float:
        """Angle of hinge `joint`, rad (wrapped to [-pi, pi) after every control step)."""
        return float(self.mj_data.qpos[self._addresses(joint)[0]])

    def joint_velocity(self, joint: str) -> float:
        """Rate of hinge `joint`, rad/s."""
        return float(self.mj_data.qvel[self._addresses(joint)[1]])

    def motor_voltage(self) -> float:
        """Voltage applied to the motor in the current step, V."""
        return float(self.named.data.ctrl["motor"])

    def motor_torque(self) -> float:
        """Torque the voltage produces on the motor's joint, N m (back-EMF is in the damping)."""
        return float(self.named.data.actuator_force["motor"] * self.named.model.actuator_gear["motor"][0])

    # --- physical parameters read from the compiled model ---------------------------------
    def numeric(self, name: str) -> float:
        """The model's <numeric> field `name` (e.g. motor_resistance)."""
        return float(self.model.ptr.numeric(name).data[0])

    def gravity(self) -> float:
        """Magnitude of gravity, m/s^2."""
        return float(np.linalg.norm(self.model.opt.gravity))

    def torque_per_volt(self, actuator: str = "motor") -> float:
        """Stall torque per volt of `actuator`, N m/V (its gain times its gear)."""
        model = self.named.model
        return float(model.actuator_gainprm[actuator][0] * model.actuator_gear[actuator][0])

    def voltage_limit(self, actuator: str = "motor") -> float:
        """Largest voltage magnitude `actuator` accepts, V."""
        return float(np.max(np.abs(self.named.model.actuator_ctrlrange[actuator])))

    def _axis(self, joint: str) -> np.ndarray:
        axis = self.named.model.jnt_axis[joint]
        return axis / np.linalg.norm(axis)

    def axis_distance(self, joint: str, point: np.ndarray) -> float:
        """Distance of `point` (in the frame of `joint`'s body) from the axis of hinge `joint`, m."""
        axis, offset = self._axis(joint), point - self.named.model.jnt_pos[joint]
        return float(np.linalg.norm(offset - axis * (offset @ axis)))

    def com_distance(self, body: str, joint: str) -> float:
        """Distance of `body`'s centre of mass from the axis of `joint`, a hinge of `body`, m."""
        return self.axis_distance(joint, self.named.model.body_ipos[body])

    def inertia_about_com(self, body: str, joint: str) -> float:
        """`body`'s inertia about the axis through its centre of mass parallel to `joint`, kg m^2.

        `joint` is a hinge of `body` (its axis is in `body`'s frame)."""
        axis = self._axis(joint)
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, self.named.model.body_iquat[body])
        rotation = rotation.reshape(3, 3)
        tensor = rotation @ np.diag(self.named.model.body_inertia[body]) @ rotation.T
        return float(axis @ tensor @ axis)

    def inertia_about_hinge(self, body: str, joint: str) -> float:
        """`body`'s inertia about the axis of hinge `joint` (parallel-axis theorem), kg m^2."""
        mass = float(self.named.model.body_mass[body])
        return self.inertia_about_com(body, joint) + mass * self.com_distance(body, joint) ** 2


class TaskEntriesInUserdata:
    """Mixin for a `JointStatePhysics` whose state appends `task_entries` entries that the task
    advances (a reference, a target, a dwell time), kept in mjData.userdata[:task_entries]
    (MuJoCo does not integrate them): the physics carries the task's whole observation, and
    `set_joint_state` (`write_joint_state`) restores it. The model must declare
    `<size nuserdata="..."/>`."""

    task_entries: int = 0

    def joint_state(self) -> np.ndarray:
        if self._state_signature is not None:   # the entries come with qpos and qvel in one copy
            return super().joint_state()
        return np.concatenate([super().joint_state(), self.mj_data.userdata[:self.task_entries]])

    def write_joint_state(self, state: np.ndarray) -> None:
        joints = len(state) - self.task_entries
        self.mj_data.userdata[:self.task_entries] = state[joints:]
        super().write_joint_state(state[:joints])


class JointStateTask(base.Task):
    """An rlbench task over the state x = (angles, rates) of a `JointStatePhysics`.

    Subclasses implement `initial_state()` (drawn with `self.random`) and `success(physics)`,
    and may override `terminal_batch`. The reward is -cost(x_k, u_k) on the state at the start
    of the step and the applied voltage u_k (the actions clipped to the actuator's range).
    After every control step the angles are wrapped to [-pi, pi) and the rates saturated to
    +-`velocity_limit`, in the physics state itself, so observation and physics state agree.

    Args:
      cost: the quadratic cost whose negative is the reward.
      control_timestep: the control period Ts, s (the Environment's control_timestep).
      velocity_limit: per joint, rad/s; rates are clipped to +-limit after each step (inf: none).
      velocity_bound: per joint, rad/s; the velocity half-width of the state box for grids.
      discount: the task's discount factor.
      random: seed or `np.random.RandomState` (dm_control's convention).
    """

    def __init__(self, cost: QuadraticCost, control_timestep: float, velocity_limit, velocity_bound,
                 discount: float, random=None):
        super().__init__(random=random)
        self.cost = cost
        self.control_timestep = float(control_timestep)
        self.velocity_limit = np.asarray(velocity_limit, dtype=np.float64)
        self.velocity_bound = np.asarray(velocity_bound, dtype=np.float64)
        self.discount = float(discount)
        self._start_state: np.ndarray | None = None
        self._applied_action: np.ndarray | None = None
        self._bounds_key: tuple[bytes, bytes] | None = None
        self._bounds: tuple[np.ndarray, np.ndarray, list[float], list[float]] | None = None
        self._names: dict[type, tuple[str, ...]] = {}
        self._owns: dict[str, bool] = {}

    # --- hooks shared with the transition model (vectorised over rows) ---------------------
    def postprocess(self, states: np.ndarray) -> np.ndarray:
        """States (N, 2n) after a physics step -> wrapped angles, saturated rates (new array).

        (The saturation is min(max(rate, -limit), limit), which is `np.clip` for finite rates
        at a fraction of its call overhead.)"""
        limit = self.velocity_limit
        n = len(limit)
        rates = np.minimum(np.maximum(states[:, n:], -limit), limit)
        return np.concatenate((wrap_angle(states[:, :n]), rates), axis=1)

    def _own(self, hook: str) -> bool:
        """Whether `hook` is JointStateTask's own definition (not a subclass's): the single-state
        fast paths of the Environment's hooks are exact only for those. (Kept per hook: a
        task's class does not change.)"""
        own = self._owns.get(hook)
        if own is None:
            own = self._owns[hook] = getattr(type(self), hook) is getattr(JointStateTask, hook)
        return own

    def leaves_unchanged(self, state: list[float]) -> bool:
        """Whether `postprocess` returns the single state `state` (Python floats) bit for bit
        unchanged: every angle already in [-pi, pi), every rate within +-velocity_limit (NaN
        compares False and takes `postprocess`). Checked in Python: after most steps nothing
        needs wrapping or saturating. A subclass whose `postprocess` differs gets False unless
        it overrides this too."""
        return self._own("postprocess") and self.joints_in_range(state)

    def joints_in_range(self, state: list[float]) -> bool:
        """Whether the joint part of `state` (its first 2n entries, Python floats) is left bit
        for bit unchanged by JointStateTask's `postprocess` (`leaves_unchanged`)."""
        limits = self.velocity_limit.tolist()
        n = len(limits)
        for angle in state[:n]:
            if not -_PI <= angle < _PI:
                return False
        for rate, limit in zip(state[n:], limits):
            if not -limit <= rate <= limit:
                return False
        return True

    def reward_batch(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Rewards (N,) of start states (N, 2n) under applied actions (N, nu)."""
        return -self.cost(states, actions)

    def terminal_batch(self, states: np.ndarray) -> np.ndarray:
        """Whether each state (N, 2n) ends the episode (discount 0). Default: never."""
        return np.zeros(states.shape[0], dtype=bool)

    def quadratic_cost(self) -> tuple[np.ndarray, np.ndarray]:
        return self.cost.matrices()

    def state_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the state box for grids: angles [-pi, pi], rates +-velocity_bound."""
        pi = np.full(len(self.velocity_bound), np.pi)
        return np.concatenate([-pi, -self.velocity_bound]), np.concatenate([pi, self.velocity_bound])

    def periodic(self) -> np.ndarray:
        """Per state entry: True for the (wrapped) angles."""
        n = len(self.velocity_bound)
        return np.concatenate([np.ones(n, bool), np.zeros(n, bool)])

    # --- dm_control Task -------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        raise NotImplementedError

    def initialize_episode(self, physics: JointStatePhysics) -> None:
        physics.set_joint_state(self.initial_state())
        super().initialize_episode(physics)  # calls after_step: wraps the start state

    def _control_bounds(self, model) -> tuple[np.ndarray, np.ndarray, list[float], list[float]]:
        """`control_bounds(model)`, as arrays and as Python floats, recomputed only when the
        model's control ranges change."""
        key = (model.actuator_ctrlrange.tobytes(), model.actuator_ctrllimited.tobytes())
        if self._bounds_key != key:
            low, high = control_bounds(model)
            self._bounds_key, self._bounds = key, (low, high, low.tolist(), high.tolist())
        return self._bounds

    def before_step(self, action, physics: JointStatePhysics) -> None:
        """The applied action: `action` clipped to the actuators' ranges, min(max(.)) (np.clip,
        NaN passing through, without its Python-level dispatch); on Python floats for an action
        of the actuators' shape (`clip_floats`, the same bits)."""
        low, high, low_floats, high_floats = self._control_bounds(physics.mj_model)
        action = np.asarray(action, dtype=np.float64)
        if action.shape == low.shape:
            self._applied_action = np.array(clip_floats(action.tolist(), low_floats, high_floats))
        else:
            self._applied_action = np.minimum(np.maximum(action, low), high)
        self._start_state = physics.joint_state()
        physics.set_control(self._applied_action)

    def after_step(self, physics: JointStatePhysics) -> None:
        """The state wrapped and saturated in the physics (`postprocess`), its derived
        quantities recomputed. When nothing changes, nothing is written back and only the
        acceleration stage is recomputed (`forward_after_step`): the same bits as
        `set_joint_state`, at a fraction of its cost."""
        state = physics.joint_state()
        if self.leaves_unchanged(state.tolist()):
            physics.forward_after_step()
        else:
            physics.set_joint_state(self.postprocess(state[None])[0])

    def get_observation(self, physics: JointStatePhysics) -> collections.OrderedDict:
        names = self._names.get(type(physics))
        if names is None:  # the names depend on the physics class only (its state_joints)
            names = self._names[type(physics)] = self.observation_names(physics)
        # one entry per name, each a (1,) view of its own slot of a fresh state array
        return collections.OrderedDict(zip(names, physics.joint_state()[:, None]))

    def get_reward(self, physics: JointStatePhysics) -> float:
        if self._own("reward_batch"):  # -cost of one row on Python floats: the batch's bits
            return -self.cost.single_row(self._start_state, self._applied_action)
        return float(self.reward_batch(self._start_state[None], self._applied_action[None])[0])

    def get_termination(self, physics: JointStatePhysics):
        if self._own("terminal_batch"):  # JointStateTask's own: never terminates
            return None
        return 0.0 if self.terminal_batch(physics.joint_state()[None])[0] else None

    def observation_names(self, physics: JointStatePhysics) -> tuple[str, ...]:
        joints = physics.state_joints
        return tuple(f"{j}_angle" for j in joints) + tuple(f"{j}_velocity" for j in joints)

    def transition_model(self, physics: JointStatePhysics) -> MujocoTransitionModel:
        return MujocoTransitionModel(physics, self)


def load_physics(physics_class: type[JointStatePhysics], model_name: str) -> JointStatePhysics:
    """`physics_class` built from models/<model_name>.xml (sharing its compiled model inside
    `rlbench.suite.sharing.shared_models()`)."""
    return physics_for(physics_class, model_path(model_name))


def configured_environment(physics_class: type[JointStatePhysics], model_name: str, task: JointStateTask,
                           time_limit: float, environment_kwargs, options, model_options: tuple[str, ...],
                           ) -> control.Environment:
    """The Environment of `task` on models/<model_name>.xml, its compiled model edited by
    `physics.configure(**options)`; an option not in `model_options` is a TypeError naming the
    allowed keys. The control period is the task's `control_timestep`."""
    unknown = sorted(set(options) - set(model_options))
    if unknown:
        raise TypeError(f"{model_name}: unknown task option(s) {unknown}; allowed: "
                        f"time_limit, random, environment_kwargs, {', '.join(model_options)}")
    physics = physics_for(physics_class, model_path(model_name), lambda built: built.configure(**options),
                          tuple(sorted((name, repr(value)) for name, value in options.items())))
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=task.control_timestep,
                               **(environment_kwargs or {}))
