"""Every task of `rlbench.suite` against dm_control's conventions and the rlbench extras."""
from __future__ import annotations

import inspect

import numpy as np
import pytest
from dm_control.rl import control

from rlbench import mdp, suite
from rlbench_models import model_path
from rlbench.suite.joint_state import wrap_angle

TASKS = [pytest.param(domain, task, id=f"{domain}-{task}") for domain, task in suite.ALL_TASKS]
RANDOMISED = [("rotary_pendulum", "swingup", {}), ("rotary_pendulum", "balance", {}),
              ("dcsc_pendulum", "swingup", {"random_start": True})]
OBSERVATION_NAMES = {
    "dcsc_pendulum": ("pendulum_angle", "pendulum_velocity"),
    "rotary_pendulum": ("arm_angle", "pendulum_angle", "arm_velocity", "pendulum_velocity"),
    ("spring_arm", "move"): ("arm_angle", "arm_velocity"),
    ("spring_arm", "pick_and_place"): ("arm_angle", "arm_velocity", "target", "dwell"),
    ("rotary_pendulum", "track"): ("arm_angle", "pendulum_angle", "arm_velocity", "pendulum_velocity",
                                   "arm_reference"),
}


def observation_names(domain, task, env):
    """The expected names: this table's for the joint-state robots (per (domain, task) where
    the tasks differ, else per domain); the walker's and goalkeeper's own (their test files
    check them against the source's formulation)."""
    names = OBSERVATION_NAMES.get((domain, task)) or OBSERVATION_NAMES.get(domain)
    return names if names is not None else env.task.observation_names(env.physics)


def zero_action(env) -> np.ndarray:
    return np.zeros(env.action_spec().shape)


def flat(observation) -> np.ndarray:
    return np.concatenate([np.ravel(v) for v in observation.values()])


def random_episode(env, rng, max_steps=None):
    """TimeSteps of one episode under uniform random actions within the action spec."""
    spec = env.action_spec()
    steps = [env.reset()]
    while not steps[-1].last() and (max_steps is None or len(steps) <= max_steps):
        steps.append(env.step(rng.uniform(spec.minimum, spec.maximum)))
    return steps


def test_every_robot_model_is_a_domain_and_every_domain_lists_its_tasks():
    """Inventory-free: a robot added to models/ and to `suite.DOMAINS` is covered by every test
    here that iterates `suite.ALL_TASKS`, without editing a test."""
    robots = {path.stem for path in model_path("dcsc_pendulum").parent.glob("*.xml")}
    assert robots == set(suite.DOMAINS)
    assert suite.ALL_TASKS == tuple((domain, task) for domain, module in suite.DOMAINS.items() for task in module.SUITE)
    assert all(module.SUITE for module in suite.DOMAINS.values())
    assert set(suite.task_names()) == set(suite.DOMAINS) | set(mdp.SUITES)


@pytest.mark.parametrize("domain,task", TASKS)
def test_episode_conforms_to_specs(domain, task):
    env = suite.load(domain, task, {"random": 0})
    observation_spec, action_spec = env.observation_spec(), env.action_spec()
    assert len(action_spec.shape) == 1 and np.all(action_spec.minimum == -action_spec.maximum)
    steps = random_episode(env, np.random.default_rng(0))
    is_angle = np.array([n.endswith("_angle") for n in observation_names(domain, task, env)])
    for step in steps:
        assert list(step.observation) == list(observation_spec)
        for name, value in step.observation.items():
            observation_spec[name].validate(value)
            assert value.dtype == np.float64
        angles = flat(step.observation)[is_angle]  # wrapped, or (spring arm) bounded inside
        assert np.all((angles >= -np.pi) & (angles < np.pi))
    for step in steps[1:]:
        assert isinstance(step.reward, float) and np.isfinite(step.reward)
        assert step.discount in (0.0, 1.0)
    if steps[-1].discount != 0.0:  # ran to the task factory's default time limit
        time_limit = inspect.signature(suite.DOMAINS[domain].SUITE[task]).parameters["time_limit"].default
        assert len(steps) - 1 == round(time_limit / env.control_timestep())
    assert isinstance(env.task.success(env.physics), bool)


@pytest.mark.parametrize("domain,task", TASKS)
def test_observation_names_order_the_flat_observation(domain, task):
    env = suite.load(domain, task, {"random": 1}, environment_kwargs={"flat_observation": True})
    names = env.task.observation_names(env.physics)
    assert names == observation_names(domain, task, env)
    observation = env.reset().observation["observations"]
    assert observation.shape == (len(names),)
    # Every joint-state entry is read by the physics accessor of the same name.
    accessors = [n for n in names if hasattr(env.physics, n)]
    assert accessors or domain in ("walker", "goalkeeper")
    np.testing.assert_array_equal(observation[[names.index(n) for n in accessors]],
                                  np.ravel([getattr(env.physics, n)() for n in accessors]))


