"""msenv-eval RUN_DIR: reload a trained run and evaluate it again.

With the run's own evaluation seed and episode count (the defaults) this reproduces the
run's eval.json exactly; --seed and --episodes evaluate on other drops or targets.
A missing or bad run directory or config is reported in one line, with exit status 2.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.config import algorithm, load_config, usage_errors
from agents.train import RunDirectoryError, evaluate

RUN_FILES = ("config.yaml", "model.zip", "vecnormalize.pkl")
"""what a run directory needs to be evaluated"""


def load_run(run_dir):
    """(config, model, normalizer) of the run in `run_dir`; the normalizer is frozen."""
    from stable_baselines3.common.vec_env import VecNormalize

    from msenv.sb3 import make_vec_env

    run_dir = Path(run_dir)
    missing = [name for name in RUN_FILES if not (run_dir / name).is_file()]
    if missing:
        raise RunDirectoryError(f"{run_dir}: no {missing[0]} (not the directory of a finished "
                                f"msenv-train run)")
    config = load_config(run_dir / "config.yaml")
    model = algorithm(config.algo).load(run_dir / "model.zip", device="cpu")
    normalizer = VecNormalize.load(str(run_dir / "vecnormalize.pkl"),
                                   make_vec_env(config.env.id, num_envs=1, **config.env.kwargs))
    normalizer.training = False
    normalizer.norm_reward = False
    return config, model, normalizer


def evaluate_run(run_dir, episodes: int | None = None, seed: int | None = None) -> dict:
    """The evaluation dict (mean_return, std_return, success_rate, episodes, seed, ...)."""
    config, model, normalizer = load_run(run_dir)
    return evaluate(model, config, normalizer, episodes, seed)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="msenv-eval", description=__doc__)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--episodes", type=int, help="default: the run's eval.episodes")
    parser.add_argument("--seed", type=int, help="first seed (default: the run's eval.seed)")
    args = parser.parse_args(argv)
    if args.episodes is not None and args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    with usage_errors(parser.prog):
        result = evaluate_run(args.run_dir, args.episodes, args.seed)
    print(json.dumps(result, indent=2))
    path = args.run_dir / "eval.json"
    saved = json.loads(path.read_text()) if path.is_file() else {}
    if result["seed"] == saved.get("seed") and result["episodes"] == saved.get("episodes"):
        same = all(result[k] == saved[k] for k in ("mean_return", "std_return", "success_rate"))
        print("reproduces eval.json" if same else "DIFFERS from eval.json")


if __name__ == "__main__":
    main()
