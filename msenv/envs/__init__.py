"""Gymnasium environments: the generic single and native vector env, and one factory per id."""

from __future__ import annotations

import inspect

from msenv.envs.env import MassSpringEnv
from msenv.envs.vector_env import MassSpringVectorEnv
from msenv.tasks import HoldHeight, SoftLanding

__all__ = ["MassSpringEnv", "MassSpringVectorEnv", "make_soft_landing", "make_hold_height",
           "make_soft_landing_vector", "make_hold_height_vector"]


def _split(task_class, kwargs: dict):
    """Separate a task's own keyword arguments from the environment's."""
    names = set(inspect.signature(task_class.__init__).parameters) - {"self"}
    task_kwargs = {key: kwargs.pop(key) for key in list(kwargs) if key in names}
    return task_class(**task_kwargs), kwargs


def make_soft_landing(**kwargs) -> MassSpringEnv:
    """msenv/SoftLanding-v0; its full description is `msenv.tasks.SoftLanding`'s docstring."""
    task, env_kwargs = _split(SoftLanding, kwargs)
    return MassSpringEnv(task, **env_kwargs)


def make_soft_landing_vector(num_envs: int = 1, **kwargs) -> MassSpringVectorEnv:
    """msenv/SoftLanding-v0 natively batched over `num_envs` bodies."""
    task, env_kwargs = _split(SoftLanding, kwargs)
    return MassSpringVectorEnv(task, num_envs=num_envs, **env_kwargs)


def make_hold_height(**kwargs) -> MassSpringEnv:
    """msenv/HoldHeight-v0; its full description is `msenv.tasks.HoldHeight`'s docstring."""
    task, env_kwargs = _split(HoldHeight, kwargs)
    return MassSpringEnv(task, **env_kwargs)


def make_hold_height_vector(num_envs: int = 1, **kwargs) -> MassSpringVectorEnv:
    """msenv/HoldHeight-v0 natively batched over `num_envs` bodies."""
    task, env_kwargs = _split(HoldHeight, kwargs)
    return MassSpringVectorEnv(task, num_envs=num_envs, **env_kwargs)
