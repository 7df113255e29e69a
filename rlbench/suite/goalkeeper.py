"""Camera-based robot goalkeeper (models/goalkeeper.xml): block balls seen by an overhead camera.

After Adam, Busoniu & Babuska (2012), "Experience replay for real-time reinforcement learning
control": a goalkeeper robot learns to block a ball using a video camera. All numbers are design
choices (the model file's header gives the geometry, the motor and the camera).

Shots: every episode one ball starts on the far side, x0 ~ U[1.05, 1.15] m, y0 ~ U[-0.3, 0.3] m,
rolling (no slip) at speed v ~ U[1.0, 3.0] m/s towards a point y_t on the goal line x = 0:
on target |y_t| <= 0.125 m (the mouth is |y| < 0.15 m, less the ball's radius and 5 mm, so it
never hits a post), or wide, |y_t| ~ U[0.18, 0.27] m (clear of the post by more than the ball's
radius). Every `wide_every`-th shot of an environment is wide (default 4: shots 4, 8, 12, ... so
exactly a quarter of 100 evaluation shots; 0: none), the others on target.

Control: the motor voltage u in [-12, 12] V, held over Ts = 0.02 s (10 physics steps).

Observations (`block`): the ESTIMATED ball state from the camera pipeline (`rlbench.suite.perception`:
rendered or projected frames at 50 Hz, 128 x 96 px, 0.2 px detection noise, one frame (20 ms)
of latency, a constant-velocity Kalman filter), never the true one:
    ball_x, ball_y (m, table frame), ball_vx, ball_vy (m/s),
and the keeper's encoder: keeper_angle (rad, quantised to 4096 counts/rev, 0 = straight out of
the goal, positive towards +y) and keeper_velocity (rad/s, the encoder's backward difference
over Ts). `block_oracle` observes the true ball state instead (same entries), to measure what
perception costs. Before the first frame arrives the estimate is the filter's prior (the mean
shot). `Physics.true_ball_state()` gives the truth for logs and tests.

Events (checked after every physics step; the first one ends the episode, discount 0):
- block: the ball touches the keeper's arm; reward +1;
- goal: the ball's centre crosses the goal line inside the mouth; reward -1;
- out: the ball's centre leaves the field (x > 1.25 m, |y| > 0.42 m, or past the goal line
  outside the mouth); reward 0.
Every step also costs 0.005 (u / 12 V)^2 (the effort penalty). Discount 0.98 per step (a
one-second horizon). The time limit (3 s) is never reached by a launched ball (the slowest
takes ~1.2 s).

Success (`success(physics)`): no goal conceded, i.e. the episode ended with a block, or with the
ball out. A wide shot cannot score without touching the arm (which is a block), so wide shots
always succeed and the success rate over N shots with a fraction w of wide ones is
w + (1 - w) x (the block rate on on-target shots): with the default wide_every = 4 and 100
evaluation shots, success_rate >= 0.925 means exactly that at least 90 % of the 75 on-target
shots were blocked (at least 68 of 75).

The `observation` option reduces the ball part (computed from the estimate, never the truth):
`state` (default) as above; `intercept`: ball_crossing_y (m, where the estimated ball crosses
the goal line at constant velocity) and ball_time_to_goal (s, clipped to [0, 1.5]); `aim`:
keeper_aim_error (rad, the keeper angle atan2(crossing y, d) whose arm covers that crossing,
d the pivot's distance behind the line, minus the encoder angle: how far the arm must still
turn) and ball_time_to_goal; each followed by the encoder's keeper_angle and keeper_velocity.

Task options (factory keyword arguments): perception (`rendered`, the default, for
evaluation and videos; `projected` for fast training), observation, camera_width, camera_height (px),
camera_fps (Hz; must divide the 50 Hz control rate), camera_latency (s, a multiple of Ts),
pixel_noise (px), wide_every, min_speed, max_speed (m/s), time_limit (s).

No transition model: the estimated ball state depends on the camera pipeline's history, so
the observation is not a MuJoCo state (`transition_model` returns None).
"""
from __future__ import annotations

import collections
import functools
import math

import mujoco
import numpy as np
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from controllers.goalkeeper_geometric import crossing_point
from rlbench.problem import flatten
from rlbench.suite.batched_physics import STATE_SPEC, BatchedPhysics
from rlbench.suite.fast_physics import InlineCheckedPhysics, legacy_step
from rlbench.suite.perception import MODES, BallPerception, PerceptionConfig
from rlbench.suite import base
from rlbench.suite.transition import control_bounds
from rlbench.suite.sharing import physics_for
from rlbench_models import model_path

