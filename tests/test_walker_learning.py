"""SARSA(lambda) on a linear approximator (controllers/approximate_rl/linear_sarsa_lambda.py): exact
against a hand-written tabular SARSA(lambda) on one-hot features, the shared-hash fast path equal
to the tile coding, and short learning runs on walker/walk over three seeds that a broken learner fails;
Watkins' Q(lambda) (`target: q`): exact against a hand-written one on a scripted trajectory (its
trace cuts) and converging to a chain's Q*; the from-scratch network ER experiment's first 100
trials against the same learner not learning."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from dm_env import specs

import controllers
from controllers import Problem, Transition
from controllers.actions import ActionGridConfig, ActionSet
from controllers.approximate_rl.linear_sarsa_lambda import JointLinearQ
from controllers.approximators import Box, TileCoding
from rlbench import suite
from rlbench.run.episode import run_episode
from rlbench.problem import describe, flatten

EXPERIMENT = Path(__file__).resolve().parents[1] / "experiments" / "walker_walk_sarsa_lambda.yaml"


def chain_problem(n_states: int) -> Problem:
    """A 1-D observation (the state index as a float) and a 1-D action in [-1, 1]."""
    return Problem(observation_spec=specs.Array((1,), np.float64),
                   action_spec=specs.BoundedArray((1,), np.float64, -1.0, 1.0),
                   discount=0.9, control_timestep=1.0, observation_names=("s",))


@pytest.mark.parametrize("traces", ["replacing", "accumulating"])
def test_one_hot_features_reproduce_tabular_sarsa_lambda_exactly(traces):
    n, gamma, lam, alpha = 5, 0.9, 0.7, 0.3
    params = {"approximator": {"kind": "tiles", "tiles": [n], "tilings": 1}, "action_coding": "per_action",
              "box": {"low": [-0.5], "high": [n - 0.5], "periodic": [False]}, "actions": {"count": 3},
              "learning_rate": alpha, "lam": lam, "traces": traces, "trace_cutoff": 0.0,
              "exploration": {"epsilon": 0.5}}
    learner = controllers.build("linear_sarsa_lambda", params, chain_problem(n), np.random.default_rng(0))
    rng = np.random.default_rng(1)
    q, e = np.zeros((n, 3)), np.zeros((n, 3))
    for episode in range(3):
        learner.begin_episode()
        e[:] = 0.0
        state = 0
        action = learner.actions.index_of(learner.act(np.array([float(state)]), True))
        for k in range(12):
            next_state = int(rng.integers(n))
            reward = float(rng.normal())
            terminal = k == 11 and episode == 1
            learner.update(Transition(np.array([float(state)]), learner.actions.action(action), reward,
                                      np.array([float(next_state)]), terminal))
            target = reward
            if not terminal:   # the learner's own choice of u_{k+1}, returned by act
                next_action = learner.actions.index_of(learner.act(np.array([float(next_state)]), True))
                target += gamma * q[next_state, next_action]
            delta = target - q[state, action]
            e *= gamma * lam
            e[state, action] = 1.0 if traces == "replacing" else e[state, action] + 1.0
            q += alpha * delta * e
            if terminal:
                break
            state, action = next_state, next_action
        np.testing.assert_allclose(learner.q_values(np.arange(n, dtype=float)[:, None]), q, rtol=0, atol=1e-12)


def test_joint_coding_shared_hash_equals_the_tile_coding():
    actions = ActionSet.for_spec(specs.BoundedArray((3,), np.float64, -10.7, 10.7), ActionGridConfig(count=7))
    low = np.r_[-np.ones(4), actions.values.min(axis=0)]
    high = np.r_[np.ones(4), actions.values.max(axis=0)]
    basis = TileCoding(Box(low, high, None), [4, 5, 6, 7, 3, 3, 3], tilings=16, memory=2 ** 18)
    q = JointLinearQ(basis, actions.values)
    q.theta[:] = np.random.default_rng(0).normal(size=q.theta.size)
    states = np.random.default_rng(1).uniform(-1.3, 1.3, (4, 4))
    pairs = np.concatenate([np.repeat(states, len(actions), axis=0), np.tile(actions.values, (4, 1))], axis=1)
    reference = basis.features(pairs)
    np.testing.assert_array_equal(q._hashed_indices(states).reshape(-1, 16), reference.indices)
    np.testing.assert_allclose(q.values(states), reference.dot(q.theta).reshape(4, -1), rtol=0, atol=1e-12)
    indices, weights = q.pair_features(states[-1], 100)
    np.testing.assert_array_equal(np.sort(np.unique(reference.indices[3 * len(actions) + 100])), indices)
    assert weights.sum() == pytest.approx(1.0)


def test_checkpoint_restores_q_and_continues_identically(tmp_path):
    params = {"approximator": {"kind": "tiles", "tiles": [4, 3], "tilings": 8, "memory": 4096},
              "box": {"low": [0.0], "high": [5.0], "periodic": [False]}, "actions": {"count": 5},
              "initial_values": [0.0, 0.01]}
    problem = chain_problem(5)
    learner = controllers.build("linear_sarsa_lambda", params, problem, np.random.default_rng(0))
    rng = np.random.default_rng(2)
    for _ in range(30):
        learner.update(Transition(rng.uniform(0, 5, 1), learner.actions.action(int(rng.integers(5))),
                                  float(rng.normal()), rng.uniform(0, 5, 1), False))
    learner.end_episode()
    learner.save(tmp_path / "sarsa.npz")
    restored = controllers.build("linear_sarsa_lambda", params, problem, np.random.default_rng(9))
    restored.load(tmp_path / "sarsa.npz")
    grid = np.linspace(0, 5, 11)[:, None]
    np.testing.assert_array_equal(restored.q_values(grid), learner.q_values(grid))
    assert restored.trials == 1 and restored.steps == 30
    for agent in (learner, restored):
        agent.begin_episode()
    observation = np.array([2.5])
    assert restored.act(observation, True) == pytest.approx(learner.act(observation, True))


def walker_learner(demonstrations: int, seed: int, time_limit: float = 10.0):
    """The experiment's SARSA(lambda) on walker/walk (trials cut at `time_limit` s, a non-terminal
    end), following the gait for the first `demonstrations` trials."""
    config = yaml.safe_load(EXPERIMENT.read_text())
    env = suite.load("walker", "walk", task_kwargs={**config["task"]["kwargs"], "random": seed,
                                                      "time_limit": time_limit})
    problem = describe(env)
    params = {**config["controller"]["params"], "approximator": {
        **config["controller"]["params"]["approximator"], "memory": 2 ** 20},
        "teacher": {"name": "walker_gait", "params": {}, "episodes": demonstrations}}
    return env, problem, controllers.build("linear_sarsa_lambda", params, problem, np.random.default_rng(seed))


def distances(env, problem, learner, trials: int, learn: bool) -> np.ndarray:
    out = []
    for _ in range(trials):
        run_episode(env, learner, explore=True, learn=learn, discount=problem.discount, hold_steps=1)
        out.append(env.task.episode_figures(env.physics)["distance"])
    return np.array(out)


def test_sarsa_learns_from_five_demonstrations_to_walk_further_than_without_learning():
    """Over seeds 0-2: 5 trials of 10 s following the gait (3.6 m each), then 15 of the learner's
    own (epsilon 0.05). The control: the same learner with learning disabled (its untrained Q
    falls at once). Judged on the pooled trials, since one seed's trials are chaotic (walking is
    contact-rich) and change with the physics release. Measured with MuJoCo 4.0.1 / 4.1.0: own
    trials 0.66 / 0.39 m on average against 0.20 / 0.20 m for the control; the best own trial
    3.3 / 1.7 m, the best control trial 0.49 / 0.49 m."""
    learned, baseline = [], []
    for seed in range(3):
        env, problem, learner = walker_learner(5, seed=seed)
        assert np.all(distances(env, problem, learner, 5, learn=True) > 3.0)  # the snapped teacher walks 10 s
        learned.append(distances(env, problem, learner, 15, learn=True))
        env, problem, frozen = walker_learner(0, seed=seed)
        baseline.append(distances(env, problem, frozen, 15, learn=False))
    learned, baseline = np.concatenate(learned), np.concatenate(baseline)
    assert learned.mean() > 1.5 * baseline.mean(), (learned, baseline)
    assert learned.max() > 1.0 > baseline.max()


def test_er_experiment_learns_on_the_sarsa_experiments_state_features():
    """ER Q-learning's tile coding is SARSA's over the same state (their boxes, tilings and state
    tile counts agree; SARSA adds the 3 voltage dimensions), with 7 levels of each of the three
    learned voltages; one learning trial changes Q and stays finite."""
    sarsa = yaml.safe_load(EXPERIMENT.read_text())["controller"]["params"]
    config = yaml.safe_load((EXPERIMENT.parent / "walker_walk_er_q_learning.yaml").read_text())
    params = config["controller"]["params"]
    assert params["box"] == sarsa["box"] and params["actions"] == sarsa["actions"]
    assert params["approximator"]["tilings"] == sarsa["approximator"]["tilings"] == 16
    assert params["approximator"]["tiles"] == sarsa["approximator"]["tiles"][:10]
    env = suite.load("walker", "walk", task_kwargs={**config["task"]["kwargs"], "random": 0})
    problem = describe(env)
    assert problem.observation_names == tuple(sarsa["inputs"])
    learner = controllers.build(config["controller"]["name"], params, problem, np.random.default_rng(0))
    assert len(learner.actions) == 7 ** 3
    before = learner.q.theta.copy()
    result = run_episode(env, learner, explore=True, learn=True, discount=problem.discount, hold_steps=1)
    assert result.length > 5 and np.isfinite(learner.q.theta).all()
    assert np.count_nonzero(learner.q.theta != before) > 0


def test_network_er_experiment_learns_to_stay_up_longer_than_without_learning():
    """`walker_walk_dqn.yaml` from scratch, seed 0: 100 trials of its own learning. Its trials 80
    to 100 last longer than the same trials of the control, the same learner and exploration with
    learning disabled (its untrained network falls within about a second whatever epsilon does).
    Judged on the mean of 20 trials (one trial is chaotic). Measured with MuJoCo 4.2.0: 43.6 steps
    (21.5 over its first 20 trials) against the control's 24.4 (22.2); the margin asked is 1.4x.
    About 35 s of CPU."""
    config = yaml.safe_load((EXPERIMENT.parent / "walker_walk_dqn.yaml").read_text())
    lengths = {}
    for learn in (True, False):
        env = suite.load("walker", "walk", task_kwargs={**config["task"]["kwargs"], "random": 0})
        problem = describe(env)
        learner = controllers.build(config["controller"]["name"], config["controller"]["params"], problem,
                                    np.random.default_rng(0))
        lengths[learn] = np.array([run_episode(env, learner, explore=True, learn=learn, discount=problem.discount,
                                               hold_steps=1).length for _ in range(100)])
    assert lengths[True][80:].mean() > 1.4 * lengths[False][80:].mean(), lengths


class ScriptedExploration:
    """Stands in for the exploration policy: returns the scripted action indices in turn."""

    def __init__(self, indices):
        self.indices = iter(indices)

    def select(self, q, steps, trials, rng):
        return next(self.indices)


def one_hot_learner(target: str, n: int, count: int, **extra):
    params = {"approximator": {"kind": "tiles", "tiles": [n], "tilings": 1}, "action_coding": "per_action",
              "box": {"low": [-0.5], "high": [n - 0.5], "periodic": [False]}, "actions": {"count": count},
              "trace_cutoff": 0.0, "target": target, **extra}
    return controllers.build("linear_sarsa_lambda", params, chain_problem(n), np.random.default_rng(0))


@pytest.mark.parametrize("target", ["q", "sarsa"])
def test_q_lambda_cuts_traces_exactly_after_exploratory_actions(target):
    """A hand-made 8-step trajectory on one-hot features with action 0 greedy everywhere
    (Q(x, u_0) = 1, the others 0; small steps keep it so). The chosen actions 0 0 1 0 0 2 0 0 0:
    Q(lambda) must cut its traces at exactly the steps whose next action is the exploratory 1 or 2,
    and match a hand-written tabular Watkins Q(lambda); SARSA(lambda) never cuts."""
    n, gamma, lam, alpha = 5, 0.9, 0.8, 0.1
    learner = one_hot_learner(target, n, 3, learning_rate=alpha, lam=lam)
    learner.q.theta[:, 0] = 1.0
    chosen = [0, 0, 1, 0, 0, 2, 0, 0, 0]
    learner.exploration = ScriptedExploration(chosen)
    states = [0, 1, 2, 3, 2, 1, 4, 3, 2]
    rewards = [0.5, -0.2, 0.0, 0.3, 0.1, -0.4, 0.2, 0.0]
    q, e = learner.q_values(np.arange(n, dtype=float)[:, None]).copy(), np.zeros((n, 3))
    learner.begin_episode()
    action = learner.actions.index_of(learner.act(np.array([float(states[0])]), True))
    cut_at = []
    for k in range(8):
        x, x_next = states[k], states[k + 1]
        learner.update(Transition(np.array([float(x)]), learner.actions.action(action), rewards[k],
                                  np.array([float(x_next)]), False))
        next_action = learner.actions.index_of(learner.act(np.array([float(x_next)]), True))
        assert next_action == chosen[k + 1]
        exploratory = q[x_next, next_action] < q[x_next].max()   # before this step's update
        delta = rewards[k] + gamma * (q[x_next].max() if target == "q" else q[x_next, next_action]) - q[x, action]
        e *= gamma * lam
        e[x, action] = 1.0
        q += alpha * delta * e
        if target == "q" and exploratory:
            e[:] = 0.0
        if learner.traces.active.size == 0:
            cut_at.append(k)
        np.testing.assert_allclose(learner.q_values(np.arange(n, dtype=float)[:, None]), q, rtol=0, atol=1e-12)
        action = next_action
    assert cut_at == ([1, 4] if target == "q" else [])
    assert np.all(np.argmax(q, axis=1) == 0)   # action 0 stayed greedy: the script's cuts are the right ones


def chain_q(target: str, episodes: int, n: int = 6) -> np.ndarray:
    """Q over the non-terminal states of a deterministic chain 0..n-1 (action 0 left, 1 right,
    a wall at 0; reward 1 and the end on reaching n-1), learned from epsilon-greedy (0.5) episodes
    of at most 40 steps on one-hot features, gamma 0.9, lambda 0.9, alpha 0.3."""
    learner = one_hot_learner(target, n, 2, learning_rate=0.3, lam=0.9, gamma=0.9, exploration={"epsilon": 0.5})
    for _ in range(episodes):
        learner.begin_episode()
        state = 0
        for _ in range(40):
            action = learner.actions.index_of(learner.act(np.array([float(state)]), True))
            next_state = min(state + 1, n - 1) if action == 1 else max(state - 1, 0)
            terminal = next_state == n - 1
            learner.update(Transition(np.array([float(state)]), learner.actions.action(action), float(terminal),
                                      np.array([float(next_state)]), terminal))
            if terminal:
                break
            state = next_state
        learner.end_episode()
    return learner.q_values(np.arange(n - 1, dtype=float)[:, None])


def test_q_lambda_converges_to_the_chains_optimal_q_and_sarsa_lambda_does_not():
    """Q*(s, right) = 0.9^(4 - s), Q*(s, left) = 0.9 Q*(max(s - 1, 0), right). Q(lambda) learns
    it off-policy from the 50 % exploring behaviour; SARSA(lambda) (the on-policy target) learns
    the exploring policy's lower values instead. (Without the cut Q(lambda) shares the fixed point
    Q*, each transition's TD error being 0 there: the trace test above is the one it fails.)"""
    n, gamma = 6, 0.9
    right = gamma ** (n - 2 - np.arange(n - 1))
    q_star = np.stack([gamma * right[np.maximum(np.arange(n - 1) - 1, 0)], right], axis=1)
    np.testing.assert_allclose(chain_q("q", 200), q_star, rtol=0, atol=1e-6)
    assert np.abs(chain_q("sarsa", 200) - q_star).max() > 0.1


