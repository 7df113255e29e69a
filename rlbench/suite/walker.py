"""Planar biped walker modelled on LEO (models/walker.xml): tasks `stand` and `walk`.

Control at 30 Hz (Ts = 1/30 s, 20 physics steps of 1/600 s); 25 s trials (750 steps); motor
voltages in V, clipped to +-10.7 V. Sources: Schuitema (PhD thesis, TU Delft 2012) and the GRL
library (wcaarls/grl addons/leo: LeoBhWalkSym.cpp, leo_walk.cpp, rx28_vc_leo_walk.xml).

Stance and swing leg (the source's rule, LeoBhWalkSym::updateDerivedStateVars, applied after
every control step): a foot touches when its toe or heel carries a normal force (touch sensors);
if only one foot touches, its leg is the stance leg; if both do, the front one (larger ankle x;
ankles within 1 mm keep the roles, a design choice against flicker while standing); if none
does, the stance leg stays what it was. A change of stance leg is a footstep.

Reward of a step (the source's terms and weights: GRL's LeoBhWalkSym::calculateReward with the
walking configuration rx28_vc_leo_walk.xml; weights are task options, defaults the source's):

    r = -1                                  per step ("rewardTime")
        - 3 E                               E: electrical energy of the step, J ("rewardEnergy")
        + 300 dL                            dL: foot progress of the step, m ("rewardFootstepDistCont")
        + 0 [fewer than two feet touch]     (`support_reward`, not a source term: see the note below)
        - 125 [fall], and the trial ends    ("rewardDoomedToFall"; GRL: terminal 2, absorbing)

- E = sum over the hip and knee motors of max(0, u i) Ts, i = (u - K G omega) / R, with the
  applied voltage u and omega the mean of the joint rate at the start and the end of the step
  (the source's getJointMotorWork: electrical power u i = i^2 R + K G omega i, Joule heat plus
  mechanical power; regeneration is not credited). K = 0.00992 N m/A, R = 8.6 ohm, G = 193.
- dL = L_end - L_start, L = x(swing ankle) - x(stance ankle) with the roles held during the step:
  positive when the swing foot moves ahead of the stance foot. It is continuous across a
  footstep (the new roles give L -> -L, the source's mLastFootstepLength = -mFootstepLength), so
  over a trial sum dL = the swing feet's forward travel relative to the stance feet, about twice
  the distance walked. (The source clips L to +-rewardFootstepMaxLength = 10.2 m: never active.)
- A fall: |torso angle| > 1 rad or |torso angle + stance hip angle| > 0.36 pi (the stance leg's
  angle from the vertical), tested after the step with the updated roles (isDoomedToFall).
- Note: the source's walking configuration has no support term. Its only contact term is
  rewardDoubleStance, a penalty while *both* feet touch, with weight 0; the other terms of
  calculateReward (footstep events, foot clearance, hip swing, torso upright) have weight 0 as
  well. `support_reward` (per step with fewer than two feet touching) defaults to 0 for that
  reason; a negative value (e.g. -2) penalises single support, which a walk spends most of its
  steps in.

Observation (`observation` option; one entry per name, `observation_names`):
- "joints": torso angle (the pitch of the torso, relative to the boom = absolute) and the seven
  motor joints by side: torso, shoulder, hip_left, hip_right, knee_left, knee_right, ankle_left,
  ankle_right; `<name>_angle` (rad) then `<name>_velocity` (rad/s).
- "symmetric": the same joints by role (legs swapped at each footstep): torso, shoulder,
  hip_stance, hip_swing, knee_stance, knee_swing, ankle_stance, ankle_swing.
- "symmetric_hips_knees": the source's learning state, torso, hip_stance, hip_swing,
  knee_stance, knee_swing (10 entries).
- `extras: true` appends the quantities of the step (side-named, physical): the toe/heel normal
  forces `toe_left_force`, `heel_left_force`, `toe_right_force`, `heel_right_force` (N),
  `stance_is_left` (1/0), `forward_speed` (m/s, horizontal speed of the boom pivot),
  `electrical_energy` (E of the step, J), `distance` (m, boom pivot x travelled since the
  start), and the seven motor torques `<joint>_torque` (N m at the joint: eta G K/R u minus the
  back-EMF torque, at the end of the step). The same values are `Physics` accessors and
  `episode_figures()`.

Action (`actuation` option; the action spec's `name` lists the joints, tab-separated, as
dm_control does):
- "all": the seven voltages, in the observation's joint order (by side for "joints", by role
  for the symmetric observations);
- "learned": the source's learning setup: voltages of hip_stance, hip_swing and knee_swing;
  the task holds the shoulder, the stance knee and both ankles with the source's fixed loops
  (`controllers.walker_gait.fixed_loop_voltages`).

Starts (`start` option): "walk" (the source's initial condition, rx28_vc_leo_walk.xml: left leg
straight and vertical on the floor, right thigh 0.72 rad forward, right shin 0.55 rad back
from the vertical with the foot along it, torso 0.10 rad forward) and "stand" (all joints 0,
both feet flat). The robot is placed with its lowest toe/heel sphere touching the floor, at
rest; `initial_noise` (rad) adds uniform noise to the joint angles (drawn with the task's
`random`). Task `walk` starts from "walk", task `stand` from "stand".

Success region: not fallen and, for `walk`, the boom pivot's mean forward speed since the start
>= `success_speed` (m/s); for `stand`, both feet touching and |forward speed| < 0.05 m/s.

The batched transition model (`rlbench.suite.transition`) does not fit this task, and
`transition_model` is None: the reward depends on the next state (foot progress, contacts,
energy at the mean rate) and on the stance-leg memory (kept when no foot touches), which the
model's (start state, action) reward hook and (qpos, qvel) state vector do not carry; the
learners here are model-free. The vector env batches the task all the same (`lockstep`,
`WalkerLockstep`): the model disables solver warm-start, so a rollout from the full physics
state and the controls reproduces the Environment's physics exactly (touch sensors included),
and the rules of a step above are numpy functions over copies (`step_outcome`,
`voltage_rows`, `observation_rows`, `RewardWeights.reward`), which the Environment applies to
its one state and the lockstep to N rows, with each copy's stance leg carried per copy.
"""
from __future__ import annotations

