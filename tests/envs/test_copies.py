"""A copy of an env (copy.deepcopy, pickle, cloudpickle) continues exactly as the original.

Planning and search algorithms copy envs; process pools pickle them. A copy must step its own
physics: actions, resets and instability reach it, bit for bit as they would the original.
"""

import copy
import pickle

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import msenv  # noqa: F401  (registers the ids)

IDS = ["msenv/SoftLanding-v0", "msenv/HoldHeight-v0"]
COPIES = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
    "cloudpickle": lambda env: cloudpickle.loads(cloudpickle.dumps(env)),
}


def _blow_up(sim, index):
    """Give env `index`'s body a velocity no time step resolves: its next step is unstable."""
    v = sim.v.copy()
    v[index, 0] = [0.0, 1e6, 0.0]
    sim.v = v


def _play_single(env, actions, blow_up_at):
    """Every output of the single env along `actions`, resetting when an episode ends."""
    record = []
    for step, action in enumerate(actions):
        if step == blow_up_at:
            _blow_up(env.unwrapped.sim, 0)
        obs, reward, terminated, truncated, info = env.step(action)
        record.append((obs, reward, terminated, truncated, sorted(info.items())))
        if terminated or truncated:
            record.append(env.reset())
    return record


def _play_vector(env, actions, blow_up_at):
    record = []
    for step, action in enumerate(actions):
        if step == blow_up_at:
            _blow_up(env.sim, 1)
        obs, rewards, terminated, truncated, infos = env.step(action)
        record.append((obs, rewards, terminated, truncated, sorted(infos.items())))
    return record


def _assert_same(first, second):
    assert len(first) == len(second)
    for a, b in zip(first, second):
        assert repr(a) == repr(b)  # every array, float and flag, to the last bit


@pytest.mark.parametrize("how", COPIES)
@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("copy_at", [0, 9])
def test_a_copied_single_env_continues_exactly_as_the_original(env_id, how, copy_at):
    env = gym.make(env_id, max_episode_steps=30)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (70,) + env.action_space.shape).astype(np.float32)
    for action in actions[:copy_at]:
        env.step(action)
    copied = COPIES[how](env)
    first = _play_single(env, actions[copy_at:], blow_up_at=45 - copy_at)
    second = _play_single(copied, actions[copy_at:], blow_up_at=45 - copy_at)
    assert any(entry[-1] and dict(entry[-1]).get("sim_unstable") for entry in first
               if len(entry) == 5)  # the forced blow-up was reported
    _assert_same(first, second)


@pytest.mark.parametrize("how", COPIES)
@pytest.mark.parametrize("env_id", IDS)
def test_a_copied_vector_env_continues_exactly_as_the_original(env_id, how):
    env = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point",
                       max_episode_steps=20)
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (50,) + env.action_space.shape).astype(np.float32)
    for action in actions[:7]:
        env.step(action)
    copied = COPIES[how](env)
    first = _play_vector(env, actions[7:], blow_up_at=10)
    second = _play_vector(copied, actions[7:], blow_up_at=10)
    assert any(dict(entry[-1])["sim_unstable"][1] for entry in first)
    _assert_same(first, second)
    # The reset after a copy is the copy's own too.
    _assert_same([env.reset(seed=9)], [copied.reset(seed=9)])


@pytest.mark.parametrize("how", COPIES)
def test_a_copy_renders_and_does_not_touch_the_original(how):
    env = gym.make("msenv/HoldHeight-v0", render_mode="rgb_array", render_width=64,
                   render_height=64)
    env.reset(seed=0)
    frame = env.render()
    copied = COPIES[how](env)
    before = env.unwrapped.sim.x.copy()
    for _ in range(5):
        copied.step(np.ones(3, dtype=np.float32))
    np.testing.assert_array_equal(env.unwrapped.sim.x, before)
    assert not np.array_equal(copied.unwrapped.sim.x, before)
    assert copied.render().shape == frame.shape
