"""msenv-train CONFIG: train a stable-baselines3 agent on msenv's native batched VecEnv.

CONFIG is a YAML file, or the name of a config bundled with msenv (the files of configs/,
listed below), e.g. `msenv-train ppo_hold_height`.

The run directory (--out, default runs/<config name>-seed<seed>) gets: config.yaml (the
resolved config), model.zip, vecnormalize.pkl (normalization statistics), monitor.csv (every
training episode), evaluations.json (the periodic evaluations), eval.json (the final one),
curve.png (the learning curve) and policy.gif (the trained policy, one episode).
A new run needs an empty or new run directory: --overwrite clears a previous run's
directory first, and `--resume RUN_DIR` continues a run from its directory, keeping its
step count. A bad config or run directory is reported in one line, with exit status 2.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import numpy as np
import yaml

from agents.config import (TrainConfig, UsageError, algorithm, bundled_names, config_file,
                           from_dict, load_config, policy_kwargs, read_yaml, usage_errors)
from agents.rollout import first_episodes

RESUME_FILES = ("config.yaml", "model.zip", "vecnormalize.pkl", "eval.json")
"""what a run directory needs to be resumed (a finished run of msenv-train)"""


class RunDirectoryError(UsageError):
    """A run directory that cannot be used as asked (not empty, not a run)."""


# ------------------------------------------------------------------------------- evaluation
def evaluate(model, config: TrainConfig, normalizer=None, episodes: int | None = None,
             seed: int | None = None, per_episode: bool = False) -> dict:
    """Deterministic returns of `model` on `episodes` first episodes, one env per seed.

    Env i is seeded seed + i, so the same model, statistics and seed give the same numbers.
    per_episode=True adds the lists "returns" and "successes".
    """
    episodes = config.eval.episodes if episodes is None else int(episodes)
    seed = config.eval.seed if seed is None else int(seed)

    def policy(obs):
        inputs = normalizer.normalize_obs(obs) if normalizer is not None else obs
        return model.predict(inputs, deterministic=True)[0]

    return score(policy, config, episodes, seed, per_episode)


def score(policy, config, episodes: int, seed: int, per_episode: bool = False) -> dict:
    """The evaluation record of a deterministic `policy` (obs -> action) on the first
    episodes of seeds seed .. seed + episodes - 1 of config.env: msenv-train's and
    msenv-rllib's eval.json."""
    returns, success, lengths = first_episodes(policy, range(seed, seed + episodes),
                                               config.env.id, **config.env.kwargs)
    result = dict(mean_return=float(returns.mean()), std_return=float(returns.std()),
                  success_rate=float(success.mean()), episodes=episodes, seed=seed,
                  mean_length=float(lengths.mean()))
    if per_episode:
        result.update(returns=returns.tolist(), successes=success.tolist())
    return result


# ---------------------------------------------------------------------------------- training
def _make_training_env(config: TrainConfig, run_dir: Path, stats: Path | None):
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from msenv.sb3 import make_vec_env

    venv = make_vec_env(config.env.id, num_envs=config.env.num_envs, **config.env.kwargs)
    venv.seed(config.seed)
    # SB3's monitor overwrites its file: a resumed run writes resume<k>.monitor.csv next to it.
    monitor = run_dir / "monitor.csv"
    if stats is not None:
        k = 1 + len(list(run_dir.glob("resume*.monitor.csv")))
        monitor = run_dir / f"resume{k}"
    venv = VecMonitor(venv, filename=str(monitor), info_keywords=("is_success",))
    if stats is not None:
        return VecNormalize.load(str(stats), venv)
    gamma = config.hyperparameters.get("gamma", 0.99)
    return VecNormalize(venv, norm_obs=config.normalize.observation,
                        norm_reward=config.normalize.reward,
                        clip_obs=config.normalize.clip_observation, gamma=gamma)


def _callback(config: TrainConfig, run_dir: Path, history: list):
    from stable_baselines3.common.callbacks import BaseCallback

    class PeriodicEval(BaseCallback):
        """Evaluate every config.eval.freq timesteps and log it (and to TensorBoard)."""

        def __init__(self):
            super().__init__()
            self.next = ((history[-1]["timesteps"] if history else 0) + config.eval.freq)

        def _on_step(self) -> bool:
            if config.eval.freq and self.num_timesteps >= self.next:
                self.next += config.eval.freq
                result = evaluate(self.model, config, self.model.get_env(),
                                  config.eval.periodic_episodes, config.eval.seed)
                result.update(timesteps=int(self.num_timesteps),
                              wall_s=round(time.perf_counter() - start, 1))
                history.append(result)
                self.logger.record("eval/mean_return", result["mean_return"])
                self.logger.record("eval/success_rate", result["success_rate"])
                (run_dir / "evaluations.json").write_text(json.dumps(history, indent=2))
            return True

    start = time.perf_counter()
    return PeriodicEval()


def _tensorboard(run_dir: Path):
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return None
    return str(run_dir / "tb")