import collections
import functools
import math
from dataclasses import dataclass, field

import mujoco as mj
import numpy as np
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from controllers.walker_gait import fixed_loop_voltages
from rlbench.suite import base
from rlbench.suite.batched_physics import BatchedPhysics
from rlbench.suite.fast_physics import InlineCheckedPhysics
from rlbench.suite.sharing import physics_for
from rlbench_models import model_path

CONTROL_TIMESTEP = 1.0 / 30.0     # s (source: 30 Hz)
TIME_LIMIT = 25.0                 # s (source: trialTimeoutSeconds)
DISCOUNT = 0.9962                 # source's gamma at 30 Hz
FALL_TORSO_ANGLE = 1.0            # rad (source: GRL LeoBhWalkSym::isDoomedToFall)
FALL_STANCE_ANGLE = 0.36 * math.pi   # rad (source: GRL LeoBhWalkSym::isDoomedToFall)
SUCCESS_SPEED = 0.1               # m/s, default of the walk success region (design choice)
STAND_SPEED = 0.05                # m/s, stand success region (design choice)
STANCE_TIE = 0.001                # m, ankles closer than this count as side by side (design choice)

MOTOR_JOINTS = ("shoulder", "hip_left", "hip_right", "knee_left", "knee_right", "ankle_left", "ankle_right")
ENERGY_JOINTS = ("hip_left", "hip_right", "knee_left", "knee_right")   # the source counts these
HIPS = ("hip_left", "hip_right")
_ENERGY_MOTORS = np.array([MOTOR_JOINTS.index(j) for j in ENERGY_JOINTS])   # their places in MOTOR_JOINTS
SIDES = ("left", "right")
FOOT_SENSORS = ("toe_left", "heel_left", "toe_right", "heel_right")
OBSERVED_JOINTS = {
    "joints": ("torso",) + MOTOR_JOINTS,
    "symmetric": ("torso", "shoulder", "hip_stance", "hip_swing", "knee_stance", "knee_swing",
                  "ankle_stance", "ankle_swing"),
    "symmetric_hips_knees": ("torso", "hip_stance", "hip_swing", "knee_stance", "knee_swing"),
}
LEARNED_JOINTS = ("hip_stance", "hip_swing", "knee_swing")
EXTRAS = (tuple(f"{s}_force" for s in FOOT_SENSORS) + ("stance_is_left", "forward_speed", "electrical_energy", "distance")
          + tuple(f"{j}_torque" for j in MOTOR_JOINTS))

# The source's initial condition (absolute segment angles from the vertical, our sign convention).
WALK_POSE = {"torso": -0.10, "hip_left": 0.10, "knee_left": 0.0, "ankle_left": 0.0,
             "hip_right": 0.72 + 0.10, "knee_right": -0.55 - 0.72, "ankle_right": 0.0, "shoulder": 0.0}
STAND_POSE = {name: 0.0 for name in ("torso",) + MOTOR_JOINTS}
STARTS = {"walk": WALK_POSE, "stand": STAND_POSE}

SUITE = containers.TaggedTasks()


@functools.lru_cache(maxsize=None)
def physical_joint(name: str, stance_is_left: bool) -> str:
    """The model joint of a side- or role-named joint: hip_stance -> hip_left when the left leg stands."""
    for role, side_if_left in (("stance", "left"), ("swing", "right")):
        if name.endswith("_" + role):
            side = side_if_left if stance_is_left else SIDES[1 - SIDES.index(side_if_left)]
            return name[: -len(role)] + side
    return name


