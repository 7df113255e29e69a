"""The resonating spring arm (Busoniu's lecture "Overview of reinforcement learning"; the physical
parameters are design choices, tabled in models/spring_arm.xml): the MJCF model against the closed form of its
documented parameters, the move and pick-and-place tasks, the energy accounting, and the move
learned by the lectures' reference solution (LLR fitted Q-iteration).

The reference numbers are typed here from the model's documented parameter table (the
independent source); the model and tasks are read only through MuJoCo and the tasks' interface.
Conformance, determinism and the transition model's bitwise equality with the Environment are
covered for these tasks by tests/test_suite.py and tests/test_transition.py (parametrised over
`suite.ALL_TASKS`, default options); here the same equality for the arm without its spring.
"""
from __future__ import annotations

import numpy as np
import pytest
from test_models import assert_fourth_order, integrate, one_step_errors, run_env

import controllers
from rlbench import suite
from rlbench.problem import describe
from rlbench.studies import spring_arm_energy as energy

# --- reference values (the lecture's task figures and models/spring_arm.xml's table) -----------
G = 9.81
ARM = dict(m=0.5, l=0.2, J=0.03, k=1.0, b=0.05, incline=0.4, u_max=2.0, Ts=0.05, K=0.5, R=1.0)
GRAVITY_TORQUE = ARM["m"] * G * np.sin(ARM["incline"]) * ARM["l"]  # 0.382 N m
# Measured at the default 5 ms RK4 step over 3 s of random torques (rates to 5.2 rad/s): max
# |error| 4.6e-8 rad and 3.3e-7 rad/s with the spring (2.6e-9 and 7.4e-9 without); the
# tolerances leave a factor of about 10.
ANGLE_TOL, RATE_TOL = 5e-7, 3e-6


def arm_rhs(stiffness):
    """J a'' = -k a - m g sin(incline) l sin(a) - b a' + u, the documented equation."""
    def rhs(t, x, u):
        return [x[1], (-stiffness * x[0] - GRAVITY_TORQUE * np.sin(x[0]) - ARM["b"] * x[1] + u) / ARM["J"]]
    return rhs


def damped_frequency(stiffness):
    """omega_d (rad/s) of the linearisation about 0: sqrt(k_eff / J - (b / 2J)^2)."""
    k_eff = stiffness + GRAVITY_TORQUE
    return np.sqrt(k_eff / ARM["J"] - (ARM["b"] / (2 * ARM["J"])) ** 2)


def closed_form_holding_torque(stiffness, angle):
    return stiffness * angle + GRAVITY_TORQUE * np.sin(angle)


def move_env(**options):
    return suite.load("spring_arm", "move", options)


# --- model -------------------------------------------------------------------------------------
def test_parameters_equal_the_reference_sheet():
    env = move_env()
    params = env.task.parameters(env.physics)
    expected = {"arm_inertia": ARM["J"], "mass": ARM["m"], "com_distance": ARM["l"], "incline": ARM["incline"],
                "gravity": G, "gravity_torque_amplitude": GRAVITY_TORQUE, "spring_stiffness": ARM["k"],
                "spring_rest_angle": 0.0, "damping": ARM["b"], "torque_limit": ARM["u_max"],
                "goal_holding_torque": closed_form_holding_torque(ARM["k"], 0.85),
                "angle_limit": 2.0, "velocity_limit": 2 * np.pi, "torque_constant": ARM["K"], "resistance": ARM["R"]}
    for key, value in expected.items():
        assert params[key] == pytest.approx(value, rel=1e-12, abs=1e-300), key
    assert env.control_timestep() == ARM["Ts"] and env.task.discount == 0.95


@pytest.mark.parametrize("stiffness", [ARM["k"], 0.0])
def test_linearisation_about_the_rest_has_the_closed_form_eigenvalues(stiffness):
    env = move_env(spring_stiffness=stiffness)
    a, _ = env.task.transition_model(env.physics).linearize(np.zeros(2), np.zeros(1))
    decay = -ARM["b"] / (2 * ARM["J"])
    expected = np.exp((decay + 1j * np.array([-1, 1]) * damped_frequency(stiffness)) * ARM["Ts"])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(a)), np.sort_complex(expected), atol=1e-8)


