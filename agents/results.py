"""Regenerate the README's results tables: random, heuristics, PPO (and SAC) on every task.

    python -m agents.results                  # train 3 seeds per config, evaluate, write tables
    python -m agents.results --skip-train     # only re-evaluate existing run directories
    python -m agents.results --ray            # the trainings as Ray Tune trials (one CPU each)
    python -m agents.results --task msenv/Walker-v0   # one task; the others' tables are kept
    python -m agents.results --task msenv/HoldHeight-v0 --config sac_hold_height
                                              # one config; the task's other rows are kept

With --ray every (config, seed) training is one trial of Ray Tune, on a local Ray instance, or
on the cluster at RAY_ADDRESS when that is set; each trial's run directory comes back through
Tune's storage (--storage: on a cluster a path that every node mounts, or a bucket) into
--runs, and the tables are then scored there exactly as after a serial run.

Every row is scored on the same 100 evaluation episodes (seeds 10000-10099, disjoint from
training); a learned row pools its 3 training seeds (300 episodes). Writes results/results.md,
results/results.json and results/curves.png (results/curves-<tasks>.png for some tasks,
results/curves-<tasks>-<algos>.png for some configs of theirs).
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import numpy as np

from agents.config import bundled_configs, load_config
from agents.heuristics import (GAITS, ClothFoldController, LandingSchedule, RopeReachController,
                               best_constant_stiffness, episode_returns, hold_height_pd,
                               jump_pulse, muscles_at_rest, periodic_gait, random_policy)
from agents.train import _parse_override

TASKS = {
    "msenv/HoldHeight-v0": ("ppo_hold_height", "sac_hold_height"),
    "msenv/SoftLanding-v0": ("ppo_soft_landing", "sac_soft_landing"),
    "msenv/Walker-v0": ("ppo_walker",),
    "msenv/Jumper-v0": ("ppo_jumper",),
    "msenv/Carrier-v0": ("ppo_carrier",),
    "msenv/Pusher-v0": ("ppo_pusher",),
    "msenv/RopeReach-v0": ("ppo_rope_reach",),
    "msenv/ClothFold-v0": ("ppo_cloth_fold",),
}
"""each task's learned configs (configs/<name>.yaml)"""
ACTIONS = {"msenv/ClothFold-v0": 6}
"""the action sizes of the other tasks that are not 3 (two held corners)"""
MUSCLES = {"msenv/Walker-v0": 5, "msenv/Jumper-v0": 4, "msenv/Carrier-v0": 5,
           "msenv/Pusher-v0": 5}
"""the robot tasks' action sizes (their default robots' muscles)"""
EVAL_SEEDS = range(10_000, 10_100)
GRID_SEEDS = range(16)
"""drops the constant-stiffness grid search is run on (not the evaluation drops)"""


def _row(name, returns, success, command, train_s=None):
    returns, success = np.asarray(returns, dtype=float), np.asarray(success, dtype=bool)
    return dict(policy=name, mean_return=float(returns.mean()), std_return=float(returns.std()),
                success_rate=float(success.mean()), episodes=int(returns.size),
                train_minutes=None if train_s is None else round(train_s / 60.0, 1),
                command=command)


