"""The heuristic controllers run on the public API and do what they are for."""

import numpy as np
import pytest

from agents.heuristics import LandingSchedule, best_constant_stiffness, episode_returns

HELD_OUT = range(100, 108)
"""drop conditions that the schedule's constants were not chosen on"""


def test_best_constant_stiffness_beats_random_stiffness():
    rng = np.random.default_rng(0)
    random, _ = episode_returns(lambda obs: rng.uniform(-1, 1, (len(obs), 3)), HELD_OUT)
    _, best = best_constant_stiffness(HELD_OUT, levels=3)
    assert best > random.mean() + 1.0


def test_scripted_schedule_lands_every_drop_and_beats_random_stiffness():
    rng = np.random.default_rng(0)
    random, _ = episode_returns(lambda obs: rng.uniform(-1, 1, (len(obs), 3)), HELD_OUT)
    schedule, success = episode_returns(LandingSchedule(), HELD_OUT)
    assert success.all()
    assert schedule.mean() > random.mean() + 1.0


def test_changing_stiffness_clearly_beats_the_best_constant_stiffness():
    # The task leaves room for control: the best of 125 constant settings, chosen on the
    # very drops it is scored on, lands clearly worse than the schedule (whose constants were
    # chosen on other drops). Measured: 1.95 vs 0.54 (at dt = 1 ms: 1.96 vs 0.52, and 0.92 for
    # the best of 729).
    action, best = best_constant_stiffness(HELD_OUT, levels=5)
    schedule, _ = episode_returns(LandingSchedule(), HELD_OUT)
    assert schedule.mean() > best + 1.0
    constant, _ = episode_returns(lambda obs: np.tile(action, (len(obs), 1)), HELD_OUT)
    assert constant.mean() == pytest.approx(best, abs=1e-9)
    assert (schedule > constant).mean() >= 0.75


def test_hold_height_pd_controller_succeeds_on_most_episodes():
    from agents.heuristics import hold_height_pd, random_policy

    returns, success = episode_returns(hold_height_pd, range(100, 140),
                                       env_id="msenv/HoldHeight-v0")
    assert success.mean() >= 0.9
    random, random_success = episode_returns(random_policy(3), range(100, 140),
                                             env_id="msenv/HoldHeight-v0")
    assert returns.mean() > random.mean() + 1.0 and random_success.mean() < 0.1


def test_heuristics_read_the_observation_by_name_for_any_body():
    import gymnasium as gym

    from agents.heuristics import hold_height_pd

    env = gym.make("msenv/HoldHeight-v0", body="four_cubes")
    layout = env.unwrapped.observation_layout
    returns, success = episode_returns(lambda obs: hold_height_pd(obs, layout=layout),
                                       range(100, 108), "msenv/HoldHeight-v0", body="four_cubes")
    assert success.mean() >= 0.75
    # The cube's layout on four cubes' observations reads the wrong entries.
    cube_layout = gym.make("msenv/HoldHeight-v0").unwrapped.observation_layout
    assert cube_layout["height_error"] != layout["height_error"]
