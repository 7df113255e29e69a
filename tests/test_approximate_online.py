"""The online approximate learners (ER approximate Q-learning, online LSPI), the replay
database, and checkpoints of every approximate learner."""
import copy

import numpy as np
import pytest

import controllers
from approximate_chain import STATES, chain_problem, optimal_q, policy_q
from controllers import Transition, TransitionBatch
from controllers.base import LearnerDiverged
from controllers.approximate_rl.er_q_learning import ERQLearning, ERQLearningParams
from controllers.approximate_rl.lspi import LSTDQ
from controllers.approximate_rl.online_lspi import OnlineLSPI, OnlineLSPIParams
from controllers.approximate_rl.qfunctions import LinearQ
from controllers.approximate_rl.replay import ReplayBuffer
from controllers.approximators import Box, TileConfig, TriangularConfig
from rlbench import suite
from rlbench.run.episode import SimulationDiverged, run_episode
from rlbench.problem import describe
from rlbench.bench.time_to_learn import train_step
from rlbench.vector import VectorEnv

CHAIN_ACTIONS = {"kind": "values", "values": [-1.0, 1.0]}
ONE_SECOND = 200                     # control steps of the DC pendulum (Ts = 5 ms)
ER_PARAMS = {"approximator": {"kind": "triangular", "cores": [21, 11]}, "learning_rate": 0.5,
             "replays_per_step": 20, "exploration": {"kind": "epsilon_greedy", "epsilon": 0.1}}


# --- the linear TD step ----------------------------------------------------------------------

def test_linear_td_step_is_the_gradient_step_and_averages_overlapping_samples():
    box = Box([0.0], [4.0], [False])
    q = LinearQ(TriangularConfig(cores=[5]).build(box), 2)
    q.theta[:, 1] = [0.0, 1.0, 2.0, 3.0, 4.0]
    state, nxt = np.array([[1.25]]), np.array([[3.0]])
    delta = q.step(state, np.array([0]), np.array([2.0]), nxt, np.array([1.0]), 0.5, 0.4)
    # delta = 2 + 0.5 * max_j Q(3, j) - Q(1.25, 0) = 2 + 1.5 - 0; gradient = phi(1.25) = (0, .75, .25, 0, 0)
    np.testing.assert_allclose(delta, [3.5])
    np.testing.assert_allclose(q.theta[:, 0], [0.0, 0.4 * 3.5 * 0.75, 0.4 * 3.5 * 0.25, 0.0, 0.0])
    # ten copies of one sample in a batch move theta as one copy does, not ten times as far
    single, batch = LinearQ(q.basis, 2), LinearQ(q.basis, 2)
    single.step(state, np.array([1]), np.array([2.0]), nxt, np.array([0.0]), 0.5, 0.9)
    batch.step(np.repeat(state, 10, 0), np.ones(10, int), np.full(10, 2.0), np.repeat(nxt, 10, 0), np.zeros(10), 0.5, 0.9)
    np.testing.assert_allclose(batch.theta, single.theta)
    # normalised LMS: Q at the sample moves by exactly alpha * delta
    nlms = LinearQ(q.basis, 2, normalised_step=True)
    nlms.step(state, np.array([1]), np.array([2.0]), nxt, np.array([0.0]), 0.5, 0.3)
    np.testing.assert_allclose(nlms.values(state)[0, 1], 0.3 * 2.0)


def test_double_q_bootstraps_from_the_target_at_the_action_the_current_parameters_choose():
    box = Box([0.0], [1.0], [False])
    basis = TriangularConfig(cores=[2]).build(box)
    plain, double = LinearQ(basis, 2), LinearQ(basis, 2, double=True)
    phi, phi_next = basis.features(np.array([[0.0]])), basis.features(np.array([[1.0]]))
    batch = (phi, np.array([0]), np.array([1.0]), phi_next, np.array([1.0]), 0.5)
    for q in (plain, double):
        q.theta[1] = [1.0, 0.0]           # at x' = 1 the current parameters choose action 0
    # without a target copy both bootstrap from max_j Q(x', j; theta) = 1
    np.testing.assert_allclose(double.td_errors(*batch), [1.0 + 0.5 * 1.0])
    np.testing.assert_allclose(plain.td_errors(*batch), [1.0 + 0.5 * 1.0])
    for q in (plain, double):
        q.keep_target()
        q.target_theta[1] = [-2.0, 5.0]   # the target copy's max is action 1's
    # delta = r + gamma Q(x', j*; theta^-) - Q(x, 0; theta): plain j* = 1 (5), double j* = 0 (-2)
    np.testing.assert_allclose(plain.td_errors(*batch), [1.0 + 0.5 * 5.0])
    np.testing.assert_allclose(double.td_errors(*batch), [1.0 + 0.5 * -2.0])
    # the learner's switch needs the target copy that makes the two estimates differ
    with pytest.raises(ValueError, match="double_q"):
        ERQLearningParams(approximator={"kind": "triangular", "cores": [3]}, double_q=True)
    ERQLearningParams(approximator={"kind": "triangular", "cores": [3]}, double_q=True, target_update_every=100)


@pytest.mark.parametrize("kappa", [0.5, 0.9])
def test_advantage_learning_converges_to_v_star_with_the_action_gaps_widened(kappa):
    """advantage learning on the chain, tabular (cores at the integers), every interior state-action
    pair in each full step (rate 1): its fixed point is Q_AL = V* + (Q* - V*) / (1 - kappa),
    derived from delta = 0 at the greedy action (V = r + gamma V') and at the others. kappa 0 is
    Q-iteration's Q*."""
    from approximate_chain import GAMMA, chain_tables
    nxt, rewards, terminal = chain_tables()
    interior = np.arange(1, 5)
    states, actions = np.repeat(STATES[interior], 2)[:, None], np.tile([0, 1], 4)
    next_states = nxt[interior].ravel().astype(np.float64)[:, None]
    continues = 1.0 - terminal[interior].ravel()
    q_star = optimal_q()
    v_star = q_star.max(axis=1, keepdims=True)
    for advantage, expected in ((kappa, v_star + (q_star - v_star) / (1.0 - kappa)), (0.0, q_star)):
        q = LinearQ(TriangularConfig(cores=[6]).build(Box([0.0], [5.0], [False])), 2, advantage=advantage)
        for _ in range(400):
            q.step(states, actions, rewards[interior].ravel(), next_states, continues, GAMMA, 1.0)
        np.testing.assert_allclose(q.values(STATES[interior, None]), expected[interior], atol=1e-9)
    assert (q_star[interior].max(axis=1) - q_star[interior].min(axis=1)).min() > 0.1    # gaps to widen
    with pytest.raises(ValueError, match=r"kappa must lie in \[0, 1\)"):
        LinearQ(q.basis, 2, advantage=1.0)
    with pytest.raises(ValueError, match="advantage_learning"):
        ERQLearningParams(approximator={"kind": "triangular", "cores": [3]}, advantage_learning=1.0)