@dataclass(frozen=True)
class Motor:
    """The RX-28 constants (SI) read from the model's <numeric> fields."""

    torque_constant: float
    resistance: float
    gear_ratio: float
    efficiency: float

    def current(self, voltage, rate):
        """Winding current i = (u - K G omega) / R, A (omega: joint rate, rad/s)."""
        return (np.asarray(voltage) - self.torque_constant * self.gear_ratio * np.asarray(rate)) / self.resistance

    def torque(self, voltage, rate):
        """Joint torque eta G K i, N m."""
        return self.efficiency * self.gear_ratio * self.torque_constant * self.current(voltage, rate)

    def electrical_energy(self, voltages, rates_start, rates_end, duration: float) -> np.ndarray:
        """sum_j max(0, u_j i_j) duration with omega_j the mean of the start and end rates, J;
        j runs over the last axis (one row per leading index)."""
        voltages = np.asarray(voltages, dtype=np.float64)
        rate = 0.5 * (np.asarray(rates_start, dtype=np.float64) + np.asarray(rates_end, dtype=np.float64))
        return np.sum(np.maximum(0.0, voltages * self.current(voltages, rate)), axis=-1) * duration


class Physics(InlineCheckedPhysics):
    """The walker's physics with named accessors (SI units, the model's sign convention). The
    accessors read the raw mjData (`data.ptr`): dm_control's named wrapper costs more per read."""

    def numeric(self, name: str) -> float:
        """The model's <numeric> field `name`."""
        return float(self.model.ptr.numeric(name).data[0])

    @functools.cached_property
    def motor(self) -> Motor:
        """The RX-28 constants of the model."""
        return Motor(self.numeric("motor_torque_constant"), self.numeric("motor_resistance"),
                     self.numeric("gear_ratio"), self.numeric("gear_efficiency"))

    @functools.cached_property
    def _addresses(self) -> dict[str, tuple[int, int]]:
        """(qpos address, dof address) of every joint, by name."""
        model = self.model
        return {model.id2name(j, "joint"): (int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]))
                for j in range(model.njnt)}

    @functools.cached_property
    def _index_cache(self) -> dict[tuple, np.ndarray]:
        return {}

    def _index(self, kind: int, joints: tuple[str, ...]) -> np.ndarray:
        """qpos (kind 0) or dof (kind 1) addresses of `joints`, cached per tuple of names."""
        key = (kind, joints)
        if key not in self._index_cache:
            self._index_cache[key] = np.array([self._addresses[j][kind] for j in joints])
        return self._index_cache[key]

    @functools.cached_property
    def _foot_sensor_index(self) -> np.ndarray:
        return np.array([self.model.sensor_adr[self.model.name2id(s, "sensor")] for s in FOOT_SENSORS])

    @functools.cached_property
    def _ankle_sites(self) -> dict[str, int]:
        return {side: self.model.name2id("ankle_" + side, "site") for side in SIDES}

    def angles(self, joints) -> np.ndarray:
        """Angles of the named hinges, rad."""
        return self.data.ptr.qpos[self._index(0, tuple(joints))]

    def rates(self, joints) -> np.ndarray:
        """Rates of the named hinges, rad/s."""
        return self.data.ptr.qvel[self._index(1, tuple(joints))]

    def torso_angle(self) -> float:
        """Torso pitch, rad (0 upright, > 0 leaning back)."""
        return float(self.data.ptr.qpos[self._addresses["torso"][0]])

    def torso_x(self) -> float:
        """Horizontal position of the boom pivot (torso frame origin), m."""
        return float(self.data.ptr.qpos[self._addresses["root_x"][0]])

    def forward_speed(self) -> float:
        """Horizontal speed of the boom pivot, m/s."""
        return float(self.data.ptr.qvel[self._addresses["root_x"][1]])

    def foot_forces(self) -> np.ndarray:
        """Normal forces on toe_left, heel_left, toe_right, heel_right, N (touch sensors)."""
        return self.data.ptr.sensordata[self._foot_sensor_index]

    def feet_touching(self) -> tuple[bool, bool]:
        """(left, right): whether each foot's toe or heel carries a normal force."""
        left, right = touching(self.foot_forces())
        return bool(left), bool(right)

    def ankles_x(self) -> tuple[float, float]:
        """Horizontal positions of the (left, right) ankle axes, m."""
        xpos, sites = self.data.ptr.site_xpos, self._ankle_sites
        return float(xpos[sites["left"], 0]), float(xpos[sites["right"], 0])

    def hip_angles(self) -> tuple[float, float]:
        """Angles of the (left, right) hips, rad."""
        qpos, addresses = self.data.ptr.qpos, self._addresses
        return float(qpos[addresses["hip_left"][0]]), float(qpos[addresses["hip_right"][0]])

    def voltages(self) -> np.ndarray:
        """Voltages applied to the seven motors (MOTOR_JOINTS order) in the current step, V."""
        return self.data.ptr.ctrl[: len(MOTOR_JOINTS)].copy()  # the model's first actuators, in this order

    def motor_torques(self) -> np.ndarray:
        """Joint torques of the seven motors at the current rates, N m (drive minus back-EMF)."""
        return self.motor.torque(self.voltages(), self.rates(MOTOR_JOINTS))

    def torque_per_volt(self) -> float:
        """Stall torque per volt of every motor (actuator gain times gear), N m/V."""
        return float(self.named.model.actuator_gainprm["motor_hip_left"][0]
                     * self.named.model.actuator_gear["motor_hip_left"][0])

    @functools.cached_property
    def voltage_limit(self) -> float:
        """The motors' voltage limit, V."""
        return float(self.named.model.actuator_ctrlrange["motor_hip_left"][1])

    def total_mass(self) -> float:
        return float(self.model.body_subtreemass[self.model.name2id("torso", "body")])

    @functools.cached_property
    def _foot_geoms(self) -> np.ndarray:
        """Ids of the toe and heel spheres (named as their touch sensors, `FOOT_SENSORS` order)."""
        return np.array([self.model.name2id(s, "geom") for s in FOOT_SENSORS])

    def set_pose(self, angles: dict[str, float]) -> None:
        """Joint angles (rad) at rest, root_x 0, lowered so the lowest toe/heel sphere touches the floor."""
        data, qpos = self.data.ptr, self.data.ptr.qpos
        qpos[:] = 0.0
        data.qvel[:] = 0.0
        for joint, angle in angles.items():
            qpos[self._addresses[joint][0]] = angle
        mj.mj_kinematics(self.model.ptr, data)
        feet = self._foot_geoms
        qpos[self._addresses["root_z"][0]] = -np.min(data.geom_xpos[feet, 2] - self.model.ptr.geom_size[feet, 0])
        self.forward()