CONTROL_TIMESTEP = 0.02      # Ts, s: 50 Hz, one camera frame per step by default
DISCOUNT = 0.98
DEFAULT_TIME_LIMIT = 3.0     # s
BLOCK_REWARD = 1.0
GOAL_REWARD = -1.0
EFFORT_WEIGHT = 0.005        # per step, times (u / u_max)^2
LAUNCH_X = (1.05, 1.15)      # m
LAUNCH_Y = (-0.3, 0.3)       # m
ON_TARGET_MARGIN = 0.005     # m, on-target aim |y_t| <= goal half-width - radius - margin
WIDE_AIM = (0.18, 0.27)      # m, |y_t| of a wide shot
SPEED = (1.0, 3.0)           # m/s
EVENT_SPEED_FACTOR = 2.0     # `Physics.event_possible`: the ball's reach within a step, times its speed ...
EVENT_MARGIN = 0.005         # m, ... plus this
PRIOR_STD = np.array([0.05, 0.2, 0.6, 0.4])   # filter prior std of (x, y, vx, vy), m and m/s

BLOCK, GOAL, OUT = "block", "goal", "out"
EVENT_REWARDS = {BLOCK: BLOCK_REWARD, GOAL: GOAL_REWARD}   # OUT, and no event, pay 0
KEEPER_NAMES = ("keeper_angle", "keeper_velocity")
OBSERVATIONS = {   # the `observation` option: the ball part of the observation, then the encoder's
    "state": ("ball_x", "ball_y", "ball_vx", "ball_vy") + KEEPER_NAMES,
    "intercept": ("ball_crossing_y", "ball_time_to_goal") + KEEPER_NAMES,
    "aim": ("keeper_aim_error", "ball_time_to_goal") + KEEPER_NAMES,
}
MAX_TIME_TO_GOAL = 1.5       # s, the intercept observation's time to goal is clipped to [0, this]
MIN_APPROACH_SPEED = 0.05    # m/s; a slower (or receding) ball gets the maximum time to goal

SUITE = containers.TaggedTasks()


