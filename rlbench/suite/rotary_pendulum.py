"""Rotary inverted pendulum (Furuta), Quanser QUBE-Servo 2 (models/rotary_pendulum.xml).

State and observation x = (theta, alpha, theta_d, alpha_d): the arm's angle about the vertical
and the pendulum's angle (0 upright), both rad and wrapped to [-pi, pi) after every control
step, and their rates (rad/s, not saturated). Control: the motor voltage Vm in
[-voltage_limit, voltage_limit] (default 10 V), held over the control period Ts = 0.01 s.

Reward (design choice, the same for swingup and balance): r = -(x_k' Q x_k + R u_k^2) on the state at
the start of the step and the applied voltage, Q = diag(1, 5, 0.05, 0.1), R = 0.1. The
pendulum's angle and rate carry the DC pendulum's weights (5, 0.1); the arm's angle weight 1
keeps the arm near 0 without dominating the swing-up; its rate weight 0.05 makes the arm's
terminal speed (~29 rad/s at 10 V) cost about as much as the pendulum's; R = 0.1 prices the
full 10 V like the DC pendulum's R = 1 prices its full 3 V (~10 per step). Discount 0.99
(design choice: a horizon of ~1 s at Ts = 0.01 s).

Tasks:
- `swingup`: start hanging, every state entry perturbed uniformly within +-0.05 (rad, rad/s);
  time limit 5 s; no termination.
- `balance`: start near upright, the same perturbation about (0, 0, 0, 0); time limit 5 s; the
  episode terminates (discount 0) when |alpha| > 20 degrees (gym_brt's QubeBalanceEnv bound).
- `track`: start near upright as in `balance`; the arm must follow a reference angle r(t)
  (observation `arm_reference`, rad) while the pendulum stays up. r = 0 until `reference_time`
  (default 1 s), then a step to +-`reference_amplitude` (default 0.5 rad), or, with
  `reference_shape="ramp"`, a ramp reaching it after `ramp_time` (default 1 s); the sign is
  drawn per episode (uniform +-1) unless `random_sign=False` (then +). Time limit 5 s. The
  reward is the same cost on the tracking error, r = -(e' Q e + R u^2) with
  e = (wrap(theta - r), alpha, theta_d, alpha_d) at the start of the step, minus FALL_PENALTY
  (100) on the step where the pendulum falls past 20 degrees, which ends the episode (discount
  0): without it, falling would end the costs and beat keeping the pendulum up (the penalty is
  several times the discounted cost of a whole 0.5 rad manoeuvre, ~10-25). Success region:
  |alpha| < 0.1 rad and |wrap(theta - r)| < 0.1 rad. The physics carries r (mjData.userdata),
  so its state is the whole observation; after each step the task writes the schedule's new
  value into it only when the schedule changed over that step, and holds it otherwise. The
  transition model's state is the observation (theta, alpha, theta_d, alpha_d, r) with r held
  over the step: bitwise equal to the Environment's step, from any state, for every
  step where the schedule leaves r unchanged (all but one step per episode for a step; the
  ramp's own steps differ by the ramp's increment); its reward is not quadratic (the fall
  penalty), so `quadratic_cost()` is None. The vector env steps the batch through it and sets
  each copy's reference at the copy's own step (`Track.clock_entries`), as `after_step` does.
Success region (swingup, balance): |alpha| < 0.1 rad and |theta| < 0.5 rad (design choice).
State box for grids: angles [-pi, pi], rates +-30 rad/s (design choice: above the arm's
terminal speed and the pendulum's ~21 rad/s fall from upright).

Options (edit the compiled model; the XML holds the defaults): `arm_damping` Dr and
`pendulum_damping` Dp (N m s/rad; defaults 0.0015, 0.0005; the other public set is 0.00027,
0.00005), `rotor_inertia` Jm (kg m^2, default 0; the QUBE's rotor: 4e-6), `voltage_limit` (V).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dm_control.rl import control
from dm_control.utils import containers

from rlbench.suite import joint_state
from rlbench.suite.transition import MujocoTransitionModel

CONTROL_TIMESTEP = 0.01           # Ts, s (design choice; the QUBE-Servo 2 runs at 100 Hz to 1 kHz)
DISCOUNT = 0.99                   # design choice
COST = joint_state.QuadraticCost(state_weights=(1.0, 5.0, 0.05, 0.1), action_weights=(0.1,))
VELOCITY_BOUND = 30.0             # rad/s, grid box half-width of both rates (design choice)
START_NOISE = 0.05                # half-width of the uniform start perturbation, rad and rad/s
FALL_ANGLE = math.radians(20)     # balance terminates beyond this |alpha|, rad
SUCCESS_ANGLE = 0.1               # |alpha| bound of the success region, rad
SUCCESS_ARM_ANGLE = 0.5           # |theta| bound of the success region, rad (design choice)
DEFAULT_TIME_LIMIT = 5.0          # s, all tasks
REFERENCE_NAME = "arm_reference"  # track: the observation entry of the arm's reference angle
REFERENCE_SHAPES = ("step", "ramp")
FALL_PENALTY = 100.0              # track: extra cost of the step where the pendulum falls
TRACK_TOLERANCE = 0.1             # track: |wrap(theta - r)| bound of the success region, rad
JOINT_DIM = 4                     # (theta, alpha, theta_d, alpha_d)

SUITE = containers.TaggedTasks()


class Physics(joint_state.JointStatePhysics):
    """The Furuta pendulum's physics, with named accessors in SI units."""

    state_joints = ("arm", "pendulum")

    def arm_angle(self) -> float:
        """Arm angle theta about +z, rad (wrapped to [-pi, pi) after every control step)."""
        return self.joint_angle("arm")

    def pendulum_angle(self) -> float:
        """Pendulum angle alpha about the arm's axis, rad, 0 upright (wrapped)."""
        return self.joint_angle("pendulum")

    def arm_velocity(self) -> float:
        """theta_d, rad/s."""
        return self.joint_velocity("arm")

    def pendulum_velocity(self) -> float:
        """alpha_d, rad/s."""
        return self.joint_velocity("pendulum")

    def back_emf_damping(self) -> float:
        """km^2 / Rm, N m s/rad: the motor's share of the arm's joint damping."""
        return self.numeric("motor_torque_constant") ** 2 / self.numeric("motor_resistance")

    def configure(self, arm_damping: float | None = None, pendulum_damping: float | None = None,
                  rotor_inertia: float | None = None, voltage_limit: float | None = None) -> None:
        """Edits the compiled model; None keeps the XML's default. Units as in the module docstring."""
        options = {"arm_damping": arm_damping, "pendulum_damping": pendulum_damping,
                   "rotor_inertia": rotor_inertia, "voltage_limit": voltage_limit}
        for name, value in options.items():
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                      or not math.isfinite(value) or value < 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if voltage_limit is not None and voltage_limit <= 0:
            raise ValueError(f"voltage_limit must be > 0 V, got {voltage_limit!r}")
        model = self.named.model
        if arm_damping is not None:
            model.dof_damping["arm"] = arm_damping + self.back_emf_damping()
        if pendulum_damping is not None:
            model.dof_damping["pendulum"] = pendulum_damping
        if rotor_inertia is not None:
            model.dof_armature["arm"] = rotor_inertia
        if voltage_limit is not None:
            model.actuator_ctrlrange["motor"] = (-voltage_limit, voltage_limit)