@pytest.mark.parametrize("stiffness,period_range", [(ARM["k"], (0.85, 1.05)), (0.0, (1.7, 1.9))])
def test_small_oscillation_period_matches_the_closed_form(stiffness, period_range):
    """A free swing of 0.01 rad: its zero crossings (interpolated) are half periods apart."""
    env = move_env(spring_stiffness=stiffness)
    angles = run_env(env, [0.01, 0.0], np.zeros(59))[:, 0]  # the whole 3 s episode after the first step
    times = ARM["Ts"] * np.arange(1, len(angles) + 1)
    crossing = np.flatnonzero(np.sign(angles[:-1]) != np.sign(angles[1:]))
    crossing_times = times[crossing] - angles[crossing] * ARM["Ts"] / (angles[crossing + 1] - angles[crossing])
    assert len(crossing_times) >= 3
    period = 2 * np.mean(np.diff(crossing_times))
    closed_form = 2 * np.pi / damped_frequency(stiffness)
    assert period == pytest.approx(closed_form, rel=1e-3)  # measured 1.3e-4: linear interpolation over Ts
    low, high = period_range
    assert low < closed_form < high  # with the spring about 1 s (lectures); without, almost twice


@pytest.mark.parametrize("stiffness", [ARM["k"], 0.0])
@pytest.mark.parametrize("angle", [0.85, -0.85, 1.6])
def test_static_holding_torque_matches_the_closed_form(stiffness, angle):
    env = move_env(spring_stiffness=stiffness)
    physics = env.physics
    torque = closed_form_holding_torque(stiffness, angle)
    assert physics.holding_torque(angle) == pytest.approx(torque, rel=1e-12)
    physics.set_joint_state(np.array([angle, 0.0]))
    physics.set_control(np.array([torque]))
    physics.forward()
    assert abs(physics.data.qacc[0]) < 1e-9
    physics.set_control(np.array([0.0]))
    physics.forward()
    assert abs(physics.data.qacc[0]) == pytest.approx(abs(torque) / ARM["J"], rel=1e-12)  # the spring and gravity alone


@pytest.mark.parametrize("stiffness,torque", [(ARM["k"], 1.137), (0.0, 0.287)])
def test_the_goal_is_held_within_the_torque_limit(stiffness, torque):
    """The lecture's goal, 0.85 rad, must be holdable within 2 N m; the Environment holds it for 1 s."""
    assert closed_form_holding_torque(stiffness, 0.85) == pytest.approx(torque, abs=1e-3)
    assert torque < ARM["u_max"]
    env = move_env(spring_stiffness=stiffness)
    held = run_env(env, [0.85, 0.0], np.full(20, closed_form_holding_torque(stiffness, 0.85)))
    assert np.abs(held[:, 0] - 0.85).max() < 1e-9 and np.abs(held[:, 1]).max() < 1e-8


@pytest.mark.parametrize("stiffness", [ARM["k"], 0.0])
def test_trajectory_matches_the_documented_equation(stiffness):
    # Random torques within +-0.8 N m held for one step each, 3 s: the lightly damped arm is
    # easily pumped past its bounds, which would take the task's end stop out of the equation.
    torques = np.random.default_rng(0).uniform(-0.8, 0.8, 60)
    x0 = [-0.85, 0.0]
    reference = integrate(arm_rhs(stiffness), x0, torques, ARM["Ts"])
    assert np.abs(reference[:, 0]).max() < 2.0 and np.abs(reference[:, 1]).max() < 2 * np.pi  # no bounds hit
    assert np.ptp(reference[:, 0]) > 1.0  # a real swing
    observed = run_env(move_env(spring_stiffness=stiffness), x0, torques)
    assert np.abs(observed[:, 0] - reference[:, 0]).max() < ANGLE_TOL
    assert np.abs(observed[:, 1] - reference[:, 1]).max() < RATE_TOL


def test_transition_converges_as_the_physics_step_shrinks():
    rng = np.random.default_rng(1)
    states = np.column_stack([rng.uniform(-1.5, 1.5, 8), rng.uniform(-3, 3, 8)])  # no bound reached
    actions = rng.uniform(-1, 1, (8, 1))
    sub_steps = [1, 2, 4]
    assert_fourth_order(sub_steps, one_step_errors("spring_arm", "move", arm_rhs(ARM["k"]), ARM["Ts"],
                                                   sub_steps, states, actions))


