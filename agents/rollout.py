"""Batched first-episode rollouts on the public API: what every score in agents/ comes from."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import msenv  # noqa: F401  (registers the ids)


def first_episodes(policy, seeds, env_id: str, **kwargs):
    """Returns (E,), successes (E,) and lengths (E,) of the first episode of one env per seed.

    All E envs step together in msenv's native vector env; env i is seeded seeds[i].
    policy: maps (E, D) observations to (E, A) actions.
    """
    venv = gym.make_vec(env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point",
                        **kwargs)
    obs, _ = venv.reset(seed=list(seeds))
    returns = np.zeros(len(seeds))
    lengths = np.zeros(len(seeds), dtype=np.int64)
    done = np.zeros(len(seeds), dtype=bool)
    success = np.zeros(len(seeds), dtype=bool)
    while not done.all():
        obs, rewards, terminated, truncated, infos = venv.step(policy(obs))
        returns += rewards * ~done
        lengths += ~done
        success |= infos["is_success"] & ~done
        done |= terminated | truncated
    venv.close()
    return returns, success, lengths
