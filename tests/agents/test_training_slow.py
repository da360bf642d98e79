"""Full training runs (marked slow: minutes each): the baselines reach what the README reports."""

from pathlib import Path

import numpy as np
import pytest

from agents.config import load_config
from agents.heuristics import (ClothFoldController, RopeReachController, best_constant_stiffness,
                               episode_returns, hold_height_pd)
from agents.train import train

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
pytestmark = pytest.mark.slow


def test_ppo_reaches_the_pd_controllers_success_rate_on_hold_height(tmp_path):
    config = load_config(CONFIGS / "ppo_hold_height.yaml")
    result = train(config, tmp_path / "run", progress_bar=False, gif=False)
    seeds = range(config.eval.seed, config.eval.seed + config.eval.episodes)
    _, pd_success = episode_returns(hold_height_pd, seeds, config.env.id)
    assert result["success_rate"] >= pd_success.mean()
    assert result["train_wall_s"] < 15 * 60


def test_ppo_beats_the_best_constant_stiffness_on_soft_landing(tmp_path):
    config = load_config(CONFIGS / "ppo_soft_landing.yaml")
    result = train(config, tmp_path / "run", progress_bar=False, gif=False)
    seeds = range(config.eval.seed, config.eval.seed + config.eval.episodes)
    action, _ = best_constant_stiffness(range(16), levels=5)
    constant, _ = episode_returns(lambda obs: np.tile(action, (len(obs), 1)), seeds,
                                  config.env.id)
    assert result["mean_return"] > constant.mean() + 0.5
    assert result["train_wall_s"] < 20 * 60


def test_ppo_beats_the_scripted_controller_on_rope_reach(tmp_path):
    config = load_config(CONFIGS / "ppo_rope_reach.yaml")
    result = train(config, tmp_path / "run", progress_bar=False, gif=False)
    seeds = range(config.eval.seed, config.eval.seed + config.eval.episodes)
    scripted, success = episode_returns(RopeReachController(), seeds, config.env.id)
    assert result["success_rate"] >= success.mean()
    assert result["mean_return"] > scripted.mean()
    assert result["train_wall_s"] < 15 * 60


def test_ppo_folds_the_cloth_on_cloth_fold(tmp_path):
    config = load_config(CONFIGS / "ppo_cloth_fold.yaml")
    result = train(config, tmp_path / "run", progress_bar=False, gif=False)
    seeds = range(config.eval.seed, config.eval.seed + config.eval.episodes)
    scripted, _ = episode_returns(ClothFoldController(), seeds, config.env.id)
    still, _ = episode_returns(lambda obs: np.zeros((len(obs), 6)), seeds, config.env.id)
    # PPO folds, but does not reach the tuned scripted fold (README: -5.39 against -4.27).
    assert result["success_rate"] >= 0.9
    assert result["mean_return"] > still.mean() + 10.0
    assert result["mean_return"] > scripted.mean() - 2.0
    assert result["train_wall_s"] < 20 * 60


def test_rllib_ppo_reaches_the_pd_controllers_success_rate_on_hold_height(tmp_path):
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.rllib")
    from agents.config import config_file, load_rllib_config
    from agents.rllib import train as train_rllib

    config = load_rllib_config(config_file("ppo_hold_height", "rllib"))
    try:
        result = train_rllib(config, tmp_path / "run", num_cpus=2)
    finally:
        ray.shutdown()
    seeds = range(config.eval.seed, config.eval.seed + config.eval.episodes)
    _, pd_success = episode_returns(hold_height_pd, seeds, config.env.id)
    assert result["success_rate"] >= pd_success.mean()
    assert result["train_wall_s"] < 30 * 60