def test_er_fills_its_database_with_the_teachers_demonstrations_and_learns_on_its_inputs():
    """walker_walk_er_q_learning_demo.yaml's learner, 2 demonstration trials of 10 s: the snapped
    gait walks both (> 3 m), all 600 transitions are in the database as the 10 `inputs` entries
    of the 19-entry observation, Q has moved, the teaching ends after them, and a checkpoint
    round trip (teacher included) keeps the Q-values and the next exploring action."""
    config = yaml.safe_load((EXPERIMENT.parent / "walker_walk_er_q_learning_demo.yaml").read_text())
    env = suite.load("walker", "walk", task_kwargs={**config["task"]["kwargs"], "random": 0, "time_limit": 10.0})
    problem = describe(env)
    params = {**config["controller"]["params"], "teacher": {"name": "walker_gait", "params": {}, "episodes": 2}}
    learner = controllers.build("er_q_learning_approx", params, problem, np.random.default_rng(0))
    assert np.all(distances(env, problem, learner, 2, learn=True) > 3.0)
    assert len(learner.buffer) == 600 and learner.buffer.states.shape[1] == len(params["inputs"]) == 10
    assert len(problem.observation_names) > 10 and not learner.teaching()
    assert np.count_nonzero(learner.q.theta) > 0 and np.isfinite(learner.q.theta).all()
    restored = controllers.build("er_q_learning_approx", params, problem, np.random.default_rng(1))
    restored.load_state_dict(learner.state_dict())
    observation = flatten(env.reset().observation)
    np.testing.assert_array_equal(restored.q_values(restored.state_of(observation)[None, :]),
                                  learner.q_values(learner.state_of(observation)[None, :]))
    np.testing.assert_array_equal(restored.act(observation, True), learner.act(observation, True))