def command_line_overrides(args) -> dict:
    """The config overrides of a training command line: each --set KEY=VALUE, then
    --timesteps and --seed (msenv-train's and msenv-rllib's)."""
    overrides = dict(args.set)
    if args.timesteps is not None:
        overrides["total_timesteps"] = args.timesteps
    if args.seed is not None:
        overrides["seed"] = args.seed
    return overrides


def prepare_run_dir(run_dir, resume: bool = False, overwrite: bool = False) -> Path:
    """Check `run_dir` for a new run (empty or new; cleared first with overwrite) or a resumed one.

    A new run never shares its directory with an old one: the learning curve reads every
    monitor file there, and an old policy.gif would outlive a run with gif=False.
    """
    run_dir = Path(run_dir)
    if resume and overwrite:
        raise RunDirectoryError(f"{run_dir}: resume and overwrite exclude each other")
    if resume:
        missing = [name for name in RESUME_FILES if not (run_dir / name).is_file()]
        if missing:
            raise RunDirectoryError(f"{run_dir}: cannot resume: no {missing[0]} (not the "
                                    f"directory of a finished msenv-train run)")
        return run_dir
    if run_dir.exists() and not run_dir.is_dir():
        raise RunDirectoryError(f"{run_dir}: the run directory exists and is not a directory")
    if run_dir.is_dir() and any(run_dir.iterdir()):
        # A safeguard for a mistyped --out: only a previous run's directory is ever cleared.
        if not (run_dir / "config.yaml").is_file():
            raise RunDirectoryError(f"{run_dir}: the run directory is not empty and holds no "
                                    f"run (no config.yaml); choose another --out")
        if not overwrite:
            raise RunDirectoryError(f"{run_dir}: the run directory holds a previous run "
                                    f"(--overwrite clears it for a new run; --resume {run_dir} "
                                    f"continues that run)")
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    return run_dir


def _write_config(config: TrainConfig, run_dir: Path) -> None:
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))


def train(config: TrainConfig, run_dir, resume: bool = False, progress_bar: bool = True,
          extra_timesteps: int | None = None, gif: bool = True, overwrite: bool = False) -> dict:
    """Train (or with resume=True continue) the run in `run_dir`; returns eval.json's dict.

    A new run needs `run_dir` empty or absent; overwrite=True clears a previous run's
    directory first (`prepare_run_dir`). Raises RunDirectoryError before any training.
    """
    run_dir = prepare_run_dir(run_dir, resume, overwrite)
    if not resume:
        _write_config(config, run_dir)  # first, so that even a failed run's directory is a run's
    import torch

    # Small MLPs on a CPU: one thread is as fast, and leaves the other cores to the physics.
    torch.set_num_threads(1)
    algo_class = algorithm(config.algo)
    history = []
    if resume:
        history = json.loads((run_dir / "evaluations.json").read_text()) \
            if (run_dir / "evaluations.json").exists() else []
        venv = _make_training_env(config, run_dir, run_dir / "vecnormalize.pkl")
        model = algo_class.load(run_dir / "model.zip", env=venv, device="cpu")
        previous = json.loads((run_dir / "eval.json").read_text())
        timesteps = extra_timesteps or config.total_timesteps
        wall_before = previous.get("train_wall_s", 0.0)
    else:
        venv = _make_training_env(config, run_dir, None)
        model = algo_class("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0,
                           policy_kwargs=policy_kwargs(config), **config.hyperparameters)
        timesteps = config.total_timesteps
        wall_before = 0.0
    _write_config(config, run_dir)
    # SB3 makes a logger of its own at learn() unless given one, and with it a new directory
    # in the system's temp folder for every run (SB3-<time>), never removed: the run's own.
    from stable_baselines3.common.logger import configure as configure_logger

    tensorboard = _tensorboard(run_dir)
    model.set_logger(configure_logger(tensorboard or str(run_dir),
                                      ["tensorboard"] if tensorboard else []))

    start = time.perf_counter()
    model.learn(timesteps, callback=_callback(config, run_dir, history),
                reset_num_timesteps=not resume, progress_bar=progress_bar)
    wall = time.perf_counter() - start
    model.save(run_dir / "model.zip")
    venv.save(str(run_dir / "vecnormalize.pkl"))

    venv.training = False
    result = evaluate(model, config, venv)
    result.update(algo=config.algo, env=config.env.id, timesteps=int(model.num_timesteps),
                  train_seed=config.seed, train_wall_s=round(wall_before + wall, 1))
    (run_dir / "eval.json").write_text(json.dumps(result, indent=2))
    (run_dir / "evaluations.json").write_text(json.dumps(history, indent=2))
    venv.close()
    plot_curve(run_dir)
    if gif:
        write_policy_gif(model, config, venv, run_dir / "policy.gif")
    return result