class _FurutaTask(joint_state.JointStateTask):
    """Both Furuta tasks: cost, discount, success region and parameters (module docstring)."""

    def __init__(self, random=None):
        super().__init__(COST, CONTROL_TIMESTEP, velocity_limit=[np.inf, np.inf],
                         velocity_bound=[VELOCITY_BOUND, VELOCITY_BOUND], discount=DISCOUNT, random=random)

    def _perturbed(self, centre: np.ndarray) -> np.ndarray:
        return centre + self.random.uniform(-START_NOISE, START_NOISE, size=4)

    def success_bounds(self) -> dict[str, tuple[float, float]]:
        return {"arm_angle": (-SUCCESS_ARM_ANGLE, SUCCESS_ARM_ANGLE), "pendulum_angle": (-SUCCESS_ANGLE, SUCCESS_ANGLE)}

    def success(self, physics: Physics) -> bool:
        return self.success_within(physics, 1.0)

    def success_within(self, physics: Physics, margin: float) -> bool:
        return bool(abs(physics.pendulum_angle()) < margin * SUCCESS_ANGLE
                    and abs(physics.arm_angle()) < margin * SUCCESS_ARM_ANGLE)

    def parameters(self, physics: Physics) -> dict[str, float]:
        """Physical parameters read from the compiled model, SI units."""
        model = physics.named.model
        pendulum_mass = float(model.body_mass["pendulum"])
        com_distance = physics.com_distance("pendulum", "pendulum")
        # The pendulum's hinge in the arm's frame (the pendulum body is not rotated in the arm's).
        pivot = model.body_pos["pendulum"] + model.jnt_pos["pendulum"]
        return {
            "pendulum_pivot_inertia": physics.inertia_about_hinge("pendulum", "pendulum"),
            "pendulum_mgl": pendulum_mass * physics.gravity() * com_distance,
            "gravity": physics.gravity(),
            "voltage_limit": physics.voltage_limit(),
            "torque_per_volt": physics.torque_per_volt(),
            "arm_inertia": physics.inertia_about_hinge("arm", "arm"),
            "arm_length": physics.axis_distance("arm", pivot),
            "pendulum_mass": pendulum_mass,
            "pendulum_length": 2.0 * com_distance,  # uniform rod: centre at half its length
            "pendulum_inertia_com": physics.inertia_about_com("pendulum", "pendulum"),
            "arm_damping": float(model.dof_damping["arm"][0]) - physics.back_emf_damping(),
            "pendulum_damping": float(model.dof_damping["pendulum"][0]),
            "rotor_inertia": float(model.dof_armature["arm"][0]),
            "torque_constant": physics.numeric("motor_torque_constant"),
            "resistance": physics.numeric("motor_resistance"),
        }


