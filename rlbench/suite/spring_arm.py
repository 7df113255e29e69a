"""Resonating spring arm (models/spring_arm.xml): move and pick-and-place on an inclined plane.

State x = (alpha, alpha_d): the arm's angle (rad, 0 pointing downhill, where both the spring and
gravity along the incline pull it) and its rate (rad/s), as in the lectures (Busoniu, "Overview
of reinforcement learning"). The arm angle is **not** wrapped: it lives in the published box
[-2, 2] rad, bounded after every control step by an inelastic end stop (alpha clipped to the
box, an outward rate set to 0); the rate is saturated to [-2 pi, 2 pi] rad/s. Both are written
back into the physics, so the observation equals the physics state and the batched transition
model stays exact. Control: the motor torque u in [-2, 2] N m, held over Ts = 0.05 s.

Reward (design choice, the lectures' quadratic form about the goal alpha_g):

    r(x_k, u_k) = -(5 (alpha_k - alpha_g)^2 + 0.1 alpha_d_k^2 + 0.05 u_k^2)

on the state at the start of the step and the applied (clipped) torque. The angle error dominates
(5 rad^-2: 14.5 per step at the start's 1.7 rad error); the rate term (0.1 s^2/rad^2) damps the
arrival; the torque term prices copper loss (proportional to u^2) lightly enough that holding the
goal pays: the steady state that minimises 5 (alpha - 0.85)^2 + 0.05 u_hold(alpha)^2 lies within
0.02 rad of 0.85 (u_hold = 1.14 N m there). Discount 0.95 (lectures). Because the reward is
quadratic about the goal, not in x itself, `quadratic_cost()` is None (a controller designing
an LQR about the goal gives its weights explicitly).

Tasks:
- `move`: from alpha = -0.85 at rest to alpha_g = 0.85 (lectures); with `random_start=True`
  the start is uniform over the state box instead. Time limit 3 s (60 steps; design choice: the
  resonant move takes about one half period, 0.5 s, the rest shows the arm settled).
- `pick_and_place`: the goal alternates between +0.85 and -0.85. The episode starts at -0.85
  at rest with the goal at +0.85; once the arm has stayed settled at the goal (the success
  region below) for DWELL = 0.5 s (design choice: the time to grip or release), the goal
  flips. The observation is (alpha, alpha_d, target, dwell): the current goal (rad) and the
  time settled at it so far (s, from 0 up to DWELL, reset to 0 when the arm leaves the region or
  the goal flips). The dwell entry makes the task Markov in its observation, so it too has an
  exact batched transition model. Time limit 10 s (design choice: room for several moves).
  The pick-and-place state (target, dwell) lives in mjData.userdata (two entries) so the
  physics carries the whole task state.
Success region (both, design choice): |alpha - alpha_g| < 0.1 rad and |alpha_d| < 2.5 rad/s,
"reached and settled": at the station, and not sweeping through it. The rate bound is loose on
purpose: with the lectures' three actions {-2, 0, 2} N m at Ts = 0.05 s the arm cannot stand
still at the goal (holding it takes 1.14 N m), so a good policy alternates 0 and 2 N m in a
limit cycle of about +-0.07 rad and +-1.8 rad/s inside the 0.1 rad band. An episode succeeds
when the region holds over its last second (the experiments' `hold_seconds`).

Options: `spring_stiffness` k (N m/rad, >= 0, default the XML's 1.0; 0 = no spring). The state
box for grids is the published [-2, 2] rad x [-2 pi, 2 pi] rad/s (pick and place adds target
[-0.85, 0.85] rad and dwell [0, DWELL] s); no entry is periodic.
"""
from __future__ import annotations

import functools
import math

import mujoco
import numpy as np
from dm_control.rl import control
from dm_control.utils import containers

from rlbench.suite import joint_state
from rlbench.suite.transition import MujocoTransitionModel

CONTROL_TIMESTEP = 0.05           # Ts, s (lectures)
DISCOUNT = 0.95                   # gamma (lectures)
ANGLE_LIMIT = 2.0                 # |alpha| end stop, rad (lectures' state box)
VELOCITY_LIMIT = 2 * np.pi        # |alpha_d| saturation, rad/s (lectures' state box)
GOAL = 0.85                       # alpha_g, rad (lectures); pick and place alternates +-GOAL
COST = joint_state.QuadraticCost(state_weights=(5.0, 0.1), action_weights=(0.05,))  # on (alpha - alpha_g, alpha_d)
SUCCESS_ANGLE = 0.1               # |alpha - alpha_g| bound of the success region, rad (design choice)
SUCCESS_VELOCITY = 2.5            # |alpha_d| bound of the success region, rad/s (design choice)
TARGET_NAME = "target"            # pick and place: the observation entry of the current goal angle
DWELL = 0.5                       # s settled at a station before the goal flips (design choice)
MOVE_TIME_LIMIT = 3.0             # s, design choice (module docstring)
PICK_AND_PLACE_TIME_LIMIT = 10.0  # s, design choice
GRIPPER_RADIUS = 0.3              # m, where the goal marker is drawn (the link's tip)
ARM_DIM = 2                       # (alpha, alpha_d)

