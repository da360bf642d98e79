"""Every config in configs/ loads; bad configs fail with a message naming the key and file."""

from pathlib import Path

import pytest
import yaml

from agents.config import ConfigError, from_dict, load_config

CONFIGS = sorted(Path(__file__).resolve().parents[2].joinpath("configs").glob("*.yaml"))


def test_there_are_ppo_and_sac_configs_for_both_tasks():
    names = {path.stem for path in CONFIGS}
    assert {"ppo_hold_height", "sac_hold_height", "ppo_soft_landing", "sac_soft_landing"} <= names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_config_loads(path):
    config = load_config(path)
    assert config.algo in ("PPO", "SAC")
    assert config.total_timesteps > 0 and config.env.id.startswith("msenv/")


def _valid():
    return yaml.safe_load(CONFIGS[0].read_text())


def _write(tmp_path, data):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("edit, key", [
    (lambda d: d.update(learning_rat=0.1), "learning_rat"),                     # unknown, top
    (lambda d: d["env"].update(num_env=4), "env.num_env"),                      # unknown, nested
    (lambda d: d["hyperparameters"].update(n_step=64), "hyperparameters.n_step"),  # not PPO's
    (lambda d: d.update(total_timesteps="many"), "total_timesteps"),           # wrong type
    (lambda d: d["env"].update(num_envs=2.5), "env.num_envs"),                   # wrong type
    (lambda d: d["hyperparameters"].update(n_epochs="10"), "hyperparameters.n_epochs"),
    (lambda d: d.pop("algo"), "algo"),                                           # missing
    (lambda d: d.update(algo="DQN"), "algo"),                                    # bad value
    (lambda d: d["env"].update(num_envs=0), "env.num_envs"),                    # bad value
    (lambda d: d["env"].update(id="msenv/Nothing-v0"), "env.id"),               # bad value
    (lambda d: d["policy"].update(activation="sigmoidish"), "policy.activation"),
    (lambda d: d["hyperparameters"].update(seed=3), "hyperparameters.seed"),    # reserved
])
def test_bad_config_names_the_key_and_the_file(tmp_path, edit, key):
    data = _valid()
    edit(data)
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert f"'{key}'" in str(error.value) and str(path) in str(error.value)


def test_overrides_replace_dotted_keys():
    config = load_config(CONFIGS[0], {"env.num_envs": 4, "total_timesteps": 100})
    assert config.env.num_envs == 4 and config.total_timesteps == 100


def test_from_dict_round_trips_the_resolved_config():
    config = load_config(CONFIGS[0])
    assert from_dict(config.to_dict()) == config
