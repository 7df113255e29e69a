"""The goalkeeper's model, task and controllers (models/goalkeeper.xml, rlbench/suite/goalkeeper.py,
controllers/goalkeeper_geometric.py, ER Q-learning on `goalkeeper/block`).

The camera pipeline itself is tests/test_perception.py's; the generic conformance, determinism
and fresh-array checks of every task are tests/test_suite.py's. Controller checks run on the
projection mode, which test_perception.py checks against the rendered pipeline.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import controllers
from rlbench import suite
from rlbench.run.episode import run_episode
from rlbench.problem import describe
from rlbench.suite import goalkeeper

TS = goalkeeper.CONTROL_TIMESTEP
G = 9.81


def oracle_env(**options):
    return suite.load("goalkeeper", "block_oracle", {"random": 0, **options})


def launch(env, start, velocity, keeper_angle=0.0):
    """Reset, then replace the drawn shot by a hand-made one (the oracle observes the truth)."""
    env.reset()
    env.physics.set_shot(np.asarray(start, dtype=float), np.asarray(velocity, dtype=float))
    env.physics.set_keeper(keeper_angle)
    env.physics.forward()


def play_out(env, voltage=0.0):
    """Steps at a constant voltage until the episode ends; the TimeSteps."""
    steps = [env.step(np.array([voltage]))]
    while not steps[-1].last():
        steps.append(env.step(np.array([voltage])))
    return steps


# --- the model -------------------------------------------------------------------------------
def test_rolling_ball_decelerates_at_the_rolling_resistance_rate():
    """A solid ball rolling without slip: dv/dt = -(5/7) mu_r g / r (the header's 0.0701 m/s^2),
    measured after the first 0.1 s (the soft contact settles from zero penetration meanwhile)."""
    env = oracle_env()
    physics = env.physics
    launch(env, [1.1, 0.3], [-1.2, 0.0], keeper_angle=-1.1)
    params = env.task.parameters(physics)
    expected = 5.0 / 7.0 * params["rolling_friction"] * G / params["ball_radius"]
    assert expected == pytest.approx(0.0701, abs=5e-5)
    physics.step(int(round(0.1 / physics.model.opt.timestep)))
    start = physics.true_ball_state()
    steps = int(round(0.7 / physics.model.opt.timestep))
    physics.step(steps)
    end = physics.true_ball_state()
    deceleration = (end[2] - start[2]) / (steps * physics.model.opt.timestep)
    assert deceleration == pytest.approx(expected, rel=0.01)
    assert end[1] == pytest.approx(0.3, abs=1e-6) and abs(end[3]) < 1e-6     # a straight path
    spin = physics.named.data.qvel["ball"][3:6]
    assert spin[1] * params["ball_radius"] == pytest.approx(end[2], rel=5e-3)   # rolling: slip < 0.5 %
    assert physics.event is None


def test_keeper_is_the_documented_dc_motor():
    """J theta'' = (K/R) u - (b + K^2/R) theta': from rest at 12 V, theta'(t) = w (1 - e^{-t/tau}) and
    theta(t) = w (t - tau (1 - e^{-t/tau})) with w = (K/R) u / c, tau = J / c, c = b + K^2/R. The
    angle is compared at t + h/2 (h the physics step): semi-implicit Euler's position runs half a
    step ahead (under constant acceleration a it gives a h^2 n (n + 1) / 2 after n steps)."""
    env = oracle_env()
    physics = env.physics
    p = env.task.parameters(physics)
    k, r, b = p["torque_constant"], p["resistance"], p["bearing_friction"]
    assert p["torque_per_volt"] == pytest.approx(k / r, rel=1e-12)
    assert p["keeper_damping"] == pytest.approx(b + k ** 2 / r, rel=1e-12)
    assert p["keeper_inertia"] == pytest.approx(2.2e-3, rel=1e-9)
    assert p["keeper_pivot_distance"] == pytest.approx(0.10) and p["voltage_limit"] == 12.0
    launch(env, [1.1, 0.3], [0.0, 0.0], keeper_angle=-0.9)
    c = p["keeper_damping"]
    w, tau = p["torque_per_volt"] * 12.0 / c, p["keeper_inertia"] / c
    angles, rates = [], []
    for _ in range(15):
        env.step(np.array([12.0]))
        angles.append(physics.keeper_angle() + 0.9)
        rates.append(physics.keeper_velocity())
    t = TS * np.arange(1, 16)
    np.testing.assert_allclose(rates, w * (1.0 - np.exp(-t / tau)), rtol=1e-3)
    shifted = t + physics.model.opt.timestep / 2.0
    residual = 43.64 * physics.model.opt.timestep ** 2 / 8.0     # a h^2 / 8 of the half-step rule, rad
    np.testing.assert_allclose(angles, w * (shifted - tau * (1.0 - np.exp(-shifted / tau))), rtol=2e-3,
                               atol=2 * residual)
    # the header's figure: a bang-bang swing from the centre to a post takes about 0.3 s
    half = 0.983 / 2.0
    t_half = math.sqrt(2.0 * half * p["keeper_inertia"] / (p["torque_per_volt"] * 12.0))
    assert 2.0 * t_half == pytest.approx(0.30, abs=0.01)


def test_arm_spans_the_mouth_within_the_joint_range():
    env = oracle_env()
    p = env.task.parameters(env.physics)
    reach_angle = math.atan(p["goal_half_width"] / p["keeper_pivot_distance"])
    assert reach_angle < p["keeper_angle_limit"]
    assert p["keeper_arm_length"] > p["keeper_pivot_distance"] / math.cos(reach_angle)


# --- the task --------------------------------------------------------------------------------
@pytest.mark.parametrize("start, velocity, angle, event, reward", [
    ([0.6, 0.0], [-2.0, 0.0], 0.0, "block", goalkeeper.BLOCK_REWARD),        # straight at the arm
    ([0.6, 0.0], [-2.0, 0.0], 1.1, "goal", goalkeeper.GOAL_REWARD),          # the arm turned away
    ([0.6, -0.3], [-1.5, 1.0], -1.1, "goal", goalkeeper.GOAL_REWARD),  # across
    ([0.6, 0.0], [-2.0, 0.45 * 2.0 / 0.6], 0.0, "out", 0.0),                 # wide: past the post
    ([0.6, 0.0], [2.0, 0.0], 0.0, "out", 0.0),                               # back over the far edge
    ([0.6, 0.1], [0.0, 2.0], 0.0, "out", 0.0),                               # off the side
])
def test_events_on_hand_made_launches(start, velocity, angle, event, reward):
    env = oracle_env()
    launch(env, start, velocity, keeper_angle=angle)
    steps = play_out(env)
    assert env.physics.event == event
    assert steps[-1].reward == pytest.approx(reward, abs=1e-12) and steps[-1].discount == 0.0
    assert all(s.discount == 1.0 and s.reward == 0.0 for s in steps[:-1])
    assert env.task.success(env.physics) == (event != "goal")
    assert len(steps) < goalkeeper.DEFAULT_TIME_LIMIT / TS


def test_block_is_seen_even_when_the_ball_bounces_off_within_a_control_step():
    env = oracle_env()
    launch(env, [0.2, 0.0], [-3.0, 0.0], keeper_angle=0.0)
    play_out(env)
    assert env.physics.event == "block"
    assert env.physics.true_ball_state()[2] > -3.0     # the arm has slowed or reversed it


def test_steps_without_possible_events_are_the_checked_steps_bit_for_bit():
    """Where no event can happen within a control step the physics steps it in one call; over
    whole episodes (blocks, goals, outs) that gives the states, events and rewards of checking
    after every physics step, and it is used for most steps."""
    fast, checked = oracle_env(), oracle_env()
    checked.physics.event_possible = lambda duration: True
    possible = fast.physics.event_possible
    calls = []
    fast.physics.event_possible = lambda duration: calls.append(possible(duration)) or calls[-1]
    voltages, events, k = np.random.default_rng(2).uniform(-12, 12, 5000), set(), 0
    for _ in range(30):
        fast.reset(), checked.reset()
        done = False
        while not done:
            a, b = fast.step(voltages[k:k + 1]), checked.step(voltages[k:k + 1])
            k += 1
            np.testing.assert_array_equal(fast.physics.data.qpos, checked.physics.data.qpos)
            np.testing.assert_array_equal(fast.physics.data.qvel, checked.physics.data.qvel)
            assert (a.reward, a.last(), fast.physics.event) == (b.reward, b.last(), checked.physics.event)
            done = a.last()
        events.add(fast.physics.event)
    assert events == {"block", "goal", "out"}
    assert calls.count(False) >= 0.7 * len(calls)


def test_effort_penalty_is_the_stated_quadratic():
    env = oracle_env()
    launch(env, [1.1, 0.0], [-1.0, 0.0], keeper_angle=0.0)
    for voltage in (6.0, -12.0, 30.0):         # 30 V is clipped to the 12 V limit
        step = env.step(np.array([voltage]))
        expected = goalkeeper.EFFORT_WEIGHT * (min(abs(voltage), 12.0) / 12.0) ** 2
        assert step.reward == pytest.approx(-expected, rel=1e-12)


def test_shots_on_target_and_wide_as_documented():
    env = suite.load("goalkeeper", "block_oracle", {"random": 5, "min_speed": 1.2, "max_speed": 2.0})
    half_width, radius = 0.15, 0.02
    for shot in range(1, 41):
        observation = env.reset().observation
        x, y, vx, vy = (observation[n][0] for n in ("ball_x", "ball_y", "ball_vx", "ball_vy"))
        crossing = goalkeeper.crossing_point(x, y, vx, vy)
        assert 1.05 <= x <= 1.15 and abs(y) <= 0.3 and 1.2 <= math.hypot(vx, vy) <= 2.0
        assert env.task.shot_is_wide == (shot % 4 == 0)
        if env.task.shot_is_wide:
            assert 0.18 <= abs(crossing) <= 0.27
        else:
            assert abs(crossing) <= half_width - radius - goalkeeper.ON_TARGET_MARGIN + 1e-12


def test_block_observes_the_estimate_and_the_oracle_the_truth():
    camera = suite.load("goalkeeper", "block", {"random": 2, "perception": "projected"})
    oracle = suite.load("goalkeeper", "block_oracle", {"random": 2})
    names = ("ball_x", "ball_y", "ball_vx", "ball_vy")
    for env in (camera, oracle):
        env.reset()
        for _ in range(15):
            step = env.step(np.array([3.0]))
        estimate = np.array([step.observation[n][0] for n in names])
        truth = env.physics.true_ball_state()
        if env is oracle:
            np.testing.assert_array_equal(estimate, truth)
        else:
            assert not np.array_equal(estimate, truth)
            np.testing.assert_allclose(estimate[:2], truth[:2], atol=0.01)     # m
            np.testing.assert_allclose(estimate[2:], truth[2:], atol=0.15)     # m/s
        counts = step.observation["keeper_angle"][0] / (2 * math.pi / 4096)   # the encoder's counts
        assert counts == pytest.approx(round(counts), abs=1e-9)
        assert abs(step.observation["keeper_angle"][0] - env.physics.keeper_angle()) <= math.pi / 4096 + 1e-12


def test_intercept_observation_is_where_and_when_the_estimate_crosses():
    env = suite.load("goalkeeper", "block_oracle", {"random": 4, "observation": "intercept"})
    observation = env.reset().observation
    x, y, vx, vy = env.physics.true_ball_state()
    assert observation["ball_crossing_y"][0] == pytest.approx(y + vy * x / -vx, rel=1e-12)
    assert observation["ball_time_to_goal"][0] == pytest.approx(x / -vx, rel=1e-12)
    np.testing.assert_array_equal(goalkeeper.intercept(np.array([0.5, 0.1, 0.3, 0.0])),
                                  [0.1, goalkeeper.MAX_TIME_TO_GOAL])     # receding: no crossing


def test_aim_observation_is_the_turn_left_to_cover_the_crossing():
    """aim: atan2(crossing y, d) - encoder angle (the arm at angle theta crosses the goal line at
    d tan(theta)), then the time to goal; checked at the reset and after the arm has moved."""
    env = suite.load("goalkeeper", "block_oracle", {"random": 4, "observation": "aim"})
    d = env.task.parameters(env.physics)["keeper_pivot_distance"]
    step = env.reset()
    for _ in range(4):
        x, y, vx, vy = env.physics.true_ball_state()
        crossing = y + vy * x / -vx
        assert step.observation["keeper_aim_error"][0] == pytest.approx(
            math.atan2(crossing, d) - step.observation["keeper_angle"][0], rel=1e-12)
        assert step.observation["ball_time_to_goal"][0] == pytest.approx(x / -vx, rel=1e-12)
        step = env.step(np.array([12.0]))
    assert step.observation["keeper_angle"][0] > 0.01          # the arm did move


@pytest.mark.parametrize("options, message", [
    ({"observation": "pixels"}, "observation"), ({"wide_every": -1}, "wide_every"),
    ({"min_speed": 2.0, "max_speed": 1.0}, "min_speed"), ({"perception": "camera"}, "perception"),
    ({"camera_latency": 0.03}, "camera_latency"), ({"pixel_noise": -1.0}, "pixel_noise")])
def test_bad_task_options_are_clear_errors(options, message):
    with pytest.raises(ValueError, match=message):
        suite.load("goalkeeper", "block", {"random": 0, **options})


# --- controllers -----------------------------------------------------------------------------
def block_rate(env, controller, shots):
    """Blocks / on-target shots over `shots` greedy episodes."""
    blocked, on_target = 0, 0
    for _ in range(shots):
        run_episode(env, controller, explore=False, learn=False, discount=goalkeeper.DISCOUNT, hold_steps=1)
        if not env.task.shot_is_wide:
            on_target += 1
            blocked += env.physics.event == "block"
    return blocked / on_target


def block_rates_before_and_after_training(task, options, learner, training_shots, judged_shots):
    """(block rate before, after): the greedy `learner` on `judged_shots` fixed shots (seed 9),
    before and after `training_shots` exploring, learning episodes of `task` (seed 0)."""
    env = suite.load("goalkeeper", task, {"random": 0, **options})
    before = block_rate(suite.load("goalkeeper", task, {"random": 9, **options}), learner, judged_shots)
    for _ in range(training_shots):
        run_episode(env, learner, explore=True, learn=True, discount=goalkeeper.DISCOUNT, hold_steps=1)
    return before, block_rate(suite.load("goalkeeper", task, {"random": 9, **options}), learner, judged_shots)


@pytest.mark.parametrize("params, blocks_most", [({}, True), ({"kp": 4.0}, False)])
def test_geometric_baseline_blocks_most_on_target_shots(params, blocks_most):
    """The baseline on 40 camera-observed shots; a too-weak servo (kp 4 V/rad) fails the same check."""
    env = suite.load("goalkeeper", "block", {"random": 11, "perception": "projected"})
    keeper = controllers.build("goalkeeper_geometric", params, describe(env), np.random.default_rng(0))
    assert (block_rate(env, keeper, 40) >= 0.9) == blocks_most


def test_er_q_learning_improves_the_block_rate_over_its_first_episodes():
    """A short seeded ER run (40 training shots, true ball state, the experiment's tile coding on
    the aim observation): the greedy keeper blocks clearly more of 30 fixed on-target shots than
    the untrained one (Q = 0: always -12 V, the arm parked at its limit, which no longer covers
    the mouth)."""
    options = {"observation": "aim", "wide_every": 0}
    env = suite.load("goalkeeper", "block_oracle", {"random": 0, **options})
    params = {"box": {"low": [-1.5, 0.0, -1.1, -15.0], "high": [1.5, 1.5, 1.1, 15.0], "periodic": [False] * 4},
              "approximator": {"kind": "tiles", "tiles": [8, 3, 2, 5], "tilings": 8}, "actions": {"count": 3},
              "learning_rate": 0.5, "normalised_step": True, "exploration": {"epsilon": 0.1}, "replays_per_step": 10}
    learner = controllers.build("er_q_learning_approx", params, describe(env), np.random.default_rng(0))
    before, after = block_rates_before_and_after_training("block_oracle", options, learner, 40, 30)
    assert after >= before + 0.5, (before, after)


def test_raw_estimate_network_learner_blocks_more_than_its_untrained_self():
    """`goalkeeper_block_raw_dqn.yaml` (an MLP over the camera's raw estimate and the encoder, no
    interception feature), seed 0: after 100 of its training shots (projected camera) the greedy
    keeper blocks clearly more of 40 fixed shots than the same learner untrained. Measured with
    MuJoCo 4.2.0: 0.53 against 0.13; the experiment's 100-shot evaluations over seeds 0-4 range
    0.36 to 0.63, so the margin asked is 0.2. About 25 s of CPU."""
    experiment = Path(__file__).resolve().parents[1] / "experiments" / "goalkeeper_block_raw_dqn.yaml"
    config = yaml.safe_load(experiment.read_text())
    options = config["task"]["kwargs"]
    env = suite.load("goalkeeper", "block", {"random": 0, **options})
    learner = controllers.build(config["controller"]["name"], config["controller"]["params"], describe(env),
                                np.random.default_rng(0))
    before, after = block_rates_before_and_after_training("block", options, learner, 100, 40)
    assert after >= before + 0.2, (before, after)


def test_reach_reads_the_first_evaluation_that_met_the_criterion(tmp_path):
    """The study's time-to-criterion figures from a hand-written run directory."""
    from rlbench.run import rundir
    from rlbench.studies.goalkeeper import reach
    (tmp_path / "config.yaml").write_text("seed: 3\nsuccess: {threshold: 0.925}\n")
    evals = rundir.CsvLog(tmp_path / "eval.csv", rundir.EVAL_COLUMNS)
    for episode, steps, rate in ((50, 1500, 0.9), (100, 3000, 0.93), (150, 4500, 0.91)):
        evals.append({"episode": episode, "env_steps": steps, "success_rate": rate})
    metrics = rundir.CsvLog(tmp_path / "metrics.csv", ("episode", "wall_s"))
    for episode in range(150):
        metrics.append({"episode": episode, "wall_s": 0.5 * (episode + 1)})
    figures = reach(tmp_path)
    assert (figures["shots"], figures["seed"], figures["success_rate"]) == (100, 3, 0.93)
    assert figures["sim_minutes"] == pytest.approx(3000 * TS / 60.0, rel=1e-12)
    assert figures["wall_s"] == pytest.approx(50.0) and figures["final_success_rate"] == pytest.approx(0.91)
    (tmp_path / "config.yaml").write_text("seed: 3\nsuccess: {threshold: 0.95}\n")
    assert reach(tmp_path)["shots"] is None


def test_seed_table_reads_block_rates_from_the_sweep_results(tmp_path):
    """The seeds study's block rates ((success - 0.25) / 0.75) and first evaluation meeting the
    criterion, from hand-written experiment_seeds results."""
    import json
    from rlbench.studies.goalkeeper import load_seeds, seeds_table
    path = "experiments/goalkeeper_block_raw_er_q_learning.yaml"   # evaluated every 100 shots
    for seed, checks in ((0, [0.55, 0.925]), (1, [0.4, 0.7, 0.91])):
        row = {"path": path, "seed": seed, "budget_episodes": 300, "checks": checks}
        (tmp_path / f"gk_seed{seed}.json").write_text(json.dumps(row))
    text = seeds_table({"gk": load_seeds(tmp_path, "gk")})
    assert "| gk | 0 | 100: 0.40, 200: 0.90 | 200 shots |" in text
    assert "| gk | 1 | 100: 0.20, 200: 0.60, 300: 0.88 | not reached |" in text


def test_event_detection_equals_scanning_every_contact():
    """`_detect_event` reads the contact sensor `ball_on_arm`, and only while the ball is within
    the keeper's reach; at every physics step of whole episodes (blocks, goals, outs) it must
    give the event of scanning every contact first, then the ball's position."""
    env = oracle_env()
    physics = env.physics
    physics.event_possible = lambda duration: True        # every physics step checked
    field = physics.field
    pair = {physics.model.ptr.geom("ball").id, physics.model.ptr.geom("arm").id}
    detect, seen, outside = physics._detect_event, [], 0

    def full_scan():
        data = physics.data.ptr
        for first, second in data.contact.geom[:data.ncon].tolist():
            if {first, second} == pair:
                return "block"
        x, y = physics.true_ball_state()[:2]
        if x < 0.0:
            return "goal" if abs(y) < field["goal_half_width"] else "out"
        return "out" if x > field["field_length"] or abs(y) > field["field_half_width"] else None

    def checked():
        nonlocal outside
        event = detect()
        assert event == full_scan()
        pivot_x, pivot_y, reach = physics._keeper_reach
        x, y = physics.true_ball_state()[:2]
        outside += np.hypot(x - pivot_x, y - pivot_y) > reach
        return event

    physics._detect_event = checked
    voltages, k = np.random.default_rng(4).uniform(-12, 12, 5000), 0
    for _ in range(40):
        env.reset()
        done = False
        while not done:
            done = env.step(voltages[k:k + 1]).last()
            k += 1
        seen.append(physics.event)
    assert set(seen) == {"block", "goal", "out"} and outside > 0