@dataclass
class StepRecord:
    """What the task measured in the last control step (SI units)."""

    energy: float = 0.0
    progress: float = 0.0
    touching: tuple[bool, bool] = (True, True)
    fell: bool = False
    footstep: bool = False


@dataclass
class TrialRecord:
    """Totals of the trial so far."""

    start_x: float = 0.0
    energy: float = 0.0
    progress: float = 0.0
    footsteps: int = 0
    steps: int = 0
    fell: bool = False
    last: StepRecord = field(default_factory=StepRecord)


@dataclass(frozen=True)
class RewardWeights:
    """The reward's weights (the module docstring); defaults are the source's."""

    time: float = -1.0          # per step
    energy: float = -3.0        # per J
    progress: float = 300.0     # per m of foot progress
    support: float = 0.0        # per step with fewer than two feet touching (not a source term)
    fall: float = -125.0        # once, at the fall

    def reward(self, energy, progress, both_touching, fell):
        """The step's reward, of one state or of rows (below): energy J, progress m, whether both
        feet touch, whether it fell."""
        return (self.time + self.energy * energy + self.progress * progress
                + _select(both_touching, 0.0, self.support) + _select(fell, self.fall, 0.0))


# The rules of a step below take one state (Python or numpy scalars: the Environment) or N rows
# (arrays over the copies: `WalkerLockstep`), with the same bits per row; pairs are (left, right).

def _select(condition, if_true, if_false):
    """`if_true` where `condition`, else `if_false`: a Python conditional for one state (cheaper
    than numpy's dispatch), np.where over rows."""
    if isinstance(condition, (bool, np.bool_)):
        return if_true if condition else if_false
    return np.where(condition, if_true, if_false)


def _entries(values: np.ndarray, index):
    """values[..., index] of one state (1-D) or of rows (2-D): the same entries, without the
    cost of numpy's ellipsis indexing (several microseconds on one state)."""
    return values.T[index].T


def touching(forces):
    """(left, right): whether each foot's toe or heel carries a normal force, from the forces
    (..., 4) N in FOOT_SENSORS order."""
    toe_left, heel_left, toe_right, heel_right = forces.T
    return (toe_left > 0) | (heel_left > 0), (toe_right > 0) | (heel_right > 0)


def stance_after(touching, ankle_x, stance_is_left):
    """The source's stance-leg rule (module docstring): one foot down -> its leg; both -> the
    front one; none -> unchanged. Feet side by side (ankles within STANCE_TIE m) keep the
    current roles (design choice: no role flicker while standing). touching and ankle_x (m) are
    (left, right) pairs."""
    left, right = touching
    kept = _select(abs(ankle_x[0] - ankle_x[1]) <= STANCE_TIE, stance_is_left, ankle_x[0] > ankle_x[1])
    return _select(left != right, left, _select(left, kept, stance_is_left))