def heuristics(env_id: str) -> list[tuple[str, object, str]]:
    """(row name, policy, where it comes from) of random actions and each heuristic controller
    of `env_id`, in the results table's order."""
    policies = [("random", random_policy(MUSCLES.get(env_id, ACTIONS.get(env_id, 3))),
                 "python -m agents.results --skip-train")]
    if env_id in MUSCLES:
        gait = GAITS[env_id]
        policies += [("muscles at rest", muscles_at_rest(MUSCLES[env_id]),
                      "agents.heuristics.muscles_at_rest"),
                     (f"periodic gait, {gait['frequency']:.2f} Hz (heuristic)",
                      periodic_gait(env_id), "agents.heuristics.periodic_gait")]
        if env_id == "msenv/Jumper-v0":
            policies.append(("contract-then-extend pulse (heuristic)", jump_pulse(),
                             "agents.heuristics.jump_pulse"))
    elif env_id == "msenv/RopeReach-v0":
        # the held end's velocity: zero actions keep it still (the rope hangs where it starts)
        policies += [("still (zero actions)", muscles_at_rest(3),
                      "agents.heuristics.muscles_at_rest(3)"),
                     ("scripted controller (heuristic)", RopeReachController(),
                      "agents.heuristics.RopeReachController")]
    elif env_id == "msenv/ClothFold-v0":
        # the held corners' velocities: zero actions leave the cloth lying flat
        policies += [("still (zero actions)", muscles_at_rest(6),
                      "agents.heuristics.muscles_at_rest(6)"),
                     ("scripted fold (heuristic)", ClothFoldController(),
                      "agents.heuristics.ClothFoldController")]
    elif env_id == "msenv/HoldHeight-v0":
        policies.append(("PD controller (heuristic)", hold_height_pd,
                         "agents.heuristics.hold_height_pd"))
    else:
        action, _ = best_constant_stiffness(GRID_SEEDS, levels=5)
        policies += [(f"best constant stiffness {np.round(action, 2).tolist()} (heuristic)",
                      lambda obs: np.tile(action, (len(obs), 1)),
                      "agents.heuristics.best_constant_stiffness"),
                     ("scripted schedule (heuristic)", LandingSchedule(),
                      "agents.heuristics.LandingSchedule")]
    return policies


def heuristic_rows(env_id: str) -> list[dict]:
    """Random and the heuristic controllers of `env_id`, on the evaluation episodes."""
    rows = []
    for name, policy, command in heuristics(env_id):
        returns, success = episode_returns(policy, EVAL_SEEDS, env_id)
        rows.append(_row(name, returns, success, command))
    return rows


def learned_row(config_name: str, seeds, runs: Path, train: bool,
                overrides: dict | None = None) -> tuple[dict, list[Path]]:
    """Train (unless train=False) and evaluate one config over `seeds`; pooled row.

    overrides: dotted config keys set in every training (`--set`)."""
    from agents.evaluate import load_run
    from agents.train import evaluate
    from agents.train import train as train_run

    config_path = bundled_configs() / f"{config_name}.yaml"
    run_dirs, returns, success, walls = [], [], [], []
    for seed in seeds:
        run_dir = runs / f"{config_name}-seed{seed}"
        config = load_config(config_path, {**(overrides or {}), "seed": seed})
        if train:  # a fresh run: its previous directory, if any, is replaced
            train_run(config, run_dir, progress_bar=False, overwrite=True)
        config, model, normalizer = load_run(run_dir)
        result = evaluate(model, config, normalizer, len(EVAL_SEEDS), EVAL_SEEDS[0],
                          per_episode=True)
        returns.append(np.array(result["returns"]))
        success.append(np.array(result["successes"]))
        walls.append(json.loads((run_dir / "eval.json").read_text())["train_wall_s"])
        run_dirs.append(run_dir)
    row = _row(f"{config.algo} ({len(seeds)} seeds, {config.total_timesteps:,} steps)",
               np.concatenate(returns),
               np.concatenate(success), f"msenv-train configs/{config_name}.yaml --seed S",
               train_s=float(np.mean(walls)))
    row["per_seed_mean_return"] = [float(r.mean()) for r in returns]
    row["per_seed_success_rate"] = [float(s.mean()) for s in success]
    return row, run_dirs