def test_factored_q_sums_a_column_per_action_dimension_and_generalises_to_unseen_combinations():
    """A 3 x 2 grid of 2-D actions; one-step (terminal) rewards additive in the two dimensions.
    Trained on 4 of the 6 pairs (every value of each dimension seen), the factored Q-function
    reaches the exact rewards of all 6, the two pairs it never saw included; the plain one
    leaves those at 0. A network whose outputs are summed the same way reaches them too."""
    from dm_env import specs

    from controllers.actions import ActionGridConfig, ActionSet
    from controllers.approximate_rl.qfunctions import FactoredLinearQ
    spec = specs.BoundedArray((2,), np.float64, [-1.0, 0.0], [1.0, 2.0])
    actions = ActionSet.for_spec(spec, ActionGridConfig(kind="equidistant", count=3))
    assert actions.values.shape == (9, 2)
    np.testing.assert_array_equal(actions.components[:4], [[0, 0], [0, 1], [0, 2], [1, 0]])   # first slowest
    np.testing.assert_array_equal(actions.values, [[[-1.0, 0.0, 1.0][i], [0.0, 1.0, 2.0][k]]
                                                   for i, k in actions.components])
    components = np.array([[i, k] for i in range(3) for k in range(2)])        # 6 actions, first dimension slowest
    first, second = np.array([1.0, -2.0, 0.5]), np.array([0.0, 3.0])
    reward = first[components[:, 0]] + second[components[:, 1]]
    seen = np.array([0, 1, 3, 5])                     # (0,0) (0,1) (1,1) (2,1): not (1,0), (2,0)
    basis = TriangularConfig(cores=[2]).build(Box([0.0], [1.0], [False]))
    state = np.zeros((len(seen), 1))
    factored, plain = FactoredLinearQ(basis, components, normalised_step=True), LinearQ(basis, 6, normalised_step=True)
    for q in (factored, plain):
        for _ in range(2000):
            q.step(state, seen, reward[seen], state, np.zeros(len(seen)), 0.9, 0.5)
    assert factored.theta.shape == (2, 5)
    np.testing.assert_allclose(factored.values(np.zeros((1, 1)))[0], reward, atol=1e-9)
    np.testing.assert_allclose(plain.values(np.zeros((1, 1)))[0, seen], reward[seen], atol=1e-9)
    np.testing.assert_array_equal(plain.values(np.zeros((1, 1)))[0, [2, 4]], 0.0)
    # A network with one output per value of each dimension (action branching): the same sums,
    # fitted by Adam on the seen pairs; the unseen pairs' values follow from them
    # (Q(1, 0) = r(1, 1) - r(0, 1) + r(0, 0) under any split of the sums).
    from controllers.approximate_rl.network_q import NetworkQ
    from controllers.approximators import NetworkConfig
    network = NetworkQ(Box([0.0], [1.0], [False]), 6, NetworkConfig(hidden=[8], dtype="float64"), seed=0,
                       learning_rate=1e-2, components=components)
    assert network.net.layers[-1].out_features == 5
    for _ in range(3000):
        network.regress(state, seen, reward[seen], 1e-2)
    np.testing.assert_allclose(network.values(np.zeros((1, 1)))[0], reward, atol=1e-3)
    restored = NetworkQ(Box([0.0], [1.0], [False]), 6, NetworkConfig(hidden=[8], dtype="float64"), seed=1,
                        learning_rate=1e-2, components=components)
    restored.load_state_dict(network.state_dict())
    np.testing.assert_array_equal(restored.values(np.zeros((1, 1))), network.values(np.zeros((1, 1))))
    problem = describe(suite.load("dcsc_pendulum", "swingup", {"random": 0}))
    with pytest.raises(ValueError, match="two or more action dimensions"):
        ERQLearning(ERQLearningParams(**ER_PARAMS, factored_actions=True), problem, np.random.default_rng(0))


def test_mirror_learns_each_transition_and_its_mirror_image():
    """`mirror`: a transition (x, u, r, x') is learned together with (signs x, -u, r, signs x'),
    bit for bit as a batch of the two without it; the step counter counts real transitions.
    Actions not symmetric about 0, or a sign per entry missing, are clear errors."""
    problem = describe(suite.load("dcsc_pendulum", "swingup", {"random": 0}))
    signs = np.array([-1.0, 1.0])     # any signs: the step does not check the symmetry is true
    mirrored = ERQLearning(ERQLearningParams(**ER_PARAMS, mirror=signs.tolist()), problem, np.random.default_rng(3))
    plain = ERQLearning(ERQLearningParams(**ER_PARAMS), problem, np.random.default_rng(3))
    rng = np.random.default_rng(0)
    for _ in range(30):
        x, x_next = rng.uniform(-3.0, 3.0, (2, 2))
        u, r = rng.choice(mirrored.actions.values.ravel()), rng.normal()
        mirrored.update(Transition(x, np.array([u]), r, x_next, False))
        plain.update_batch(TransitionBatch(np.array([x, signs * x]), np.array([[u], [-u]]), np.array([r, r]),
                                           np.array([x_next, signs * x_next]), np.array([False, False])))
    np.testing.assert_array_equal(mirrored.q.theta, plain.q.theta)
    assert np.abs(mirrored.q.theta).max() > 0 and (mirrored.steps, plain.steps) == (30, 60)
    with pytest.raises(ValueError, match="mirror: 1 signs, but the learner's state has 2 entries"):
        ERQLearning(ERQLearningParams(**ER_PARAMS, mirror=[-1.0]), problem, np.random.default_rng(0))
    with pytest.raises(ValueError, match="symmetric about 0"):
        ERQLearning(ERQLearningParams(**ER_PARAMS, mirror=[-1.0, -1.0], actions={"kind": "values", "values": [0.0, 1.0]}),
                    problem, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"each sign must be \+1 or -1"):
        ERQLearningParams(**ER_PARAMS, mirror=[0.5, -1.0])