def footstep_length(ankle_x, stance_is_left):
    """x(swing ankle) - x(stance ankle) under the roles `stance_is_left`, m (ankle_x: (left, right))."""
    return _select(stance_is_left, ankle_x[1] - ankle_x[0], ankle_x[0] - ankle_x[1])


def has_fallen(torso_angle, stance_hip_angle, torso_limit: float = FALL_TORSO_ANGLE,
               stance_limit: float = FALL_STANCE_ANGLE):
    """|torso| > torso_limit or |torso + stance hip| > stance_limit (rad)."""
    return (abs(torso_angle) > torso_limit) | (abs(torso_angle + stance_hip_angle) > stance_limit)


def step_outcome(motor: Motor, voltages, rates_start, rates_end, length_start, ankle_x, forces, stance_is_left,
                 torso_angle, hip_angles):
    """What a control step did (module docstring), from the energy motors' voltages (..., 4) V
    and their rates at the start and the end (..., 4) rad/s, the footstep length at the start m
    (under the roles held during the step, `stance_is_left`), and at the end: the ankles' x m,
    the foot forces (..., 4) N, the torso angle and the hips' angles rad (pairs: (left, right)).
    Returns (energy J, progress m, touching (left, right), the stance leg after the step, fell)."""
    energy = motor.electrical_energy(voltages, rates_start, rates_end, CONTROL_TIMESTEP)
    progress = footstep_length(ankle_x, stance_is_left) - length_start
    feet = touching(forces)
    stance = stance_after(feet, ankle_x, stance_is_left)
    fell = has_fallen(torso_angle, _select(stance, hip_angles[0], hip_angles[1]))
    return energy, progress, feet, stance, fell


