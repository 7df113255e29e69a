"""The vectorised environment against N separate Environments with the same seeds (rlbench/vector.py)."""
from __future__ import annotations

import sys

import numpy as np
import pytest

from rlbench import mdp, suite
from rlbench.problem import flatten
from rlbench.vector import VectorEnv

# Short episodes so that every run crosses auto-resets; the goalkeeper's camera makes its steps slow.
SHORT = {"dcsc_pendulum": 0.1, "rotary_pendulum": 0.2, "spring_arm": 0.5, "walker": 0.2, "goalkeeper": 0.1,
         "gridworld": 6, "cleaning_robot": 4}
STEPS = {"goalkeeper": 8}
SEEDS = (3, 11, 12)
FEWER_SEEDS = {"goalkeeper": (3, 11)}  # its camera renderer takes about a second to start, per copy
TASKS = [pytest.param(domain, task, id=f"{domain}-{task}")
         for domain, tasks in suite.task_names().items() for task in tasks]
EXPECT_BATCHED = {("dcsc_pendulum", "swingup"), ("rotary_pendulum", "swingup"), ("rotary_pendulum", "balance"),
                  ("rotary_pendulum", "track"),
                  ("spring_arm", "move"), ("spring_arm", "pick_and_place"),
                  ("walker", "walk"), ("walker", "stand"), ("goalkeeper", "block"), ("goalkeeper", "block_oracle")}


def random_actions(spec, rng: np.random.Generator, n: int) -> np.ndarray:
    """n actions from the spec, a fifth of the continuous ones outside its bounds (clipped by the task)."""
    if hasattr(spec, "num_values"):
        return rng.integers(spec.num_values, size=n)
    return rng.uniform(1.25 * spec.minimum, 1.25 * spec.maximum, size=(n, *spec.shape))


def assert_copies_equal_separate_environments(domain, task, kwargs, seeds, steps, hard=False, final_rewards=None):
    """Steps a VectorEnv and separate Environments with the same seeds under the same random
    actions (`hard`: the action spec's maximum), asserting every observation, reward and flag
    equal, bit for bit; returns (the VectorEnv, resets, terminations, the next observations).
    `final_rewards`: a list that gets the reward of every terminating step."""
    vector = VectorEnv(domain, task, seeds, task_kwargs=kwargs)
    separate = [suite.load(domain, task, {**kwargs, "random": seed}) for seed in seeds]
    observations = vector.reset()
    for env, observation in zip(separate, observations):
        np.testing.assert_array_equal(flatten(env.reset().observation), observation)
    rng = np.random.default_rng(0)
    resets = terminations = 0
    seen = []
    for _ in range(steps):
        actions = random_actions(vector.action_spec(), rng, len(seeds))
        if hard:
            actions[:] = vector.action_spec().maximum
        step = vector.step(actions)
        for i, env in enumerate(separate):
            timestep = env.step(actions[i])
            np.testing.assert_array_equal(flatten(timestep.observation), step.next_observation[i])
            assert float(timestep.reward) == step.reward[i]
            assert step.terminated[i] == (timestep.last() and timestep.discount == 0.0)
            assert step.truncated[i] == (timestep.last() and timestep.discount == 1.0)
            if timestep.last():
                np.testing.assert_array_equal(flatten(env.reset().observation), step.observation[i])
            else:
                np.testing.assert_array_equal(step.observation[i], step.next_observation[i])
        resets += int(step.done.sum())
        terminations += int(step.terminated.sum())
        if final_rewards is not None:
            final_rewards += step.reward[step.terminated].tolist()
        seen.append(step.next_observation)
    return vector, resets, terminations, np.array(seen)


@pytest.mark.parametrize("domain,task", TASKS)
def test_copies_equal_separate_environments_bitwise_across_resets(domain, task):
    kwargs, seeds = {"time_limit": SHORT.get(domain, 5 if domain in mdp.SUITES else 0.2)}, FEWER_SEEDS.get(domain, SEEDS)
    # balance: swing hard one way, so the pendulum falls before the time limit
    vector, resets, terminations, _ = assert_copies_equal_separate_environments(
        domain, task, kwargs, seeds, STEPS.get(domain, 40), hard=task == "balance")
    assert vector.batched == ((domain, task) in EXPECT_BATCHED)
    assert resets > 0
    if task == "balance":
        assert terminations > 0