@pytest.mark.parametrize("domain,task", TASKS)
def test_deterministic_for_a_seed(domain, task):
    kwargs = {"random": 7, "random_start": True} if domain == "dcsc_pendulum" else {"random": 7}
    runs = [[flat(s.observation) for s in random_episode(suite.load(domain, task, kwargs),
                                                         np.random.default_rng(3), max_steps=50)]
            for _ in range(2)]
    assert len(runs[0]) == len(runs[1])
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("domain,task", TASKS)
def test_observations_are_fresh_arrays(domain, task):
    env = suite.load(domain, task, {"random": 0})
    first = env.reset().observation
    second = env.step(zero_action(env)).observation
    for name in first:
        assert not np.shares_memory(first[name], second[name])
        for physics_array in (env.physics.data.qpos, env.physics.data.qvel):
            assert not np.shares_memory(second[name], physics_array)
    before = env.physics.data.qpos.copy()
    for value in second.values():
        value += 1.0
    np.testing.assert_array_equal(env.physics.data.qpos, before)


@pytest.mark.parametrize("domain,task,options", RANDOMISED)
def test_two_resets_differ_where_the_start_is_random(domain, task, options):
    env = suite.load(domain, task, {"random": 0, **options})
    assert not np.array_equal(flat(env.reset().observation), flat(env.reset().observation))


def test_dcsc_default_start_is_hanging_at_rest():
    env = suite.load("dcsc_pendulum", "swingup", {"random": 0})
    for _ in range(2):
        np.testing.assert_array_equal(flat(env.reset().observation), [-np.pi, 0.0])


def test_furuta_starts_near_their_centres():
    for task, alpha in (("swingup", -np.pi), ("balance", 0.0)):
        env = suite.load("rotary_pendulum", task, {"random": 5})
        x = flat(env.reset().observation)
        assert np.all(np.abs(wrap_angle(x - [0.0, alpha, 0.0, 0.0])) <= 0.05)


def test_dcsc_reward_is_the_lectures_rho_on_the_start_state_and_applied_voltage():
    env = suite.load("dcsc_pendulum", "swingup")
    env.reset()
    env.physics.set_joint_state(np.array([0.7, -4.0]))
    step = env.step(np.array([5.0]))  # beyond the 3 V limit: the motor gets 3 V
    assert step.reward == pytest.approx(-(5 * 0.7 ** 2 + 0.1 * 4.0 ** 2) - 1 * 3.0 ** 2, rel=1e-14)
    assert env.physics.motor_voltage() == 3.0
    assert env.task.discount == 0.98


def test_furuta_reward_is_the_documented_quadratic_cost():
    env = suite.load("rotary_pendulum", "swingup")
    env.reset()
    x = np.array([0.3, -2.0, 1.5, -4.0])
    env.physics.set_joint_state(x)
    step = env.step(np.array([-4.0]))
    expected = -(1.0 * x[0] ** 2 + 5.0 * x[1] ** 2 + 0.05 * x[2] ** 2 + 0.1 * x[3] ** 2 + 0.1 * 4.0 ** 2)
    assert step.reward == pytest.approx(expected, rel=1e-14)
    assert env.task.discount == 0.99


def test_dcsc_velocity_is_saturated_and_angle_wrapped_in_the_physics_state():
    env = suite.load("dcsc_pendulum", "swingup")
    env.reset()
    env.physics.set_joint_state(np.array([3.1, 60.0]))
    step = env.step(np.array([3.0]))
    assert flat(step.observation)[1] == 15 * np.pi
    assert -np.pi <= flat(step.observation)[0] < 0  # passed pi, wrapped
    np.testing.assert_array_equal(env.physics.joint_state(), flat(step.observation))


def test_balance_terminates_when_the_pendulum_falls():
    env = suite.load("rotary_pendulum", "balance", {"random": 0})
    steps = [env.reset()]
    while not steps[-1].last():
        steps.append(env.step(np.zeros(1)))
    assert steps[-1].discount == 0.0
    assert len(steps) - 1 < 500  # before the 5 s limit
    assert abs(env.physics.pendulum_angle()) > np.radians(20)
    assert all(abs(flat(s.observation)[1]) <= np.radians(20) for s in steps[:-1])


