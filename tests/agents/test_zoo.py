"""configs/zoo works with rl-baselines3-zoo's own trainer (the `zoo` extra)."""

import subprocess
import sys
from pathlib import Path

import pytest

from agents.config import read_yaml

ZOO = Path(__file__).resolve().parents[2] / "configs" / "zoo" / "ppo.yml"


def test_zoo_config_covers_every_task():
    import gymnasium as gym

    import msenv  # noqa: F401  (registers the ids)

    ids = {env_id for env_id in gym.registry if env_id.startswith("msenv/")}
    assert set(read_yaml(ZOO.read_text())) == ids


def test_rl_zoo3_enjoy_starts():
    # rl_zoo3.enjoy imports requests (through rl_zoo3.load_from_hub) without declaring it.
    pytest.importorskip("rl_zoo3")
    done = subprocess.run([sys.executable, "-m", "rl_zoo3.enjoy", "--help"], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]


def test_rl_zoo3_trains_from_the_zoo_config(tmp_path):
    pytest.importorskip("rl_zoo3")
    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env",
               "msenv/HoldHeight-v0", "--gym-packages", "msenv", "--conf-file", str(ZOO),
               "-n", "4096", "--log-folder", str(tmp_path), "--seed", "0", "--verbose", "0",
               "--eval-freq", "-1"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert list(tmp_path.glob("ppo/msenv-HoldHeight-v0_*/msenv-HoldHeight-v0.zip"))
