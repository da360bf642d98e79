"""msenv-rllib CONFIG: train an RLlib agent on Ray, each env runner stepping a native vector env.

CONFIG is a YAML file, or the name of a config bundled in configs/rllib/ (listed below), e.g.
`msenv-rllib ppo_hold_height`. Ray starts a local instance (--num-cpus, default every core),
or joins the cluster at RAY_ADDRESS when that is set (`ray start --head` prints it).

The run directory (--out, default runs/rllib-<config name>-seed<seed>) gets: config.yaml (the
resolved config), checkpoint/ (RLlib's checkpoint of the algorithm: policy, optimizer, env
runners), progress.json (each training iteration: steps, episodes, mean return, success rate),
evaluations.json (the periodic evaluations), eval.json (the final one, of the policy read back
from checkpoint/) and curve.png (the learning curve). Evaluations are msenv-train's: the
deterministic policy on the first episodes of seeds eval.seed, eval.seed + 1, ...
A new run needs an empty or new run directory (--overwrite clears a previous run's first).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import yaml

from agents.config import (RllibConfig, bundled_names, config_file, load_rllib_config,
                           read_yaml, usage_errors)
from agents.train import _parse_override, command_line_overrides, prepare_run_dir, score

CHECKPOINT = "checkpoint"
MODULE_PATH = ("learner_group", "learner", "rl_module", "default_policy")
"""where RLlib keeps the policy's RLModule inside an algorithm checkpoint"""


def init_ray(num_cpus: int | None = None) -> None:
    """Start a local Ray instance of `num_cpus` CPUs (None: every core), or join the cluster
    at RAY_ADDRESS when that is set; nothing when Ray is already initialized."""
    import ray

    if ray.is_initialized():
        return
    if os.environ.get("RAY_ADDRESS"):
        ray.init()  # Ray reads the address; a cluster's CPUs are the cluster's own
    else:
        ray.init(num_cpus=num_cpus, include_dashboard=False)


def algorithm_config(config: RllibConfig):
    """RLlib's PPOConfig for `config`: msenv's env with its native vector env in every env
    runner (`msenv.rllib.configure`), the policy network, seed and hyperparameters."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    import msenv.rllib

    algo_config = msenv.rllib.configure(PPOConfig(), config.env.id,
                                        num_env_runners=config.num_env_runners,
                                        num_envs_per_env_runner=config.env.num_envs,
                                        env_config=config.env.kwargs)
    # As SB3's MlpPolicy (msenv-train) has them: separate policy and value networks (RLlib's
    # default shares the layers, and the value loss then swamps the policy's gradient), and
    # a log standard deviation of the actions that is a parameter, not a network output.
    model = DefaultModelConfig(fcnet_hiddens=list(config.policy.net_arch),
                               fcnet_activation=config.policy.activation,
                               vf_share_layers=False, free_log_std=True)
    return (algo_config.rl_module(model_config=model)
            .training(**config.hyperparameters)
            .debugging(seed=config.seed))


def deterministic_policy(module):
    """A function (E, D) observations -> (E, A) actions: the mean action of RLlib's RLModule
    `module`, clipped to the action space [-1, 1] as RLlib's env runners clip."""
    import torch
    from ray.rllib.core.columns import Columns

    dist_class = module.get_inference_action_dist_cls()

    def policy(obs):
        with torch.no_grad():
            out = module.forward_inference({Columns.OBS: torch.as_tensor(obs)})
            dist = dist_class.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic()
            return np.clip(dist.sample().numpy(), -1.0, 1.0)

    return policy