def test_spring_stiffness_option_and_bad_options():
    env = move_env(spring_stiffness=0.3)
    assert env.task.parameters(env.physics)["spring_stiffness"] == 0.3
    for bad in (-1.0, float("nan"), "stiff", True):
        with pytest.raises(ValueError, match="spring_stiffness"):
            move_env(spring_stiffness=bad)
    with pytest.raises(TypeError, match="allowed.*spring_stiffness"):
        move_env(stiffness=1.0)
    with pytest.raises(ValueError, match="random_start"):
        suite.load("spring_arm", "move", {"random_start": 1})


# --- tasks -------------------------------------------------------------------------------------
def step_from(env, state, torque):
    env.reset()
    env.physics.set_joint_state(np.asarray(state, dtype=float))
    step = env.step(np.array([torque]))
    return np.concatenate(list(step.observation.values())), step.reward


@pytest.mark.parametrize("task", ["move", "pick_and_place"])
def test_transition_model_equals_the_environment_without_the_spring(task):
    env = suite.load("spring_arm", task, {"spring_stiffness": 0.0})
    model = env.task.transition_model(env.physics)
    rng = np.random.default_rng(5)
    states = rng.uniform(model.state_low, model.state_high, (30, model.state_dim))
    torques = rng.uniform(-2.5, 2.5, (30, 1))
    next_states, rewards, _ = model.step(states, torques)
    for state, torque, next_state, reward in zip(states, torques, next_states, rewards):
        observation, env_reward = step_from(env, state, torque[0])
        np.testing.assert_array_equal(observation, next_state)
        assert env_reward == reward
    sprung = suite.load("spring_arm", task)
    assert np.abs(sprung.task.transition_model(sprung.physics).step(states, torques)[0] - next_states).max() > 0.01


def test_move_starts_at_minus_the_goal_and_its_reward_is_the_documented_form():
    env = move_env()
    for _ in range(2):
        np.testing.assert_array_equal(np.concatenate(list(env.reset().observation.values())), [-0.85, 0.0])
    _, reward = step_from(env, [0.3, -2.0], 3.5)  # beyond the 2 N m limit: the motor gets 2 N m
    assert reward == pytest.approx(-(5 * (0.3 - 0.85) ** 2 + 0.1 * 2.0 ** 2 + 0.05 * 2.0 ** 2), rel=1e-14)
    assert env.physics.data.ctrl[0] == 2.0
    assert env.task.transition_model(env.physics).quadratic_cost() is None  # quadratic about the goal


def test_random_start_covers_the_state_box():
    env = suite.load("spring_arm", "move", {"random": 0, "random_start": True})
    starts = np.array([np.concatenate(list(env.reset().observation.values())) for _ in range(50)])
    assert np.all(np.abs(starts[:, 0]) <= 2.0) and np.all(np.abs(starts[:, 1]) <= 2 * np.pi)
    assert np.ptp(starts[:, 0]) > 3.0 and np.ptp(starts[:, 1]) > 9.0


def test_end_stop_and_rate_saturation_are_written_into_the_physics():
    env = move_env()
    observation, _ = step_from(env, [1.95, 6.0], 2.0)  # driven into the stop at +2 rad
    np.testing.assert_array_equal(observation, [2.0, 0.0])
    np.testing.assert_array_equal(env.physics.joint_state(), observation)
    observation, _ = step_from(env, [2.0, 0.0], 0.0)  # the spring pulls it away from the stop again
    assert observation[0] < 2.0 and observation[1] < 0.0
    observation, _ = step_from(env, [-0.5, 6.0], 2.0)  # speeding up past 2 pi rad/s
    assert observation[1] == 2 * np.pi


def test_success_region():
    env = move_env()
    env.reset()
    for state, inside in (([0.8, 2.0], True), ([0.94, -2.4], True), ([0.74, 0.0], False),
                          ([0.96, 0.0], False), ([0.85, 2.6], False), ([-0.85, 0.0], False)):
        env.physics.set_joint_state(np.array(state))
        assert env.task.success(env.physics) is inside, state