@pytest.mark.parametrize("shape", ["step", "ramp"])
def test_batched_track_sets_each_copys_reference_at_its_own_step(shape):
    """The track's reference follows each copy's clock and sign: it changes within each
    episode (a step, or the ramp's three increments), the copies draw both signs."""
    kwargs = {"time_limit": 0.15, "reference_time": 0.04, "ramp_time": 0.03, "reference_shape": shape}
    seeds = (3, 11, 12, 5)
    vector, resets, _, seen = assert_copies_equal_separate_environments("rotary_pendulum", "track", kwargs, seeds, 40)
    assert vector.batched and resets >= len(seeds)
    references = seen[:, :, -1]
    assert (references > 0).any() and (references < 0).any()
    assert len(np.unique(np.abs(references))) == (2 if shape == "step" else 4)   # 0, 0.5 rad; the ramp's steps between


@pytest.mark.parametrize("kwargs", [
    {"observation": "symmetric", "actuation": "learned", "initial_noise": 0.05},
    {"observation": "symmetric_hips_knees", "actuation": "learned", "extras": False, "support_reward": -2.0},
    {"observation": "joints", "initial_noise": 0.1, "time_limit": 3.0}])
def test_batched_walker_equals_separate_environments_over_its_options(kwargs):
    """The walker's lockstep (full physics states through one rollout, the stance legs per copy)
    against separate Environments: the role-named observations and actions follow each copy's
    own stance leg, falls end episodes at different steps, and both legs stand in some copies."""
    kwargs = {"time_limit": 1.0, **kwargs}
    vector, _, terminations, seen = assert_copies_equal_separate_environments(
        "walker", "walk", kwargs, (3, 11, 12, 5), 60)
    assert vector.batched and terminations > 0
    if "stance_is_left" in vector.problem.observation_names:
        stance = seen[:, :, vector.problem.observation_names.index("stance_is_left")]
        assert (stance == 1.0).any() and (stance == 0.0).any()


@pytest.mark.parametrize("initial_noise", [0.0, 0.05])
def test_walker_copies_restart_from_the_one_start_without_a_reset(initial_noise):
    """Without start noise every episode starts the same: auto-resets restart copies from that
    state, and their Environments are reset only by `reset()`; with noise every episode is one."""
    vector = VectorEnv("walker", "walk", (3, 11), task_kwargs={"time_limit": 0.5, "initial_noise": initial_noise})
    calls = []
    for i, env in enumerate(vector.envs):
        env.reset = (lambda reset, i: lambda: calls.append(i) or reset())(env.reset, i)
    vector.reset()
    episodes = 2
    for _ in range(30):   # 0.5 s at 30 Hz is 15 steps: every copy's episode ends twice or more
        episodes += int(vector.step(np.zeros((2, *vector.action_spec().shape))).done.sum())
    assert episodes > 2
    assert len(calls) == (2 if initial_noise == 0.0 else episodes)


@pytest.mark.parametrize("task,kwargs,steps", [("block_oracle", {}, 400), ("block", {"perception": "projected"}, 400),
                                               ("block", {}, 150)])
def test_batched_goalkeeper_equals_separate_environments_through_its_events(task, kwargs, steps):
    """Blocks (+1), goals (-1) and balls out (0, less the effort), found on the rollout's
    sub-step states: every copy's events, rewards and camera estimates equal its own
    Environment's."""
    rewards = []
    vector, _, _, _ = assert_copies_equal_separate_environments("goalkeeper", task, kwargs, (3, 11, 12, 5), steps,
                                                                final_rewards=rewards)
    assert vector.batched
    rewards = np.array(rewards)
    kinds = [(rewards > 0.5).sum(), (rewards < -0.5).sum(), (np.abs(rewards) < 0.5).sum()]
    assert min(kinds) >= (1 if steps < 400 else 3), kinds


