"""The stable-baselines3 adapter over the native vector env."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from msenv.sb3 import make_vec_env  # noqa: E402


def test_ended_envs_report_terminal_observation_and_time_limit():
    venv = make_vec_env("msenv/HoldHeight-v0", num_envs=3)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (3, 59) and len(venv.reset_infos) == 3
    for step in range(250):
        obs, rewards, dones, infos = venv.step(np.zeros((3, 3), dtype=np.float32))
        if dones.any():
            break
    assert step == 249 and dones.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == (59,)
        assert "is_success" in info
    # SB3 resets in the same step: the returned observation starts the next episode.
    assert not np.allclose(obs[0], infos[0]["terminal_observation"])
    assert venv.get_attr("num_envs") == [3, 3, 3]


def test_seed_makes_resets_reproducible():
    first = make_vec_env("msenv/SoftLanding-v0", num_envs=2)
    second = make_vec_env("msenv/SoftLanding-v0", num_envs=2)
    first.seed(5)
    second.seed(5)
    np.testing.assert_array_equal(first.reset(), second.reset())


def test_terminated_episode_is_not_marked_truncated():
    venv = make_vec_env("msenv/SoftLanding-v0", num_envs=2, k_regular=1e7, k_face=1e7,
                        k_diagonal=1e7, action_mode="force")
    venv.reset()
    _, _, dones, infos = venv.step(np.zeros((2, 24), dtype=np.float32))
    assert dones.all()
    assert all(info["TimeLimit.truncated"] is False and info["sim_unstable"] for info in infos)


def test_env_method_and_set_attr_reach_the_vector_env():
    venv = make_vec_env("msenv/SoftLanding-v0", num_envs=2)
    stiffness = venv.env_method("stiffness_from_action", np.zeros(3), indices=[0])[0]
    assert stiffness.shape == (3,)
    venv.set_attr("arena_size", 5.0)
    assert venv.get_attr("arena_size", indices=1) == [5.0]
    assert venv.env_is_wrapped(object) == [False, False]


def test_env_method_calls_the_shared_env_once():
    # The vector env's methods act on every env: one call per index would reset all B times.
    venv = make_vec_env("msenv/SoftLanding-v0", num_envs=3)
    calls = []
    reset = venv.venv.reset
    venv.venv.reset = lambda **kwargs: calls.append(kwargs) or reset(**kwargs)
    results = venv.env_method("reset", indices=[0, 2])
    assert len(calls) == 1 and len(results) == 2
    assert venv.env_method("reset", indices=[]) == [] and len(calls) == 1


def test_set_options_reach_the_next_reset_once():
    venv = make_vec_env("msenv/SoftLanding-v0", num_envs=2)
    venv.seed(0)
    first = venv.reset()
    for _ in range(3):
        venv.step_async(np.zeros((2, 3)))
        moved = venv.step_wait()[0]
    # reset_mask, the native env's one option: only env 0 starts again.
    venv.set_options({"reset_mask": [True, False]})
    venv.seed(0)
    again = venv.reset()
    np.testing.assert_array_equal(again[0], first[0])
    np.testing.assert_array_equal(again[1], moved[1])
    venv.seed(0)
    np.testing.assert_array_equal(venv.reset(), first)  # used once: this reset is of both
    venv.set_options([{"reset_mask": [True, False]}, {}])
    with pytest.raises(ValueError, match="every env must get the same options"):
        venv.reset()
    venv.reset()  # the rejected options were dropped
    # Separate dicts of equal arrays are the same options.
    venv.set_options([{"reset_mask": np.array([True, False])},
                      {"reset_mask": np.array([True, False])}])
    venv.reset()
