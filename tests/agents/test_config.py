"""Every config in configs/ loads; bad configs fail with a message naming the key and file."""

from pathlib import Path

import pytest
import yaml

from agents.config import ConfigError, from_dict, load_config

CONFIGS = sorted(Path(__file__).resolve().parents[2].joinpath("configs").glob("*.yaml"))


def test_there_are_ppo_and_sac_configs_for_both_tasks_and_ppo_for_the_robots():
    names = {path.stem for path in CONFIGS}
    assert {"ppo_hold_height", "sac_hold_height", "ppo_soft_landing", "sac_soft_landing",
            "ppo_walker", "ppo_jumper", "ppo_carrier", "ppo_pusher", "ppo_rope_reach",
            "ppo_cloth_fold"} <= names


def test_every_registered_task_has_a_results_table_with_its_configs():
    import gymnasium as gym

    import msenv  # noqa: F401  (registers the ids)
    from agents.results import TASKS

    assert set(TASKS) == {env_id for env_id in gym.registry if env_id.startswith("msenv/")}
    for env_id, names in TASKS.items():
        assert names[0].startswith("ppo_")
        for name in names:
            assert load_config(CONFIGS[0].with_name(f"{name}.yaml")).env.id == env_id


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


def test_the_configs_are_bundled_by_name():
    from agents.config import bundled_names, config_file

    assert bundled_names() == [path.stem for path in CONFIGS]
    repo_copy = next(path for path in CONFIGS if path.stem == "ppo_hold_height")
    assert config_file("ppo_hold_height").read_text() == repo_copy.read_text()


def test_an_unknown_config_name_lists_the_bundled_ones():
    from agents.config import config_file

    with pytest.raises(ConfigError, match="bundled: demo, ppo_carrier, ppo_cloth_fold, ppo_hold_height"):
        config_file("ppo_hold_hieght")


@pytest.mark.parametrize("text, key, line", [
    ("env:\n  id: msenv/HoldHeight-v0\n  num_envs: 4\n  num_envs: 8\n", "env.num_envs", 4),
    ("seed: 1\nalgo: PPO\nseed: 2\n", "seed", 3),
    ("env:\n  kwargs: {mass: 1.0, mass: 2.0}\n", "env.kwargs.mass", 2),
])
def test_a_key_given_twice_is_an_error_naming_it_and_its_line(tmp_path, text, key, line):
    path = tmp_path / "twice.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert str(error.value) == f"{path}: duplicate key '{key}' (line {line})"


def test_invalid_yaml_is_reported_in_one_line_with_its_position(tmp_path):
    path = _write(tmp_path, _valid())
    path.write_text(path.read_text().replace("algo: PPO", "algo: [PPO"))
    with pytest.raises(ConfigError) as error:
        load_config(path)
    message = str(error.value)
    assert message.startswith(f"{path}: invalid YAML at line ") and "\n" not in message


@pytest.mark.parametrize("kwargs, key", [
    ({"mas": 1.0}, "env.kwargs.mas"),          # unknown keyword (TypeError from the env)
    ({"mass": -1.0}, "env.kwargs.mass"),       # bad value (ValueError from the env)
    ({"dt": 0.002, "substeps": 0}, "env.kwargs.substeps"),
])
def test_a_bad_env_keyword_names_the_file_and_the_key_when_loaded(tmp_path, kwargs, key):
    data = _valid()
    data["env"]["kwargs"] = kwargs
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    message = str(error.value)
    assert message.startswith(f"{path}: '{key}' is rejected by {data['env']['id']}: ")
    assert "\n" not in message


@pytest.mark.parametrize("command", ["train", "demo", "eval"])
def test_commands_report_a_config_error_in_one_line_with_status_2(tmp_path, capsys, command):
    from agents import demo, evaluate, train

    data = _valid()
    data["env"]["kwargs"] = {"mas": 1.0}
    path = _write(tmp_path, data)
    run = tmp_path / "run"
    if command == "train":
        argv, main, key = [str(path), "--out", str(run)], train.main, "env.kwargs.mas"
    elif command == "demo":
        argv, main, key = ["--timesteps", "0", "--out", str(run)], demo.main, "total_timesteps"
    else:  # a run directory whose config.yaml has been broken
        run.mkdir()
        for name in ("model.zip", "vecnormalize.pkl"):
            (run / name).write_bytes(b"")
        (run / "config.yaml").write_text(path.read_text())
        path = run / "config.yaml"
        argv, main, key = [str(run)], evaluate.main, "env.kwargs.mas"
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and f"'{key}'" in lines[0]
    assert (str(path) if command != "demo" else "demo.yaml") in lines[0]
    if command != "eval":
        assert not run.exists(), "the run directory was created before the config was checked"