def load_policy(run_dir):
    """The deterministic policy (see `deterministic_policy`) of the checkpoint in `run_dir`."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    module = RLModule.from_checkpoint(Path(run_dir, CHECKPOINT, *MODULE_PATH).resolve())
    return deterministic_policy(module)


def evaluate(policy, config: RllibConfig, episodes: int | None = None,
             seed: int | None = None, per_episode: bool = False) -> dict:
    """msenv-train's evaluation of a deterministic `policy`: first episodes of seeds seed ..
    seed + episodes - 1; per_episode=True adds the lists "returns" and "successes"."""
    episodes = config.eval.episodes if episodes is None else int(episodes)
    seed = config.eval.seed if seed is None else int(seed)
    return score(policy, config, episodes, seed, per_episode)


def _iteration_row(result: dict, wall: float) -> dict:
    """The progress.json entry of one `algo.train()` result. An iteration that no env runner
    returned samples from (RLlib restarts failed runners and leaves their results out) raises
    RuntimeError: its runners' errors are in Ray's log above, and a policy whose actions went
    non-finite (msenv's envs refuse them) fails every iteration after it."""
    runners = result.get("env_runners")
    if not runners or "num_env_steps_sampled_lifetime" not in runners:
        raise RuntimeError(
            f"RLlib's iteration {result.get('training_iteration', '?')} has no env runner "
            "results: every env runner failed (their errors are in Ray's log above; an env "
            "refuses non-finite actions, which a diverged policy gives)")

    def number(key):
        value = runners.get(key)
        return None if value is None or not np.isfinite(value) else float(value)

    return dict(iteration=int(result["training_iteration"]),
                timesteps=int(runners["num_env_steps_sampled_lifetime"]),
                episodes=int(runners.get("num_episodes", 0)),
                episode_return_mean=number("episode_return_mean"),
                success_rate=number("is_success"), wall_s=round(wall, 1))


def train(config: RllibConfig, run_dir, overwrite: bool = False,
          num_cpus: int | None = None) -> dict:
    """Train the run in `run_dir` (empty or new; overwrite=True clears a previous run's);
    returns eval.json's dict. Starts or joins Ray (`init_ray`) if it is not running."""
    import torch

    run_dir = prepare_run_dir(run_dir, overwrite=overwrite)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    # Small MLPs on a CPU: one learner thread is as fast, and leaves the cores to the runners.
    torch.set_num_threads(1)
    init_ray(num_cpus)
    algo = algorithm_config(config).build_algo()
    progress, history = [], []
    start = time.perf_counter()
    next_eval = config.eval.freq
    try:
        while not progress or progress[-1]["timesteps"] < config.total_timesteps:
            progress.append(_iteration_row(algo.train(), time.perf_counter() - start))
            (run_dir / "progress.json").write_text(json.dumps(progress, indent=2))
            if config.eval.freq and progress[-1]["timesteps"] >= next_eval:
                next_eval += config.eval.freq
                result = evaluate(deterministic_policy(algo.get_module()), config,
                                  config.eval.periodic_episodes)
                result.update(timesteps=progress[-1]["timesteps"],
                              wall_s=round(time.perf_counter() - start, 1))
                history.append(result)
                (run_dir / "evaluations.json").write_text(json.dumps(history, indent=2))
        wall = time.perf_counter() - start
        algo.save_to_path(str((run_dir / CHECKPOINT).resolve()))
    finally:
        algo.stop()
    result = evaluate(load_policy(run_dir), config)
    result.update(algo=f"RLlib {config.algo}", env=config.env.id,
                  timesteps=progress[-1]["timesteps"], train_seed=config.seed,
                  train_wall_s=round(wall, 1), num_env_runners=config.num_env_runners,
                  num_envs_per_env_runner=config.env.num_envs)
    (run_dir / "eval.json").write_text(json.dumps(result, indent=2))
    (run_dir / "evaluations.json").write_text(json.dumps(history, indent=2))
    plot_curve(run_dir)
    return result


def plot_curve(run_dir) -> Path:
    """curve.png: the mean training-episode return after each iteration (RLlib's, over the
    last 100 episodes), and the periodic deterministic evaluations, against env steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    progress = json.loads((run_dir / "progress.json").read_text())
    rows = [row for row in progress if row["episode_return_mean"] is not None]
    figure, axes = plt.subplots(figsize=(6, 3.5))
    if rows:
        axes.plot([row["timesteps"] for row in rows], [row["episode_return_mean"] for row in rows],
                  ".-", markersize=3, label="training episodes (RLlib's mean of the last 100)")
    path = run_dir / "evaluations.json"
    history = json.loads(path.read_text()) if path.exists() else []
    if history:
        axes.plot([h["timesteps"] for h in history], [h["mean_return"] for h in history], "o-",
                  label="deterministic evaluation")
    config = read_yaml((run_dir / "config.yaml").read_text())
    axes.set_title(f"RLlib {config['algo']} on {config['env']['id']} (seed {config['seed']}, "
                   f"{config['num_env_runners']} env runners)")
    axes.set_xlabel("timesteps")
    axes.set_ylabel("episode return")
    if axes.get_legend_handles_labels()[0]:
        axes.legend(fontsize=8)
    figure.tight_layout()
    out = run_dir / "curve.png"
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(
        prog="msenv-rllib", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=f"bundled configs: {', '.join(bundled_names('rllib'))}")
    parser.add_argument("config", metavar="CONFIG",
                        help="a YAML config file, or a bundled config's name (e.g. ppo_hold_height)")
    parser.add_argument("--out", type=Path,
                        help="run directory (default runs/rllib-<config name>-seed<seed>)")
    parser.add_argument("--timesteps", type=int, help="override total_timesteps")
    parser.add_argument("--seed", type=int, help="override seed")
    parser.add_argument("--set", type=_parse_override, action="append", default=[],
                        metavar="KEY=VALUE", help="override a config key, e.g. num_env_runners=4")
    parser.add_argument("--overwrite", action="store_true",
                        help="clear the run directory of a previous run first")
    parser.add_argument("--num-cpus", type=int,
                        help="CPUs of the local Ray instance (default: every core; ignored "
                             "with RAY_ADDRESS)")
    args = parser.parse_args(argv)
    try:
        import ray.rllib  # noqa: F401
    except ImportError:
        parser.error("needs Ray's RLlib: pip install \"msenv[rllib]\"")
    overrides = command_line_overrides(args)
    with usage_errors(parser.prog):
        path = config_file(args.config, "rllib")
        config = load_rllib_config(path, overrides)
        name = path.name.removesuffix(".yaml")
        run_dir = args.out or Path("runs") / f"rllib-{name}-seed{config.seed}"
        result = train(config, run_dir, overwrite=args.overwrite, num_cpus=args.num_cpus)
    print(json.dumps(result, indent=2))
    print(f"wrote {run_dir}")


if __name__ == "__main__":
    main()