def test_pick_and_place_flips_the_goal_after_the_dwell():
    env = suite.load("spring_arm", "pick_and_place")
    first = np.concatenate(list(env.reset().observation.values()))
    np.testing.assert_array_equal(first, [-0.85, 0.0, 0.85, 0.0])
    env.physics.set_joint_state(np.array([0.85, 0.0, 0.85, 0.0]))  # at the station, still
    torque = env.physics.holding_torque(0.85)
    dwells = []
    for _ in range(10):
        step = env.step(np.array([torque]))
        dwells.append(step.observation["dwell"][0])
        assert env.task.success(env.physics) == (step.observation["target"][0] == 0.85)
    # The dwell grows by Ts per settled step; at 0.5 s the goal flips to the other station.
    np.testing.assert_allclose(dwells[:9], 0.05 * np.arange(1, 10), rtol=1e-12)
    assert dwells[9] == 0.0 and step.observation["target"][0] == -0.85
    assert env.physics.target() == -0.85
    # The rendered goal marker has moved to the other station.
    np.testing.assert_allclose(env.physics.named.data.geom_xpos["goal"][0], -0.3 * np.sin(0.85), rtol=1e-12)
    # From now on the reward measures the error to -0.85.
    x = env.physics.joint_state()
    step = env.step(np.array([torque]))
    assert step.reward == pytest.approx(-(5 * (x[0] + 0.85) ** 2 + 0.1 * x[1] ** 2 + 0.05 * torque ** 2), rel=1e-14)


def test_pick_and_place_dwell_resets_when_the_arm_leaves_the_station():
    env = suite.load("spring_arm", "pick_and_place")
    env.reset()
    env.physics.set_joint_state(np.array([0.85, 0.0, 0.85, 0.3]))
    step = env.step(np.array([-2.0]))  # 3.1 N m net towards 0: out at about 5 rad/s after one step
    assert not env.task.success(env.physics)
    assert step.observation["dwell"][0] == 0.0 and step.observation["target"][0] == 0.85


# --- energy accounting (rlbench/studies/spring_arm_energy.py) ------------------------------------
def test_step_energies_by_hand():
    motor = energy.MotorModel(torque_constant=0.5, resistance=1.0)
    steps = energy.step_energies(np.array([0.0, 0.1, 0.3]), np.array([2.0, -1.0]), 0.05, motor)
    np.testing.assert_allclose(steps["mechanical"], [0.2, -0.2], rtol=1e-12)
    np.testing.assert_allclose(steps["copper"], [(2 / 0.5) ** 2 * 0.05, (1 / 0.5) ** 2 * 0.05], rtol=1e-12)
    np.testing.assert_allclose(steps["electrical"], [1.0, 0.0], rtol=1e-12, atol=1e-15)  # braking: not recovered
    totals = energy.energy_totals(steps, slice(None))
    assert totals["positive_work"] == pytest.approx(0.2) and totals["absolute_work"] == pytest.approx(0.4)


def test_motor_work_per_step_is_the_change_of_the_arms_energy_without_damping():
    """u_k (alpha_{k+1} - alpha_k) is the motor's exact work while u is held: with the damping
    removed it equals the change of kinetic + spring + gravity energy (MuJoCo's energy)."""
    env = move_env()
    env.physics.named.model.dof_damping["arm"] = 0.0
    torques = np.random.default_rng(3).uniform(-0.5, 0.5, 40)  # 2 s that stay inside the bounds
    env.reset()
    start = env.physics.data.energy.sum()
    states = [env.physics.joint_state()]
    for torque in torques:
        env.step(np.array([torque]))
        states.append(env.physics.joint_state())
    states = np.array(states)
    assert np.abs(states[:, 1]).max() < 2 * np.pi and np.abs(states[:, 0]).max() < 2  # no bound touched
    work = energy.step_energies(states[:, 0], torques, 0.05, energy.MotorModel(0.5, 1.0))["mechanical"]
    assert np.abs(work).sum() > 1.0  # the motor did real work, both ways
    assert work.sum() == pytest.approx(env.physics.data.energy.sum() - start, abs=1e-7)  # measured 3e-9


def test_reach_step_is_where_the_region_holds_to_the_end():
    assert energy.reach_step(np.array([False, True, False, True, True])) == 3
    assert energy.reach_step(np.array([True, True])) == 0
    assert energy.reach_step(np.array([True, False])) is None