@pytest.mark.parametrize("normalised", [False, True])
def test_a_compounded_step_on_n_copies_of_a_sample_is_n_sequential_steps(normalised):
    """overlap "compounded": 10 copies of one sample (between cores, so it shares two MFs; a
    terminal one, so its target stays put) in one batch move theta exactly as 10 sequential
    steps, over 3x as far as "mean" (one step); two samples on disjoint parameters get the
    plain gradient step under both rules."""
    basis = TriangularConfig(cores=[5]).build(Box([0.0], [4.0], [False]))

    def stepped(rule, states, actions, rewards, times=1):
        q = LinearQ(basis, 2, normalised, rule)
        for _ in range(times):
            q.step(np.array(states), np.array(actions), np.array(rewards), np.zeros((len(rewards), 1)),
                   np.zeros(len(rewards)), 0.5, 0.3)
        return q.theta

    ten = stepped("compounded", [[1.25]] * 10, [1] * 10, [2.0] * 10)
    np.testing.assert_allclose(ten, stepped("compounded", [[1.25]], [1], [2.0], times=10), rtol=1e-12)
    mean = stepped("mean", [[1.25]] * 10, [1] * 10, [2.0] * 10)
    np.testing.assert_allclose(mean, stepped("mean", [[1.25]], [1], [2.0]), rtol=1e-12)
    np.testing.assert_array_less(3.0 * np.abs(mean[1:3, 1]), np.abs(ten[1:3, 1]))
    apart = ([[1.25], [3.5]], [1, 0], [2.0, -1.0])
    np.testing.assert_allclose(stepped("compounded", *apart), stepped("mean", *apart), rtol=1e-14)
    with pytest.raises(ValueError, match="overlap"):
        LinearQ(basis, 2, overlap="sum")


def test_the_sparse_td_step_equals_a_dense_features_x_actions_step_on_hashed_tiles():
    """The step touches only the batch's active parameters; a dense reference (dense Phi, a
    features x actions scatter of the steps and of the hit counts) gives the same theta to
    1e-12 over 50 batches with hash collisions (memory 32 < the 4 x 25 tiles)."""
    box = Box([-1.0, -1.0], [1.0, 1.0], [False, False])
    q = LinearQ(TileConfig(tiles=[4, 4], tilings=4, memory=32).build(box), 3)
    theta = q.theta.copy()
    rng = np.random.default_rng(0)
    for _ in range(50):
        x, x_next = rng.uniform(-1.0, 1.0, (2, 8, 2))
        actions, rewards, continues = rng.integers(3, size=8), rng.normal(size=8), rng.integers(2, size=8)
        weights = rng.uniform(0.5, 1.0, 8)
        delta = q.step(x, actions, rewards, x_next, continues.astype(float), 0.9, 0.3, weights)
        phi, phi_next = q.basis.features(x).dense(), q.basis.features(x_next).dense()
        expected = rewards + 0.9 * continues * (phi_next @ theta).max(axis=1) - (phi @ theta)[np.arange(8), actions]
        steps, hits = np.zeros_like(theta), np.zeros_like(theta)
        for b in range(8):
            steps[:, actions[b]] += phi[b] * 0.3 * weights[b] * expected[b]
            hits[:, actions[b]] += np.bincount(q.basis.features(x[b:b + 1]).indices[0], minlength=32)
        theta = theta + steps / np.maximum(hits, 1.0)
        np.testing.assert_allclose(delta, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(q.theta, theta, rtol=0, atol=1e-12)


def test_the_step_s_sparse_finiteness_check_agrees_with_the_dense_one_as_q_overflows():
    """Rewards of 1e306 with gamma 0.99 drive Q towards 1e308 (and overshoot) until it overflows: after every
    step `changed_finite` (the parameters the step changed) equals `finite` (all of theta), both
    True before the overflow and False from its step on, on a hashed tile coding x 5 actions."""
    box = Box([-1.0, -1.0], [1.0, 1.0], [False, False])
    q = LinearQ(TileConfig(tiles=[4, 4], tilings=4, memory=64).build(box), 5, normalised_step=True)
    rng = np.random.default_rng(0)
    verdicts = []
    for _ in range(400):
        states = rng.uniform(-1.0, 1.0, (6, 2))
        with np.errstate(over="ignore", invalid="ignore"):
            q.step(states, rng.integers(5, size=6), np.full(6, 1e306), states, np.ones(6), 0.99, 1.0)
        verdicts.append((q.changed_finite(), q.finite()))
        if not verdicts[-1][1]:
            break
    sparse, dense = np.array(verdicts).T
    np.testing.assert_array_equal(sparse, dense)
    assert dense[:-1].all() and not dense[-1] and len(dense) > 10


# --- the replay database ---------------------------------------------------------------------

def test_replay_buffer_is_a_ring_and_prioritized_sampling_follows_the_priorities():
    buffer = ReplayBuffer(capacity=4, state_dim=1)
    for k in range(6):
        buffer.add([[k]], [k % 2], [float(k)], [[k + 1]], [k == 5])
    assert len(buffer) == 4
    np.testing.assert_array_equal(np.sort(buffer.rewards), [2.0, 3.0, 4.0, 5.0])
    assert buffer.continues[buffer.rewards == 5.0][0] == 0.0
    buffer.set_priorities(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]) - 1e-6)
    rng = np.random.default_rng(0)
    slots, weights = buffer.sample_prioritized(200_000, rng, exponent=1.0, importance=1.0)
    expected = np.array([1.0, 2.0, 3.0, 4.0]) / 10.0
    np.testing.assert_allclose(np.bincount(slots, minlength=4) / slots.size, expected, atol=0.005)
    # importance weights (N P)^-b / max: slot 0 (least likely) gets weight 1, slot 3 gets 1/4
    np.testing.assert_allclose(weights[slots == 3], 0.25)
    np.testing.assert_allclose(weights[slots == 0], 1.0)