class Physics(InlineCheckedPhysics):
    """The goalkeeper's physics: named readers in SI units and the block/goal/out events.

    `step` checks for an event after every physics step, so a contact between ball and arm is
    seen even when the ball has bounced off again by the end of the control period; the first
    event is kept in `event` (None before) until `clear_event()`.
    """

    event: str | None = None

    @functools.cached_property
    def _addresses(self) -> dict[str, float]:
        model = self.model.ptr
        ball_joint, keeper_joint = model.joint("ball"), model.joint("keeper")
        return {"ball_on_arm": int(model.sensor("ball_on_arm").adr[0]),
                "ball_qpos": int(ball_joint.qposadr[0]), "ball_dof": int(ball_joint.dofadr[0]),
                "keeper_qpos": int(keeper_joint.qposadr[0]), "keeper_dof": int(keeper_joint.dofadr[0]),
                "ball_radius": float(model.geom("ball").size[0])}

    @functools.cached_property
    def field(self) -> dict[str, float]:
        """Goal half-width, field length and half-width, m (the model's numerics)."""
        return {name: self.numeric(name) for name in ("goal_half_width", "field_length", "field_half_width")}

    @functools.cached_property
    def _keeper_reach(self) -> tuple[float, float, float]:
        """The keeper's pivot (x, y) on the table and the distance (m) from it within which the
        ball's centre can touch a keeper geom at any angle (geom offsets from the pivot plus
        their bounding spheres, plus the ball's radius)."""
        model, data = self.model.ptr, self.data.ptr
        body = model.body("keeper").id
        geoms = np.flatnonzero(model.geom_bodyid == body)
        reach = float(np.max(np.linalg.norm(model.geom_pos[geoms, :2], axis=1) + model.geom_rbound[geoms]))
        reach += self.ball_radius()
        pivot = model.body_pos[body] if model.body_parentid[body] == 0 else data.xpos[body]
        return float(pivot[0]), float(pivot[1]), reach

    def numeric(self, name: str) -> float:
        return float(self.model.ptr.numeric(name).data[0])

    def clear_event(self) -> None:
        self.event = None

    def step(self, nstep: int = 1) -> None:
        """`nstep` physics steps, exactly as dm_control's `Physics.step(nstep)` sequences them
        (legacy: mj_step2 then mj_step1 per step, so positions are current after each), with the
        event check after each. When no event can happen within them (`event_possible`), they
        run in one call, without the checks: the same states, bit for bit."""
        if self.event is None and self.event_possible(nstep * self.mj_option.timestep):
            step = legacy_step if self.legacy_step else mujoco.mj_step
            self._checked(self._step_checking_events, step, self.mj_model, self.mj_data, nstep)
        else:
            super().step(nstep)

    def _step_checking_events(self, step, model, data, nstep: int) -> None:
        for _ in range(nstep):
            step(model, data, 1)
            if self.event is None:
                self.event = self._detect_event()

    def event_possible(self, duration: float) -> bool:
        """Whether an event could happen within `duration` s (`event_possible` of the true ball)."""
        return bool(event_possible(self.true_ball_floats(), duration, self.field, self._keeper_reach))

    def _detect_event(self) -> str | None:
        """The event of the current state (`detect_event`, the contact from the model's sensor
        `ball_on_arm`, computed with the positions), None if none."""
        data, adr = self.mj_data, self._addresses
        q = adr["ball_qpos"]
        x, y = data.qpos[q:q + 2].tolist()
        return detect_event(x, y, self.field, self._keeper_reach, lambda: data.sensordata[adr["ball_on_arm"]] > 0.0)

    # --- readers -------------------------------------------------------------------------------
    def true_ball_state(self) -> np.ndarray:
        """The ball's true (x, y, vx, vy): centre position on the table (m), velocity (m/s)."""
        return np.array(self.true_ball_floats())

    def true_ball_floats(self) -> list[float]:
        """`true_ball_state` as Python floats."""
        adr, data = self._addresses, self.mj_data
        q, v = adr["ball_qpos"], adr["ball_dof"]
        return data.qpos[q:q + 2].tolist() + data.qvel[v:v + 2].tolist()

    def ball_radius(self) -> float:
        return self._addresses["ball_radius"]

    def keeper_angle(self) -> float:
        """The keeper's true angle, rad (0 straight out of the goal, positive towards +y)."""
        return float(self.mj_data.qpos[self._addresses["keeper_qpos"]])

    def keeper_velocity(self) -> float:
        return float(self.mj_data.qvel[self._addresses["keeper_dof"]])

    def motor_voltage(self) -> float:
        return float(self.named.data.ctrl["motor"][0])

    def set_shot(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """Put the ball at table position (x, y) rolling without slip at velocity (vx, vy)."""
        adr, radius = self._addresses, self.ball_radius()
        qpos, qvel = self.data.ptr.qpos, self.data.ptr.qvel
        qpos[adr["ball_qpos"]:adr["ball_qpos"] + 7] = [position[0], position[1], radius, 1.0, 0.0, 0.0, 0.0]
        # rolling: contact point at -r z still, v + w x (-r z) = 0 -> w = (-vy, vx, 0) / r
        qvel[adr["ball_dof"]:adr["ball_dof"] + 6] = [velocity[0], velocity[1], 0.0,
                                                     -velocity[1] / radius, velocity[0] / radius, 0.0]

    def set_keeper(self, angle: float, velocity: float = 0.0) -> None:
        adr = self._addresses
        self.data.ptr.qpos[adr["keeper_qpos"]] = angle
        self.data.ptr.qvel[adr["keeper_dof"]] = velocity

    def keeper_parameters(self) -> dict[str, float]:
        """The keeper's geometry and motor, SI units, read from the compiled model."""
        model = self.model.ptr
        body, joint, actuator = model.body("keeper"), model.joint("keeper"), model.actuator("motor")
        arm = model.geom("arm")
        inertia_about_com = float(body.inertia[2])   # the arm's inertial frame is aligned with the body
        pivot_x = float(body.pos[0])
        return {
            "keeper_pivot_x": pivot_x,
            "keeper_pivot_distance": -pivot_x,
            "keeper_arm_length": float(2.0 * arm.size[0]),
            "keeper_arm_half_thickness": float(arm.size[1]),
            "keeper_angle_limit": float(joint.range[1]),
            "keeper_inertia": inertia_about_com + float(body.mass[0]) * float(body.ipos[0]) ** 2
            + float(joint.armature[0]),
            "keeper_damping": float(joint.damping[0]),
            "torque_per_volt": float(actuator.gear[0] * actuator.gainprm[0]),
            "voltage_limit": float(np.max(np.abs(actuator.ctrlrange))),
            "torque_constant": self.numeric("motor_torque_constant"),
            "resistance": self.numeric("motor_resistance"),
            "bearing_friction": self.numeric("bearing_friction"),
            "encoder_counts": self.numeric("encoder_counts"),
        }


def event_possible(ball, duration: float, field: dict[str, float], keeper_reach: tuple[float, float, float]):
    """Whether an event could happen within `duration` s, from the ball's true (x, y, vx, vy)
    (m, m/s; four floats, or four arrays over rows, giving an array of flags): whether the ball,
    moving at up to EVENT_SPEED_FACTOR times its current speed plus EVENT_MARGIN, could reach
    the goal line, the far end or a side of the field (`Physics.field`), or the disc the
    keeper's geoms sweep (`keeper_reach`: pivot x, y and reach, m). Without a contact with the
    keeper the ball only rolls and slows down, so this never misses an event
    (tests/test_goalkeeper.py compares with checking every step)."""
    x, y, vx, vy = ball
    travel = EVENT_SPEED_FACTOR * (vx * vx + vy * vy) ** 0.5 * duration + EVENT_MARGIN
    pivot_x, pivot_y, reach = keeper_reach
    return ((x - travel <= 0.0) | (x + travel >= field["field_length"]) | (abs(y) + travel >= field["field_half_width"])
            | (((x - pivot_x) ** 2 + (y - pivot_y) ** 2) ** 0.5 - travel <= reach))


def detect_event(x: float, y: float, field: dict[str, float], keeper_reach: tuple[float, float, float],
                 touching) -> str | None:
    """The event (module docstring) of a state whose ball centre is at (x, y) (m), None if none.
    `touching()` says whether the state's contacts hold the ball on the arm (the model's
    sensor `ball_on_arm`); it is asked only
    where the ball is within the keeper's reach (`keeper_reach`: pivot x, y and reach, m),
    outside which no keeper geom can touch the ball."""
    pivot_x, pivot_y, reach = keeper_reach
    if math.hypot(x - pivot_x, y - pivot_y) <= reach and touching():
        return BLOCK
    if x < 0.0:
        return GOAL if abs(y) < field["goal_half_width"] else OUT
    if x > field["field_length"] or abs(y) > field["field_half_width"]:
        return OUT
    return None


def event_candidates(x: np.ndarray, y: np.ndarray, may_touch: np.ndarray, field: dict[str, float],
                     keeper_reach: tuple[float, float, float]) -> np.ndarray:
    """Where `detect_event` can find an event, over arrays of ball centres (m): the ball within
    the keeper's reach where it may touch the arm (`may_touch`, bool), or its centre past the
    goal line or off the field."""
    pivot_x, pivot_y, reach = keeper_reach
    return (((np.hypot(x - pivot_x, y - pivot_y) <= reach) & may_touch) | (x < 0.0) | (x > field["field_length"])
            | (np.abs(y) > field["field_half_width"]))


def step_reward(event_reward, voltage, voltage_limit: float):
    """A step's reward: the event's (`EVENT_REWARDS`) less the effort penalty EFFORT_WEIGHT
    (u / u_max)^2 of the applied voltage u (V); floats, or arrays over rows."""
    ratio = voltage / voltage_limit
    return event_reward - EFFORT_WEIGHT * (ratio * ratio)   # a product, not libm's pow: one rounding in both


def intercept(ball: np.ndarray) -> np.ndarray:
    """(crossing y, time to goal) of a ball (x, y, vx, vy) at constant velocity: where (m) and
    when (s, clipped to [0, MAX_TIME_TO_GOAL]) it reaches the goal line x = 0; a ball slower
    than MIN_APPROACH_SPEED towards the goal gets (y, MAX_TIME_TO_GOAL)."""
    x, y, vx, vy = (float(v) for v in ball)
    if vx > -MIN_APPROACH_SPEED:
        return np.array([y, MAX_TIME_TO_GOAL])
    time_to_goal = min(max(x / -vx, 0.0), MAX_TIME_TO_GOAL)
    return np.array([crossing_point(x, y, vx, vy), time_to_goal])


def aim_angle(crossing_y: float, pivot_distance: float) -> float:
    """The keeper angle (rad) whose arm crosses the goal line at `crossing_y` (m): the arm turns
    about a pivot `pivot_distance` (m) behind the line, so it crosses it at d tan(theta)."""
    return math.atan2(crossing_y, pivot_distance)


class Encoder:
    """An incremental encoder read every control step: angle quantised to `counts` per revolution,
    rate as the backward difference of successive readings over `timestep`. The angles may be
    floats (one encoder) or arrays (one per row: `GoalkeeperLockstep`'s copies)."""

    def __init__(self, counts: float, timestep: float):
        self.resolution = 2.0 * math.pi / counts
        self.timestep = timestep
        self.angle = 0.0
        self.rate = 0.0

    def reset(self, angle: float) -> None:
        self.angle, self.rate = self.quantise(angle), 0.0

    def quantise(self, angle):
        return self.resolution * np.rint(angle / self.resolution)   # half to even, as Python's round

    def read(self, angle: float) -> None:
        reading = self.quantise(angle)
        self.rate = (reading - self.angle) / self.timestep
        self.angle = reading


class Block(base.Task):
    """Block the shots (module docstring). `perception` None: the oracle (true ball state)."""

    discount = DISCOUNT

    def __init__(self, perception: PerceptionConfig | None, wide_every: int = 4,
                 speed: tuple[float, float] = SPEED, observation: str = "state", random=None):
        super().__init__(random=random)
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {sorted(OBSERVATIONS)}, got {observation!r}")
        self.observation = observation
        self.names = OBSERVATIONS[observation]
        self.perception_config = perception
        self.wide_every = int(wide_every)
        self.speed = (float(speed[0]), float(speed[1]))
        self.shots = 0
        self.shot_is_wide = False
        self.perception: BallPerception | None = None
        self.encoder: Encoder | None = None
        self._noise = np.random.default_rng(0)
        self._applied_voltage = 0.0
        self._voltage_limit = 1.0
        self._pivot_distance = 1.0
        self._bounds = (-math.inf, math.inf)   # the motor's control range, V (from the model at the first reset)

    # --- shots ----------------------------------------------------------------------------------
    def draw_shot(self, goal_half_width: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """The next shot's start (x0, y0) and velocity (vx, vy); a fixed number of draws per shot."""
        self.shots += 1
        self.shot_is_wide = self.wide_every > 0 and self.shots % self.wide_every == 0
        x0, y0 = self.random.uniform(*LAUNCH_X), self.random.uniform(*LAUNCH_Y)
        on_target = self.random.uniform(-1.0, 1.0) * (goal_half_width - radius - ON_TARGET_MARGIN)
        wide = self.random.uniform(*WIDE_AIM) * (1.0 if self.random.uniform() < 0.5 else -1.0)
        speed = self.random.uniform(*self.speed)
        aim = np.array([0.0, wide if self.shot_is_wide else on_target])
        start = np.array([x0, y0])
        direction = (aim - start) / np.linalg.norm(aim - start)
        return start, speed * direction

    def prior(self) -> tuple[np.ndarray, np.ndarray]:
        """The filter's prior: the mean shot (centre of the launch area, mean speed towards -x)."""
        mean = np.array([np.mean(LAUNCH_X), 0.0, -np.mean(self.speed), 0.0])
        return mean, PRIOR_STD

    # --- dm_control Task ------------------------------------------------------------------------
    def initialize_episode(self, physics: Physics) -> None:
        start, velocity = self.draw_shot(physics.field["goal_half_width"], physics.ball_radius())
        noise_seed = self.random.randint(2 ** 31)   # drawn by the oracle too: the same shots either way
        if self.perception_config is not None:
            self._noise = np.random.default_rng(noise_seed)   # the episode's pixel noise
        physics.set_shot(start, velocity)
        physics.set_keeper(0.0)
        physics.clear_event()
        physics.forward()
        if self.encoder is None:
            params = physics.keeper_parameters()
            self.encoder = Encoder(params["encoder_counts"], CONTROL_TIMESTEP)
            self._voltage_limit = params["voltage_limit"]
            self._pivot_distance = params["keeper_pivot_distance"]
            self._bounds = tuple(float(bound[0]) for bound in control_bounds(physics.model.ptr))
        self.encoder.reset(physics.keeper_angle())
        self._applied_voltage = 0.0
        if self.perception_config is not None:
            if self.perception is None:
                self.perception = BallPerception(physics, self.perception_config, CONTROL_TIMESTEP)
            self.perception.reset(physics, *self.prior(), self._noise)
        # (dm_control's Task.initialize_episode would call after_step: a control step that is not one)

    def before_step(self, action, physics: Physics) -> None:
        """The voltage (the one actuator's control), clipped to its range, V."""
        low, high = self._bounds
        self._applied_voltage = min(max(np.asarray(action, dtype=np.float64).item(0), low), high)
        physics.mj_data.ctrl[0] = self._applied_voltage

    def after_step(self, physics: Physics) -> None:
        self.encoder.read(physics.keeper_angle())
        if self.perception is not None:
            self.perception.advance(physics, self._noise)

    def ball_estimate(self, physics: Physics) -> np.ndarray:
        """What the task observes of the ball: (x, y, vx, vy), estimated (or true for the oracle)."""
        return physics.true_ball_state() if self.perception is None else self.perception.estimate()

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        encoder = [self.encoder.angle, self.encoder.rate]
        if self.perception is None and self.observation == "state":   # the oracle's state: one array of floats
            values = np.array(physics.true_ball_floats() + encoder)
        else:
            ball = self.ball_estimate(physics)
            if self.observation != "state":
                ball = intercept(ball)
            if self.observation == "aim":
                ball[0] = aim_angle(ball[0], self._pivot_distance) - self.encoder.angle
            values = np.concatenate([ball, encoder])
        return collections.OrderedDict(zip(self.names, values[:, None]))   # fresh, one row each

    def observation_spec(self, physics: Physics) -> collections.OrderedDict:
        """One float64 entry of shape (1,) per name (known before the first reset)."""
        return collections.OrderedDict((name, specs.Array((1,), np.float64, name)) for name in self.names)

    def get_reward(self, physics: Physics) -> float:
        return float(step_reward(EVENT_REWARDS.get(physics.event, 0.0), self._applied_voltage, self._voltage_limit))

    def get_termination(self, physics: Physics):
        return 0.0 if physics.event is not None else None

    # --- rlbench extras --------------------------------------------------------------------------
    def observation_names(self, physics: Physics) -> tuple[str, ...]:
        return self.names

    def success(self, physics: Physics) -> bool:
        """No goal conceded: the episode ended with a block or with the ball out."""
        return physics.event in (BLOCK, OUT)

    def blocked(self, physics: Physics) -> bool:
        return physics.event == BLOCK

    def parameters(self, physics: Physics) -> dict[str, float]:
        """The keeper, the field, the ball and the camera pipeline, SI units (px for the camera)."""
        model = physics.model.ptr
        camera = model.camera("overhead").id
        params = {**physics.keeper_parameters(), **physics.field,
                  "ball_radius": physics.ball_radius(), "ball_mass": float(model.body("ball").mass[0]),
                  "rolling_friction": float(model.geom("ball").friction[2]),
                  "camera_height": float(model.cam_pos[camera][2]), "camera_fovy_deg": float(model.cam_fovy[camera]),
                  "block_reward": BLOCK_REWARD, "goal_reward": GOAL_REWARD, "effort_weight": EFFORT_WEIGHT}
        cfg = self.perception_config
        if cfg is not None:
            params.update({"camera_width": float(cfg.width), "camera_height_px": float(cfg.height),
                           "camera_fps": 1.0 / (cfg.frame_every * CONTROL_TIMESTEP),
                           "camera_latency": cfg.latency_steps * CONTROL_TIMESTEP, "pixel_noise": cfg.noise_px})
        return params

    def transition_model(self, physics: Physics):
        return None   # the estimate depends on the camera pipeline's history (module docstring)

    def lockstep(self, environments) -> "GoalkeeperLockstep":
        """`rlbench.vector`'s batched stepper of copies of this task (their Environments)."""
        return GoalkeeperLockstep(environments)

    def estimated_positions(self) -> dict[str, tuple[str, int]]:
        """Observation entries that estimate a body's position, for the estimate-against-truth
        figure: name -> (model body, world axis: 0 x, 1 y); empty for the intercept observations."""
        return {"ball_x": ("ball", 0), "ball_y": ("ball", 1)} if self.observation == "state" else {}

    def camera_images(self, physics: Physics) -> dict[str, np.ndarray]:
        """The sensing camera's latest frame with the detection (magenta cross) and the current
        estimate (cyan ring) drawn on it; empty for the oracle."""
        if self.perception is None:
            return {}
        return {"overhead": self.perception.annotated_image()}


class GoalkeeperLockstep:
    """N copies of a goalkeeper task stepped at once (`rlbench.vector`'s batched mode).

    The physics of all copies runs in one `mujoco.rollout` call on their full physics states
    (`rlbench.suite.batched_physics`: the model's warm start is off, so a step depends on the
    state and the voltage alone). The events are found on the rollout's state after every
    physics step, as `Physics.step` checks them: for the copies where `event_possible` at the
    start of the control step, at the sub-steps that are `event_candidates`, with the contacts
    from MuJoCo's collision of that sub-step's positions (`detect_event`). The rest:

    - the oracle's state observation (`block_oracle`, observation "state"): on the rows, with
      one `Encoder` over the copies;
    - any other: each copy's task, on its own Environment's physics set to its end state: the
      voltage (`before_step`), the encoder and the camera pipeline with its history
      (`after_step`, positions computed first where a camera renders them), the observation,
      the reward and the termination.

    Each row equals its copy's own `Environment.step` bit for bit (tests/test_vector.py).
    `batched_physics`: the `BatchedPhysics` it steps.
    """

    def __init__(self, environments):
        env = environments[0]
        physics, task = env.physics, env.task
        self._envs = environments
        self.batched_physics = batch = BatchedPhysics(
            physics.model.ptr, control.compute_n_steps(env.control_timestep(), physics.timestep()))
        adr = physics._addresses
        self._ball_qpos = batch.qpos_columns[adr["ball_qpos"] + np.arange(2)]
        self._ball_state = np.concatenate([self._ball_qpos, batch.qvel_columns[adr["ball_dof"] + np.arange(2)]])
        self._keeper_qpos = batch.qpos_columns[adr["keeper_qpos"]]
        self._ball_on_arm = adr["ball_on_arm"]
        self._field, self._keeper_reach = physics.field, physics._keeper_reach
        self._duration = batch.n_sub_steps * physics.mj_option.timestep   # as `Physics.step` gives it
        self._collision = mujoco.MjData(batch.model)   # the contact sensor of a period's end state
        self._states = np.zeros((len(environments), batch.state_size))
        self._on_rows = task.perception_config is None and task.observation == "state"
        if self._on_rows:
            params = physics.keeper_parameters()
            self._encoder = Encoder(params["encoder_counts"], CONTROL_TIMESTEP)
            self._encoder.angle, self._encoder.rate = np.zeros(len(environments)), np.zeros(len(environments))
            self._voltage_limit = params["voltage_limit"]
            self._bounds = tuple(float(bound[0]) for bound in control_bounds(batch.model))

    def restart(self, i: int, observation: np.ndarray) -> None:
        """Copy i starts an episode: its state is read from its Environment, just reset."""
        env = self._envs[i]
        self._states[i] = self.batched_physics.state_of(env.physics.mj_data)
        if self._on_rows:
            self._encoder.angle[i], self._encoder.rate[i] = env.task.encoder.angle, env.task.encoder.rate

    def step(self, actions: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(observations (N, d), rewards (N,), terminal flags (N,)) of one control step of every
        copy (`steps`, the copies' step counts, are not needed: the task has no clock)."""
        if self._on_rows:
            low, high = self._bounds
            voltages = np.minimum(np.maximum(np.asarray(actions, dtype=np.float64)[:, 0], low), high)
            trajectory, sensors = self.batched_physics.trajectory(self._states, voltages[:, None])
        else:
            trajectory, sensors = self.batched_physics.trajectory(self._states, self._controls_of_each(actions))
        events = self._events(trajectory, sensors)
        self._states = ends = trajectory[:, -1].copy()
        if not self._on_rows:
            return self._outcome_of_each(ends, events)
        encoder = self._encoder
        encoder.read(ends[:, self._keeper_qpos])
        observation = np.column_stack([ends[:, self._ball_state], encoder.angle, encoder.rate])
        reward = step_reward(np.array([EVENT_REWARDS.get(event, 0.0) for event in events]), voltages, self._voltage_limit)
        return observation, reward, np.array([event is not None for event in events])

    def _controls_of_each(self, actions: np.ndarray) -> np.ndarray:
        """The controls (N, nu) each copy's task sets for its action (`before_step`)."""
        controls = np.empty((len(self._envs), self.batched_physics.model.nu))
        for i, (env, action) in enumerate(zip(self._envs, actions)):
            env.task.before_step(action, env.physics)
            controls[i] = env.physics.mj_data.ctrl
        return controls

    def _outcome_of_each(self, ends: np.ndarray, events: list[str | None]):
        """(observations, rewards, terminal flags) from each copy's task on its physics set to its end state."""
        envs, model = self._envs, self.batched_physics.model
        observation = np.empty((len(envs), len(envs[0].task.names)))
        reward, terminal = np.empty(len(envs)), np.empty(len(envs), dtype=bool)
        for i, env in enumerate(envs):
            task, physics = env.task, env.physics
            mujoco.mj_setState(model, physics.mj_data, ends[i], STATE_SPEC)
            physics.event = events[i]
            if task.perception is not None:
                physics.forward()   # the positions the camera renders
            task.after_step(physics)
            observation[i] = flatten(task.get_observation(physics))
            reward[i] = task.get_reward(physics)
            terminal[i] = task.get_termination(physics) is not None
        return observation, reward, terminal

    def _events(self, trajectory: np.ndarray, sensors: np.ndarray) -> list[str | None]:
        """The first event of each row over its sub-step states (N, n_sub_steps, state_size).
        A sub-step's contact sensor is computed at the start of the next (`sensors`, the
        rollout's (N, n_sub_steps, nsensordata)); the period's last one's here (`_touching`)."""
        events: list[str | None] = [None] * len(trajectory)
        ball = self._states[:, self._ball_state].T
        rows = np.flatnonzero(event_possible(ball, self._duration, self._field, self._keeper_reach))
        if not len(rows):
            return events
        centres = trajectory[rows][:, :, self._ball_qpos]   # (rows, sub-steps, 2)
        may_touch = np.ones(centres.shape[:2], dtype=bool)    # the last sub-step's is not known yet
        may_touch[:, :-1] = sensors[rows, 1:, self._ball_on_arm] > 0.0
        candidates = event_candidates(centres[..., 0], centres[..., 1], may_touch, self._field, self._keeper_reach)
        last = trajectory.shape[1] - 1
        for row, sub_step in zip(*np.nonzero(candidates)):
            i = rows[row]
            if events[i] is None:
                x, y = centres[row, sub_step].tolist()
                touching = ((lambda: self._touching(trajectory[i, last])) if sub_step == last
                            else (lambda: sensors[i, sub_step + 1, self._ball_on_arm] > 0.0))
                events[i] = detect_event(x, y, self._field, self._keeper_reach, touching)
        return events

    def _touching(self, state: np.ndarray) -> bool:
        """The contact sensor `ball_on_arm` at a full physics state (its positions' stage)."""
        model, data = self.batched_physics.model, self._collision
        data.qpos[:] = state[self.batched_physics.qpos_columns]
        mujoco.mj_fwdPosition(model, data)
        mujoco.mj_sensorPos(model, data)
        return data.sensordata[self._ball_on_arm] > 0.0


def _steps(name: str, seconds: float, minimum: int) -> int:
    steps = seconds / CONTROL_TIMESTEP
    if abs(steps - round(steps)) > 1e-9 or round(steps) < minimum:
        raise ValueError(f"{name} must be a multiple of the control period {CONTROL_TIMESTEP} s "
                         f"(and >= {minimum * CONTROL_TIMESTEP} s), got {seconds!r}")
    return int(round(steps))


def perception_config(perception: str = "rendered", camera_width: int = 128, camera_height: int = 96,
                      camera_fps: float = 50.0, camera_latency: float = 0.02, pixel_noise: float = 0.2) -> PerceptionConfig:
    """The camera pipeline of the task options (validated, with errors naming the option)."""
    if perception not in MODES:
        raise ValueError(f"perception must be one of {list(MODES)}, got {perception!r}")
    if not camera_fps > 0:
        raise ValueError(f"camera_fps must be > 0 Hz, got {camera_fps!r}")
    frame_every = _steps("camera_fps: the camera's frame period 1/camera_fps", 1.0 / camera_fps, 1)
    if not pixel_noise >= 0:
        raise ValueError(f"pixel_noise must be >= 0 px, got {pixel_noise!r}")
    return PerceptionConfig(mode=perception, width=int(camera_width), height=int(camera_height),
                            frame_every=frame_every, latency_steps=_steps("camera_latency", camera_latency, 0),
                            noise_px=float(pixel_noise))


def _environment(task: Block, time_limit: float, environment_kwargs) -> control.Environment:
    if not (isinstance(task.wide_every, int) and task.wide_every >= 0):
        raise ValueError(f"wide_every must be an integer >= 0, got {task.wide_every!r}")
    if not 0 < task.speed[0] <= task.speed[1]:
        raise ValueError(f"need 0 < min_speed <= max_speed (m/s), got {task.speed}")
    physics = physics_for(Physics, model_path("goalkeeper"))
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=CONTROL_TIMESTEP,
                               **(environment_kwargs or {}))


@SUITE.add("benchmarking")
def block(time_limit: float = DEFAULT_TIME_LIMIT, random=None, environment_kwargs=None, *,
          perception: str = "rendered", camera_width: int = 128, camera_height: int = 96, camera_fps: float = 50.0,
          camera_latency: float = 0.02, pixel_noise: float = 0.2, wide_every: int = 4,
          min_speed: float = SPEED[0], max_speed: float = SPEED[1], observation: str = "state") -> control.Environment:
    """Block shots seen through the overhead camera (module docstring)."""
    config = perception_config(perception, camera_width, camera_height, camera_fps, camera_latency, pixel_noise)
    task = Block(config, wide_every=wide_every, speed=(min_speed, max_speed), observation=observation, random=random)
    return _environment(task, time_limit, environment_kwargs)


@SUITE.add("benchmarking")
def block_oracle(time_limit: float = DEFAULT_TIME_LIMIT, random=None, environment_kwargs=None, *,
                 wide_every: int = 4, min_speed: float = SPEED[0], max_speed: float = SPEED[1],
                 observation: str = "state") -> control.Environment:
    """The same shots observed through the true ball state (no camera)."""
    task = Block(None, wide_every=wide_every, speed=(min_speed, max_speed), observation=observation, random=random)
    return _environment(task, time_limit, environment_kwargs)