def test_the_dynamics_are_odd_so_the_goal_mirror_is_exact():
    env = move_env()
    model = env.task.transition_model(env.physics)
    rng = np.random.default_rng(4)
    states = rng.uniform([-1.5, -4.0], [1.5, 4.0], (20, 2))
    torques = rng.uniform(-2, 2, (20, 1))
    np.testing.assert_allclose(model.step(-states, -torques)[0], -model.step(states, torques)[0], atol=1e-12)


def test_lqr_moves_and_places_with_the_documented_energy_figures(tmp_path):
    rows = {k: energy.measure(k, "lqr", energy.trained_controller("lqr", k, tmp_path / f"k{k}")) for k in (1.0, 0.0)}
    for k, row in rows.items():
        assert row["reach_s"] < 1.0 and row["placements"] >= 5
        assert row["move_electrical"] > row["move_positive_work"] > 0  # copper losses come on top
        assert row["static_hold_power_w"] == pytest.approx((closed_form_holding_torque(k, 0.85) / ARM["K"]) ** 2
                                                           * ARM["R"], rel=1e-12)
        assert row["hold_power_w"] == pytest.approx(row["static_hold_power_w"], rel=0.05)  # LQR holds still
    assert rows[1.0]["reach_s"] < rows[0.0]["reach_s"]  # the spring makes the move faster


# --- the learned move (experiments/spring_arm_move_fitted_q_iteration.yaml) ----------------------
FQI_PARAMS = energy.experiment_config("fitted_q_iteration", 1.0).controller.params


def fitted_q_iteration(params, design_stiffness=1.0):
    """FQI with `params`, fitted on the model of the arm with `design_stiffness` (fixed seed)."""
    design = suite.load("spring_arm", "move", {"spring_stiffness": design_stiffness})
    controller = controllers.build("fitted_q_iteration", params, describe(design), np.random.default_rng(0))
    controller.prepare()
    return controller


def move_figures(controller):
    """(success, reach s, mean angle over the last second) of a greedy move on the spring arm."""
    episode = energy.run(move_env(), controller)
    np.testing.assert_array_equal(episode.states[0], [-0.85, 0.0])
    reach = energy.reach_step(episode.settled)
    return episode.success, None if reach is None else reach * ARM["Ts"], float(episode.states[-21:, 0].mean())


def moves_and_settles(figures) -> bool:
    """Reached within 0.6 s (about half the 0.93 s damped period: one resonant swing), settled in
    the success region over the last second, its mean within 0.03 rad of the goal."""
    success, reach, mean = figures
    return success and reach is not None and reach <= 0.6 and abs(mean - 0.85) < 0.03


def test_fitted_q_iteration_moves_the_arm_from_minus_to_plus_085_and_settles():
    controller = fitted_q_iteration(FQI_PARAMS)
    assert len(controller.sample_states) == 31 * 15 and list(controller.actions.values[:, 0]) == [-2.0, 0.0, 2.0]
    figures = move_figures(controller)
    assert moves_and_settles(figures), figures  # measured: reach 0.50 s, mean 0.854 rad
    snapshots = controller.snapshots(resolution=41)
    q, policy = snapshots["q_slice"], snapshots["policy"]
    assert (q.x_label, q.y_label) == ("arm_angle", "arm_velocity")
    assert q.title == "Q(state, u = 0), the whole state"      # the learner sees the arm angle and velocity
    best = np.unravel_index(np.argmax(q.values), q.values.shape)  # values[velocity, angle]
    assert abs(q.x_axis[best[1]] - 0.85) < 0.3  # Q(x, 0) is highest near the goal
    start = (np.abs(policy.y_axis).argmin(), np.abs(policy.x_axis + 0.85).argmin())
    assert policy.values[start] == 2.0  # full torque from the start: the resonant swing


@pytest.mark.parametrize("broken,design_stiffness", [
    ({"approximator": {"kind": "llr", "neighbours": 1}}, 1.0),  # nearest neighbour, not local linear: 0.743 rad
    ({"samples": [11, 5]}, 1.0),                                # too coarse a sample grid: 1.618 rad
    ({}, 0.0),                                                  # fitted on the arm without its spring: 0.631 rad
], ids=["nearest-neighbour", "grid-11x5", "model-without-spring"])
def test_broken_fitted_q_iteration_fails_the_same_check(broken, design_stiffness):
    figures = move_figures(fitted_q_iteration({**FQI_PARAMS, **broken}, design_stiffness))
    assert not moves_and_settles(figures), figures