def test_n_step_returns_follow_each_copy_s_chain_and_stop_at_terminals_episode_ends_and_the_newest():
    """Two copies stored in lockstep (stride 2) in a ring of 8: copy A's chain 0 -> 1 -> 2 ->
    3 (terminal), copy B's 10 -> 11, then a new episode from 20 -> 21 (not B's next state). The
    3-step return of each stored transition, by hand (gamma 0.5, reward = the state)."""
    buffer = ReplayBuffer(capacity=8, state_dim=1)
    a, b = [(0, 1), (1, 2), (2, 3), (3, 4)], [(10, 11), (11, 12), (20, 21), (21, 22)]
    for (xa, ya), (xb, yb) in zip(a, b):
        buffer.add([[xa], [xb]], [0, 0], [float(xa), float(xb)], [[ya], [yb]], [xa == 3, False])
    returns, last, discounts = buffer.n_step(np.arange(8), 3, 0.5, stride=2)
    g = 0.5
    np.testing.assert_allclose(returns, [0 + g * 1 + g * g * 2, 10 + g * 11,     # A: 3 steps; B: its episode ends
                                         1 + g * 2 + g * g * 3, 11,
                                         2 + g * 3, 20 + g * 21,                  # A: stops at the terminal
                                         3, 21])                                  # the newest: one step
    np.testing.assert_array_equal(last, [4, 3, 6, 3, 6, 7, 6, 7])
    np.testing.assert_allclose(discounts, [g ** 3, g ** 2, 0.0, g, 0.0, g ** 2, 0.0, g])
    one = buffer.n_step(np.arange(8), 1, 0.5, stride=2)
    np.testing.assert_array_equal(one[0], buffer.rewards)
    np.testing.assert_array_equal(one[2], 0.5 * buffer.continues)
    buffer.add([[30], [40]], [0, 0], [30.0, 40.0], [[31], [41]], [False, False])   # overwrites slots 0, 1
    returns, last, _ = buffer.n_step(np.array([6, 7]), 3, 0.5, stride=2)
    np.testing.assert_array_equal(last, [6, 7])          # slot 0 now holds a later state: no chain through it

# --- ER approximate Q-learning on the DC pendulum --------------------------------------------

class FlippedTD(LinearQ):
    """A broken learner: the TD error's sign is flipped (it climbs the TD error)."""

    def td_errors(self, *args):
        return -super().td_errors(*args)


def train_er(learner, env, episodes):
    for _ in range(episodes):
        run_episode(env, learner, explore=True, learn=True, discount=0.98, hold_steps=ONE_SECOND)
    result = run_episode(env, learner, explore=False, learn=False, discount=0.98, hold_steps=ONE_SECOND, record=True)
    return result, np.array(result.trajectory.states)


def swung_up(result, states) -> bool:
    """Within 0.3 rad of upright for the whole last second, at a return only a swing-up reaches."""
    return bool(np.abs(states[-ONE_SECOND:, 0]).max() < 0.3 and result.episode_return > -9000)


@pytest.mark.slow
@pytest.mark.parametrize("batching", [{}, {"update_every": 16, "overlap": "compounded"}], ids=["every_step", "every_16"])
def test_er_q_learning_swings_the_dc_pendulum_up_within_60_simulated_seconds(batching):
    """21x11 triangular MFs, 20 training episodes of 3 s from hanging (12 000 steps), 20 replays
    per step: the greedy policy swings up and keeps the pendulum within 0.3 rad of upright for
    the last second (measured: within 0.08 rad, return -5 827). The coarse basis learns sooner
    than the lectures' 41x21 (first greedy swing-up after 16 episodes vs 20, seed 0; see
    docs/results_dcsc_pendulum.md). Learning 16 transitions and their 320 replays in one
    compounded step does too (measured: from episode 18, within 0.04 rad at 20, half the CPU
    time). The same learner with the TD error's sign flipped does not: it climbs the TD error
    until its parameters overflow (measured: at step 6807, trial 11), which the learner reports
    as LearnerDiverged and the episode loop as a diverged run, or it fails the swing-up."""
    env = suite.load("dcsc_pendulum", "swingup", {"random": 0})
    problem = describe(env)
    params = ERQLearningParams(**{**ER_PARAMS, **batching})
    learner = ERQLearning(params, problem, np.random.default_rng(0))
    assert swung_up(*train_er(learner, env, 20))

    broken = ERQLearning(params, problem, np.random.default_rng(0))
    broken.q = FlippedTD(broken.q.basis, len(broken.actions), params.normalised_step, params.overlap)
    try:
        outcome = train_er(broken, env, 20)
    except SimulationDiverged as err:
        assert isinstance(err.__cause__, LearnerDiverged) and "ERQLearning" in str(err)
    else:
        assert not swung_up(*outcome)


def test_a_learner_whose_parameters_become_non_finite_raises_learner_diverged():
    env = suite.load("dcsc_pendulum", "swingup", {"time_limit": 0.02, "random": 0})
    learner = ERQLearning(ERQLearningParams(**ER_PARAMS), describe(env), np.random.default_rng(0))
    run_episode(env, learner, explore=True, learn=True, discount=0.98, hold_steps=1)
    x = np.array([0.1, 0.0])
    # a parameter the next update reads (the step checks the parameters it changes, and those
    # become non-finite from it); a corruption elsewhere shows in the Q-values when visited (below)
    learner.q.theta[learner.q.basis.features(x[None, :]).indices[0, 0], 1] = np.inf
    with pytest.raises(LearnerDiverged, match="non-finite"):
        learner.update(Transition(x, learner.actions.action(0), -1.0, x, False))
    with pytest.raises(SimulationDiverged, match="learner diverged"):
        run_episode(env, learner, explore=True, learn=True, discount=0.98, hold_steps=1)


