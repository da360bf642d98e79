"""msenv-train writes a complete run directory; msenv-eval reproduces it; resume continues."""

import json
from pathlib import Path

import pytest
import yaml

from agents import evaluate as evaluate_cli
from agents import train as train_cli
from agents.config import load_config
from agents.evaluate import evaluate_run

CONFIGS = sorted(Path(__file__).resolve().parents[2].joinpath("configs").glob("*.yaml"))
RUN_FILES = ("config.yaml", "model.zip", "vecnormalize.pkl", "monitor.csv", "eval.json",
             "evaluations.json", "curve.png", "policy.gif")
TINY = ["--timesteps", "512", "--set", "env.num_envs=4", "--set", "eval.episodes=4",
        "--set", "eval.freq=256", "--set", "eval.periodic_episodes=2", "--no-progress"]


def _tiny(config: Path):
    # Off-policy configs learn from step learning_starts on; start at once for the smoke run.
    extra = ["--set", "hyperparameters.learning_starts=64"] if "sac" in config.stem else []
    if "ppo" in config.stem or config.stem == "demo":
        extra = ["--set", "hyperparameters.n_steps=64", "--set", "hyperparameters.batch_size=64"]
    return TINY + extra


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.stem)
def test_train_writes_a_complete_run_directory_and_eval_reproduces_it(tmp_path, config):
    run = tmp_path / "run"
    train_cli.main([str(config), "--out", str(run), *_tiny(config)])
    for name in RUN_FILES:
        assert (run / name).stat().st_size > 0, name
    saved = json.loads((run / "eval.json").read_text())
    assert saved["episodes"] == 4 and saved["timesteps"] >= 512
    assert 0.0 <= saved["success_rate"] <= 1.0
    assert json.loads((run / "evaluations.json").read_text()), "no periodic evaluation"
    again = evaluate_run(run)
    for key in ("mean_return", "std_return", "success_rate", "episodes", "seed"):
        assert again[key] == saved[key], key
    assert load_config(run / "config.yaml").env.num_envs == 4


def test_resume_continues_the_step_count(tmp_path, capsys):
    config = CONFIGS[0]
    run = tmp_path / "run"
    train_cli.main([str(config), "--out", str(run), *_tiny(config), "--no-gif"])
    first = json.loads((run / "eval.json").read_text())["timesteps"]
    train_cli.main(["--resume", str(run), "--timesteps", "256", "--no-progress", "--no-gif"])
    second = json.loads((run / "eval.json").read_text())["timesteps"]
    assert second >= first + 256
    evaluate_cli.main([str(run)])
    assert "reproduces eval.json" in capsys.readouterr().out


def test_demo_trains_and_writes_its_run_directory(tmp_path, capsys):
    from agents import demo

    demo.main(["--timesteps", "512", "--out", str(tmp_path / "demo"), "--no-progress"])
    for name in RUN_FILES:
        assert (tmp_path / "demo" / name).stat().st_size > 0, name
    assert "PD controller" in capsys.readouterr().out


def test_demo_replaces_its_previous_run_directory(tmp_path):
    from agents import demo

    run = tmp_path / "demo"
    run.mkdir()
    (run / "config.yaml").write_text("old run")
    (run / "resume1.monitor.csv").write_text("old run")
    demo.main(["--timesteps", "512", "--out", str(run), "--no-progress"])
    assert not (run / "resume1.monitor.csv").exists()


def _refused(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exit_:
        train_cli.main(argv)
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_train_refuses_the_directory_of_a_previous_run(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    for name in ("config.yaml", "policy.gif"):
        (run / name).write_text("an old run's")
    message = _refused(capsys, [str(CONFIGS[0]), "--out", str(run), *_tiny(CONFIGS[0])])
    assert str(run) in message and "--overwrite" in message and "--resume" in message
    assert sorted(path.name for path in run.iterdir()) == ["config.yaml", "policy.gif"]


def test_overwrite_clears_the_previous_run_first(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    for name in ("config.yaml", "policy.gif", "resume1.monitor.csv", "evaluations.json"):
        (run / name).write_text("an old run's")
    train_cli.main([str(CONFIGS[0]), "--out", str(run), *_tiny(CONFIGS[0]), "--no-gif",
                    "--overwrite"])
    assert not (run / "policy.gif").exists() and not (run / "resume1.monitor.csv").exists()
    assert json.loads((run / "evaluations.json").read_text())


@pytest.mark.parametrize("overwrite", [[], ["--overwrite"]], ids=["plain", "overwrite"])
def test_train_refuses_and_never_clears_a_non_empty_directory_that_is_no_run(tmp_path, capsys,
                                                                              overwrite):
    (tmp_path / "notes.txt").write_text("not a run")
    message = _refused(capsys, [str(CONFIGS[0]), "--out", str(tmp_path), *overwrite])
    assert str(tmp_path) in message and "no run" in message
    assert (tmp_path / "notes.txt").exists()


def test_resume_needs_a_finished_run_directory(tmp_path, capsys):
    message = _refused(capsys, ["--resume", str(tmp_path), "--no-progress"])
    assert str(tmp_path) in message and "config.yaml" in message
