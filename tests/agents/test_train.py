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


def test_train_leaves_no_logger_directory_in_the_temp_folder(tmp_path, monkeypatch):
    """SB3's own logger would make an SB3-<time> directory there for every run."""
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(temp))
    train_cli.main([str(CONFIGS[0]), "--out", str(tmp_path / "run"), *_tiny(CONFIGS[0])])
    assert list(temp.glob("SB3-*")) == []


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


def test_demo_trains_and_writes_its_run_directory(tmp_path, capsys, monkeypatch):
    from agents import demo

    drawn = []
    original = demo.plot_curve

    def plot_curve(run_dir, references=None):
        drawn.append(references)
        return original(run_dir, references)

    monkeypatch.setattr(demo, "plot_curve", plot_curve)
    demo.main(["--timesteps", "512", "--out", str(tmp_path / "demo"), "--no-progress"])
    for name in RUN_FILES:
        assert (tmp_path / "demo" / name).stat().st_size > 0, name
    out = capsys.readouterr().out
    assert "PD controller" in out
    # curve.png is drawn again with the printed mean returns of the two baselines
    assert list(drawn[-1]) == ["PD controller", "random actions"]
    for value in drawn[-1].values():
        assert f" {value:.3f}, " in out


def test_demo_replaces_its_previous_run_directory(tmp_path):
    from agents import demo

    run = tmp_path / "demo"
    run.mkdir()
    (run / "config.yaml").write_text("old run")
    (run / "resume1.monitor.csv").write_text("old run")
    demo.main(["--timesteps", "512", "--out", str(run), "--no-progress"])
    assert not (run / "resume1.monitor.csv").exists()


def test_the_curve_shows_references_as_labelled_horizontal_lines(tmp_path):
    import matplotlib.pyplot as plt

    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text(yaml.safe_dump(load_config(CONFIGS[0]).to_dict()))
    figure = train_cli.curve_figure(run, references={"PD controller": 4.5, "random": -2.0})
    axes = figure.axes[0]
    lines = {line.get_label(): line.get_ydata() for line in axes.get_lines()}
    plt.close(figure)
    assert list(lines["PD controller (4.50)"]) == [4.5, 4.5]
    assert list(lines["random (-2.00)"]) == [-2.0, -2.0]
    assert train_cli.plot_curve(run, references={"PD controller": 4.5}).stat().st_size > 0


def test_train_accepts_a_bundled_config_by_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file called ppo_hold_height here
    train_cli.main(["ppo_hold_height", *_tiny(Path("ppo_hold_height")), "--no-gif"])
    saved = json.loads((tmp_path / "runs" / "ppo_hold_height-seed0" / "eval.json").read_text())
    assert saved["env"] == "msenv/HoldHeight-v0"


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