def test_a_finite_runaway_of_q_raises_learner_diverged_before_any_overflow():
    """TD errors far beyond any discounted return (10 x max|r| / (1 - gamma)) mean Q runs away,
    as it did on the Furuta without a target network (1e35, still finite)."""
    env = suite.load("dcsc_pendulum", "swingup", {"time_limit": 0.02, "random": 0})
    learner = ERQLearning(ERQLearningParams(**ER_PARAMS), describe(env), np.random.default_rng(0))
    run_episode(env, learner, explore=True, learn=True, discount=0.98, hold_steps=1)
    bound = 10.0 * learner.reward_bound / (1.0 - learner.gamma)
    x, far = np.array([0.1, 0.0]), np.array([3.0, 20.0])     # far shares no MF with x
    learner.q.theta[learner.q.basis.features(x[None, :]).indices[0], :] = 0.5 * bound   # large, not yet absurd
    learner.update(Transition(x, learner.actions.action(0), -1.0, far, False))
    learner.q.theta[learner.q.basis.features(x[None, :]).indices[0], :] = 2.0 * bound
    with pytest.raises(LearnerDiverged, match="running away"):
        learner.update(Transition(x, learner.actions.action(0), -1.0, far, False))


def test_a_network_learner_is_not_called_diverged_before_any_reward_gives_a_scale():
    """Rewards all 0 so far (a goalkeeper's shot pays only at its end): the network's initial
    Q-values give TD errors, which must not read as a runaway; the first reward sets the scale."""
    env = suite.load("dcsc_pendulum", "swingup", {"random": 0})
    params = ERQLearningParams(**{**ER_PARAMS, "approximator": {"kind": "network", "hidden": [8]},
                                  "learning_rate": 1e-3, "replays_per_step": 3})
    learner = ERQLearning(params, describe(env), np.random.default_rng(0))
    x, y = np.array([0.1, 0.0]), np.array([0.2, 1.0])
    for _ in range(5):
        learner.update(Transition(x, learner.actions.action(0), 0.0, y, False))
    assert learner.reward_bound == 0.0 and learner.steps == 5
    learner.update(Transition(x, learner.actions.action(0), -1.0, y, False))
    assert learner.reward_bound == 1.0


def test_double_q_bootstraps_from_the_target_networks_value_of_the_online_networks_choice():
    """Output layers zeroed to biases: the online network prefers action 0 (Q = 1, 0), the target
    network values the actions 2 and 7. Double Q-learning bootstraps from the target's value of
    the online choice (2), plain DQN from the target's max (7). Advantage learning (kappa 0.5)
    also takes kappa times the target's gap at the state, 7 - 2 for the action taken (0)."""
    import torch

    from controllers.approximate_rl.network_q import NetworkQ
    from controllers.approximators import NetworkConfig
    box = Box([0.0, 0.0], [1.0, 1.0], [False, False])
    state = np.array([[0.3, 0.6]])
    deltas = {}
    for double, advantage in ((False, 0.0), (True, 0.0), (False, 0.5)):
        q = NetworkQ(box, 2, NetworkConfig(hidden=[8], dtype="float64"), seed=0, learning_rate=1e-3, double=double,
                     advantage=advantage)
        q.keep_target()
        for net, bias in ((q.net, [1.0, 0.0]), (q.target_net, [2.0, 7.0])):
            out = net.layers[-1]
            with torch.no_grad():
                out.weight.zero_()
                out.bias.copy_(torch.tensor(bias, dtype=torch.float64))
        deltas[double, advantage] = q.step(state, np.array([0]), np.array([0.5]), state, np.array([1.0]), 0.9, 1e-3)
    np.testing.assert_allclose(deltas[False, 0.0], [0.5 + 0.9 * 7.0 - 1.0])
    np.testing.assert_allclose(deltas[True, 0.0], [0.5 + 0.9 * 2.0 - 1.0])
    np.testing.assert_allclose(deltas[False, 0.5], [0.5 + 0.9 * 7.0 - 0.5 * (7.0 - 2.0) - 1.0])
    network = {**ER_PARAMS, "approximator": {"kind": "network", "hidden": [8]}, "double_q": True}
    with pytest.raises(ValueError, match="double_q: needs a target copy"):
        ERQLearningParams(**{**network, "target_update_every": 0})
    ERQLearningParams(**{**network, "target_update_every": 100})


def test_a_batch_of_n_transitions_is_stored_counted_and_replayed_n_times_over():
    problem = describe(suite.load("dcsc_pendulum", "swingup", {"random": 0}))
    learner = ERQLearning(ERQLearningParams(**{**ER_PARAMS, "target_update_every": 4}), problem,
                          np.random.default_rng(0))
    rng = np.random.default_rng(1)

    def batch(n):
        states = rng.uniform(-1.0, 1.0, (n, 2))
        actions = learner.actions.actions_at(rng.integers(len(learner.actions), size=n))
        return TransitionBatch(states, actions, -np.ones(n), states * 0.9, np.zeros(n, dtype=bool))
    learner.update_batch(batch(3))
    assert len(learner.buffer) == 3 and learner.steps == 3
    assert not np.array_equal(learner.q.theta, learner.q.target_theta)       # no sync yet (3 < 4)
    draws = []
    learner.buffer.sample_uniform = lambda n, rng: draws.append(n) or np.zeros(n, dtype=np.int64)
    learner.update_batch(batch(2))                                            # steps 3 -> 5 crosses 4
    assert draws == [2 * ER_PARAMS["replays_per_step"]] and learner.steps == 5
    np.testing.assert_array_equal(learner.q.theta, learner.q.target_theta)
    np.testing.assert_array_equal(learner.act_batch(np.zeros((2, 2)), explore=False),
                                  [learner.act(np.zeros(2), explore=False)] * 2)


