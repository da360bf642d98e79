"""The README's main job: train a small PPO agent on HoldHeight-v0 end to end (a few minutes).

Writes the run directory runs/demo (config, model, normalization statistics, monitor log,
eval.json, curve.png, policy.gif) and compares the agent with the PD controller and random
actions on the same evaluation episodes; curve.png shows their mean returns as reference lines.
Running the demo again replaces its previous run directory (only a run's directory: one with a
config.yaml). Its config is the bundled `demo` (configs/demo.yaml).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.config import bundled_configs, load_config, usage_errors
from agents.heuristics import episode_returns, hold_height_pd, random_policy
from agents.train import plot_curve, train


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="msenv-demo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("runs/demo"),
                        help="run directory (default runs/demo)")
    parser.add_argument("--timesteps", type=int, help="override the demo's total_timesteps")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    overrides = {} if args.timesteps is None else {"total_timesteps": args.timesteps}
    with usage_errors(parser.prog):
        config = load_config(bundled_configs() / "demo.yaml", overrides)
        result = train(config, args.out, progress_bar=not args.no_progress, overwrite=True)
    seeds = range(config.eval.seed, config.eval.seed + config.eval.episodes)
    pd, pd_success = episode_returns(hold_height_pd, seeds, config.env.id)
    rand, rand_success = episode_returns(random_policy(3), seeds, config.env.id)
    plot_curve(args.out, references={"PD controller": pd.mean(), "random actions": rand.mean()})
    print(f"\n{config.env.id}, {config.eval.episodes} evaluation episodes (return, success):")
    print(f"  PPO, {result['timesteps']:,} steps in {result['train_wall_s']:.0f} s: "
          f"{result['mean_return']:.3f}, {100 * result['success_rate']:.0f} %")
    print(f"  PD controller:                {pd.mean():.3f}, {100 * pd_success.mean():.0f} %")
    print(f"  random actions:               {rand.mean():.3f}, {100 * rand_success.mean():.0f} %")
    print(f"wrote {args.out}/ (curve.png, policy.gif, model.zip, eval.json, ...)")


if __name__ == "__main__":
    main()