class Walker(base.Task):
    """`stand` and `walk` (module docstring).

    Args:
      start: "walk" or "stand", the initial posture.
      observation: "joints", "symmetric" or "symmetric_hips_knees".
      actuation: "all" (seven voltages) or "learned" (stance hip, swing hip, swing knee).
      extras: append contact forces, stance flag, speed, energy, distance and torques.
      initial_noise: half-width (rad) of uniform noise on the start's joint angles.
      success_speed: m/s, the walk success region's mean forward speed (walk only).
      time_reward, energy_reward, progress_reward, support_reward, fall_reward: the weights.
      random: seed or RandomState.
    """

    discount = DISCOUNT

    def __init__(self, start: str = "walk", observation: str = "joints", actuation: str = "all",
                 extras: bool = True, initial_noise: float = 0.0, success_speed: float = SUCCESS_SPEED,
                 time_reward: float = -1.0, energy_reward: float = -3.0, progress_reward: float = 300.0,
                 support_reward: float = 0.0, fall_reward: float = -125.0, random=None):
        _check_choice("start", start, STARTS)
        _check_choice("observation", observation, OBSERVED_JOINTS)
        _check_choice("actuation", actuation, ("all", "learned"))
        if not isinstance(extras, bool):
            raise ValueError(f"extras must be true or false, got {extras!r}")
        if not initial_noise >= 0:
            raise ValueError(f"initial_noise must be >= 0 rad, got {initial_noise!r}")
        if actuation == "all" and observation == "symmetric_hips_knees":
            raise ValueError("actuation 'all' needs the shoulder and ankles observed: use observation "
                             "'joints' or 'symmetric', or actuation 'learned'")
        super().__init__(random=random)
        self.start, self.observation, self.actuation, self.extras = start, observation, actuation, extras
        self.initial_noise, self.success_speed = float(initial_noise), float(success_speed)
        self.weights = RewardWeights(time_reward, energy_reward, progress_reward, support_reward, fall_reward)
        self._names = self.observation_names()
        # Per stance (True: the left leg stands), the model joints of the role-named joints the
        # steps use, so a step looks up tuples instead of renaming joints.
        held = ("shoulder", "knee_stance", "ankle_stance", "ankle_swing")
        roles = {s: {n: physical_joint(n, s) for n in OBSERVED_JOINTS[observation] + LEARNED_JOINTS + held}
                 for s in (True, False)}
        self._observed = {s: tuple(roles[s][n] for n in OBSERVED_JOINTS[observation]) for s in roles}
        self._held = {s: tuple(roles[s][n] for n in held) for s in roles}
        # Where each action entry (and, for "learned", each held loop's voltage) goes in MOTOR_JOINTS.
        self._action_motor = {s: np.array([MOTOR_JOINTS.index(roles[s][n]) for n in self.action_names()])
                              for s in roles}
        self._held_motor = {s: np.array([MOTOR_JOINTS.index(j) for j in self._held[s]]) for s in roles}
        self.stance_is_left = True
        self.trial = TrialRecord()
        self._start_rates = np.zeros(len(ENERGY_JOINTS))
        self._start_length = 0.0

    # --- names ----------------------------------------------------------------------------------
    def action_names(self) -> tuple[str, ...]:
        if self.actuation == "learned":
            return LEARNED_JOINTS
        return OBSERVED_JOINTS[self.observation][1:]

    def observation_names(self, physics=None) -> tuple[str, ...]:
        joints = OBSERVED_JOINTS[self.observation]
        names = tuple(f"{j}_angle" for j in joints) + tuple(f"{j}_velocity" for j in joints)
        return names + (EXTRAS if self.extras else ())

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        limit = physics.voltage_limit
        n = len(self.action_names())
        return specs.BoundedArray((n,), np.float64, np.full(n, -limit), np.full(n, limit),
                                  name="\t".join(self.action_names()))

    # --- episode --------------------------------------------------------------------------------
    def initialize_episode(self, physics: Physics) -> None:
        pose = dict(STARTS[self.start])
        if self.initial_noise > 0:
            for joint in MOTOR_JOINTS + ("torso",):
                pose[joint] += self.random.uniform(-self.initial_noise, self.initial_noise)
        physics.set_pose(pose)
        self.stance_is_left = bool(stance_after(physics.feet_touching(), physics.ankles_x(), True))
        self.trial = TrialRecord(start_x=physics.torso_x(), last=StepRecord(touching=physics.feet_touching()))

    def motor_voltages(self, action, physics: Physics) -> np.ndarray:
        """The seven voltages (MOTOR_JOINTS order) of an action, V, clipped to the limit."""
        action = np.asarray(action, dtype=np.float64).ravel()
        names = self.action_names()
        if action.shape != (len(names),):
            raise ValueError(f"walker action: expected {len(names)} voltages for {list(names)}, got shape {action.shape}")
        return self.voltage_rows(action, self.stance_is_left, physics.data.ptr.qpos, physics)

    def voltage_rows(self, actions: np.ndarray, stance_is_left: bool, qpos: np.ndarray, physics: Physics) -> np.ndarray:
        """The seven voltages (..., 7) of actions (..., action size) under one stance leg, at the
        joint positions qpos (..., nq), V, clipped to the limit (one state, or rows)."""
        voltages = np.empty(actions.shape[:-1] + (len(MOTOR_JOINTS),))
        voltages.T[self._action_motor[stance_is_left]] = actions.T
        if self.actuation == "learned":
            held = _entries(qpos, physics._index(0, self._held[stance_is_left]))
            voltages.T[self._held_motor[stance_is_left]] = fixed_loop_voltages(*held.T)
        limit = physics.voltage_limit
        return np.minimum(np.maximum(voltages, -limit), limit)  # np.clip's definition, without its dispatch

    def before_step(self, action, physics: Physics) -> None:
        physics.data.ctrl[: len(MOTOR_JOINTS)] = self.motor_voltages(action, physics)
        self._start_rates = physics.rates(ENERGY_JOINTS)
        self._start_length = footstep_length(physics.ankles_x(), self.stance_is_left)

    def after_step(self, physics: Physics) -> None:
        energy, progress, feet, stance, fell = step_outcome(
            physics.motor, physics.data.ptr.ctrl[_ENERGY_MOTORS], self._start_rates, physics.rates(ENERGY_JOINTS),
            self._start_length, physics.ankles_x(), physics.foot_forces(), self.stance_is_left, physics.torso_angle(),
            physics.hip_angles())
        was_left, self.stance_is_left = self.stance_is_left, bool(stance)
        step = StepRecord(float(energy), progress, (bool(feet[0]), bool(feet[1])), bool(fell),
                          footstep=self.stance_is_left != was_left)
        t = self.trial
        t.energy += step.energy
        t.progress += step.progress
        t.footsteps += int(step.footstep)
        t.steps += 1
        t.fell = t.fell or step.fell
        t.last = step

    def get_reward(self, physics: Physics) -> float:
        step = self.trial.last
        return self.weights.reward(step.energy, step.progress, step.touching[0] and step.touching[1], step.fell)

    def get_termination(self, physics: Physics):
        return 0.0 if self.trial.last.fell else None

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        data = physics.data.ptr
        values = self.observation_rows(physics, self.stance_is_left, data.qpos, data.qvel, physics.foot_forces(),
                                       data.ctrl[: len(MOTOR_JOINTS)], self.trial.last.energy, self.trial.start_x)
        # (1,) views of `values` (its rows as a column, as JointStateTask's): fresh each call, so no
        # entry aliases mjData or an earlier observation
        return collections.OrderedDict(zip(self._names, values[:, None]))

    def observation_rows(self, physics: Physics, stance_is_left: bool, qpos, qvel, forces, voltages, energy,
                         start_x) -> np.ndarray:
        """Flat observations (..., d) under one stance leg (one state, or rows): qpos (..., nq),
        qvel (..., nv), foot forces (..., 4) N, the seven voltages applied (..., 7) V, the last
        step's energy J and the trial's start x m (scalars, or (n,) for rows)."""
        joints = self._observed[stance_is_left]
        columns = [_entries(qpos, physics._index(0, joints)), _entries(qvel, physics._index(1, joints))]
        if self.extras:
            x, speed = physics._addresses["root_x"]
            summary = (float(stance_is_left), _entries(qvel, speed), energy, _entries(qpos, x) - start_x)
            # (4,) of one state's scalars; (n, 4) of rows (numpy's broadcast costs microseconds on one state)
            summary = np.array(summary) if qpos.ndim == 1 else np.column_stack(np.broadcast_arrays(*summary))
            columns += [forces, summary, physics.motor.torque(voltages, _entries(qvel, physics._index(1, MOTOR_JOINTS)))]
        return np.concatenate(columns, axis=-1)

    # --- rlbench extras -------------------------------------------------------------------------
    def elapsed(self) -> float:
        return self.trial.steps * CONTROL_TIMESTEP

    def mean_speed(self, physics: Physics) -> float:
        """Boom pivot distance since the start over the elapsed time, m/s (0 before the first step)."""
        return (physics.torso_x() - self.trial.start_x) / self.elapsed() if self.trial.steps else 0.0

    def success(self, physics: Physics) -> bool:
        if self.trial.fell:
            return False
        if self.start == "stand":
            left, right = physics.feet_touching()
            return left and right and abs(physics.forward_speed()) < STAND_SPEED
        return self.trial.steps > 0 and self.mean_speed(physics) >= self.success_speed

    def episode_figures(self, physics: Physics) -> dict[str, float]:
        """Per-trial figures: distance (m), mean speed (m/s), energy (J), foot progress (m),
        footsteps, fell (1/0), duration (s)."""
        t = self.trial
        return {"distance": physics.torso_x() - t.start_x, "mean_speed": self.mean_speed(physics),
                "energy": t.energy, "foot_progress": t.progress, "footsteps": float(t.footsteps),
                "fell": float(t.fell), "duration": self.elapsed()}

    def gait_bodies(self) -> tuple[str, dict[str, str]]:
        """The gait figure's bodies (model names): the torso, whose x is the distance walked, and
        the feet by side."""
        return "torso", {"left foot": "foot_left", "right foot": "foot_right"}

    def parameters(self, physics: Physics) -> dict[str, float]:
        """Physical parameters read from the compiled model, SI units."""
        motor = physics.motor
        model = physics.named.model
        return {
            "total_mass": physics.total_mass(),
            "gravity": float(np.linalg.norm(physics.model.opt.gravity)),
            "voltage_limit": physics.voltage_limit,
            "torque_per_volt": physics.torque_per_volt(),
            "back_emf_damping": float(model.dof_damping["hip_left"][0]),
            "armature": float(model.dof_armature["hip_left"][0]),
            "dry_friction": float(model.dof_frictionloss["hip_left"][0]),
            "torque_constant": motor.torque_constant,
            "resistance": motor.resistance,
            "gear_ratio": motor.gear_ratio,
            "gear_efficiency": motor.efficiency,
            "boom_force": physics.numeric("boom_force"),
            "control_timestep": CONTROL_TIMESTEP,
        }

    def transition_model(self, physics: Physics):
        return None  # see the module docstring

    def lockstep(self, environments) -> WalkerLockstep:
        """`rlbench.vector`'s batched stepper of copies of this task (their Environments)."""
        return WalkerLockstep(environments)


