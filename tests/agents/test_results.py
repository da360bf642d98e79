"""agents.results: a run of some configs keeps the task's other rows."""

import json

import pytest


def test_results_of_one_config_keep_the_tasks_other_learned_row(tmp_path):
    from agents import results

    out, runs = tmp_path / "out", tmp_path / "runs"
    out.mkdir()
    kept = dict(policy="PPO (3 seeds, 2,000,000 steps)", mean_return=-0.28, std_return=0.13,
                success_rate=1.0, episodes=300, train_minutes=2.4,
                command="msenv-train configs/ppo_hold_height.yaml --seed S")
    walker = [dict(kept, policy="a row of another task", command="other")]
    (out / "results.json").write_text(json.dumps({"msenv/HoldHeight-v0": [kept],
                                                  "msenv/Walker-v0": walker}))
    short = ["total_timesteps=256", "env.num_envs=4", "eval.freq=128", "eval.episodes=2",
             "eval.periodic_episodes=2", "hyperparameters.learning_starts=64",
             "hyperparameters.batch_size=64"]
    results.main(["--config", "sac_hold_height", "--seeds", "0", "--runs", str(runs),
                  "--out", str(out)] + [f"--set={item}" for item in short])
    assert not (runs / "ppo_hold_height-seed0").exists()  # not retrained
    tables = json.loads((out / "results.json").read_text())
    policies = [row["policy"] for row in tables["msenv/HoldHeight-v0"]]
    assert policies == ["random", "PD controller (heuristic)", kept["policy"],
                        "SAC (1 seeds, 256 steps)"]
    assert tables["msenv/HoldHeight-v0"][2] == kept and tables["msenv/Walker-v0"] == walker
    assert (out / "curves-holdheight-sac.png").stat().st_size > 0


def test_results_of_one_config_need_the_other_rows_to_keep(tmp_path):
    from agents import results

    with pytest.raises(SystemExit, match="no previous row of ppo_hold_height"):
        results.main(["--config", "sac_hold_height", "--skip-train", "--out", str(tmp_path)])