def test_batched_physics_refuses_a_model_whose_step_depends_on_the_warm_start():
    import mujoco

    from rlbench.suite.batched_physics import BatchedPhysics
    xml = """<mujoco><option>{flag}</option><worldbody><geom type="plane" size="1 1 .1"/>
             <body pos="0 0 .1"><freejoint/><geom size=".05"/></body></worldbody></mujoco>"""
    with pytest.raises(ValueError, match="warm start is enabled"):
        BatchedPhysics(mujoco.MjModel.from_xml_string(xml.format(flag="")), 1)
    BatchedPhysics(mujoco.MjModel.from_xml_string(xml.format(flag='<flag warmstart="disable"/>')), 1)


def test_batched_physics_raises_physics_error_on_a_diverged_state():
    from dm_control.rl import control

    from rlbench.suite.batched_physics import BatchedPhysics
    env = suite.load("walker", "walk", {"random": 0})
    env.reset()
    physics = BatchedPhysics(env.physics.model.ptr, 20)
    states = np.tile(physics.state_of(env.physics.data.ptr), (2, 1))
    physics.step(states, np.zeros((2, env.physics.model.nu)))
    states[1, physics.qvel_columns] = 1e12   # beyond MuJoCo's bound on velocities: it warns and resets
    with pytest.raises(control.PhysicsError):
        physics.step(states, np.zeros((2, env.physics.model.nu)))


def test_batched_mode_checks_and_exclusions(monkeypatch):
    from rlbench.suite import goalkeeper

    monkeypatch.delattr(goalkeeper.Block, "lockstep")   # a task with neither way to batch it
    with pytest.raises(ValueError, match="cannot be stepped batched: .*nor a batched transition model"):
        VectorEnv("goalkeeper", "block_oracle", [0], batched=True)
    assert not VectorEnv("goalkeeper", "block_oracle", [0]).batched   # "auto": per copy
    monkeypatch.undo()
    with pytest.raises(ValueError, match="cannot be stepped batched: a discrete MDP"):
        VectorEnv("gridworld", next(iter(suite.task_names()["gridworld"])), [0], batched=True)
    assert not VectorEnv("dcsc_pendulum", "swingup", [0], batched=False).batched
    with pytest.raises(ValueError, match=r"batched: 'yes' is not allowed; allowed: \['auto', True, False\]"):
        VectorEnv("dcsc_pendulum", "swingup", [0], batched="yes")
    with pytest.raises(ValueError, match="'random' is not allowed"):
        VectorEnv("dcsc_pendulum", "swingup", [0], task_kwargs={"random": 1})


def test_bad_actions_and_order_are_clear_errors():
    vector = VectorEnv("rotary_pendulum", "swingup", [0, 1])
    with pytest.raises(RuntimeError, match="reset"):
        vector.step(np.zeros((2, 1)))
    vector.reset()
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 1\)"):
        vector.step(np.zeros(2))


def test_returned_arrays_are_fresh():
    vector = VectorEnv("dcsc_pendulum", "swingup", [0, 1], task_kwargs={"random_start": True})
    first = vector.reset()
    first[:] = 123.0  # must not leak into the copies' states
    step = vector.step(np.zeros((2, 1)))
    assert np.all(np.abs(step.next_observation[:, 0]) <= np.pi)
    step.observation[:] = 0.0
    again = vector.step(np.zeros((2, 1)))
    assert not np.array_equal(again.next_observation, np.zeros((2, 2)))


def test_copies_draw_their_own_start_states():
    vector = VectorEnv("rotary_pendulum", "swingup", [0, 1, 0])
    observations = vector.reset()
    np.testing.assert_array_equal(observations[0], observations[2])
    assert not np.array_equal(observations[0], observations[1])