def test_success_region():
    env = suite.load("dcsc_pendulum", "swingup")
    env.reset()
    for state, inside in (([0.05, 0.5], True), ([0.05, 2.0], False), ([0.2, 0.0], False)):
        env.physics.set_joint_state(np.array(state))
        assert env.task.success(env.physics) is inside
    env = suite.load("rotary_pendulum", "balance")
    env.reset()
    for state, inside in (([0.4, 0.05, 3, 3], True), ([0.6, 0.05, 0, 0], False), ([0.0, 0.15, 0, 0], False)):
        env.physics.set_joint_state(np.array(state, dtype=float))
        assert env.task.success(env.physics) is inside


def test_dcsc_random_starts_hang_with_the_hanging_probability():
    """random_start with hanging_probability p: each episode starts hanging with probability p,
    else uniform over the state box; p = 0 draws the same starts as random_start alone."""
    def starts(kwargs, episodes):
        env = suite.load("dcsc_pendulum", "swingup", {"random": 3, "random_start": True, **kwargs})
        return np.array([flat(env.reset().observation) for _ in range(episodes)])

    hanging = np.array([-np.pi, 0.0])
    mixed = starts({"hanging_probability": 0.3}, 400)
    at_hanging = np.all(np.isclose(mixed, hanging), axis=1)
    assert 90 <= at_hanging.sum() <= 150                                # binomial(400, 0.3): 120 +- 9
    others = mixed[~at_hanging]
    assert others[:, 0].min() < -2.5 and others[:, 0].max() > 2.5 and np.abs(others[:, 1]).max() > 40.0
    np.testing.assert_array_equal(starts({"hanging_probability": 0.0}, 20), starts({}, 20))
    assert np.all(np.isclose(starts({"hanging_probability": 1.0}, 5), hanging))
    for bad in (1.5, -0.1, "half", True):
        with pytest.raises(ValueError, match="hanging_probability must be a number in"):
            suite.load("dcsc_pendulum", "swingup", {"random_start": True, "hanging_probability": bad})
    with pytest.raises(ValueError, match="hanging_probability applies to random starts"):
        suite.load("dcsc_pendulum", "swingup", {"hanging_probability": 0.5})


def test_unknown_domain_or_task_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown domain 'cartpole'.*dcsc_pendulum"):
        suite.load("cartpole", "swingup")
    with pytest.raises(ValueError, match="unknown task 'balance'.*swingup"):
        suite.load("dcsc_pendulum", "balance")
    with pytest.raises(ValueError, match="random_start"):
        suite.load("dcsc_pendulum", "swingup", {"random_start": "yes"})


@pytest.mark.parametrize("domain,task", TASKS)
@pytest.mark.parametrize("bad_velocity", [np.nan, 1e12])
def test_diverged_simulation_raises_physics_error(domain, task, bad_velocity):
    env = suite.load(domain, task, {"random": 0})
    env.reset()
    env.physics.data.qvel[0] = bad_velocity
    with pytest.raises(control.PhysicsError):
        env.step(zero_action(env))


def test_wrap_angle_range_and_identity_inside():
    inside = np.array([-np.pi, -1e-300, 0.0, 1.0, np.nextafter(np.pi, 0)])
    np.testing.assert_array_equal(wrap_angle(inside), inside)
    outside = np.array([np.pi, -1e-17 - np.pi, 3 * np.pi, -7.5, 100.0])
    wrapped = wrap_angle(outside)
    assert np.all((wrapped >= -np.pi) & (wrapped < np.pi))
    np.testing.assert_allclose(np.cos(wrapped), np.cos(outside), atol=1e-13)
    np.testing.assert_allclose(np.sin(wrapped), np.sin(outside), atol=1e-13)


INLINE_TASKS = [pytest.param(domain, task, id=f"{domain}-{task}") for domain, task in suite.ALL_TASKS
                if domain != "goalkeeper" or task == "block_oracle"]   # the camera keeper: tests/test_perception.py