SUITE = containers.TaggedTasks()


def settled(states: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """Whether each arm state (N, >=2) is in the success region about its goal angle (N,)."""
    return (np.abs(states[:, 0] - goals) < SUCCESS_ANGLE) & (np.abs(states[:, 1]) < SUCCESS_VELOCITY)


class Physics(joint_state.JointStatePhysics):
    """The spring arm's physics, with named accessors and model parameters in SI units."""

    state_joints = ("arm",)

    def arm_angle(self) -> float:
        """alpha, rad, 0 downhill (bounded to [-2, 2] after every control step)."""
        return self.joint_angle("arm")

    def arm_velocity(self) -> float:
        """alpha_d, rad/s."""
        return self.joint_velocity("arm")

    def spring_stiffness(self) -> float:
        """k, N m/rad."""
        return float(self.named.model.jnt_stiffness["arm"])

    def configure(self, spring_stiffness: float | None = None) -> None:
        """Edits the compiled model; None keeps the XML's default."""
        if spring_stiffness is None:
            return
        if (isinstance(spring_stiffness, bool) or not isinstance(spring_stiffness, (int, float))
                or not math.isfinite(spring_stiffness) or spring_stiffness < 0):
            raise ValueError(f"spring_stiffness must be a finite number >= 0 N m/rad, got {spring_stiffness!r}")
        self.named.model.jnt_stiffness["arm"] = spring_stiffness

    def _incline_rotation(self) -> np.ndarray:
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, self.named.model.body_quat["incline"])
        return rotation.reshape(3, 3)

    def incline(self) -> float:
        """Tilt of the plane, rad: the angle between the joint axis (its normal) and the vertical."""
        axis = self._incline_rotation() @ self.named.model.jnt_axis["arm"]
        return float(np.arccos(axis[2] / np.linalg.norm(axis)))

    def gravity_torque_amplitude(self) -> float:
        """m g sin(incline) l, N m: gravity's torque about the joint is -this * sin(alpha)."""
        mass = float(self.named.model.body_mass["arm"])
        return mass * self.gravity() * math.sin(self.incline()) * self.com_distance("arm", "arm")

    def holding_torque(self, angle: float) -> float:
        """The torque that holds the arm still at `angle` (rad), N m: spring plus gravity."""
        rest = float(self.named.model.qpos_spring[self.state_indices[0][0]])
        return self.spring_stiffness() * (angle - rest) + self.gravity_torque_amplitude() * math.sin(angle)

    def goal_marker_position(self, angle: float) -> np.ndarray:
        """Where the `goal` mocap marker goes for `angle` (rad): the gripper's position, m."""
        local = np.array([GRIPPER_RADIUS * math.sin(angle), -GRIPPER_RADIUS * math.cos(angle), 0.03])
        return self.named.model.body_pos["incline"] + self._incline_rotation() @ local

    @functools.cached_property
    def _goal_mocap(self) -> int:
        return int(self.model.ptr.body_mocapid[self.model.ptr.body("goal").id])

    def _marker_position(self, angle: float) -> list[float]:
        """`goal_marker_position(angle)` as Python floats, kept per angle seen (the goals)."""
        positions = self.__dict__.setdefault("_marker_positions", {})
        position = positions.get(angle)
        if position is None:
            position = positions[angle] = self.goal_marker_position(angle).tolist()
        return position

    def goal_marker_at(self, angle: float) -> bool:
        """Whether the marker is where `set_goal_marker(angle)` puts it."""
        return self.mj_data.mocap_pos[self._goal_mocap].tolist() == self._marker_position(angle)

    def set_goal_marker(self, angle: float) -> None:
        """Moves the `goal` mocap marker to the gripper's position at `angle` (rendering only)."""
        self.mj_data.mocap_pos[self._goal_mocap] = self._marker_position(angle)