def train_on_ray(jobs, runs: Path, overrides: dict | None = None, gif: bool = True,
                 storage: Path | str | None = None, num_cpus: int | None = None) -> list[Path]:
    """Train each (config name, seed) of `jobs` as one Ray Tune trial of msenv-train (one CPU
    each) and put its run directory at runs/<config name>-seed<seed>, as the serial run does.

    overrides: dotted config keys set in every trial (a short run, say); storage: Tune's
    storage_path (default runs/ray_results). Returns the run directories, in `jobs` order.
    """
    from ray import tune

    from agents.rllib import init_ray

    jobs = [(str(name), int(seed)) for name, seed in jobs]
    runs = Path(runs).resolve()
    storage = str(runs / "ray_results" if storage is None else storage)
    if "://" not in storage:
        storage = str(Path(storage).resolve())
    init_ray(num_cpus)
    tuner = tune.Tuner(
        tune.with_resources(_trial, {"cpu": 1}),
        param_space=dict(job=tune.grid_search([[name, seed] for name, seed in jobs]),
                         overrides=dict(overrides or {}), gif=gif),
        run_config=tune.RunConfig(name=f"results-{time.strftime('%Y%m%d-%H%M%S')}",
                                  storage_path=storage, verbose=1))
    results = tuner.fit()
    errors = [result.error for result in results if result.error is not None]
    if errors:
        raise RuntimeError(f"{len(errors)} of {len(jobs)} Tune trials failed; the first: "
                           f"{errors[0]}")
    run_dirs = {}
    for result in results:
        name, seed = result.config["job"]
        run_dir = runs / f"{name}-seed{seed}"
        if run_dir.exists():  # a fresh run replaces the previous one, as in the serial run
            shutil.rmtree(run_dir)
        result.checkpoint.to_directory(str(run_dir))
        run_dirs[name, seed] = run_dir
    return [run_dirs[job] for job in jobs]


def _trial(params: dict) -> None:
    """One Tune trial: msenv-train of params["job"] = [config name, seed] in a scratch
    directory, handed to Tune as the trial's checkpoint (Tune copies it to its storage)."""
    import tempfile

    from ray import tune

    from agents.train import train as train_run

    name, seed = params["job"]
    config = load_config(bundled_configs() / f"{name}.yaml", {**params["overrides"], "seed": seed})
    with tempfile.TemporaryDirectory() as scratch:
        run_dir = Path(scratch) / "run"
        result = train_run(config, run_dir, progress_bar=False, gif=params["gif"])
        tune.report({"mean_return": result["mean_return"],
                     "success_rate": result["success_rate"]},
                    checkpoint=tune.Checkpoint.from_directory(str(run_dir)))


def kept_row(config_name: str, previous: list[dict]) -> dict:
    """The row of `config_name` in a task's previous table (the rows of results.json), for a
    run that trains and scores other configs of the task (--config)."""
    command = f"msenv-train configs/{config_name}.yaml --seed S"
    for row in previous:
        if row.get("command") == command:
            return row
    raise SystemExit(f"agents.results: no previous row of {config_name} in results.json to "
                     f"keep; run it too (--config {config_name})")


def markdown(rows: list[dict]) -> str:
    lines = ["| policy | return (mean ± std) | success | train (min, mean per seed) |",
             "|---|---|---|---|"]
    for row in rows:
        train = "" if row["train_minutes"] is None else f"{row['train_minutes']}"
        lines.append(f"| {row['policy']} | {row['mean_return']:.2f} ± {row['std_return']:.2f} | "
                     f"{100 * row['success_rate']:.0f} % | {train} |")
    return "\n".join(lines)


