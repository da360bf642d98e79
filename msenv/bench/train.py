"""Train section: PPO training steps per second, learner included, over three SB3 VecEnvs.

The same PPO (MlpPolicy, device="cpu", the same hyperparameters and seed) on n_envs copies of
msenv/HoldHeight-v0 behind SB3's DummyVecEnv (a Python loop over `gymnasium.make` envs),
SubprocVecEnv (one process per env, forkserver) and msenv.sb3.make_vec_env (the native batched
env behind one adapter). Each figure: timesteps of `model.learn(n)` over its wall time, after a
warm-up `learn` of one rollout (first-call costs outside the timing); median of repeats, the
three taking turns repeat by repeat. The learner runs on one torch thread (see `run`).
"""

from __future__ import annotations

import contextlib

from msenv.bench.envs import ENV_ID, make_single, preload_forkserver
from msenv.bench.timing import enter, interleaved

N_ENVS = 8
N_STEPS = 64  # per env and rollout: a rollout is N_ENVS * N_STEPS = 512 timesteps
TORCH_THREADS = 1
HYPERPARAMETERS = dict(n_steps=N_STEPS, batch_size=128, n_epochs=4, learning_rate=3e-4,
                       gamma=0.99, policy_kwargs=dict(net_arch=[64, 64]))


def _vec_env(kind: str, n_envs: int):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from msenv.sb3 import make_vec_env

    if kind == "DummyVecEnv":
        return DummyVecEnv([make_single for _ in range(n_envs)])
    if kind == "SubprocVecEnv":
        return SubprocVecEnv([make_single for _ in range(n_envs)], start_method="forkserver")
    return make_vec_env(ENV_ID, n_envs)


def train_runner(kind: str, n_envs: int, rollouts: int):
    """(run, work, close): PPO.learn over `rollouts` rollouts (learner updates included)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger

    torch.manual_seed(0)
    env = _vec_env(kind, n_envs)
    try:
        model = PPO("MlpPolicy", env, device="cpu", seed=0, verbose=0, **HYPERPARAMETERS)
        # A logger that writes nothing: without one, every learn() makes a /tmp/SB3-<time>.
        model.set_logger(Logger(None, []))
        model.learn(n_envs * N_STEPS)  # warm-up: first rollout, first update
    except BaseException:
        env.close()
        raise
    timesteps = rollouts * n_envs * N_STEPS
    return (lambda: model.learn(timesteps, reset_num_timesteps=False)), timesteps, env.close


def train_rates(kinds, n_envs: int, rollouts: int, repeats: int) -> dict[str, float]:
    """Timesteps/s of each kind, the kinds taking turns repeat by repeat (median of repeats)."""
    with contextlib.ExitStack() as stack:
        runners = {kind: enter(stack, train_runner(kind, n_envs, rollouts)) for kind in kinds}
        return interleaved(runners, repeats, 0.0)


def run(quick: bool = False) -> list[dict]:
    """All rows of the train section."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError:
        return [dict(section="train", name="PPO training",
                     note="stable-baselines3 / torch not installed (pip install 'msenv[train]')")]
    import torch

    preload_forkserver()
    rollouts, repeats = (1, 3) if quick else (4, 5)
    kinds = ("DummyVecEnv", "SubprocVecEnv", "msenv.sb3.make_vec_env")
    threads = torch.get_num_threads()
    # One learner thread: on a 2-core machine a [64, 64] MLP gains nothing from a second torch
    # thread, and its spinning threads fight the env processes (and any other load) for cores.
    torch.set_num_threads(TORCH_THREADS)
    try:
        rates = train_rates(kinds, N_ENVS, rollouts, repeats)
    finally:
        torch.set_num_threads(threads)
    hyper = ", ".join(f"{k}={v}" for k, v in HYPERPARAMETERS.items() if k != "policy_kwargs")
    rows = []
    for kind in kinds:
        row = dict(section="train", name=f"PPO MlpPolicy [64, 64], {kind}", num_envs=N_ENVS,
                   timesteps_per_learn=rollouts * N_ENVS * N_STEPS,
                   train_steps_per_s=rates[kind])
        if kind != kinds[-1]:
            row["msenv_over_this"] = rates[kinds[-1]] / rates[kind]
        row["note"] = f"device=cpu, {TORCH_THREADS} torch thread, {hyper}"
        rows.append(row)
    return rows
