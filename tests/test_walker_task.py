"""walker/stand and walker/walk: conformance, determinism, the stance rule, fall detection and
every reward term on hand-made states (the expected values computed here from the formulas of
the task's docstring and the reference sheet's motor constants)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rlbench import suite
from rlbench.problem import describe, flatten
from rlbench.suite import walker

K_T, R, GEAR, TS = 0.00992, 8.6, 193.0, 1 / 30
TORQUE_TO_VOLTAGE = 14.0 / 3.3


def make(task="walk", **kwargs):
    return suite.load("walker", task, task_kwargs=kwargs)


@pytest.mark.parametrize("task", ["walk", "stand"])
@pytest.mark.parametrize("observation,actuation,extras,n_obs,n_act", [
    ("joints", "all", True, 16 + 15, 7), ("symmetric", "all", False, 16, 7),
    ("symmetric", "learned", True, 16 + 15, 3), ("symmetric_hips_knees", "learned", False, 10, 3),
])
def test_specs_names_and_the_first_steps_conform(task, observation, actuation, extras, n_obs, n_act):
    env = make(task, observation=observation, actuation=actuation, extras=extras)
    problem = describe(env)
    assert problem.observation_spec.shape == (n_obs,) and len(problem.observation_names) == n_obs
    assert len(set(problem.observation_names)) == n_obs
    spec = problem.action_spec
    assert spec.shape == (n_act,) and np.all(spec.minimum == -10.7) and np.all(spec.maximum == 10.7)
    assert len(spec.name.split("\t")) == n_act
    assert problem.control_timestep == pytest.approx(TS) and problem.discount == 0.9962
    assert problem.model is None
    timestep = env.reset()
    assert flatten(timestep.observation).shape == (n_obs,)
    for _ in range(3):
        timestep = env.step(np.zeros(n_act))
        assert np.all(np.isfinite(flatten(timestep.observation))) and math.isfinite(timestep.reward)
    assert env._step_limit == pytest.approx(750)   # 25 s at 30 Hz


def test_options_are_checked_with_clear_errors():
    with pytest.raises(ValueError, match="observation: 'legs' not allowed"):
        make(observation="legs")
    with pytest.raises(ValueError, match="actuation"):
        make(actuation="some")
    with pytest.raises(ValueError, match="actuation 'all' needs"):
        make(observation="symmetric_hips_knees", actuation="all")
    with pytest.raises(ValueError, match="walker action: expected 7 voltages"):
        env = make()
        env.reset()
        env.step(np.zeros(3))


def rollout(env, actions):
    timestep, out = env.reset(), []
    out.append(flatten(timestep.observation))
    for action in actions:
        timestep = env.step(action)
        out.append(np.append(flatten(timestep.observation), timestep.reward))
        if timestep.last():
            break
    return out


def test_same_seed_same_trial_and_initial_noise_depends_on_the_seed():
    actions = np.random.default_rng(3).uniform(-10.7, 10.7, (40, 7))
    first = rollout(make(random=5, initial_noise=0.05), actions)
    second = rollout(make(random=5, initial_noise=0.05), actions)
    assert len(first) == len(second) and all(np.array_equal(a, b) for a, b in zip(first, second))
    other = rollout(make(random=6, initial_noise=0.05), actions)
    assert not np.array_equal(first[0], other[0])
    # without noise every seed starts from the source's initial condition
    assert np.array_equal(rollout(make(random=1), actions[:1])[0], rollout(make(random=2), actions[:1])[0])


def test_walk_start_is_the_sources_initial_condition_on_the_floor():
    env = make(observation="joints")
    env.reset()
    physics = env.physics
    absolute = {  # segment angles from the vertical (rx28_vc_leo_walk.xml, our sign convention)
        "thigh_left": 0.0, "shin_left": 0.0, "thigh_right": 0.72, "shin_right": -0.55, "torso": -0.10}
    angles = {"torso": physics.torso_angle(), **dict(zip(walker.MOTOR_JOINTS, physics.angles(walker.MOTOR_JOINTS)))}
    assert angles["torso"] + angles["hip_left"] == pytest.approx(absolute["thigh_left"])
    assert angles["torso"] + angles["hip_right"] == pytest.approx(absolute["thigh_right"])
    assert angles["torso"] + angles["hip_right"] + angles["knee_right"] == pytest.approx(absolute["shin_right"])
    assert angles["torso"] == pytest.approx(absolute["torso"])
    lowest = min(physics.named.data.geom_xpos[g][2] for g in walker.FOOT_SENSORS) - 0.013
    assert lowest == pytest.approx(0.0, abs=1e-12)
    assert env.task.stance_is_left


def test_stance_rule_of_the_source():
    front_right = (0.0, 0.1)
    cases = [((True, False), front_right, False, True),
             ((False, True), front_right, True, False),
             ((False, False), front_right, True, True),       # memory
             ((False, False), front_right, False, False),
             ((True, True), front_right, True, False),        # the front foot stands
             ((True, True), (0.1, 0.0), False, True),
             ((True, True), (0.0, 0.0005), True, True)]       # side by side: kept
    for touching, ankles, stance, expected in cases:
        assert bool(walker.stance_after(touching, ankles, stance)) is expected
    # the rule over rows (the vector env's copies) gives each row's own answer
    touching, ankles, stances, _ = (np.array(column) for column in zip(*cases))
    rows = walker.stance_after(tuple(touching.T), tuple(ankles.T), stances)
    assert rows.tolist() == [case[3] for case in cases]
    assert walker.physical_joint("hip_stance", False) == "hip_right"
    assert walker.physical_joint("knee_swing", False) == "knee_left"
    assert walker.physical_joint("torso", False) == "torso"


def test_fall_detection_on_hand_made_angles():
    assert not walker.has_fallen(0.99, 0.0) and walker.has_fallen(1.01, 0.0) and walker.has_fallen(-1.01, 0.0)
    limit = 0.36 * math.pi
    assert not walker.has_fallen(0.2, limit - 0.21) and walker.has_fallen(0.2, limit - 0.19)
    assert walker.has_fallen(-0.2, -limit + 0.19)


def set_state(physics, qpos, qvel=None):
    physics.data.qpos[:] = qpos
    physics.data.qvel[:] = 0.0 if qvel is None else qvel
    physics.forward()


def hand_made_step(task_kwargs, start, end, action):
    """The task's step bookkeeping between two hand-set physics states (no simulation):
    before_step at `start`, the physics moved to `end`, after_step. Returns env, reward, end info."""
    env = make(**task_kwargs)
    env.reset()
    physics, task = env.physics, env.task
    set_state(physics, *start)
    task.stance_is_left = True
    task.before_step(action, physics)
    set_state(physics, *end)
    task.after_step(physics)
    return env, task.get_reward(physics), task.get_termination(physics)


def walker_qpos(torso=0.0, joints=None, z=0.0, x=0.0):
    env = make()
    names = ["root_x", "root_z", "torso"] + list(walker.MOTOR_JOINTS)
    values = {"root_x": x, "root_z": z, "torso": torso, **(joints or {})}
    qpos = np.zeros(10)
    for i, name in enumerate(names):
        qpos[env.physics.model.jnt_qposadr[env.physics.model.name2id(name, "joint")]] = values.get(name, 0.0)
    return qpos


def test_energy_progress_and_time_terms_and_the_optional_support_term_on_hand_made_states():
    # start: standing straight, feet flat on the floor; end: the right foot moved ahead and lifted
    start = walker_qpos()
    rates = np.zeros(10)
    model = make().physics.model
    dof = {n: int(model.jnt_dofadr[model.name2id(n, "joint")]) for n in ("root_x", "torso") + walker.MOTOR_JOINTS}
    rates_end = rates.copy()
    rates_end[dof["hip_left"]], rates_end[dof["knee_right"]] = 2.0, -1.0
    end = walker_qpos(joints={"hip_right": 0.3}, z=0.01)
    voltages = np.array([1.0, 4.0, -3.0, 2.0, 6.0, -1.0, 0.5])  # MOTOR_JOINTS order (observation "joints")
    env, reward, termination = hand_made_step({"observation": "joints"}, (start, rates), (end, rates_end), voltages)
    physics, task = env.physics, env.task
    # energy: hips and knees, omega the mean of start and end rates, max(0, u i) Ts
    energy = 0.0
    for joint, u in zip(walker.MOTOR_JOINTS, voltages):
        if joint in ("hip_left", "hip_right", "knee_left", "knee_right"):
            omega = 0.5 * (rates[dof[joint]] + rates_end[dof[joint]])
            energy += max(0.0, u * (u - K_T * GEAR * omega) / R) * TS
    step = task.trial.last
    assert step.energy == pytest.approx(energy, rel=1e-12) and energy > 0
    # progress: the swing (right) ankle's x gain over the stance (left) ankle's
    swing_ahead = 0.116 * math.sin(0.3) + 0.1045 * math.sin(0.3) + 0.00405 * math.cos(0.3) - 0.00405
    assert step.progress == pytest.approx(swing_ahead, abs=1e-12)
    assert step.touching == (False, False) and not step.fell and termination is None
    expected = -1.0 - 3.0 * energy + 300.0 * swing_ahead   # the source's terms: no support term
    assert reward == pytest.approx(expected, rel=1e-12)
    # the optional support term: the same step with no foot touching costs support_reward more
    _, penalised, _ = hand_made_step({"observation": "joints", "support_reward": -2.0}, (start, rates),
                                     (end, rates_end), voltages)
    assert penalised == pytest.approx(expected - 2.0, rel=1e-12)
    # the observation extras report the step
    observation = dict(zip(task.observation_names(), flatten(task.get_observation(physics))))
    assert observation["electrical_energy"] == pytest.approx(energy, rel=1e-12)
    assert observation["stance_is_left"] == 1.0


def test_a_fall_costs_125_and_ends_the_trial():
    start = walker_qpos()
    end = walker_qpos(torso=1.05, z=0.02)
    env, reward, termination = hand_made_step({}, (start, None), (end, None), np.zeros(7))
    assert env.task.trial.last.fell and termination == 0.0
    assert reward == pytest.approx(-1.0 - 125.0, abs=1e-9)   # no energy at 0 V, no progress
    # the stance leg past 0.36 pi with the torso within 1 rad also ends it
    end = walker_qpos(torso=0.3, joints={"hip_left": 0.9}, z=0.02)   # |0.3 + 0.9| = 1.2 > 1.131
    env, reward, termination = hand_made_step({}, (start, None), (end, None), np.zeros(7))
    assert env.task.trial.last.fell and termination == 0.0


def test_a_fall_in_simulation_terminates_with_discount_zero():
    env = make()
    timestep = env.reset()
    steps = 0
    while not timestep.last():   # 0 V: the robot topples
        timestep = env.step(np.zeros(7))
        steps += 1
    assert steps < 750 and timestep.discount == 0.0 and env.task.trial.fell
    last = env.task.trial.last
    assert timestep.reward == pytest.approx(-1.0 - 3.0 * last.energy + 300.0 * last.progress - 125.0, rel=1e-12)
    assert not env.task.success(env.physics)


def test_learned_actuation_holds_the_other_joints_with_the_sources_loops():
    env = make(observation="symmetric", actuation="learned")
    env.reset()
    physics, task = env.physics, env.task
    volts = task.motor_voltages(np.array([1.5, -2.5, 3.5]), physics)
    # left stance at the walk start: hip_stance = hip_left, hip_swing = hip_right, knee_swing = knee_right
    by_joint = dict(zip(walker.MOTOR_JOINTS, volts))
    assert (by_joint["hip_left"], by_joint["hip_right"], by_joint["knee_right"]) == (1.5, -2.5, 3.5)
    angles = dict(zip(walker.MOTOR_JOINTS, physics.angles(walker.MOTOR_JOINTS)))
    clip = lambda u: float(np.clip(u, -10.7, 10.7))  # noqa: E731
    assert by_joint["shoulder"] == pytest.approx(clip(TORQUE_TO_VOLTAGE * 5 * (-math.radians(15) - angles["shoulder"])))
    assert by_joint["knee_left"] == pytest.approx(clip(TORQUE_TO_VOLTAGE * 5 * (0.0 - angles["knee_left"])))
    for ankle in ("ankle_left", "ankle_right"):
        assert by_joint[ankle] == pytest.approx(clip(TORQUE_TO_VOLTAGE * 10 * (math.radians(3.72) - angles[ankle])))
    # with the right leg standing, the roles swap
    task.stance_is_left = False
    by_joint = dict(zip(walker.MOTOR_JOINTS, task.motor_voltages(np.array([1.5, -2.5, 3.5]), physics)))
    assert (by_joint["hip_right"], by_joint["hip_left"], by_joint["knee_left"]) == (1.5, -2.5, 3.5)
    assert np.all(np.abs(task.motor_voltages(np.array([50.0, -50.0, 0.0]), physics)) <= 10.7)


def test_symmetric_observation_swaps_the_legs_with_the_stance_leg():
    env = make(observation="symmetric")
    env.reset()
    physics, task = env.physics, env.task
    for stance_is_left, (stance, swing) in ((True, ("left", "right")), (False, ("right", "left"))):
        task.stance_is_left = stance_is_left
        observation = dict(zip(task.observation_names(), flatten(task.get_observation(physics))))
        for joint in ("hip", "knee", "ankle"):
            assert observation[f"{joint}_stance_angle"] == physics.angles([f"{joint}_{stance}"])[0]
            assert observation[f"{joint}_swing_angle"] == physics.angles([f"{joint}_{swing}"])[0]


def test_extras_report_speed_distance_contacts_and_torques():
    env = make(observation="joints")
    env.reset()
    for _ in range(5):
        timestep = env.step(np.full(7, 2.0))
    physics, task = env.physics, env.task
    observation = dict(zip(task.observation_names(), flatten(timestep.observation)))
    assert observation["forward_speed"] == physics.named.data.qvel["root_x"][0]
    assert observation["distance"] == pytest.approx(physics.torso_x() - task.trial.start_x)
    assert [observation[f"{s}_force"] for s in walker.FOOT_SENSORS] == list(physics.foot_forces())
    for joint, rate in zip(walker.MOTOR_JOINTS, physics.rates(walker.MOTOR_JOINTS)):
        expected = 0.75 * GEAR * K_T * (2.0 - K_T * GEAR * rate) / R
        assert observation[f"{joint}_torque"] == pytest.approx(expected, rel=1e-12)
    figures = task.episode_figures(physics)
    assert figures["duration"] == pytest.approx(5 * TS) and figures["fell"] == 0.0


@pytest.mark.parametrize("observation,actuation", [("symmetric", "all"), ("symmetric", "learned"), ("joints", "all")])
def test_the_inline_step_path_equals_dm_controls_physics_and_the_named_reads(observation, actuation):
    """The walker steps through `common.InlineCheckedPhysics` and per-stance lookup tables. Over
    random trials (falls and resets included) it must leave mjData, the observations and the
    rewards exactly as dm_control's own Physics.step/forward/set_control do, and every
    role-named observation must be the named joint that `physical_joint` gives for the stance."""
    import types

    from dm_control import mujoco as dm_mujoco

    envs = [make(observation=observation, actuation=actuation, initial_noise=0.05, random=3) for _ in range(2)]
    for method in ("step", "forward", "set_control"):
        setattr(envs[1].physics, method, types.MethodType(getattr(dm_mujoco.Physics, method), envs[1].physics))
    rng = np.random.default_rng(0)
    n_act = envs[0].action_spec().shape[0]
    timesteps = [env.reset() for env in envs]
    stances, resets = set(), 0
    for _ in range(400):
        action = rng.uniform(-12.0, 12.0, n_act)   # beyond the 10.7 V limit: the clip is exercised
        if timesteps[0].last():
            timesteps, resets = [env.reset() for env in envs], resets + 1
        else:
            timesteps = [env.step(action) for env in envs]
        ours, theirs = timesteps
        assert ours.reward == theirs.reward and ours.step_type == theirs.step_type
        assert flatten(ours.observation).tobytes() == flatten(theirs.observation).tobytes()
        data = [env.physics.data.ptr for env in envs]
        for field in ("qpos", "qvel", "qacc", "ctrl", "sensordata", "site_xpos", "actuator_force"):
            assert getattr(data[0], field).tobytes() == getattr(data[1], field).tobytes(), field
        task, physics = envs[0].task, envs[0].physics
        stances.add(task.stance_is_left)
        for joint in walker.OBSERVED_JOINTS[observation]:
            named = walker.physical_joint(joint, task.stance_is_left)
            assert ours.observation[f"{joint}_angle"][0] == physics.named.data.qpos[named][0]
            assert ours.observation[f"{joint}_velocity"][0] == physics.named.data.qvel[named][0]
    assert stances == {True, False} and resets > 0   # both stances and a reset were exercised


def test_all_actuation_maps_role_named_actions_to_the_stance_legs_motors():
    env = make(observation="symmetric", actuation="all")
    env.reset()
    physics, task = env.physics, env.task
    action = np.array([0.5, 1.0, -2.0, 3.0, -4.0, 5.0, 20.0])   # shoulder, hip/knee/ankle stance/swing
    for stance_is_left in (True, False):
        task.stance_is_left = stance_is_left
        by_joint = dict(zip(walker.MOTOR_JOINTS, task.motor_voltages(action, physics)))
        expected = {walker.physical_joint(name, stance_is_left): min(value, 10.7)
                    for name, value in zip(task.action_names(), action)}
        assert by_joint == expected