def test_bench_measures_the_vector_against_its_rollout():
    from rlbench.bench import speed as bench

    row = bench.task_rates("dcsc_pendulum", "swingup", steps=40, batches=(1, 4))
    assert row["vector_batched"] and row["physics_substeps"] == 5
    assert set(row["vector_per_s"]) == set(row["rollout_per_s"]) == {1, 4}
    assert all(rate > 0 for rate in [*row["vector_per_s"].values(), *row["rollout_per_s"].values()])
    track = bench.task_rates("rotary_pendulum", "track", steps=20, batches=(1, 64))
    assert track["vector_batched"] and set(track["vector_per_s"]) == set(track["rollout_per_s"]) == {1, 64}
    walker = bench.task_rates("walker", "walk", steps=20, batches=(1, 4))   # batched on full physics states
    assert walker["vector_batched"] and set(walker["vector_per_s"]) == set(walker["rollout_per_s"]) == {1, 4}
    keeper = bench.task_rates("goalkeeper", "block_oracle", steps=20, batches=(1, 4))   # full physics states too
    assert keeper["vector_batched"] and set(keeper["vector_per_s"]) == set(keeper["rollout_per_s"]) == {1, 4}
    per_copy = {**keeper, "vector_batched": False, "rollout_per_s": {}, "vector_per_s": {1: 1e3}}
    assert np.isfinite(row["wrapper_cpu_us"])
    # the bare loop drives the model's actuators, which need not match the action spec (the walker)
    walker = suite.load("walker", "walk", {"random": 0})
    assert walker.action_spec().shape[0] != walker.physics.model.nu
    assert np.isfinite(bench.wrapper_cpu_us(walker, 20, steps=5, blocks=1))
    walker_row = {"env_steps_per_s": 2e3, "raw_mj_step_per_s": 4e3, "physics_substeps": 20, "wrapper_cpu_us": 90.0,
                  "rollout_per_s": {}, "vector_per_s": {1: 1e3}, "reference": bench.reference_for("walker/walk")}
    pendulum = {"env_steps_per_s": 1e4, "raw_mj_step_per_s": 1e5, "physics_substeps": 1, "wrapper_cpu_us": 20.0}
    dm_walker = {"env_steps_per_s": 5e3, "raw_mj_step_per_s": 1e4, "physics_substeps": 10, "wrapper_cpu_us": 45.0}
    table = bench.format_table({"references": {"dm_control pendulum/swingup": pendulum, "dm_control walker/walk": dm_walker},
                                "batches": [1, 64], "peak_rss_mb": 1.0,
                                "tasks": {"dcsc_pendulum/swingup": row, "rotary_pendulum/track": track,
                                          "goalkeeper/block_oracle": per_copy, "walker/walk": walker_row}})
    assert "| rotary_pendulum/track | batched |" in table and "| goalkeeper/block_oracle | per copy |" in table
    # each task against its closest dm_control task: the pendulums against the pendulum, the walker the walker
    assert row["reference"] == track["reference"] == "dm_control pendulum/swingup"
    assert "| dcsc_pendulum/swingup | pendulum/swingup | 5 |" in table
    assert f"| {row['wrapper_cpu_us']:.1f} | {row['wrapper_cpu_us'] / 20.0:.2f} |" in table
    assert "| walker/walk | walker/walk | 20 |" in table and "| 90.0 | 2.00 |" in table
    assert "| dm_control walker/walk (reference) | itself | 10 |" in table


def test_the_bench_rolls_out_states_the_episodes_visit():
    """The state-batched tasks' rollout column steps states of the task's own random-action
    episodes, as the vector env's copies are, not N copies of the start state."""
    from rlbench.bench import speed as bench
    from rlbench.suite.batched_physics import BatchedPhysics

    env = suite.load("walker", "stand", {"random": 0})
    physics = BatchedPhysics(env.physics.model.ptr, 20)
    states = bench.visited_states(env, physics, 12, seed=0)
    env.reset()
    start = physics.state_of(env.physics.data.ptr)
    assert states.shape == (12, physics.state_size)
    at_start = [np.array_equal(row, start) for row in states]   # a fall resets: a few rows may start again
    assert sum(at_start) < 4
    assert len({row.tobytes() for row, fresh in zip(states, at_start) if not fresh}) == 12 - sum(at_start)
    np.testing.assert_array_equal(bench.visited_states(env, physics, 12, seed=0), states)