class SwingUp(_FurutaTask):
    """Swing the pendulum up from hanging, arm near 0 (module docstring)."""

    def initial_state(self) -> np.ndarray:
        return self._perturbed(np.array([0.0, np.pi, 0.0, 0.0]))


class Balance(_FurutaTask):
    """Keep the pendulum upright from a perturbed upright start (module docstring)."""

    def initial_state(self) -> np.ndarray:
        return self._perturbed(np.zeros(4))

    def terminal_batch(self, states: np.ndarray) -> np.ndarray:
        return np.abs(states[:, 1]) > FALL_ANGLE

    def get_termination(self, physics: Physics):
        """`terminal_batch` of the current state, on the one float it reads."""
        return 0.0 if abs(physics.pendulum_angle()) > FALL_ANGLE else None


@dataclass(frozen=True)
class ReferenceSchedule:
    """The arm's reference r(t), rad, of the `track` task (module docstring): 0 before `start`
    (s), then `amplitude` (rad, times the episode's sign) as a step, or reached linearly over
    `ramp_time` (s)."""

    shape: str = "step"
    amplitude: float = 0.5
    start: float = 1.0
    ramp_time: float = 1.0

    def __post_init__(self):
        if self.shape not in REFERENCE_SHAPES:
            raise ValueError(f"reference_shape must be one of {list(REFERENCE_SHAPES)}, got {self.shape!r}")
        for name, value, low in (("reference_amplitude", abs(self.amplitude), 0.0),
                                 ("reference_time", self.start, 0.0), ("ramp_time", self.ramp_time, 1e-12)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < low:
                raise ValueError(f"{name} must be a finite number >= {low:g}, got {value!r}")
        if abs(self.amplitude) >= math.pi:
            raise ValueError(f"reference_amplitude must lie in (-pi, pi) rad, got {self.amplitude!r}")

    def __call__(self, time: float) -> float:
        """r at `time` (s from the episode start), for sign +1."""
        if time < self.start:
            return 0.0
        if self.shape == "step":
            return float(self.amplitude)
        return float(self.amplitude) * min(1.0, (time - self.start) / self.ramp_time)


class TrackPhysics(joint_state.TaskEntriesInUserdata, Physics):
    """The `track` task's physics: the state x = (theta, alpha, theta_d, alpha_d, r), the arm's
    reference r (rad) in mjData.userdata[0] (`joint_state.TaskEntriesInUserdata`)."""

    task_entries = 1

    def arm_reference(self) -> float:
        """The arm's reference angle r now, rad."""
        return float(self.mj_data.userdata[0])


class Track(Balance):
    """Keep the pendulum upright while the arm follows `schedule` (module docstring).

    The reference lives in the physics (`TrackPhysics`); after every control step the task sets
    it to the schedule's value at the new time k Ts where the schedule changed over the step,
    and otherwise holds it, so a state written with `set_joint_state` keeps its reference.
    """

    def __init__(self, schedule: ReferenceSchedule, random_sign: bool = True, random=None):
        super().__init__(random=random)
        self.schedule = schedule
        self.random_sign = bool(random_sign)
        self.sign = 1.0

    def scheduled_reference(self, step: int) -> float:
        """The schedule's reference at control step `step` (time step Ts), rad, this episode's sign."""
        return self.sign * self.schedule(step * self.control_timestep) + 0.0  # + 0.0: no -0.0

    def tracking_errors(self, states: np.ndarray) -> np.ndarray:
        """Observation rows (N, 5) -> the balance state relative to the reference, (N, 4):
        (wrap(theta - r), alpha, theta_d, alpha_d)."""
        errors = states[:, :JOINT_DIM].copy()
        errors[:, 0] = joint_state.wrap_angle(states[:, 0] - states[:, JOINT_DIM])
        return errors

    def reward_batch(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """-(e' Q e + R u^2) of observation rows (N, 5) at the step's start under applied actions
        (N, 1); the fall penalty comes on top (`fall_penalty_batch`)."""
        return super().reward_batch(self.tracking_errors(states), actions)

    @staticmethod
    def fall_penalty_batch(terminals: np.ndarray) -> np.ndarray:
        """The extra cost (N,) of the steps whose next state ends the episode (N,) bool."""
        return FALL_PENALTY * terminals

    def postprocess(self, states: np.ndarray) -> np.ndarray:
        """The joint state wrapped and saturated (`JointStateTask.postprocess`), the reference held."""
        return np.concatenate([super().postprocess(states[:, :JOINT_DIM]), states[:, JOINT_DIM:]], axis=1)

    def quadratic_cost(self) -> None:
        """None: the cost is on the tracking error, plus the fall penalty."""
        return None

    def state_box(self) -> tuple[np.ndarray, np.ndarray]:
        low, high = super().state_box()
        return np.append(low, -np.pi), np.append(high, np.pi)

    def periodic(self) -> np.ndarray:
        return np.append(super().periodic(), True)  # the reference is an arm angle

    def initial_state(self) -> np.ndarray:
        return np.append(super().initial_state(), self.scheduled_reference(0))

    def initialize_episode(self, physics: TrackPhysics) -> None:
        # RandomState.choice([-1.0, 1.0]) draws randint(0, 2) and indexes: the same draw, unwrapped
        self.sign = (-1.0, 1.0)[self.random.randint(0, 2)] if self.random_sign else 1.0
        super().initialize_episode(physics)

    def after_step(self, physics: TrackPhysics) -> None:
        super().after_step(physics)
        data = physics.mj_data
        for column, value in self.clock_entries(round(data.time / self.control_timestep)).items():
            data.userdata[column - JOINT_DIM] = value

    def clock_entries(self, step: int) -> dict[int, float]:
        """The state entries (column: value) the schedule sets after control step `step` of the
        episode: the reference where it changed over that step, else none. What `after_step`
        writes, and what `rlbench.vector` applies to a batched step's copies at their own step."""
        reference = self.scheduled_reference(step)
        return {JOINT_DIM: reference} if reference != self.scheduled_reference(step - 1) else {}

    def observation_names(self, physics: TrackPhysics) -> tuple[str, ...]:
        return super().observation_names(physics) + (REFERENCE_NAME,)

    def leaves_unchanged(self, state: list[float]) -> bool:
        """`postprocess` holds the reference: the state is unchanged where its joint part is."""
        return self.joints_in_range(state[:JOINT_DIM])

    def get_reward(self, physics: TrackPhysics) -> float:
        """`reward_batch` minus the fall penalty of one row, on Python floats (the same bits)."""
        start = self._start_state.tolist()
        error = start[0] - start[JOINT_DIM]
        if not -math.pi <= error < math.pi:
            error = float(joint_state.wrap_angle(error))
        terminal = abs(physics.pendulum_angle()) > FALL_ANGLE
        cost = self.cost.of_floats([error, *start[1:JOINT_DIM]], self._applied_action.tolist())
        return -cost - FALL_PENALTY * terminal

    def success_bounds(self) -> dict[str, tuple]:
        return {"arm_angle": (-TRACK_TOLERANCE, TRACK_TOLERANCE, REFERENCE_NAME),   # about the moving reference
                "pendulum_angle": (-SUCCESS_ANGLE, SUCCESS_ANGLE)}

    def success(self, physics: TrackPhysics) -> bool:
        return self.success_within(physics, 1.0)

    def success_within(self, physics: TrackPhysics, margin: float) -> bool:
        error = joint_state.wrap_angle(physics.arm_angle() - physics.arm_reference())
        return bool(abs(physics.pendulum_angle()) < margin * SUCCESS_ANGLE and abs(error) < margin * TRACK_TOLERANCE)

    def transition_model(self, physics: TrackPhysics) -> "ReferenceHeldModel":
        return ReferenceHeldModel(physics, self)


class ReferenceHeldModel(MujocoTransitionModel):
    """The `track` task's transition model over its observation (theta, alpha, theta_d,
    alpha_d, r): MuJoCo steps the joint state, the reference rides along held, the reward is
    the task's tracking reward with its fall penalty. It equals the Environment's step wherever
    the schedule leaves the reference unchanged over the step (module docstring)."""

    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Next observation rows (N, 5), rewards (N,) with the fall penalty, terminal flags (N,)."""
        next_states, rewards, terminals = super().step(states, actions)
        return next_states, rewards - self._task.fall_penalty_batch(terminals), terminals


MODEL_OPTIONS = ("arm_damping", "pendulum_damping", "rotor_inertia", "voltage_limit")


@SUITE.add("benchmarking")
def swingup(time_limit: float = DEFAULT_TIME_LIMIT, random=None, environment_kwargs=None,
            **options) -> control.Environment:
    """The Furuta swing-up (module docstring). `random`: seed of the start perturbation;
    `options`: any of MODEL_OPTIONS (see `Physics.configure`)."""
    return joint_state.configured_environment(Physics, "rotary_pendulum", SwingUp(random=random), time_limit,
                                         environment_kwargs, options, MODEL_OPTIONS)


@SUITE.add("benchmarking")
def balance(time_limit: float = DEFAULT_TIME_LIMIT, random=None, environment_kwargs=None,
            **options) -> control.Environment:
    """The Furuta balance (module docstring). `random`: seed of the start perturbation;
    `options`: any of MODEL_OPTIONS (see `Physics.configure`)."""
    return joint_state.configured_environment(Physics, "rotary_pendulum", Balance(random=random), time_limit,
                                         environment_kwargs, options, MODEL_OPTIONS)


@SUITE.add("benchmarking")
def track(time_limit: float = DEFAULT_TIME_LIMIT, random=None, environment_kwargs=None,
          reference_shape: str = "step", reference_amplitude: float = 0.5, reference_time: float = 1.0,
          ramp_time: float = 1.0, random_sign: bool = True, **options) -> control.Environment:
    """The Furuta reference tracking (module docstring): the reference options in rad and s;
    `random`: seed of the start perturbation and the reference's sign; `options`: any of
    MODEL_OPTIONS (see `Physics.configure`)."""
    schedule = ReferenceSchedule(reference_shape, reference_amplitude, reference_time, ramp_time)
    return joint_state.configured_environment(TrackPhysics, "rotary_pendulum", Track(schedule, random_sign, random=random),
                                         time_limit, environment_kwargs, options, MODEL_OPTIONS)
