"""Controllers without learning, on the public API: the baselines that agents must beat."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np

import msenv  # noqa: F401  (registers the ids)

# Observation layout of the msenv envs (see MassSpringVectorEnv): centroid velocity at 3:6,
# then the task's extras last; SoftLanding's extras are (lowest_height, payload_load).
_CENTROID_VY = 4
_LOWEST_HEIGHT = -2


def landing_schedule(obs: np.ndarray, press=0.0, rebound=-1.0, air=1.0, rest=-1.0) -> np.ndarray:
    """SoftLanding stiffness actions (B, 3) from observations (B, D): a scripted schedule.

    REGULAR and FACE springs stay at their softest; the DIAGONAL springs, which carry the
    payload, are stiff in the air, nominal while the body compresses, softest while it
    rebounds (so the stored energy is not given back as a bounce) and soft at rest.
    """
    vy = obs[:, _CENTROID_VY]
    touching = obs[:, _LOWEST_HEIGHT] <= 0.005
    diagonal = np.where(~touching, air, np.where(vy < -0.05, press, np.where(vy > 0.02, rebound, rest)))
    actions = np.full((len(obs), 3), -1.0)
    actions[:, 2] = diagonal
    return actions


def episode_returns(policy, seeds, env_id="msenv/SoftLanding-v0", **kwargs):
    """First-episode returns (E,) and successes (E,) of `policy` on one env per seed, batched.

    policy: maps (E, D) observations to (E, A) actions.
    """
    venv = gym.make_vec(env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point",
                        **kwargs)
    obs, _ = venv.reset(seed=list(seeds))
    returns = np.zeros(len(seeds))
    done = np.zeros(len(seeds), dtype=bool)
    success = np.zeros(len(seeds), dtype=bool)
    while not done.all():
        obs, rewards, terminated, truncated, infos = venv.step(policy(obs))
        returns += rewards * ~done
        success |= infos["is_success"] & ~done
        done |= terminated | truncated
    return returns, success


def best_constant_stiffness(seeds, levels=5, **kwargs):
    """Grid search over constant stiffness actions: the best (3,) action and its mean return."""
    grid = np.array(list(itertools.product(np.linspace(-1.0, 1.0, levels), repeat=3)))
    repeated = np.repeat(grid, len(seeds), axis=0)
    returns, _ = episode_returns(lambda obs: repeated, list(seeds) * len(grid), **kwargs)
    means = returns.reshape(len(grid), len(seeds)).mean(axis=1)
    best = int(np.argmax(means))
    return grid[best], float(means[best])
