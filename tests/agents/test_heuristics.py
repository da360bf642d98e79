"""The heuristic controllers run on the public API and do what they are for."""

import numpy as np

from agents.heuristics import best_constant_stiffness, episode_returns, landing_schedule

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
    schedule, success = episode_returns(landing_schedule, HELD_OUT)
    assert success.all()
    assert schedule.mean() > random.mean() + 1.0
