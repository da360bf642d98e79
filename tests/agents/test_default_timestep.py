"""The envs' default time step (2 ms, 10 substeps per 20 ms control step) is accurate.

Judged where it matters, on the task scores: the heuristic controllers' episodes at the
default dt against the same episodes with a 20x finer time step (0.1 ms, 200 substeps).
Measured on these seeds: PD returns agree to 3e-4 per episode, the landing schedule's mean
to 0.008 (0.04 at most per episode), and every episode ends the same way.
"""

import numpy as np
import pytest

from agents.heuristics import LandingSchedule, episode_returns, hold_height_pd

SEEDS = range(200, 216)
FINE = dict(dt=1e-4, substeps=200)


@pytest.mark.parametrize("env_id, policy, per_episode, mean", [
    ("msenv/HoldHeight-v0", hold_height_pd, 0.005, 0.002),
    ("msenv/SoftLanding-v0", LandingSchedule, 0.1, 0.03),
])
def test_default_time_step_scores_like_a_fine_one(env_id, policy, per_episode, mean):
    fresh = policy if isinstance(policy, type) else lambda: policy  # a stateful one per run
    default, default_success = episode_returns(fresh(), SEEDS, env_id)
    fine, fine_success = episode_returns(fresh(), SEEDS, env_id, **FINE)
    assert np.abs(default - fine).max() < per_episode
    assert abs(default.mean() - fine.mean()) < mean
    np.testing.assert_array_equal(default_success, fine_success)


def test_default_time_step_is_the_documented_one():
    import gymnasium as gym

    for env_id in ("msenv/SoftLanding-v0", "msenv/HoldHeight-v0"):
        env = gym.make(env_id).unwrapped.vector
        assert (env.sim.params.dt, env.substeps) == (2e-3, 10)
        assert env.control_dt == pytest.approx(0.02)
        env.close()