def test_fitted_q_iteration_move_shows_the_spring_shortens_it_and_costs_holding_power():
    """The study's rows for the lectures' reference solution, designed on each arm."""
    rows = {}
    for k in (1.0, 0.0):
        controller = fitted_q_iteration(FQI_PARAMS, design_stiffness=k)
        rows[k] = energy.measure(k, "fitted_q_iteration", controller)
    assert rows[1.0]["success"] and rows[0.0]["success"]
    assert rows[1.0]["reach_s"] < 0.5 * rows[0.0]["reach_s"]  # measured 0.50 s against 1.60 s
    assert rows[1.0]["move_electrical"] < rows[0.0]["move_electrical"]  # measured 5.83 J against 8.33 J
    assert rows[1.0]["hold_power_w"] > 2 * rows[0.0]["hold_power_w"]  # the spring must be held: 9.0 W against 2.3 W
    for row in rows.values():  # bang-bang {0, 2} N m holds at a higher mean u^2 than the exact torque
        assert row["hold_power_w"] > row["static_hold_power_w"]



def test_study_names_its_controllers_and_sets_each_arms_feedforward():
    with pytest.raises(ValueError, match="allowed.*fitted_q_iteration"):
        energy.experiment_config("pid", 1.0)
    for k in (1.0, 0.0):
        config = energy.experiment_config("lqr", k)
        assert config.task.kwargs == {"spring_stiffness": k} and not config.video.enabled
        assert config.controller.params["equilibrium_action"] == [pytest.approx(closed_form_holding_torque(k, 0.85))]


def test_pick_and_place_step_equals_writing_the_postprocessed_state_bit_for_bit():
    """The task's after_step (goal advanced on floats, the marker moved only when the target
    flips) leaves the physics exactly as writing the whole postprocessed state, moving the
    marker and running mj_forward, over episodes with flips, dwells and end-stop hits."""
    from rlbench.suite.joint_state import JointStateTask

    def written(task, physics):
        JointStateTask.after_step(task, physics)          # postprocess written back, mj_forward
        physics.set_goal_marker(physics.target())
        physics.forward()

    fast = suite.load("spring_arm", "pick_and_place", {"random": 0})
    slow = suite.load("spring_arm", "pick_and_place", {"random": 0})
    slow.task.after_step = lambda physics: written(slow.task, physics)
    rng, flips, stops = np.random.default_rng(0), 0, 0
    for env in (fast, slow):
        env.reset()
    for k in range(1500):
        p = fast.physics
        target = p.target()
        push = 5.0 * (k // 300 % 2)                      # every other 300 steps: drive into an end stop
        u = p.holding_torque(target) + 3.0 * (target - p.arm_angle()) - 0.6 * p.arm_velocity() + push
        u = np.array([u + 0.05 * rng.normal()])
        a, b = fast.step(u), slow.step(u)
        for name in ("qpos", "qvel", "qacc", "xpos", "mocap_pos", "userdata", "sensordata", "actuator_force"):
            assert getattr(fast.physics.data.ptr, name).tobytes() == getattr(slow.physics.data.ptr, name).tobytes(), name
        assert a.reward == b.reward and a.last() == b.last()
        flips += p.target() != target
        stops += abs(p.arm_angle()) == 2.0
        if a.last():
            fast.reset(), slow.reset()
    assert flips >= 10 and stops >= 1


def test_the_arms_bounds_on_floats_are_postprocess_bit_for_bit():
    """`bounded_arm` (after_step's end stop and rate saturation on Python floats) against the
    batched `postprocess` on one row, over the limits, signed zeros, NaN and infinities."""
    task = suite.load("spring_arm", "pick_and_place", {"random": 0}).task
    limit, rate = 2.0, 2 * np.pi
    angles = [-np.inf, -3.0, -limit, np.nextafter(-limit, 0), -0.0, 0.0, 1.0, limit, np.nextafter(limit, 3), 3.0, np.inf, np.nan]
    rates = [-np.inf, -7.0, -rate, -1.0, -0.0, 0.0, 1.0, rate, 7.0, np.inf, np.nan]
    for angle in angles:
        for velocity in rates:
            expected = task.postprocess(np.array([[angle, velocity, 0.85, 0.0]]))[0, :2]
            assert np.array(task.bounded_arm(angle, velocity)).tobytes() == expected.tobytes(), (angle, velocity)
