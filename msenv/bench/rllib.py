"""RLlib section: env steps per second that RLlib's env runners sample, native vector env or not.

`msenv-bench rllib` (not part of `all`: it starts a local Ray instance, and needs
`pip install "msenv[rllib]"`). PPO's env runners on msenv/HoldHeight-v0 (RLlib's default
[256, 256] policy network, explore=True), each with n_envs envs, either msenv's native vector
env (`msenv.rllib.configure`, gym_env_vectorize_mode "vector_entry_point": n_envs bodies in one
Simulator call, sampled by msenv's `VectorEnvRunner`) or RLlib's default vectorization at the
same number of envs (RLlib's own runner over a SyncVectorEnv of n_envs `gymnasium.make` envs),
at 64 and 256 envs per runner. Each figure: env steps that `EnvRunner.sample` returns,
over the wall time of one call on every runner at once as the driver sees it (remote calls,
Ray's transfer of the episodes included), with 1 and with 2 env runners. The two algorithms
stay up side by side (the runners ask Ray for no CPUs, so that both fit) and take turns repeat
by repeat; each figure is the median of its repeats.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time

from msenv.bench.envs import ENV_ID
from msenv.bench.timing import interleaved

RUNNERS = (1, 2)
ENVS_PER_RUNNER = (64, 256)
TARGET = 10.0
"""native over RLlib's default vectorization, at the same number of envs per runner"""


def _sample(runner, num_timesteps: int) -> int:
    """Env steps of one `sample` call of an env runner (the episodes' chunks, summed)."""
    import torch

    # Asking for no CPUs, a runner gets no OMP_NUM_THREADS from Ray, and torch would take every
    # core in each runner: one thread, as in a runner of one CPU, for either kind of runner
    # (set in the thread that samples: OpenMP's thread count is per thread).
    torch.set_num_threads(1)
    episodes = runner.sample(num_timesteps=num_timesteps, explore=True)
    return sum(len(episode) for episode in episodes)


def _algorithm(native: bool, n_envs: int, runners: int):
    from ray.rllib.algorithms.ppo import PPOConfig

    import msenv.rllib

    config = msenv.rllib.configure(PPOConfig(), ENV_ID, num_env_runners=runners,
                                   num_envs_per_env_runner=n_envs, native=native)
    return config.env_runners(num_cpus_per_env_runner=0).debugging(seed=0).build_algo()


def sample_runner(algo, runners: int, num_timesteps: int):
    """(run, work): one sample call of num_timesteps on each of the first `runners` runners."""
    ids = list(range(1, runners + 1))
    call = functools.partial(_sample, num_timesteps=num_timesteps)
    steps = sum(algo.env_runner_group.foreach_env_runner(call, local_env_runner=False,
                                                         remote_worker_ids=ids))
    # Each call samples whole vector steps: its work is what the warm-up call returned.
    return (lambda: algo.env_runner_group.foreach_env_runner(
        call, local_env_runner=False, remote_worker_ids=ids)), float(steps)


def run(quick: bool = False) -> list[dict]:
    """All rows of the rllib section."""
    try:
        import ray
        import ray.rllib  # noqa: F401
        import torch
    except ImportError:
        return [dict(section="rllib", name="RLlib sampling",
                     note="Ray's RLlib not installed (pip install 'msenv[rllib]')")]
    env_counts, steps_per_env, repeats, min_seconds = (
        ((16,), 16, 3, 0.2) if quick else (ENVS_PER_RUNNER, 64, 5, 1.0))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
    rates, seconds = {}, {}
    try:
        for n_envs in env_counts:  # one pair of algorithms up at a time
            with contextlib.ExitStack() as stack:
                algos = {}
                for native in (True, False):
                    algos[native] = _algorithm(native, n_envs, max(RUNNERS))
                    stack.callback(algos[native].stop)
                start = time.perf_counter()
                runners = {(native, count): sample_runner(algo, count, n_envs * steps_per_env)
                           for native, algo in algos.items() for count in RUNNERS}
                for key, rate in interleaved(runners, repeats, min_seconds).items():
                    rates[(n_envs, *key)] = rate
                seconds[n_envs] = time.perf_counter() - start
    finally:
        torch.set_num_threads(threads)
        if started:
            ray.shutdown()
    rows = []
    for n_envs in env_counts:
        for count in RUNNERS:
            for native in (True, False):
                name = ("native vector env (VectorEnvRunner)" if native
                        else "RLlib default: SyncVectorEnv over gymnasium.make")
                rate = rates[n_envs, native, count]
                row = dict(section="rllib", name=f"RLlib PPO env runners, {name}",
                           env_runners=count, envs_per_runner=n_envs, env_steps_per_s=rate)
                if native:
                    row["native_over_default"] = rate / rates[n_envs, False, count]
                    row["target"] = TARGET
                row["note"] = (f"sample(num_timesteps={n_envs * steps_per_env}) per runner, "
                               f"explore=True, median of {repeats}")
                rows.append(row)
        rows[-1]["note"] += f"; {seconds[n_envs]:.0f} s of sampling at {n_envs} envs"
    return rows