def plot_curves(run_dirs: dict, path: Path) -> None:
    """Periodic deterministic evaluations of every run, one panel per task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = min(3, len(run_dirs))
    rows = -(-len(run_dirs) // columns)
    figure, panels = plt.subplots(rows, columns, figsize=(6 * columns, 3.6 * rows), squeeze=False)
    for axes in panels.ravel()[len(run_dirs):]:
        axes.set_visible(False)
    panels = np.atleast_1d(panels)
    for axes, (env_id, by_config) in zip(panels.ravel(), run_dirs.items()):
        for config_name, dirs in by_config.items():
            color = f"C{TASKS[env_id].index(config_name)}"  # PPO's and SAC's, in every figure
            for k, run_dir in enumerate(dirs):
                history = json.loads((run_dir / "evaluations.json").read_text())
                if history:
                    axes.plot([h["timesteps"] for h in history],
                              [h["mean_return"] for h in history], color=color, alpha=0.8,
                              label=config_name.split("_")[0].upper() if k == 0 else None)
        axes.set_title(env_id)
        axes.set_xlabel("timesteps")
        axes.set_ylabel("evaluation return")
        if axes.get_legend_handles_labels()[0]:  # runs without periodic evaluations draw none
            axes.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skip-train", action="store_true", help="evaluate existing runs only")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--runs", type=Path, default=Path("runs/results"))
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--task", choices=list(TASKS), action="append",
                        help="only this task (repeatable)")
    parser.add_argument("--config", choices=[name for names in TASKS.values() for name in names],
                        action="append", help="of the learned rows, train and score only this "
                        "config's (repeatable); the task's other learned rows are kept from "
                        "results.json")
    parser.add_argument("--set", type=_parse_override, action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a config key of every training, e.g. total_timesteps=50000")
    parser.add_argument("--ray", action="store_true",
                        help="train as Ray Tune trials (local Ray, or the cluster at RAY_ADDRESS)")
    parser.add_argument("--storage", help="with --ray: Tune's storage path (default "
                                          "RUNS/ray_results; on a cluster, shared by all nodes)")
    parser.add_argument("--num-cpus", type=int,
                        help="with --ray: CPUs of the local Ray instance (default every core)")
    args = parser.parse_args(argv)
    if args.task is None and args.config:  # the tasks of the configs asked for
        args.task = [env_id for env_id, names in TASKS.items() if set(names) & set(args.config)]
    args.out.mkdir(parents=True, exist_ok=True)
    train = not args.skip_train
    if args.ray:
        try:
            import ray.tune  # noqa: F401
        except ImportError:
            parser.error("--ray needs Ray Tune: pip install \"msenv[rllib]\"")
    if args.ray and train:
        jobs = [(name, seed) for env_id in args.task or TASKS for name in TASKS[env_id]
                if not args.config or name in args.config for seed in args.seeds]
        train_on_ray(jobs, args.runs, dict(args.set), storage=args.storage,
                     num_cpus=args.num_cpus)
        train = False  # trained: the tables are scored from the run directories
    # A run of some tasks keeps the other tasks' tables from the previous runs.
    saved = args.out / "results.json"
    tables = json.loads(saved.read_text()) if saved.is_file() else {}
    run_dirs = {}
    for env_id in args.task or TASKS:
        start = time.perf_counter()
        rows = heuristic_rows(env_id)
        run_dirs[env_id] = {}
        for config_name in TASKS[env_id]:
            if args.config and config_name not in args.config:
                rows.append(kept_row(config_name, tables.get(env_id, [])))
                continue
            row, dirs = learned_row(config_name, args.seeds, args.runs, train, dict(args.set))
            rows.append(row)
            run_dirs[env_id][config_name] = dirs
        tables[env_id] = rows
        print(f"### {env_id}\n\n{markdown(rows)}\n", f"({time.perf_counter() - start:.0f} s)")
    tables = {env_id: tables[env_id] for env_id in TASKS if env_id in tables}
    text = [f"### {env_id}\n\n{markdown(rows)}\n" for env_id, rows in tables.items()]
    (args.out / "results.md").write_text("\n".join(text))
    (args.out / "results.json").write_text(json.dumps(tables, indent=2))
    # The curves of this run's tasks: all of them in curves.png, some in a figure of their own
    # (so that a run of some tasks leaves the figure of the others).
    names = [env_id.split("/")[1].removesuffix("-v0").lower() for env_id in run_dirs]
    every_config = all(set(by_config) == set(TASKS[env_id])
                       for env_id, by_config in run_dirs.items())
    if not every_config:  # the figure of some configs: named by their algorithms too
        names += sorted({name.split("_")[0] for by_config in run_dirs.values()
                         for name in by_config})
    figure = ("curves.png" if set(run_dirs) == set(TASKS) and every_config
              else f"curves-{'-'.join(names)}.png")
    plot_curves(run_dirs, args.out / figure)
    print(f"wrote {args.out}/results.md, results.json, {figure}")


if __name__ == "__main__":
    main()