def test_update_every_holds_k_transitions_and_learns_them_with_k_times_the_replays_in_one_step(tmp_path):
    """update_every 4: the first three transitions wait (database empty, theta 0); the fourth
    brings all four into the database and one step draws 4 x 20 replays; the episode's end
    learns what is held; held transitions survive a checkpoint, and learning goes on from it
    as from the original."""
    problem = describe(suite.load("dcsc_pendulum", "swingup", {"random": 0}))
    params = ERQLearningParams(**{**ER_PARAMS, "update_every": 4, "overlap": "compounded"})
    learner = ERQLearning(params, problem, np.random.default_rng(0))
    rng = np.random.default_rng(1)

    def transition():
        x = rng.uniform(-1.0, 1.0, 2)
        return Transition(x, learner.actions.action(int(rng.integers(len(learner.actions)))), -1.0, 0.9 * x, False)
    draws = []
    sample = learner.buffer.sample_uniform
    learner.buffer.sample_uniform = lambda n, rng: draws.append(n) or sample(n, rng)
    for _ in range(3):
        assert learner.update(transition()) == {}
    assert len(learner.buffer) == 0 and learner.steps == 0 and not learner.q.theta.any()
    figures = learner.update(transition())
    assert len(learner.buffer) == 4 and learner.steps == 4 and draws == [80] and figures["td_error"] > 0.0
    for _ in range(2):
        learner.update(transition())
    learner.save(tmp_path / "held.npz")                      # two transitions held
    restored = ERQLearning(params, problem, np.random.default_rng(0))
    restored.load(tmp_path / "held.npz")
    learner.end_episode()
    restored.end_episode()
    assert len(learner.buffer) == len(restored.buffer) == 6 and draws == [80, 40]
    np.testing.assert_array_equal(restored.q.theta, learner.q.theta)
    with pytest.raises(ValueError, match="overlap"):
        ERQLearningParams(**{**ER_PARAMS, "approximator": {"kind": "network", "hidden": [8]}, "overlap": "compounded"})
    with pytest.raises(ValueError, match="update_every"):
        ERQLearningParams(**{**ER_PARAMS, "update_every": 0})
    with pytest.raises(ValueError, match="n_step"):
        ERQLearningParams(**{**ER_PARAMS, "n_step": 0})