# ---------------------------------------------------------------------------------- outputs
def read_monitor(run_dir) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative timesteps (E,) at the end of each training episode and its return (E,)."""
    rows = []
    for path in sorted(Path(run_dir).glob("*monitor.csv")):
        rows += [line.split(",") for line in path.read_text().splitlines()[2:] if line]
    if not rows:
        return np.zeros(0), np.zeros(0)
    returns = np.array([float(r[0]) for r in rows])
    lengths = np.array([int(r[1]) for r in rows])
    return np.cumsum(lengths), returns


def plot_curve(run_dir, references: dict | None = None) -> Path:
    """curve.png: training episode returns (rolling mean), the periodic evaluations, and
    `references` (label -> mean return, e.g. a heuristic controller's) as horizontal lines."""
    import matplotlib.pyplot as plt

    figure = curve_figure(run_dir, references)
    out = Path(run_dir) / "curve.png"
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return out


def curve_figure(run_dir, references: dict | None = None):
    """The matplotlib Figure of `plot_curve` (closing it is the caller's)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    steps, returns = read_monitor(run_dir)
    figure, axes = plt.subplots(figsize=(6, 3.5))
    if len(returns):
        window = max(1, min(100, len(returns) // 10))
        smooth = np.convolve(returns, np.ones(window) / window, mode="valid")
        axes.plot(steps[window - 1:], smooth, label=f"training episodes (mean of {window})")
    path = run_dir / "evaluations.json"
    history = json.loads(path.read_text()) if path.exists() else []
    if history:
        axes.plot([h["timesteps"] for h in history], [h["mean_return"] for h in history], "o-",
                  label="deterministic evaluation")
    for k, (label, value) in enumerate((references or {}).items()):
        axes.axhline(float(value), color=f"C{k + 2}", linestyle="--", linewidth=1,
                     label=f"{label} ({float(value):.2f})")
    config = read_yaml((run_dir / "config.yaml").read_text())
    axes.set_title(f"{config['algo']} on {config['env']['id']} (seed {config['seed']})")
    axes.set_xlabel("timesteps")
    axes.set_ylabel("episode return")
    if axes.get_legend_handles_labels()[0]:
        axes.legend(fontsize=8)
    figure.tight_layout()
    return figure


def write_policy_gif(model, config: TrainConfig, normalizer, path, seed: int | None = None,
                     every: int = 2) -> Path:
    """One episode of the deterministic policy, rendered to a GIF (every `every` steps)."""
    import gymnasium as gym

    from msenv.render import write_gif

    env = gym.make(config.env.id, render_mode="rgb_array", render_width=320, render_height=320,
                   **config.env.kwargs)
    obs, _ = env.reset(seed=config.eval.seed if seed is None else seed)
    frames = [env.render()]
    for step in range(10_000):
        inputs = normalizer.normalize_obs(obs[None]) if normalizer is not None else obs[None]
        action, _ = model.predict(inputs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action[0])
        if step % every == 0:
            frames.append(env.render())
        if terminated or truncated:
            break
    env.close()
    fps = env.metadata.get("render_fps", 50) / every
    return write_gif(frames, path, fps=fps)


# ------------------------------------------------------------------------------ command line
def _parse_override(text: str):
    key, _, value = text.partition("=")
    if not key or not _:
        raise argparse.ArgumentTypeError(f"--set expects KEY=VALUE, got {text!r}")
    try:
        return key, read_yaml(value)
    except yaml.YAMLError as error:
        raise argparse.ArgumentTypeError(f"--set {key}: not a YAML value: {value!r}") from error


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(
        prog="msenv-train", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=f"bundled configs: {', '.join(bundled_names())}")
    parser.add_argument("config", nargs="?", metavar="CONFIG",
                        help="a YAML config file, or a bundled config's name (e.g. demo)")
    parser.add_argument("--out", type=Path, help="run directory (default runs/<name>-seed<seed>)")
    parser.add_argument("--timesteps", type=int, help="override total_timesteps")
    parser.add_argument("--seed", type=int, help="override seed")
    parser.add_argument("--set", type=_parse_override, action="append", default=[],
                        metavar="KEY=VALUE", help="override a config key, e.g. env.num_envs=8")
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR",
                        help="continue the run in RUN_DIR (for --timesteps more steps)")
    parser.add_argument("--overwrite", action="store_true",
                        help="clear the run directory of a previous run first")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-gif", action="store_true", help="skip policy.gif")
    args = parser.parse_args(argv)
    if args.resume is None and args.config is None:
        parser.error("a CONFIG or --resume RUN_DIR is required")
    if args.resume is not None and (args.config is not None or args.overwrite):
        parser.error("--resume RUN_DIR takes its run's config, and clears nothing: "
                     "give no CONFIG and no --overwrite with it")

    overrides = command_line_overrides(args)
    with usage_errors(parser.prog):
        if args.resume is not None:
            run_dir = prepare_run_dir(args.resume, resume=True)
            config = load_config(run_dir / "config.yaml", overrides)
        else:
            path = config_file(args.config)
            config = load_config(path, overrides)
            name = path.name.removesuffix(".yaml")
            run_dir = args.out or Path("runs") / f"{name}-seed{config.seed}"
        result = train(config, run_dir, resume=args.resume is not None,
                       progress_bar=not args.no_progress, extra_timesteps=args.timesteps,
                       gif=not args.no_gif, overwrite=args.overwrite)
    print(json.dumps(result, indent=2))
    print(f"wrote {run_dir}")


__all__ = ["evaluate", "train", "main", "from_dict"]

if __name__ == "__main__":
    main()
