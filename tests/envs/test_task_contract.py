"""What every task of the suite owes Gymnasium and SB3 users: the checkers pass with warnings
as errors, the native vector env steps exactly as single envs across autoresets, the
observation layout names every entry once, and the same seed and actions give the same
trajectory. (HoldHeight and SoftLanding: test_envs.)"""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import msenv  # noqa: F401  (registers the ids)
from tests.envs.vector_checks import assert_vector_equals_singles

IDS = ["msenv/Walker-v0", "msenv/Jumper-v0", "msenv/Carrier-v0", "msenv/Pusher-v0",
       "msenv/RopeReach-v0", "msenv/ClothFold-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes_without_warnings(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped)


@pytest.mark.parametrize("env_id", IDS)
def test_stable_baselines3_check_env_passes(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(gym.make(env_id), warn=True)


@pytest.mark.parametrize("env_id, limit, episodes", [
    ("msenv/Walker-v0", None, 3), ("msenv/Jumper-v0", None, 3), ("msenv/Carrier-v0", None, 3),
    ("msenv/Carrier-v0", 40, 3), ("msenv/Pusher-v0", None, 3), ("msenv/RopeReach-v0", 40, 6),
    ("msenv/ClothFold-v0", 20, 6)])
def test_vector_env_equals_single_envs_across_autoresets(env_id, limit, episodes):
    """`episodes`: at least this many end in the run (time limits, terminations), so that the
    autoresets are compared too."""
    num_envs, seed = 3, 11
    limit = gym.spec(env_id).max_episode_steps if limit is None else limit
    vector = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                          max_episode_steps=limit)
    singles = [gym.make(env_id, max_episode_steps=limit) for _ in range(num_envs)]
    steps = limit + 30 if limit > 100 else 3 * limit  # through the time limit and a reset
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (steps, num_envs) + singles[0].action_space.shape)
    assert assert_vector_equals_singles(vector, singles, actions, seed) >= episodes


@pytest.mark.parametrize("env_id", IDS)
def test_the_observation_layout_names_every_entry_once(env_id):
    env = gym.make(env_id).unwrapped
    covered = np.zeros(env.observation_space.shape[0], dtype=int)
    for part in env.observation_layout.values():
        covered[part] += 1
    assert (covered == 1).all()


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_and_actions_give_the_same_trajectory(env_id):
    def rollout(seed):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=seed)
        trajectory = [obs]
        for action in np.random.default_rng(0).uniform(-1, 1, (40,) + env.action_space.shape):
            trajectory.append(env.step(action)[0])
        return np.array(trajectory)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    # the seed moves the start (the robots', the cloth's) or the target (RopeReach's)
    assert not np.allclose(rollout(7)[0], rollout(8)[0])