class GoalPhysics(joint_state.TaskEntriesInUserdata, Physics):
    """Pick-and-place physics: the state x = (alpha, alpha_d, target, dwell), the target (rad)
    and the dwell (s) in mjData.userdata[:2] (`joint_state.TaskEntriesInUserdata`)."""

    task_entries = 2

    def target(self) -> float:
        """The current goal angle, rad."""
        return float(self.mj_data.userdata[0])

    def dwell(self) -> float:
        """Time settled at the current goal so far, s."""
        return float(self.mj_data.userdata[1])


class _ArmTask(joint_state.JointStateTask):
    """What both tasks share: the bounded arm state, cost, discount, box and parameters."""

    action_unit = "N m"   # the actuator is the torque itself (gear 1)

    def __init__(self, random=None):
        super().__init__(COST, CONTROL_TIMESTEP, velocity_limit=[VELOCITY_LIMIT],
                         velocity_bound=[VELOCITY_LIMIT], discount=DISCOUNT, random=random)

    def goal_angles(self, states: np.ndarray) -> np.ndarray:
        """alpha_g for each state (N,)."""
        raise NotImplementedError

    def goal_angle(self, state: list[float]) -> float:
        """alpha_g of one state (Python floats): `goal_angles` of one row."""
        raise NotImplementedError

    def postprocess(self, states: np.ndarray) -> np.ndarray:
        """The end stop on alpha (clip to +-ANGLE_LIMIT, an outward rate set to 0) and the rate
        saturation to +-VELOCITY_LIMIT; entries after the arm's pass through (new array)."""
        angle, velocity = states[:, 0], states[:, 1]
        velocity = np.where(angle > ANGLE_LIMIT, np.minimum(velocity, 0.0), velocity)
        velocity = np.where(angle < -ANGLE_LIMIT, np.maximum(velocity, 0.0), velocity)
        arm = np.column_stack([np.clip(angle, -ANGLE_LIMIT, ANGLE_LIMIT),
                               np.clip(velocity, -VELOCITY_LIMIT, VELOCITY_LIMIT)])
        return np.concatenate([arm, states[:, ARM_DIM:]], axis=1)

    @staticmethod
    def bounded_arm(angle: float, velocity: float) -> tuple[float, float]:
        """`postprocess`'s arm entries of one state on Python floats, bit for bit: numpy's
        minimum and maximum give the bound on ties and keep a NaN, np.clip is their pair
        (`joint_state.clip_floats`)."""
        if angle > ANGLE_LIMIT:
            velocity = 0.0 if velocity >= 0.0 else velocity  # noqa: FURB136 (np.minimum(velocity, 0.0))
        if angle < -ANGLE_LIMIT:
            velocity = 0.0 if velocity <= 0.0 else velocity  # noqa: FURB136 (np.maximum(velocity, 0.0))
        angle, velocity = joint_state.clip_floats([angle, velocity], [-ANGLE_LIMIT, -VELOCITY_LIMIT],
                                                  [ANGLE_LIMIT, VELOCITY_LIMIT])
        return angle, velocity

    def leaves_unchanged(self, state: list[float]) -> bool:
        """Whether `postprocess` leaves the single state `state` unchanged: the arm within its
        end stops and rate limit (see `JointStateTask.leaves_unchanged`)."""
        if type(self).postprocess is not _ArmTask.postprocess:
            return False
        return -ANGLE_LIMIT <= state[0] <= ANGLE_LIMIT and -VELOCITY_LIMIT <= state[1] <= VELOCITY_LIMIT

    def reward_batch(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        errors = states[:, :ARM_DIM].copy()  # (alpha - alpha_g, alpha_d)
        errors[:, 0] -= self.goal_angles(states)
        return -self.cost(errors, actions)

    def get_reward(self, physics: Physics) -> float:
        """`reward_batch` of the step's start state and applied action, on Python floats (the
        same subtraction and cost, so the same bits) without numpy's per-call overhead."""
        state = self._start_state.tolist()
        return -self.cost.of_floats([state[0] - self.goal_angle(state), state[1]], self._applied_action.tolist())

    def quadratic_cost(self):
        """None: the reward is quadratic about the goal, not x'Qx (module docstring)."""
        return None

    def state_box(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([-ANGLE_LIMIT, -VELOCITY_LIMIT]), np.array([ANGLE_LIMIT, VELOCITY_LIMIT])

    def periodic(self) -> np.ndarray:
        return np.zeros(ARM_DIM, dtype=bool)

    def success(self, physics: Physics) -> bool:
        state = physics.joint_state()[None]
        return bool(settled(state, self.goal_angles(state))[0])

    def parameters(self, physics: Physics) -> dict[str, float]:
        """Physical parameters read from the compiled model, SI units."""
        model = physics.named.model
        return {
            "arm_inertia": physics.inertia_about_hinge("arm", "arm"),
            "mass": float(model.body_mass["arm"]),
            "com_distance": physics.com_distance("arm", "arm"),
            "incline": physics.incline(),
            "gravity": physics.gravity(),
            "gravity_torque_amplitude": physics.gravity_torque_amplitude(),
            "spring_stiffness": physics.spring_stiffness(),
            "spring_rest_angle": float(model.qpos_spring["arm"][0]),
            "damping": float(model.dof_damping["arm"][0]),
            "torque_limit": physics.voltage_limit(),  # the actuator's control bound (a torque here)
            "goal_holding_torque": physics.holding_torque(GOAL),
            "angle_limit": ANGLE_LIMIT,
            "velocity_limit": VELOCITY_LIMIT,
            "torque_constant": physics.numeric("motor_torque_constant"),
            "resistance": physics.numeric("motor_resistance"),
        }


class Move(_ArmTask):
    """Move the arm from -0.85 rad to 0.85 rad and settle there (module docstring)."""

    def __init__(self, random_start: bool = False, random=None):
        if not isinstance(random_start, bool):
            raise ValueError(f"random_start must be true or false, got {random_start!r}")
        super().__init__(random=random)
        self.random_start = random_start

    def goal_angles(self, states: np.ndarray) -> np.ndarray:
        return np.full(states.shape[0], GOAL)

    def goal_angle(self, state: list[float]) -> float:
        return GOAL

    def success_bounds(self) -> dict[str, tuple[float, float]]:
        return {"arm_angle": (GOAL - SUCCESS_ANGLE, GOAL + SUCCESS_ANGLE),
                "arm_velocity": (-SUCCESS_VELOCITY, SUCCESS_VELOCITY)}

    def initial_state(self) -> np.ndarray:
        if self.random_start:
            low, high = self.state_box()
            return self.random.uniform(low, high)
        return np.array([-GOAL, 0.0])

    def initialize_episode(self, physics: Physics) -> None:
        physics.set_goal_marker(GOAL)
        super().initialize_episode(physics)


class PickAndPlace(_ArmTask):
    """Alternate between the stations +-0.85 rad, dwelling at each (module docstring)."""

    def goal_angles(self, states: np.ndarray) -> np.ndarray:
        return states[:, ARM_DIM]

    def goal_angle(self, state: list[float]) -> float:
        return state[ARM_DIM]

    def success_bounds(self) -> dict[str, tuple]:
        return {"arm_angle": (-SUCCESS_ANGLE, SUCCESS_ANGLE, TARGET_NAME),   # about the current station
                "arm_velocity": (-SUCCESS_VELOCITY, SUCCESS_VELOCITY)}

    def advance_goal(self, arm: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """(target, dwell) after a step, from the arm's state after it (N, 2) and the (target,
        dwell) before it (N, 2): the dwell grows by Ts while the arm is settled at the target
        and resets to 0 otherwise; reaching DWELL (to within half a step) flips the target."""
        dwell = np.where(settled(arm, goals[:, 0]), goals[:, 1] + self.control_timestep, 0.0)
        flip = dwell > DWELL - 0.5 * self.control_timestep
        return np.column_stack([np.where(flip, -goals[:, 0], goals[:, 0]), np.where(flip, 0.0, dwell)])

    def postprocess(self, states: np.ndarray) -> np.ndarray:
        """The arm's bounds (see `_ArmTask.postprocess`), then the goal's bookkeeping."""
        arm = super().postprocess(states[:, :ARM_DIM])
        return np.concatenate([arm, self.advance_goal(arm, states[:, ARM_DIM:])], axis=1)

    @staticmethod
    def goal_jacobian(goal: np.ndarray, next_goal: np.ndarray) -> np.ndarray:
        """d(target, dwell)_next / d(target, dwell) of one step from (target, dwell) `goal` to
        `next_goal`: piecewise constant (the target flips sign or stays; the dwell continues
        or resets)."""
        flips = next_goal[0] != goal[0]
        continues = next_goal[1] > 0.0
        return np.diag([-1.0 if flips else 1.0, 1.0 if continues else 0.0])

    def initial_state(self) -> np.ndarray:
        # Never settled at the start, so the reset's after_step leaves the goal as it is.
        return np.array([-GOAL, 0.0, GOAL, 0.0])

    def advance_goal_single(self, state: list[float]) -> tuple[float, float]:
        """`advance_goal` of one state (alpha, alpha_d, target, dwell), its arm already bounded
        (`bounded_arm`), on Python floats: the same operations, so the same bits."""
        angle, velocity, target, dwell = state
        settled_now = abs(angle - target) < SUCCESS_ANGLE and abs(velocity) < SUCCESS_VELOCITY
        dwell = dwell + self.control_timestep if settled_now else 0.0
        if dwell > DWELL - 0.5 * self.control_timestep:
            return -target, 0.0
        return target, dwell

    def after_step(self, physics: GoalPhysics) -> None:
        """`postprocess` applied to the physics (`JointStateTask.after_step`), the goal marker
        at the target, the derived quantities recomputed, all on Python floats (`bounded_arm`,
        `advance_goal_single`). Where the arm needs no bounding only the userdata is written,
        and where the marker stays too only the acceleration stage is recomputed
        (`forward_after_step`); else the state and the marker are written and mj_forward runs
        once: the same bits as writing the whole postprocessed state, moving the marker and
        running mj_forward (tests/test_spring_arm.py)."""
        angle, velocity, target, dwell = physics.joint_state().tolist()
        inside = -ANGLE_LIMIT <= angle <= ANGLE_LIMIT and -VELOCITY_LIMIT <= velocity <= VELOCITY_LIMIT
        if not inside:
            angle, velocity = self.bounded_arm(angle, velocity)
        target, dwell = self.advance_goal_single([angle, velocity, target, dwell])
        if inside:
            userdata = physics.mj_data.userdata
            userdata[0], userdata[1] = target, dwell
            if physics.goal_marker_at(target):
                physics.forward_after_step()
                return
        else:
            physics.write_joint_state(np.array([angle, velocity, target, dwell]))
        physics.set_goal_marker(target)
        physics.forward()  # the rendered poses follow the (possibly moved) marker

    def state_box(self) -> tuple[np.ndarray, np.ndarray]:
        low, high = super().state_box()
        return np.concatenate([low, [-GOAL, 0.0]]), np.concatenate([high, [GOAL, DWELL]])

    def periodic(self) -> np.ndarray:
        return np.zeros(ARM_DIM + 2, dtype=bool)

    def observation_names(self, physics: GoalPhysics) -> tuple[str, ...]:
        return ("arm_angle", "arm_velocity", TARGET_NAME, "dwell")

    def transition_model(self, physics: GoalPhysics) -> "GoalTransitionModel":
        return GoalTransitionModel(physics, self)


class GoalTransitionModel(MujocoTransitionModel):
    """The batched model of pick and place over x = (alpha, alpha_d, target, dwell): MuJoCo
    steps the arm, the goal entries ride along unchanged into the task's `postprocess`, which
    bounds the arm and advances the goal, exactly as the Environment's `after_step` does."""

    def linearize(self, state: np.ndarray, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) as `MujocoTransitionModel.linearize` for the arm; the goal rows are the
        goal bookkeeping's piecewise-constant derivative (`PickAndPlace.goal_jacobian`)."""
        a, b = super().linearize(state, action)
        state, action = self._check(np.atleast_2d(state), np.atleast_2d(action))
        next_state = self.step(state, action)[0][0]
        a[ARM_DIM:, ARM_DIM:] = self._task.goal_jacobian(state[0, ARM_DIM:], next_state[ARM_DIM:])
        return a, b


MODEL_OPTIONS = ("spring_stiffness",)


@SUITE.add("benchmarking")
def move(time_limit: float = MOVE_TIME_LIMIT, random=None, environment_kwargs=None,
         random_start: bool = False, **options) -> control.Environment:
    """The move from -0.85 to 0.85 rad (module docstring). `random`: seed of a random start;
    `options`: spring_stiffness (N m/rad)."""
    return joint_state.configured_environment(Physics, "spring_arm", Move(random_start=random_start, random=random),
                                         time_limit, environment_kwargs, options, MODEL_OPTIONS)


@SUITE.add("benchmarking")
def pick_and_place(time_limit: float = PICK_AND_PLACE_TIME_LIMIT, random=None, environment_kwargs=None,
                   **options) -> control.Environment:
    """Alternating moves between +-0.85 rad with a dwell (module docstring); `options`:
    spring_stiffness (N m/rad)."""
    return joint_state.configured_environment(GoalPhysics, "spring_arm", PickAndPlace(random=random), time_limit,
                                         environment_kwargs, options, MODEL_OPTIONS)