def test_policy_average_is_the_exponential_average_the_greedy_policy_reads_while_exploring_acts_follow_the_learned():
    """policy_average tau with update_every 3: after each TD step learning k real transitions the
    average moves by 1 - (1 - tau)^k towards theta; greedy acts are argmax of the average,
    exploring ones (epsilon 0) argmax of theta, and the two differ somewhere. A network's average
    moves the same way, parameter by parameter."""
    problem = describe(suite.load("dcsc_pendulum", "swingup", {"random": 0}))
    tau = 0.2
    params = ERQLearningParams(**{**ER_PARAMS, "update_every": 3, "policy_average": tau,
                                  "exploration": {"kind": "epsilon_greedy", "epsilon": 0.0}})
    learner = ERQLearning(params, problem, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    expected = learner.q.theta.copy()
    for _ in range(40):
        x = rng.uniform(-3.0, 3.0, 2)
        before = learner.steps
        learner.update(Transition(x, learner.actions.action(int(rng.integers(len(learner.actions)))),
                                  -float(x @ x), rng.uniform(-3.0, 3.0, 2), False))
        if learner.steps > before:
            expected += (1.0 - (1.0 - tau) ** (learner.steps - before)) * (learner.q.theta - expected)
    np.testing.assert_allclose(learner.q.average_theta, expected, rtol=1e-12, atol=1e-12)
    states = rng.uniform(-3.0, 3.0, (200, 2))
    features = learner.q.basis.features(states)
    greedy_average = np.argmax(features.dot(expected), axis=1)
    greedy_learned = np.argmax(features.dot(learner.q.theta), axis=1)
    acts = np.array([[learner.act(x, explore=False), learner.act(x, explore=True)] for x in states])[..., 0]
    np.testing.assert_array_equal(acts[:, 0], learner.actions.values[greedy_average, 0])
    learned = features.dot(learner.q.theta)
    unique = (learned == learned.max(axis=1, keepdims=True)).sum(axis=1) == 1   # exploring acts break ties at random
    np.testing.assert_array_equal(acts[unique, 1], learner.actions.values[greedy_learned[unique], 0])
    np.testing.assert_array_equal(learner.act_batch(states, explore=False)[:, 0], acts[:, 0])
    assert unique.sum() > 100 and (greedy_average != greedy_learned)[unique].any()
    network = ERQLearning(ERQLearningParams(**{**ER_PARAMS, "approximator": {"kind": "network", "hidden": [8]},
                                              "learning_rate": 0.01, "policy_average": tau}),
                          problem, np.random.default_rng(0))
    averaged = [p.detach().clone() for p in network.q.average_net.parameters()]
    for _ in range(3):
        x = rng.uniform(-3.0, 3.0, 2)
        network.update(Transition(x, network.actions.action(0), -1.0, 0.9 * x, False))
        for mean, learned in zip(averaged, network.q.net.parameters()):
            mean += tau * (learned.detach() - mean)
    for mean, kept in zip(averaged, network.q.average_net.parameters()):
        np.testing.assert_allclose(kept.detach().numpy(), mean.numpy(), rtol=1e-6, atol=1e-7)
    assert any(not np.array_equal(a.detach().numpy(), b.detach().numpy())
               for a, b in zip(network.q.average_net.parameters(), network.q.net.parameters()))
    with pytest.raises(ValueError, match="policy_average"):
        ERQLearningParams(**{**ER_PARAMS, "policy_average": 0.0})


def test_the_cached_features_of_the_database_give_bitwise_the_uncached_steps():
    """The replay database's cached features (computed once per stored transition) against the
    basis' features recomputed at every replay: the same theta, bit for bit, after 300 prioritized
    replay steps on a hashed tile coding, 5 transitions at a time."""
    problem = describe(suite.load("dcsc_pendulum", "swingup", {"random": 0}))
    params = ERQLearningParams(**{**ER_PARAMS, "approximator": {"kind": "tiles", "tiles": [6, 6], "tilings": 4,
                                                                "memory": 64}, "sampling": "prioritized",
                                  "update_every": 5, "overlap": "compounded", "buffer_size": 400})
    cached, uncached = (ERQLearning(params, problem, np.random.default_rng(3)) for _ in range(2))
    assert cached.cache is not None
    uncached.cache = None
    rng = np.random.default_rng(4)
    for _ in range(1500):
        x = rng.uniform(-3.0, 3.0, 2)
        transition = Transition(x, cached.actions.action(int(rng.integers(5))), float(-x @ x), 0.9 * x, False)
        cached.update(transition)
        uncached.update(transition)
    assert cached.steps == 1500 and len(cached.buffer) == 400       # the ring wrapped
    np.testing.assert_array_equal(cached.q.theta, uncached.q.theta)


@pytest.mark.slow
def test_er_q_learning_from_eight_copies_in_lockstep_swings_the_dc_pendulum_up():
    """The learner of the single-environment test above on 8 copies in lockstep (`VectorEnv`,
    batched physics, 8 new and 160 replayed transitions per step): after 40 episodes (24 000
    transitions, twice the single environment's budget: a batch's updates share one step) its
    greedy policy swings up
    (measured: from 24 episodes, ~2.5 s wall); with the TD error's sign flipped it does not."""
    def train(q_class):
        vector = VectorEnv("dcsc_pendulum", "swingup", list(range(8)))
        learner = ERQLearning(ERQLearningParams(**ER_PARAMS), vector.problem, np.random.default_rng(0))
        learner.q = q_class(learner.q.basis, len(learner.actions))
        observations, episodes = vector.reset(), 0
        while episodes < 40:
            observations, done = train_step(vector, learner, observations)
            episodes += int(done.sum())
        env = suite.load("dcsc_pendulum", "swingup", {"random": 0})
        result = run_episode(env, learner, explore=False, learn=False, discount=0.98, hold_steps=ONE_SECOND,
                             record=True)
        return swung_up(result, np.array(result.trajectory.states))

    assert train(LinearQ)
    try:
        assert not train(FlippedTD)
    except LearnerDiverged as err:                   # the batched loop has no episode wrapper
        assert "ERQLearning" in str(err)


# --- online LSPI -----------------------------------------------------------------------------

def chain_episodes(learner, rng, episodes, samples=None):
    """Episodes of the chain from x0 = 2 or 3 (the lectures' cleaning robot), learning online.

    `samples` (a list) collects (x, u index, r, x', terminal, h_k(x')) per step, h_k the policy
    greedy in the learner's parameters when the sample arrived."""
    model = learner.problem.model
    for _ in range(episodes):
        x = np.array([float(rng.integers(2, 4))])
        for _ in range(20):
            u = learner.act(x, explore=True)
            nxt, reward, terminal = model.step(x[None, :], np.asarray(u)[None, :])
            if samples is not None:
                samples.append((x[0], learner.actions.index_of(u), reward[0], nxt[0, 0], terminal[0],
                                learner.greedy_indices(nxt)[0]))
            learner.update(Transition(x, u, float(reward[0]), nxt[0], bool(terminal[0])))
            x = nxt[0]
            if terminal[0]:
                break
        learner.end_episode()


def chain_online_lspi(update_every: int) -> OnlineLSPI:
    """Online LSPI on the chain with indicator features (triangular MFs with cores at the integers)."""
    params = OnlineLSPIParams(approximator={"kind": "triangular", "cores": [6]}, actions=CHAIN_ACTIONS,
                              update_every=update_every, ridge=1e-6,
                              exploration={"kind": "epsilon_greedy", "epsilon": 0.5})
    return OnlineLSPI(params, chain_problem(), np.random.default_rng(5))


def lstd_solution(learner: OnlineLSPI) -> np.ndarray:
    """theta = A^-1 b of everything seen so far, (n_features, M): Q(x_i, u_j) at the chain's states."""
    return (learner.a_inverse @ learner.b).reshape(learner.q.theta.shape)


def test_online_lspi_is_lstd_q_of_its_samples_with_the_policies_of_their_time():
    """The recursive inverse is exact, and theta = A^-1 b equals offline LSTD-Q of the same samples
    when each sample's next action is the policy greedy at the time it arrived (Busoniu et al.
    2010, online LSPI: Lambda accumulates phi(x, u) phi(x', h_k(x'))', never recomputed)."""
    learner = chain_online_lspi(update_every=5)
    samples = []
    chain_episodes(learner, np.random.default_rng(6), 60, samples)
    x, u, r, x_next, terminal, h_next = (np.array(column) for column in zip(*samples))
    basis = learner.q.basis
    a = LSTDQ(basis.features(x[:, None]), u, r, basis.features(x_next[:, None]), 1.0 - terminal,
              learner.gamma, 2, ridge=learner.params.ridge)
    a_dense = a.matrix(h_next) + learner.params.ridge * np.eye(12)
    np.testing.assert_allclose(learner.a_inverse @ a_dense, np.eye(12), atol=1e-6)
    np.testing.assert_allclose(lstd_solution(learner), a.evaluate(h_next), rtol=1e-9, atol=1e-9)
    assert len(set(h_next.tolist())) == 2          # the policy did change while learning


def test_online_lspi_approaches_q_star_of_the_chain_as_old_policies_samples_are_outweighed():
    """Online LSPI never forgets the samples evaluated with earlier policies, so Q(theta) is not
    Q* after a few dozen trials (measured max error after 60 trials: 0.70 with K = 5, 0.19 with
    K = 1; after 1000 trials with K = 1: 0.028): the error shrinks with the share of those samples
    while the greedy policy is h* early. Without policy improvement (K beyond the whole run) the
    estimate stays at Q of the initial policy (always left), far from Q*."""
    q_star = optimal_q()
    learner = chain_online_lspi(update_every=1)
    rng = np.random.default_rng(6)
    chain_episodes(learner, rng, 60)
    early = np.abs(lstd_solution(learner) - q_star)[1:5].max()
    chain_episodes(learner, rng, 240)
    late = np.abs(lstd_solution(learner) - q_star)[1:5].max()
    np.testing.assert_array_equal(learner.greedy_indices(STATES[1:5, None]), q_star[1:5].argmax(axis=1))
    assert late < 0.1 and late < early / 2

    frozen = chain_online_lspi(update_every=10**9)
    chain_episodes(frozen, np.random.default_rng(6), 100)
    np.testing.assert_allclose(lstd_solution(frozen)[1:5], policy_q(np.zeros(6, dtype=int))[1:5], atol=1e-3)
    assert np.abs(lstd_solution(frozen) - q_star)[1:5].max() > 0.3


def pendulum_online_lspi(mirror: bool, update_every: int) -> OnlineLSPI:
    """Online LSPI on the DC pendulum with a small wrapped RBF grid and {-3, 0, 3} V."""
    params = OnlineLSPIParams(approximator={"kind": "rbf", "centres": [5, 5]},
                              box={"low": [-np.pi, -15 * np.pi], "high": [np.pi, 15 * np.pi], "periodic": [True, False]},
                              actions={"kind": "values", "values": [-3.0, 0.0, 3.0]}, update_every=update_every,
                              mirror=mirror)
    problem = describe(suite.load("dcsc_pendulum", "swingup", {"random": 0}))
    return OnlineLSPI(params, problem, np.random.default_rng(0))


def test_mirrored_online_lspi_learns_each_transition_and_its_mirror_image():
    """mirror: true is the same learner fed every transition followed by (-x, -u, r, -x'): with
    K = 4 against K = 8 its policy improvements fall on the same samples, so A^-1, b and theta
    agree; the mirror images are true transitions of the pendulum (odd dynamics, even cost)."""
    mirrored, plain = pendulum_online_lspi(True, 4), pendulum_online_lspi(False, 8)
    model = mirrored.problem.model
    rng = np.random.default_rng(1)
    states = mirrored.box.uniform(40, rng)
    actions = mirrored.actions.values[rng.integers(3, size=40)]
    next_states, rewards, _ = model.step(states, actions)
    mirror_next, mirror_rewards, _ = model.step(-states, -actions)
    np.testing.assert_allclose(mirror_next, -next_states, atol=1e-9)     # angles away from the wrap at -pi
    np.testing.assert_allclose(mirror_rewards, rewards)
    for x, u, r, x_next in zip(states, actions, rewards, next_states):
        mirrored.update(Transition(x, u, float(r), x_next, False))
        plain.update(Transition(x, u, float(r), x_next, False))
        plain.update(Transition(-x, -u, float(r), -x_next, False))
    assert mirrored.steps == 40 and plain.steps == 80
    np.testing.assert_allclose(mirrored.a_inverse, plain.a_inverse, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(mirrored.b, plain.b, rtol=1e-12)
    np.testing.assert_allclose(mirrored.q.theta, plain.q.theta, rtol=1e-9, atol=1e-9)
    assert np.abs(mirrored.q.theta).max() > 1.0                        # it did improve the policy


def test_mirror_needs_actions_symmetric_about_zero():
    problem = describe(suite.load("dcsc_pendulum", "swingup", {"random": 0}))
    with pytest.raises(ValueError, match="mirror: needs actions symmetric about 0"):
        controllers.build("online_lspi", {"approximator": {"kind": "rbf", "centres": [3, 3]}, "mirror": True,
                                          "actions": {"kind": "values", "values": [-3.0, 0.0, 1.5]}},
                          problem, np.random.default_rng(0))


# --- checkpoints -----------------------------------------------------------------------------

def _learners(problem):
    """(registry name, params, how to train it briefly) of every approximate learner."""
    swing = {"actions": {"kind": "values", "values": [-3.0, 0.0, 3.0]}}
    return [
        ("fuzzy_q_iteration", {"cores": [11, 7], "policy": "interpolated"}, "prepare"),
        ("lspi", {**swing, "approximator": {"kind": "rbf", "centres": [5, 5]}, "samples": 300}, "prepare"),
        ("fitted_q_iteration", {**swing, "samples": [9, 7], "iterations": 20}, "prepare"),
        ("fitted_q_iteration", {**swing, "samples": 200, "iterations": 2, "fit_steps": 5,
                                "approximator": {"kind": "network", "hidden": [8]}}, "prepare"),
        ("online_lspi", {**swing, "approximator": {"kind": "rbf", "centres": [4, 4]}, "update_every": 7}, "online"),
        ("er_q_learning_approx", {**swing, "approximator": {"kind": "tiles", "tiles": [6, 6], "tilings": 4, "memory": 512},
                                  "sampling": "prioritized", "target_update_every": 25}, "online"),
        ("er_q_learning_approx", {**swing, "approximator": {"kind": "network", "hidden": [16]}, "learning_rate": 0.01,
                                  "replays_per_step": 8, "target_update_every": 10, "policy_average": 0.1}, "online"),
        ("er_q_learning_approx", {**swing, "approximator": {"kind": "triangular", "cores": [7, 5]}, "mirror": [-1, -1],
                                  "update_every": 3, "n_step": 3, "policy_average": 0.05}, "online"),
    ]


@pytest.mark.parametrize("index", range(8))
def test_every_learner_round_trips_through_a_checkpoint(index, tmp_path):
    env = suite.load("dcsc_pendulum", "swingup", {"time_limit": 0.25, "random": 0})
    problem = describe(env)
    name, params, training = _learners(problem)[index]
    learner = controllers.build(name, params, problem, np.random.default_rng(7))
    if training == "prepare":
        learner.prepare()
    else:
        run_episode(env, learner, explore=True, learn=True, discount=0.98, hold_steps=1)
    learner.save(tmp_path / "checkpoint.npz")
    restored = controllers.build(name, params, problem, np.random.default_rng(99))
    restored.load(tmp_path / "checkpoint.npz")
    states = Box.of_model(problem.model).uniform(50, np.random.default_rng(8))
    for x in states:
        np.testing.assert_array_equal(restored.act(x, explore=False), learner.act(x, explore=False))
    judged = copy.deepcopy(learner)       # the runner evaluates a copy; the task's model is shared
    assert judged.problem.model is learner.problem.model and judged.rng is not learner.rng
    np.testing.assert_array_equal([judged.act(x, explore=False) for x in states],
                                  [learner.act(x, explore=False) for x in states])
    np.testing.assert_array_equal([restored.act(x, explore=True) for x in states],   # same generator state
                                  [learner.act(x, explore=True) for x in states])
    snapshot = learner.snapshots()
    assert set(snapshot) == {"q_slice", "policy"}
    np.testing.assert_array_equal(restored.snapshots()["q_slice"].values, snapshot["q_slice"].values)
    if training == "online":     # learning continues identically
        transition = Transition(states[0], learner.act(states[0], False), -1.0, states[1], False)
        learner.update(transition)
        restored.update(transition)
        np.testing.assert_array_equal(restored.q_values(states), learner.q_values(states))