def _by_stance(stance_is_left: np.ndarray):
    """(stance, rows) for each stance leg some of the rows hold."""
    for stance in (True, False):
        rows = np.flatnonzero(stance_is_left == stance)
        if rows.size:
            yield stance, rows


class WalkerLockstep:
    """N copies of a walker task stepped at once (`rlbench.vector`'s batched mode): the physics
    of all copies in one `mujoco.rollout` call on their full physics states
    (`rlbench.suite.batched_physics`), the task's rules of a step (`voltage_rows`,
    `step_outcome`, the reward, `observation_rows`) on the rows, and per copy what the task
    carries between steps: the stance leg, the ankles' x and the trial's start x. Each row equals
    its copy's own `Environment.step` bit for bit (tests/test_vector.py); the copies'
    Environments only serve resets. Without `initial_noise` a start draws nothing, so every
    episode of every copy starts in the same state: after the first reset, `next_start` restarts
    a copy from that one's state without its Environment (a reset costs about 0.3 ms, a walker
    falling under random actions every few dozen steps). `batched_physics`: the `BatchedPhysics` it steps.
    """

    def __init__(self, environments):
        env = environments[0]
        self._envs, self._task, self._physics = environments, env.task, env.physics
        physics = env.physics
        self.batched_physics = BatchedPhysics(physics.model.ptr,
                                              control.compute_n_steps(env.control_timestep(), physics.timestep()))
        n = len(environments)
        self._states = np.zeros((n, self.batched_physics.state_size))
        self._stance = np.ones(n, dtype=bool)
        self._ankle_x = np.zeros((n, 2))
        self._start_x = np.zeros(n)
        self._ankle_sites = np.array([physics._ankle_sites[side] for side in SIDES])
        self._energy_dofs = physics._index(1, ENERGY_JOINTS)
        self._hips = physics._index(0, HIPS)
        self._torso = physics._addresses["torso"][0]
        self._same_start = env.task.initial_noise == 0.0
        self._start: tuple | None = None   # (state, stance, ankles' x, start x, observation) of that start

    def restart(self, i: int, observation: np.ndarray) -> None:
        """Copy i starts an episode: its state is read from its Environment, just reset."""
        env = self._envs[i]
        self._states[i] = self.batched_physics.state_of(env.physics.data.ptr)
        self._stance[i] = env.task.stance_is_left
        self._ankle_x[i] = env.physics.ankles_x()
        self._start_x[i] = env.task.trial.start_x
        if self._same_start and self._start is None:
            self._start = (self._states[i].copy(), self._stance[i], self._ankle_x[i].copy(), self._start_x[i],
                           observation.copy())

    def next_start(self, i: int) -> np.ndarray | None:
        """Copy i starts its next episode without a reset of its Environment where every episode
        starts the same (no `initial_noise`) and one has started: its first observation; else
        None (reset the copy's Environment, then `restart`)."""
        if self._start is None:
            return None
        state, stance, ankle_x, start_x, observation = self._start
        self._states[i], self._stance[i], self._ankle_x[i], self._start_x[i] = state, stance, ankle_x, start_x
        return observation.copy()

    def step(self, actions: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(observations (N, d), rewards (N,), fell (N,)) of one control step of every copy
        (`steps`, the copies' step counts, are not needed: the task has no clock)."""
        task, physics, batch = self._task, self._physics, self.batched_physics
        actions = np.asarray(actions, dtype=np.float64)
        qpos, qvel = self._states[:, batch.qpos_columns], self._states[:, batch.qvel_columns]
        voltages = np.empty((len(actions), len(MOTOR_JOINTS)))
        for stance, rows in _by_stance(self._stance):
            voltages[rows] = task.voltage_rows(actions[rows], stance, qpos[rows], physics)
        controls = np.zeros((len(actions), batch.model.nu))
        controls[:, : len(MOTOR_JOINTS)] = voltages
        states, sensors = batch.step(self._states, controls)
        qpos_end, qvel_end = states[:, batch.qpos_columns], states[:, batch.qvel_columns]
        ankle_x = batch.site_positions(qpos_end, self._ankle_sites)[..., 0]
        forces = sensors[:, physics._foot_sensor_index]
        energy, progress, feet, stance_after_step, fell = step_outcome(
            physics.motor, voltages[:, _ENERGY_MOTORS], qvel[:, self._energy_dofs], qvel_end[:, self._energy_dofs],
            footstep_length(self._ankle_x.T, self._stance), ankle_x.T, forces, self._stance,
            qpos_end[:, self._torso], qpos_end[:, self._hips].T)
        reward = task.weights.reward(energy, progress, feet[0] & feet[1], fell)
        observation = np.empty((len(actions), len(task.observation_names())))
        for stance, rows in _by_stance(stance_after_step):
            observation[rows] = task.observation_rows(physics, stance, qpos_end[rows], qvel_end[rows], forces[rows],
                                                      voltages[rows], energy[rows], self._start_x[rows])
        self._states, self._stance, self._ankle_x = states, stance_after_step, ankle_x
        return observation, reward, fell


def _check_choice(key: str, value, allowed) -> None:
    if value not in allowed:
        raise ValueError(f"{key}: {value!r} not allowed; choose one of {sorted(allowed)}")


def _environment(start: str, time_limit: float, random, environment_kwargs, task_kwargs) -> control.Environment:
    physics = physics_for(Physics, model_path("walker"))
    task = Walker(start=start, random=random, **task_kwargs)
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=CONTROL_TIMESTEP,
                               **(environment_kwargs or {}))


@SUITE.add("benchmarking")
def walk(time_limit: float = TIME_LIMIT, random=None, environment_kwargs=None, **task_kwargs) -> control.Environment:
    """Walk forward from the source's initial condition (module docstring)."""
    return _environment("walk", time_limit, random, environment_kwargs, task_kwargs)


@SUITE.add("benchmarking")
def stand(time_limit: float = TIME_LIMIT, random=None, environment_kwargs=None, **task_kwargs) -> control.Environment:
    """Stand still on both feet from the straight posture (module docstring)."""
    return _environment("stand", time_limit, random, environment_kwargs, task_kwargs)
