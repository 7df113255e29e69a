"""The Gymnasium adapter (rlbench/gym.py); skipped, visibly, when the `gym` extra is absent."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the optional extra `gym` (gymnasium) is not installed")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from rlbench import suite  # noqa: E402
from rlbench import gym as rlbench_gym  # noqa: E402
from rlbench.problem import flatten  # noqa: E402

IDS = [pytest.param(domain, task, id=f"{domain}-{task}")
       for domain, tasks in suite.task_names().items() for task in tasks]


def test_every_task_is_registered():
    expected = {rlbench_gym.env_id(d, t) for d, tasks in suite.task_names().items() for t in tasks}
    assert expected == set(rlbench_gym.IDS) and expected <= set(gymnasium.registry)


@pytest.mark.parametrize("domain,task", IDS)
def test_check_env_passes(domain, task):
    env = gymnasium.make(rlbench_gym.env_id(domain, task))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its advice on unbounded Boxes and unnormalised actions
        check_env(env.unwrapped, skip_render_check=True)  # rendering: test_render_returns_a_frame


@pytest.mark.parametrize("domain,task", [("rotary_pendulum", "balance"), ("gridworld", "default")])
def test_seeded_episode_equals_the_suite_environment(domain, task):
    kwargs = {"time_limit": 0.3 if domain == "rotary_pendulum" else 5}
    env = gymnasium.make(rlbench_gym.env_id(domain, task), task_kwargs=kwargs)
    reference = suite.load(domain, task, {**kwargs, "random": 7})
    observation, _ = env.reset(seed=7)
    np.testing.assert_array_equal(observation, flatten(reference.reset().observation))
    rng = np.random.default_rng(0)
    for _ in range(40):
        action = env.action_space.sample() if domain == "gridworld" else rng.uniform(-10, 10, 1)
        observation, reward, terminated, truncated, info = env.step(action)
        timestep = reference.step(action)
        np.testing.assert_array_equal(observation, flatten(timestep.observation))
        assert reward == timestep.reward and isinstance(info["success"], bool)
        assert terminated == (timestep.last() and timestep.discount == 0.0)
        assert truncated == (timestep.last() and timestep.discount == 1.0)
        if terminated or truncated:
            observation, _ = env.reset()
            np.testing.assert_array_equal(observation, flatten(reference.reset().observation))


def test_render_returns_a_frame():
    env = gymnasium.make(rlbench_gym.env_id("dcsc_pendulum", "swingup"), render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (*rlbench_gym.RENDER_SIZE, 3) and frame.dtype == np.uint8 and frame.std() > 0
    with pytest.raises(ValueError, match="render_mode: 'human' is not allowed"):
        rlbench_gym.RlbenchEnv("dcsc_pendulum", "swingup", render_mode="human")
    with pytest.raises(ValueError, match="a discrete MDP has no scene"):
        rlbench_gym.RlbenchEnv("gridworld", "default", render_mode="rgb_array")


@pytest.mark.parametrize("domain,task", [("rotary_pendulum", "balance"), ("walker", "stand"),
                                         ("goalkeeper", "block_oracle")])
def test_vector_env_equals_single_envs_seeded_s_plus_i(domain, task):
    kwargs = {"time_limit": 0.3 if domain == "rotary_pendulum" else 0.1}
    envs = gymnasium.make_vec(rlbench_gym.env_id(domain, task), num_envs=3, task_kwargs=kwargs)
    assert isinstance(envs, rlbench_gym.RlbenchVectorEnv)
    assert envs.vector.batched   # every MuJoCo task steps its copies batched
    singles = [gymnasium.make(rlbench_gym.env_id(domain, task), task_kwargs=kwargs) for _ in range(3)]
    observations, _ = envs.reset(seed=5)
    for i, single in enumerate(singles):
        np.testing.assert_array_equal(observations[i], single.reset(seed=5 + i)[0])
    assert observations in envs.observation_space
    ended = 0
    for _ in range(40):
        actions = envs.action_space.sample()
        observations, rewards, terminated, truncated, infos = envs.step(actions)
        for i, single in enumerate(singles):
            observation, reward, term, trunc, _ = single.step(actions[i])
            assert reward == rewards[i] and term == terminated[i] and trunc == truncated[i]
            if term or trunc:
                ended += 1
                assert infos["_final_obs"][i]
                np.testing.assert_array_equal(infos["final_obs"][i], observation)
                observation, _ = single.reset()
            np.testing.assert_array_equal(observations[i], observation)
    assert ended > 0


def test_a_short_stable_baselines3_run_completes():
    sb3 = pytest.importorskip("stable_baselines3", reason="stable-baselines3 (extra `bench`) is not installed")
    import torch

    torch.set_num_threads(1)
    env = gymnasium.make(rlbench_gym.env_id("gridworld", "default"), task_kwargs={"time_limit": 50})
    model = sb3.DQN("MlpPolicy", env, learning_starts=50, buffer_size=500, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [16]})
    model.learn(total_timesteps=300)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(int(action))