@pytest.mark.parametrize("domain,task", INLINE_TASKS)
def test_the_inline_physics_equals_dm_controls_over_steps_and_resets(domain, task):
    """`fast_physics.InlineCheckedPhysics` runs dm_control's step, forward, set_control, reset,
    after_reset and reset_context on the raw structs. A copy of the task on dm_control's own
    methods (the goalkeeper keeps its event-checking step) must give the same observations,
    rewards, step types and mjData, bit for bit, over random episodes with resets, the actions
    beyond their bounds (the clip exercised); `joint_state` is the concatenation it stands for."""
    import types

    from dm_control import mujoco as dm_mujoco

    envs = [suite.load(domain, task, {"random": 4}) for _ in range(2)]
    methods = ["forward", "set_control", "reset", "after_reset", "reset_context"] + ([] if domain == "goalkeeper" else ["step"])
    for method in methods:
        setattr(envs[1].physics, method, types.MethodType(getattr(dm_mujoco.Physics, method), envs[1].physics))
    rng, spec = np.random.default_rng(1), envs[0].action_spec()
    flags = [env.physics.model.opt.disableflags for env in envs]
    timesteps, resets = [env.reset() for env in envs], 0
    for i in range(300):
        if timesteps[0].last() or i % 100 == 99:   # also mid-episode: the long episodes reset too
            timesteps, resets = [env.reset() for env in envs], resets + 1
        else:
            action = rng.uniform(1.5 * spec.minimum, 1.5 * spec.maximum)
            timesteps = [env.step(action) for env in envs]
        ours, theirs = timesteps
        assert (ours.reward, ours.discount, ours.step_type) == (theirs.reward, theirs.discount, theirs.step_type)
        assert flat(ours.observation).tobytes() == flat(theirs.observation).tobytes()
        data = [env.physics.data.ptr for env in envs]
        for field in ("time", "qpos", "qvel", "qacc", "act", "ctrl", "qacc_warmstart", "userdata", "sensordata",
                      "xpos", "actuator_force", "mocap_pos"):
            assert np.asarray(getattr(data[0], field)).tobytes() == np.asarray(getattr(data[1], field)).tobytes(), field
        assert envs[0].physics.data.warning.number.tobytes() == envs[1].physics.data.warning.number.tobytes()
        assert [env.physics.model.opt.disableflags for env in envs] == flags   # actuation enabled again after resets
    physics = envs[0].physics
    if hasattr(physics, "joint_state"):
        d = physics.data.ptr
        qpos_adr, dof_adr = physics.state_indices
        expected = np.concatenate([d.qpos[qpos_adr], d.qvel[dof_adr], d.userdata[:getattr(physics, "task_entries", 0)]])
        assert physics.joint_state().tobytes() == expected.tobytes()
    assert resets >= 2


def test_clip_floats_is_numpys_min_max_bit_for_bit():
    """`clip_floats` stands for np.minimum(np.maximum(x, low), high) on Python floats: the same
    value and sign of zero on ties (numpy gives the bound), NaN kept, infinite bounds."""
    from rlbench.suite.joint_state import clip_floats

    specials = [-np.inf, -3.0, -1.0, -0.0, 0.0, 1e-300, 1.0, 3.0, np.inf, np.nan]
    bounds = [(-1.0, 1.0), (-0.0, 0.0), (0.0, -0.0), (0.0, 0.0), (-0.0, -0.0), (-np.inf, np.inf), (-3.0, 0.0), (1.0, 1.0)]
    for low, high in bounds:
        values = np.array(specials)
        expected = np.minimum(np.maximum(values, low), high)
        got = np.array(clip_floats(values.tolist(), [low] * len(values), [high] * len(values)))
        assert got.tobytes() == expected.tobytes(), (low, high)


def test_a_margin_shrinks_every_box_region_about_its_centre():
    """`success_within(physics, margin)` on the tasks whose success region is a box on the state
    (the pendulums): at margin 1 it is `success`; an entry at 0.9 of its bound (either side) is in
    the region but not in the region shrunk to 0.8, one at 0.7 is in both. The other tasks have
    none, and `problem.supports_margin` says so."""
    from rlbench import problem
    shrinkable = []
    for domain, task in suite.ALL_TASKS:
        env = suite.load(domain, task, {"random": 0})
        env.reset()
        if env.task.success_within is None:
            assert not problem.supports_margin(env), (domain, task)
            continue
        assert problem.supports_margin(env)
        shrinkable.append((domain, task))
        names = env.task.observation_names(env.physics)
        for name, (low, high, *_) in env.task.success_bounds().items():
            assert low == -high, (domain, task, name)
            for side in (1.0, -1.0):
                for fraction, inside_shrunk in ((0.9, False), (0.7, True)):
                    state = np.zeros_like(env.physics.joint_state())
                    state[names.index(name)] = side * fraction * high
                    env.physics.set_joint_state(state)
                    assert env.task.success(env.physics) and env.task.success_within(env.physics, 1.0)
                    assert env.task.success_within(env.physics, 0.8) is inside_shrunk, (domain, task, name, side)
                    assert problem.in_success_region(env, 0.8) is inside_shrunk
    assert shrinkable == [("dcsc_pendulum", "swingup"), ("rotary_pendulum", "swingup"),
                          ("rotary_pendulum", "balance"), ("rotary_pendulum", "track")]
