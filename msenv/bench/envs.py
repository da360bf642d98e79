"""Envs section: environment steps per second, single env against native and Gymnasium vectors.

All with msenv/HoldHeight-v0's defaults (dt 2 ms, 10 substeps per control step, force actions on
the body, episodes of 250 steps that end and reset inside the timing). The random actions are
sampled before the timing; the timing is of `step` (and the single env's `reset` at episode
ends) only. Rows:

- `gymnasium.make` single env, with its default wrappers (TimeLimit, OrderEnforcing,
  PassiveEnvChecker), stepped and reset from Python; SoftLanding's too, for reference;
- the native vector env (`gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`):
  B bodies in one Simulator call per step;
- Gymnasium's SyncVectorEnv over B single envs (one process, a Python loop);
- Gymnasium's AsyncVectorEnv over B single envs, one process each (forkserver).

A native row also gives the physics ceiling: env steps/s of `Simulator.step(10)` alone at the
same B, what the env would reach with no Python around the physics. Figures compared with each
other (native, its ceiling, Sync and Async at the same B) are measured interleaved, repeat by
repeat; each is the median of its repeats.

Then the tasks of TASK_TARGETS (the robots Walker, Jumper, Carrier, Pusher with random muscle
actions; RopeReach with random driven-end velocities), each with its defaults: its single env,
its native vector env and SyncVectorEnv at B = 1024 (16 quick), interleaved.
"""

from __future__ import annotations

import contextlib
import os

import numpy as np

from msenv.bench.timing import enter, interleaved

ENV_ID = "msenv/HoldHeight-v0"
SOFT_ID = "msenv/SoftLanding-v0"  # its single env is timed too, for reference
SINGLE_TARGET = 20_000.0  # env steps/s of the single env via gymnasium.make
NATIVE_TARGET = (1024, 1_000_000.0)  # env steps/s of the native vector env at this B
SYNC_RATIO_TARGET = 100.0  # native over SyncVectorEnv at the same B
TASK_TARGETS = {
    "msenv/Walker-v0": 300_000.0, "msenv/Jumper-v0": 300_000.0,
    "msenv/Carrier-v0": 100_000.0, "msenv/Pusher-v0": 100_000.0,  # two bodies in contact
    "msenv/RopeReach-v0": None,  # no target of its own: only native over Sync (50x)
    "msenv/ClothFold-v0": None,  # likewise (121 particles, 20 substeps of 1 ms: physics-bound)
}
"""env steps/s of each task's native vector env at B = TASK_BATCH (None: no target)"""
TASK_BATCH = 1024
QUICK_TASK_BATCH = 16
TASK_SYNC_RATIO_TARGET = 50.0  # each robot task's native env over SyncVectorEnv at TASK_BATCH
TASK_SINGLE_TARGET = 10_000.0  # env steps/s of each robot task's single env via gymnasium.make


def preload_forkserver() -> None:
    """Have the forkserver import msenv (and SB3's worker) once, so workers start in ~0.1 s.

    Takes effect only before this process's forkserver starts; both envs and train call it.
    """
    import multiprocessing

    multiprocessing.set_forkserver_preload(
        ["msenv.bench.envs", "stable_baselines3.common.vec_env.subproc_vec_env"])


def make_single(env_id: str = ENV_ID):
    """The single env as `gymnasium.make` gives it (module level: picklable for processes)."""
    import gymnasium as gym

    import msenv  # noqa: F401  (registers the ids)

    return gym.make(env_id)


def _actions(space, steps: int, num_envs: int | None, seed: int = 0) -> np.ndarray:
    """(steps, [B,] A) uniform random actions in the Box, drawn before any timing."""
    rng = np.random.default_rng(seed)
    shape = (steps,) + (() if num_envs is None else (num_envs,)) + space.shape
    return rng.uniform(space.low.min(), space.high.max(), shape).astype(space.dtype)


def single_runner(steps: int, env_id: str = ENV_ID):
    """(run, work, close) of `gymnasium.make(env_id)`: reset at episode ends, inside the timing."""
    env = make_single(env_id)
    env.reset(seed=0)
    actions = _actions(env.action_space, steps, None)
    for action in actions[:20]:  # warm-up: first-step checks and caches
        env.step(action)

    def run():
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()

    return run, steps, env.close


