"""DCSC inverted pendulum (models/dcsc_pendulum.xml): the lectures' swing-up problem.

State and observation x = (alpha, alpha_d): the angle of the mass (rad, 0 upright, wrapped to
[-pi, pi)) and its rate (rad/s, saturated to [-15 pi, 15 pi] after every control step), as in
Busoniu et al. (2010) and the ApproxRL toolbox (ipsetup_problem.m). Control: the motor voltage
u in [-3, 3] V, held over the control period Ts = 0.005 s.

Task `swingup`: start hanging, alpha = -pi (pi wrapped), alpha_d = 0 (or, with
`random_start=True`, uniform over the state box [-pi, pi) x [-15 pi, 15 pi), except that with
`hanging_probability=p` each episode starts hanging with probability p: exploring starts that
keep visiting the hanging state, like the ApproxRL toolbox's 'randfixed' reset, which starts one
trial in every `resetper` at its fixed state); reward
rho(x_k, u_k) = -x_k' diag(5, 0.1) x_k - 1 * u_k^2 on the state at the start of the step and the
applied voltage; discount 0.98; no termination. Default time limit 3 s (600 steps): design
choice, the swing-up takes about 1.5 s (the trials of the ApproxRL toolbox's online-LSPI demo
last 1.5 s) and the rest shows that the controller holds the pendulum up. Success region:
|alpha| < 0.1 rad and |alpha_d| < 1 rad/s (design choice: near upright and nearly still).
"""
from __future__ import annotations

import numpy as np
from dm_control.rl import control
from dm_control.utils import containers

from rlbench.suite import joint_state

CONTROL_TIMESTEP = 0.005          # Ts, s (source)
VELOCITY_LIMIT = 15 * np.pi       # |alpha_d| saturation, rad/s (source)
DISCOUNT = 0.98                   # gamma (source)
COST = joint_state.QuadraticCost(state_weights=(5.0, 0.1), action_weights=(1.0,))  # source's rho
DEFAULT_TIME_LIMIT = 3.0          # s, design choice (module docstring)
SUCCESS_ANGLE = 0.1               # rad
SUCCESS_VELOCITY = 1.0            # rad/s, design choice

SUITE = containers.TaggedTasks()


class Physics(joint_state.JointStatePhysics):
    """The DC pendulum's physics, with named accessors in SI units."""

    state_joints = ("pendulum",)

    def pendulum_angle(self) -> float:
        """Angle of the mass, rad, 0 upright (wrapped to [-pi, pi) after every control step)."""
        return self.joint_angle("pendulum")

    def pendulum_velocity(self) -> float:
        """Angular rate, rad/s."""
        return self.joint_velocity("pendulum")


class SwingUp(joint_state.JointStateTask):
    """Swing the pendulum up from hanging and keep it upright (see the module docstring)."""

    def __init__(self, random_start: bool = False, hanging_probability: float = 0.0, random=None):
        if not isinstance(random_start, bool):
            raise ValueError(f"random_start must be true or false, got {random_start!r}")
        if isinstance(hanging_probability, bool) or not isinstance(hanging_probability, (int, float)) \
                or not 0.0 <= hanging_probability <= 1.0:
            raise ValueError(f"hanging_probability must be a number in [0, 1], got {hanging_probability!r}")
        if hanging_probability and not random_start:
            raise ValueError("hanging_probability applies to random starts: set random_start true (without it every episode starts hanging)")
        super().__init__(COST, CONTROL_TIMESTEP, velocity_limit=[VELOCITY_LIMIT],
                         velocity_bound=[VELOCITY_LIMIT], discount=DISCOUNT, random=random)
        self.random_start = random_start
        self.hanging_probability = float(hanging_probability)

    def initial_state(self) -> np.ndarray:
        """Hanging at rest, or (random_start) uniform over the state box, hanging with
        probability `hanging_probability` (one extra draw per episode only when it is > 0)."""
        hanging = np.array([-np.pi, 0.0])
        if not self.random_start or (self.hanging_probability and self.random.uniform() < self.hanging_probability):
            return hanging
        low, high = self.state_box()
        return self.random.uniform(low, high)

    def success_bounds(self) -> dict[str, tuple[float, float]]:
        return {"pendulum_angle": (-SUCCESS_ANGLE, SUCCESS_ANGLE), "pendulum_velocity": (-SUCCESS_VELOCITY, SUCCESS_VELOCITY)}

    def success(self, physics: Physics) -> bool:
        return self.success_within(physics, 1.0)

    def success_within(self, physics: Physics, margin: float) -> bool:
        return bool(abs(physics.pendulum_angle()) < margin * SUCCESS_ANGLE
                    and abs(physics.pendulum_velocity()) < margin * SUCCESS_VELOCITY)

    def parameters(self, physics: Physics) -> dict[str, float]:
        """Physical parameters read from the compiled model, SI units."""
        mass = float(physics.named.model.body_mass["disk"])
        com_distance = physics.com_distance("disk", "pendulum")
        return {
            "pendulum_pivot_inertia": physics.inertia_about_hinge("disk", "pendulum"),
            "pendulum_mgl": mass * physics.gravity() * com_distance,
            "gravity": physics.gravity(),
            "voltage_limit": physics.voltage_limit(),
            "torque_per_volt": physics.torque_per_volt(),
            "mass": mass,
            "com_distance": com_distance,
            "damping": float(physics.named.model.dof_damping["pendulum"][0]),
            "velocity_limit": VELOCITY_LIMIT,
            "torque_constant": physics.numeric("motor_torque_constant"),
            "resistance": physics.numeric("motor_resistance"),
        }


@SUITE.add("benchmarking")
def swingup(time_limit: float = DEFAULT_TIME_LIMIT, random=None, environment_kwargs=None,
            random_start: bool = False, hanging_probability: float = 0.0) -> control.Environment:
    """The DC pendulum swing-up (module docstring). `random`: seed of the start state."""
    physics = joint_state.load_physics(Physics, "dcsc_pendulum")
    task = SwingUp(random_start=random_start, hanging_probability=hanging_probability, random=random)
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=CONTROL_TIMESTEP,
                               **(environment_kwargs or {}))
