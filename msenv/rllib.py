"""RLlib adapter: msenv ids registered with RLlib, each env runner stepping one native vector env.

    import msenv.rllib
    from ray.rllib.algorithms.ppo import PPOConfig

    config = msenv.rllib.configure(PPOConfig(), "msenv/HoldHeight-v0", num_env_runners=2,
                                   num_envs_per_env_runner=32)
    algo = config.build_algo()

RLlib's new API stack builds the envs of an env runner with `gymnasium.make_vec(...,
vectorization_mode=config.gym_env_vectorize_mode)`. `configure` sets that mode to
`"vector_entry_point"`, so each runner holds one `MassSpringVectorEnv` of
`num_envs_per_env_runner` bodies stepped by one compiled call, instead of RLlib's default: a
Python loop (`SyncVectorEnv`) over as many single envs. Ray is imported here only: install it
with `pip install "msenv[rllib]"`.
"""

from __future__ import annotations

import gymnasium as gym

try:
    from ray.tune.registry import register_env
except ImportError as error:  # pragma: no cover - depends on the installed extras
    raise ImportError("msenv.rllib needs Ray's RLlib: pip install \"msenv[rllib]\"") from error

import msenv  # noqa: F401  (registers the ids with Gymnasium)

NATIVE = gym.VectorizeMode.VECTOR_ENTRY_POINT
"""the vectorization mode that gives each env runner msenv's native vector env"""
PER_ENV = gym.VectorizeMode.SYNC
"""RLlib's default: one single env per sub-env, stepped in a Python loop"""


def env_ids() -> list[str]:
    """Every msenv id registered with Gymnasium, e.g. ["msenv/HoldHeight-v0", ...]."""
    return sorted(env_id for env_id in gym.registry if env_id.startswith("msenv/"))


def make_env(env_id: str, env_config: dict):
    """The env RLlib asks for: `env_config` holds the env's keyword arguments, and "num_envs"
    when RLlib calls the vector entry point (then a native vector env of that many bodies).

    The Gymnasium id's registration adds its time limit (max_episode_steps) either way.
    """
    import msenv  # noqa: F401, F811  (an env runner's process registers the ids itself)

    kwargs = dict(env_config)
    if "num_envs" in kwargs:
        num_envs = kwargs.pop("num_envs")
        return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=NATIVE, **kwargs)
    return gym.make(env_id, **kwargs)


def register(ids=None) -> list[str]:
    """Register msenv ids (default: all of them) with RLlib's env registry, under the same
    names; returns the names. `configure` calls it; call it yourself to pass an id to RLlib
    (`config.environment("msenv/HoldHeight-v0")`) without `configure`."""
    names = env_ids() if ids is None else list(ids)
    for env_id in names:
        if env_id not in gym.registry:
            raise ValueError(f"ids must be registered msenv ids ({', '.join(env_ids())}), "
                             f"got {env_id!r}")
        register_env(env_id, lambda env_config, env_id=env_id: make_env(env_id, env_config))
    return names


def report_success(*, episode, metrics_logger, **kwargs) -> None:
    """RLlib's on_episode_end callback: logs the episode's `is_success` as the metric
    "is_success" (its mean over the iteration's episodes is the success rate)."""
    infos = episode.get_infos(-1)
    metrics_logger.log_value("is_success", float(bool(infos.get("is_success", False))),
                             reduce="mean")


def configure(config, env_id: str, *, num_env_runners: int = 2,
              num_envs_per_env_runner: int = 16, native: bool = True, env_config=None):
    """`config` (an RLlib AlgorithmConfig) set up for `env_id`: `num_env_runners` env
    runners (0: sample in the driver), each with `num_envs_per_env_runner` envs, native=True
    one native vector env (native=False: RLlib's default, that many single envs), the env's
    keyword arguments `env_config`, and `is_success` reported (`report_success`)."""
    from msenv.physics.params import check_integer
    from msenv.physics.simulator import MAX_BODIES

    num_env_runners = check_integer("num_env_runners", num_env_runners, low=0)
    num_envs_per_env_runner = check_integer("num_envs_per_env_runner", num_envs_per_env_runner,
                                            high=MAX_BODIES)
    register([env_id])
    # Every msenv action space is [-1, 1] and its step clips to it: RLlib's unsquash-and-clip
    # of each env's action would be identity work, a third of a native runner's sampling time.
    return (config
            .environment(env_id, env_config=dict(env_config or {}), normalize_actions=False,
                         clip_actions=False)
            .env_runners(num_env_runners=num_env_runners,
                         num_envs_per_env_runner=num_envs_per_env_runner,
                         gym_env_vectorize_mode=NATIVE if native else PER_ENV)
            .callbacks(on_episode_end=report_success))