def vector_runner(env, steps: int):
    """(run, work, close) of a Gymnasium VectorEnv, autoresetting inside the timing."""
    env.reset(seed=0)
    actions = _actions(env.single_action_space, steps, env.num_envs)
    for action in actions[:2]:
        env.step(action)

    def run():
        for action in actions:
            env.step(action)

    return run, steps * env.num_envs, env.close


def native_env(num_envs: int, env_id: str = ENV_ID):
    import gymnasium as gym

    import msenv  # noqa: F401

    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")


def task_rows(quick: bool = False) -> list[dict]:
    """The tasks of TASK_TARGETS side by side: each one's single env, native vector env and
    SyncVectorEnv at the same B (TASK_BATCH; QUICK_TASK_BATCH when quick), the three
    interleaved."""
    import functools

    import gymnasium as gym
    from gymnasium.vector import SyncVectorEnv

    # Quick: a smoke run of every row (the contact scenes step at a few thousand a second).
    repeats = 3 if quick else 5
    num_envs = QUICK_TASK_BATCH if quick else TASK_BATCH
    rows = []
    for env_id, target in TASK_TARGETS.items():
        # A repeat of the native env spans an episode (the spec's max_episode_steps; the
        # batch's envs start together): Carrier's batch steps at about half its first steps'
        # rate mid-episode, where its envs' bodies have moved apart (a chunk of envs evaluates
        # every pair that any of its envs has near), so a shorter repeat would time the start.
        # A single env's step costs no more later in an episode, so SyncVectorEnv's shorter
        # repeats, from the episodes' start, do not flatter the ratio.
        steps = 20 if quick else max(gym.spec(env_id).max_episode_steps,
                                     _steps_for(num_envs, quick))
        maker = functools.partial(make_single, env_id)
        with contextlib.ExitStack() as stack:
            runners = {"single": enter(stack, single_runner(300 if quick else 3000, env_id)),
                       "native": enter(stack, vector_runner(native_env(num_envs, env_id), steps)),
                       "sync": enter(stack, vector_runner(
                           SyncVectorEnv([maker for _ in range(num_envs)]), max(3, steps // 16)))}
            rates = interleaved(runners, repeats, 0.0)
        ratio = rates["native"] / rates["sync"]
        row = dict(section="envs", name=f"{env_id}: gymnasium.make single env", num_envs=1,
                   processes=1, env_steps_per_s=rates["single"])
        if target is not None:  # the robot tasks' targets
            row.update(target=f">= {TASK_SINGLE_TARGET:,.0f} steps/s",
                       met="yes" if rates["single"] >= TASK_SINGLE_TARGET else "no")
        rows.append(row)
        row = dict(section="envs", name=f"{env_id}: native vector env", num_envs=num_envs,
                   processes=1, env_steps_per_s=rates["native"],
                   ratio_to_single=rates["native"] / rates["single"])
        if num_envs == TASK_BATCH and target is not None:
            row["target"] = f">= {target:,.0f} steps/s"
            row["met"] = "yes" if rates["native"] >= target else "no"
        rows.append(row)
        rows.append(dict(section="envs", name=f"{env_id}: Gymnasium SyncVectorEnv",
                         num_envs=num_envs, processes=1, env_steps_per_s=rates["sync"],
                         native_over_this=ratio, target=f"native >= {TASK_SYNC_RATIO_TARGET:g}x",
                         met="yes" if ratio >= TASK_SYNC_RATIO_TARGET else "no"))
    return rows


def physics_runner(num_envs: int, params, substeps: int, steps: int):
    """(run, work, close): `Simulator.step(substeps, forces)` alone on B cubes on the floor,
    with the env's physics parameters and one upward force per body, as the env passes it."""
    from msenv.physics import Body, Simulator

    sim = Simulator(Body.cube(), params, num_envs=num_envs)
    forces = np.zeros((num_envs, 1, 3))
    forces[..., 1] = 1.0
    sim.step(substeps, forces=forces)

    def run():
        sim.reset()
        for _ in range(steps):
            sim.step(substeps, forces=forces)

    return run, steps * num_envs, lambda: None


def _steps_for(num_envs: int, quick: bool) -> int:
    """Control steps per repeat: about 100k env steps (10k quick), at least 6 steps: long
    enough (0.1 s at B = 1024) that a burst of outside load does not take a whole repeat."""
    total = 10_000 if quick else 100_000
    return max(6, total // num_envs)


def run(quick: bool = False) -> list[dict]:
    """All rows of the envs section."""
    from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

    preload_forkserver()
    repeats = 3 if quick else 5
    native_sizes = (2, 16, 64, 1024) if quick else (2, 16, 64, 1024, 4096)
    sync_sizes = (64,) if quick else (64, 1024)
    async_sizes = (2,) if quick else (2, 16)
    cores = os.cpu_count() or 1

    with contextlib.ExitStack() as stack:
        steps = 4000 if quick else 20000
        runners = {"single": enter(stack, single_runner(steps)),
                   "soft": enter(stack, single_runner(steps, SOFT_ID))}
        rates = interleaved(runners, repeats, 0.0)
    single = rates["single"]
    rows = [dict(section="envs", name="gymnasium.make single env (default wrappers)",
                 num_envs=1, processes=1, env_steps_per_s=single,
                 target=f">= {SINGLE_TARGET:,.0f} steps/s",
                 met="yes" if single >= SINGLE_TARGET else "no"),
            dict(section="envs", name=f"gymnasium.make single env, {SOFT_ID}",
                 num_envs=1, processes=1, env_steps_per_s=rates["soft"],
                 note="stiffness actions; its reward reads cell volumes and speeds")]
    native_rows, other_rows = [], []
    for num_envs in native_sizes:
        steps = _steps_for(num_envs, quick)
        with contextlib.ExitStack() as stack:  # every env closed, even if one fails to start
            env = native_env(num_envs)
            runners = {"native": enter(stack, vector_runner(env, steps)),
                       "physics": enter(stack, physics_runner(
                           num_envs, env.unwrapped.sim.params, env.unwrapped.substeps, steps))}
            if num_envs in sync_sizes:
                sync = SyncVectorEnv([make_single for _ in range(num_envs)])
                runners["sync"] = enter(stack, vector_runner(sync, max(6, steps // 8)))
            if num_envs in async_sizes:
                workers = AsyncVectorEnv([make_single for _ in range(num_envs)],
                                         context="forkserver")
                runners["async"] = enter(stack, vector_runner(workers, max(50, steps // 8)))
            rates = interleaved(runners, repeats, 0.0)  # native, physics, Sync, Async in turns
        rate = rates["native"]
        row = dict(section="envs", name="native vector env (make_vec, vector_entry_point)",
                   num_envs=num_envs, processes=1, env_steps_per_s=rate,
                   physics_only_steps_per_s=rates["physics"],
                   physics_share=rate / rates["physics"], ratio_to_single=rate / single)
        if num_envs == NATIVE_TARGET[0]:
            row["target"] = f">= {NATIVE_TARGET[1]:,.0f} steps/s"
            row["met"] = "yes" if rate >= NATIVE_TARGET[1] else "no"
        native_rows.append(row)
        if "sync" in rates:
            ratio = rate / rates["sync"]
            other_rows.append(dict(
                section="envs", name="Gymnasium SyncVectorEnv over gymnasium.make",
                num_envs=num_envs, processes=1, env_steps_per_s=rates["sync"],
                ratio_to_single=rates["sync"] / single, native_over_this=ratio,
                target=f"native >= {SYNC_RATIO_TARGET:g}x",
                met="yes" if ratio >= SYNC_RATIO_TARGET else "no"))
        if "async" in rates:
            note = f"{num_envs} worker processes on {cores} cores"
            if num_envs == max(async_sizes) and num_envs > cores:
                note += "; larger B only oversubscribes the cores further"
            other_rows.append(dict(
                section="envs", name="Gymnasium AsyncVectorEnv over gymnasium.make",
                num_envs=num_envs, processes=num_envs, env_steps_per_s=rates["async"],
                ratio_to_single=rates["async"] / single, native_over_this=rate / rates["async"],
                note=note))
    other_rows.sort(key=lambda r: ("Async" in r["name"], r["num_envs"]))
    return rows + native_rows + other_rows + task_rows(quick)