def test_one_row_equals_its_row_in_a_batch_bit_for_bit():
    """The single-env step scores and wraps one row on a fast path (Python floats, a Python
    range check); the batched model takes the numpy path. Both must give the same bits,
    including at the wrap's edges and for rows that are not finite."""
    from rlbench.suite.joint_state import QuadraticCost, wrap_angle
    rng = np.random.default_rng(0)
    edges = [np.pi, -np.pi, np.nextafter(np.pi, 0), -1e-300, 3 * np.pi, 1e9, -0.0, np.nan, np.inf]
    states = np.column_stack([np.concatenate([edges, rng.normal(0, 5, 40)]),
                              rng.normal(0, 30, len(edges) + 40)])
    actions = rng.uniform(-4, 4, (len(states), 1))
    cost = QuadraticCost(state_weights=(5.0, 0.1), action_weights=(1.0,))
    batch, wrapped = cost(states, actions), wrap_angle(states)
    assert len(states) > 8  # the batch takes the numpy paths
    for k in range(len(states)):
        assert cost(states[k:k + 1], actions[k:k + 1]).tobytes() == batch[k:k + 1].tobytes()
        assert wrap_angle(states[k:k + 1]).tobytes() == wrapped[k:k + 1].tobytes()
        # the Environment's reward: -single_row, as the batch's -cost
        assert np.float64(-cost.single_row(states[k], actions[k])).tobytes() == (-batch[k:k + 1]).tobytes()


def test_inline_invalid_state_check_logs_inside_suppress_physics_errors(caplog):
    """JointStatePhysics checks MuJoCo's warnings inline (fast_physics.InlineCheckedPhysics._checked);
    inside dm_control's suppress_physics_errors a diverged step is logged, not raised, and the
    warning counts are left as MuJoCo wrote them."""
    env = suite.load("dcsc_pendulum", "swingup", {"random": 0})
    env.reset()
    env.physics.data.qvel[0] = np.nan
    with env.physics.suppress_physics_errors():
        env.physics.step(1)
    assert "Physics state is invalid" in caplog.text
    assert env.physics.data.warning.number.sum() > 0


@pytest.mark.parametrize("integrator", ["mjINT_EULER", "mjINT_RK4", "mjINT_IMPLICITFAST"])
def test_inline_step_equals_dm_control_physics_step(integrator):
    """JointStatePhysics.step re-implements dm_control's legacy step on the raw structs; it must
    leave mjData exactly as dm_control's own Physics.step does, for every integrator branch."""
    import mujoco
    from dm_control import mujoco as dm_mujoco
    runs = []
    for step in ("rlbench", "dm_control"):
        env = suite.load("dcsc_pendulum", "swingup", {"random": 0})
        physics = env.physics
        physics.model.opt.integrator = getattr(mujoco.mjtIntegrator, integrator).value
        env.reset()
        physics.data.ctrl[:] = 1.5
        for _ in range(7):
            physics.step(3) if step == "rlbench" else dm_mujoco.Physics.step(physics, 3)
        data = physics.data.ptr
        runs.append(b"".join(f.tobytes() for f in (data.qpos, data.qvel, data.qacc, data.xpos, data.qacc_warmstart)))
    assert runs[0] == runs[1]


def _joint_state_tasks() -> list[tuple[str, str]]:
    from rlbench.suite.joint_state import JointStateTask
    return [(domain, task) for domain, tasks in suite.task_names().items() for task in tasks
            if isinstance(getattr(suite.load(domain, task, {"random": 0}), "task", None), JointStateTask)]


def _mjdata_bytes(data) -> bytes:
    """Every array of an MjData, in name order (poses, forces, sensors, warm start, warnings)."""
    return b"".join(getattr(data, name).tobytes() for name in sorted(dir(data))
                    if not name.startswith("_") and isinstance(getattr(data, name, None), np.ndarray))


@pytest.mark.parametrize("domain, task", _joint_state_tasks())
def test_after_step_fast_path_leaves_mjdata_as_the_write_back_does(domain, task):
    """When `postprocess` would change nothing, `after_step` writes nothing back and recomputes
    only the acceleration stage (`forward_after_step`). Against the general path (postprocess,
    write back, mj_forward) every array of mjData must match after every step, on actions up to
    1.5x the limits (wraps, saturations and resets happen on the way)."""
    runs, fast_steps = [], 0
    for fast in (True, False):
        env = suite.load(domain, task, {"random": 3})
        if not fast:
            env.task.leaves_unchanged = lambda state: False
        rng, spec = np.random.default_rng(0), env.action_spec()
        digest, timestep = [], env.reset()
        for _ in range(1500):
            if fast:
                fast_steps += env.task.leaves_unchanged(env.physics.joint_state().tolist())
            timestep = env.reset() if timestep.last() else env.step(rng.uniform(1.5 * spec.minimum, 1.5 * spec.maximum))
            digest.append(_mjdata_bytes(env.physics.data.ptr) + np.float64(timestep.reward or 0.0).tobytes())
        runs.append(digest)
    assert runs[0] == runs[1]
    if task != "pick_and_place" and not task.startswith("track"):
        assert fast_steps > 100  # the fast path was taken


