"""msenv-rllib (RLlib PPO configs and run directories) and the results' trainings on Ray Tune."""

import json
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")
pytest.importorskip("stable_baselines3")

from agents.config import ConfigError, bundled_names, config_file, load_rllib_config  # noqa: E402

RLLIB_CONFIGS = sorted(Path(__file__).resolve().parents[2].joinpath("configs", "rllib")
                       .glob("*.yaml"))
SHORT = {"total_timesteps": 1000, "num_env_runners": 1, "env.num_envs": 4,
         "hyperparameters.train_batch_size_per_learner": 500, "hyperparameters.minibatch_size": 250,
         "hyperparameters.num_epochs": 1, "eval.episodes": 3, "eval.periodic_episodes": 2,
         "eval.freq": 500}
"""two iterations of 500 steps on one runner of 4 envs, an evaluation after each"""


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_there_are_rllib_configs_for_both_tasks():
    assert bundled_names("rllib") == ["ppo_hold_height", "ppo_soft_landing"]
    assert config_file("ppo_hold_height", "rllib").name == "ppo_hold_height.yaml"


@pytest.mark.parametrize("path", RLLIB_CONFIGS, ids=lambda p: p.stem)
def test_bundled_rllib_configs_load(path):
    config = load_rllib_config(path)
    assert config.algo == "PPO" and config.num_env_runners >= 1
    assert config.env.id.startswith("msenv/")


@pytest.mark.parametrize("key, value, message", [
    ("hyperparameters.no_such_setting", 1, "unknown key 'hyperparameters.no_such_setting'"),
    ("hyperparameters.num_env_runners", 4, "is set by msenv-rllib"),
    ("hyperparameters.lr", "fast", "'hyperparameters.lr' must be of type float"),
    ("hyperparameters.gamma", -0.5, r"must be in \[0, inf\)"),
    ("num_env_runners", -1, r"'num_env_runners' must be an integer in \[0, inf\)"),
    ("algo", "DQN", "'algo' must be one of PPO"),
    ("env.kwargs.no_such_kwarg", 1, "'env.kwargs.no_such_kwarg' is rejected"),
    ("normalize", {"observation": True}, "unknown key 'normalize'"),
])
def test_a_bad_rllib_config_names_the_key(key, value, message):
    with pytest.raises(ConfigError, match=message):
        load_rllib_config(RLLIB_CONFIGS[0], {key: value})


def test_msenv_rllib_writes_checkpoint_eval_and_curve(local_ray, tmp_path, capsys):
    from agents.rllib import evaluate, load_policy, main

    run_dir = tmp_path / "run"
    main(["ppo_hold_height", "--out", str(run_dir), "--seed", "3"]
         + [f"--set={key}={value}" for key, value in SHORT.items()])
    assert "wrote" in capsys.readouterr().out
    for name in ("config.yaml", "eval.json", "curve.png", "progress.json", "evaluations.json",
                 "checkpoint/rllib_checkpoint.json"):
        assert (run_dir / name).stat().st_size > 0, name
    result = json.loads((run_dir / "eval.json").read_text())
    assert result["timesteps"] >= 1000 and result["episodes"] == 3 and result["train_seed"] == 3
    assert len(json.loads((run_dir / "evaluations.json").read_text())) == 2
    # eval.json is the checkpoint's policy: scoring it again gives the same numbers.
    config = load_rllib_config(run_dir / "config.yaml")
    again = evaluate(load_policy(run_dir), config)
    assert again["mean_return"] == result["mean_return"]
    assert again["success_rate"] == result["success_rate"]


def test_msenv_rllib_refuses_a_previous_runs_directory_in_one_line(tmp_path, capsys):
    from agents.rllib import main

    (tmp_path / "config.yaml").write_text("algo: PPO\n")
    with pytest.raises(SystemExit) as exit_info:
        main(["ppo_hold_height", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "holds a previous run" in capsys.readouterr().err


def test_results_on_tune_train_two_trials_and_give_the_serial_runs_tables(local_ray, tmp_path):
    from agents import results

    runs, short = tmp_path / "runs", ["total_timesteps=256", "env.num_envs=4", "eval.freq=0",
                                      "eval.episodes=2", "hyperparameters.batch_size=64"]
    common = ["--task", "msenv/HoldHeight-v0", "--seeds", "0", "--runs", str(runs)]
    common += [f"--set={item}" for item in short]
    results.main(["--ray", "--out", str(tmp_path / "ray")] + common)
    # Two trials (PPO and SAC, seed 0), each run directory collected into --runs:
    for name in ("ppo_hold_height-seed0", "sac_hold_height-seed0"):
        for file in ("config.yaml", "model.zip", "vecnormalize.pkl", "eval.json", "curve.png",
                     "policy.gif"):
            assert (runs / name / file).stat().st_size > 0, (name, file)
        assert json.loads((runs / name / "eval.json").read_text())["timesteps"] >= 256
    # The serial run's scoring of the same directories writes the same tables.
    results.main(["--skip-train", "--out", str(tmp_path / "serial")] + common)
    table = (tmp_path / "ray" / "results.md").read_text()
    assert "| PPO (1 seeds, 256 steps) |" in table and "| SAC (1 seeds, 256 steps) |" in table
    assert table == (tmp_path / "serial" / "results.md").read_text()


def test_an_iteration_without_env_runner_results_raises_naming_it():
    # What algo.train() returns when every env runner failed that iteration (RLlib restarts
    # them and leaves their results out): a KeyError on "env_runners" before.
    from agents.rllib import _iteration_row

    with pytest.raises(RuntimeError, match="iteration 7 has no env runner results"):
        _iteration_row({"training_iteration": 7, "timers": {}}, 1.0)
    row = _iteration_row({"training_iteration": 1, "env_runners": {
        "num_env_steps_sampled_lifetime": 500, "num_episodes": 2,
        "episode_return_mean": float("nan")}}, 1.0)
    assert row["timesteps"] == 500 and row["episodes"] == 2
    assert row["episode_return_mean"] is None