@pytest.mark.parametrize("domain, task", _joint_state_tasks())
def test_leaves_unchanged_only_where_postprocess_changes_nothing(domain, task):
    """`leaves_unchanged(x)` must imply `postprocess(x) == x` bit for bit, at the edges too."""
    env = suite.load(domain, task, {"random": 0})
    env.reset()
    dim = len(env.physics.joint_state())
    rng = np.random.default_rng(1)
    edges = [np.pi, -np.pi, np.nextafter(np.pi, 0), np.nextafter(-np.pi, 0), -0.0, 0.0, np.nan, np.inf, -np.inf,
             1.0, -1.0, 50.0, -50.0, 1e9]
    rows = [rng.choice(edges, dim) for _ in range(400)] + [rng.normal(0, 3, dim) for _ in range(200)]
    for row in rows:
        if env.task.leaves_unchanged(row.tolist()):
            assert env.task.postprocess(row[None])[0].tobytes() == row.tobytes(), row


@pytest.mark.parametrize("domain, task", _joint_state_tasks())
def test_single_step_reward_and_termination_equal_the_batch_hooks(domain, task):
    """The Environment's `get_reward` and `get_termination` take single-state fast paths; they
    must give the bits of the batched hooks (`reward_batch`, `terminal_batch`, the transition
    model's) for the same state and applied action, over wraps, saturations and resets."""
    env = suite.load(domain, task, {"random": 5})
    rng, spec, timestep = np.random.default_rng(2), env.action_spec(), env.reset()
    for _ in range(600):
        timestep = env.reset() if timestep.last() else env.step(rng.uniform(1.5 * spec.minimum, 1.5 * spec.maximum))
        if timestep.first():
            continue
        start, applied = env.task._start_state[None], env.task._applied_action[None]
        expected = env.task.reward_batch(start, applied)
        if hasattr(env.task, "fall_penalty_batch"):  # track: the fall penalty on top
            expected = expected - env.task.fall_penalty_batch(env.task.terminal_batch(env.physics.joint_state()[None]))
        assert np.float64(timestep.reward).tobytes() == expected[0].tobytes()
        terminal = env.task.terminal_batch(env.physics.joint_state()[None])[0]
        assert (env.task.get_termination(env.physics) == 0.0) == terminal


def _resident_mib() -> float:
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS")) / 1024


def test_copies_share_one_compiled_model_with_their_own_data():
    vector = VectorEnv("rotary_pendulum", "track", [0, 1, 2], task_kwargs={"arm_damping": 0.01})
    models = {id(env.physics.model.ptr) for env in vector.envs}
    datas = {id(env.physics.data.ptr) for env in vector.envs}
    assert len(models) == 1 and len(datas) == 3
    separate = suite.load("rotary_pendulum", "track", {"random": 0, "arm_damping": 0.01})
    np.testing.assert_array_equal(vector.envs[2].physics.model.ptr.dof_damping, separate.physics.model.ptr.dof_damping)
    other = VectorEnv("rotary_pendulum", "track", [0], task_kwargs={"arm_damping": 0.02})
    assert other.envs[0].physics.model.ptr is not vector.envs[0].physics.model.ptr      # other options, other model
    assert suite.load("rotary_pendulum", "track", {"random": 0}).physics.model.ptr is not vector.envs[0].physics.model.ptr


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/status")
def test_a_copy_costs_an_mjdata_not_a_model():
    """64 copies cost less than 1 MiB each (a compiled model of these tasks is about 6 MiB)."""
    VectorEnv("dcsc_pendulum", "swingup", [0]).reset()
    before = _resident_mib()
    vector = VectorEnv("dcsc_pendulum", "swingup", range(64))
    vector.reset()
    assert _resident_mib() - before < 64.0
