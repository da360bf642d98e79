"""Gymnasium environments: the generic single and native vector env, and one factory per id.

Each id's factories take the env's keyword arguments and its task's, by name: their
signatures (`help(msenv.envs.make_hold_height)`, `inspect.signature`) list every one with its
default, and their docstrings are the task's, whose Arguments section is the full table.
"""

from __future__ import annotations

import inspect

from msenv.envs.env import MassSpringEnv
from msenv.envs.vector_env import (ENV_ARGUMENTS, MassSpringVectorEnv, arguments_table,
                                   observation_layout)
from msenv.tasks import (Carrier, ClothFold, HoldHeight, Jumper, Pusher, RopeReach, SoftLanding,
                         Walker)

TASKS = {"soft_landing": SoftLanding, "hold_height": HoldHeight, "walker": Walker,
         "jumper": Jumper, "carrier": Carrier, "pusher": Pusher, "rope_reach": RopeReach,
         "cloth_fold": ClothFold}
"""factory name (make_<name>, make_<name>_vector) -> task class"""

__all__ = ["MassSpringEnv", "MassSpringVectorEnv", "observation_layout", "env_parameters",
           "TASKS"] + [f"make_{name}{kind}" for name in TASKS for kind in ("", "_vector")]


def env_parameters(task_class) -> list[inspect.Parameter]:
    """The keyword-only parameters of an env of `task_class`: the task's own, then the env's
    (physics, actions, rendering), each with its default."""
    task = [p for p in inspect.signature(task_class.__init__).parameters.values()
            if p.name != "self"]
    env = [p for p in inspect.signature(MassSpringVectorEnv.__init__).parameters.values()
           if p.name not in ("self", "task", "num_envs", "max_episode_steps")]
    # The task's own defaults of env arguments (its robot, its physics) replace the env's.
    env = [p.replace(default=task_class.env_defaults[p.name]) if p.name in task_class.env_defaults
           else p for p in env]
    return [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in task + env]


def _factories(task_class):
    """The single-env and vector-env entry points of one task, with explicit signatures."""
    task_names = set(inspect.signature(task_class.__init__).parameters) - {"self"}
    parameters = env_parameters(task_class)
    allowed = {p.name for p in parameters}

    def split(kwargs: dict):
        unknown = sorted(set(kwargs) - allowed - {"num_envs", "max_episode_steps"})
        if unknown:
            raise TypeError(f"{task_class.__name__} env got an unexpected keyword argument "
                            f"{unknown[0]!r} (see help(msenv.envs.make_*) for the allowed ones)")
        task_kwargs = {key: kwargs.pop(key) for key in list(kwargs) if key in task_names}
        return task_class(**task_kwargs), {**task_class.env_defaults, **kwargs}

    def make(**kwargs) -> MassSpringEnv:
        task, env_kwargs = split(kwargs)
        return MassSpringEnv(task, **env_kwargs)

    def make_vector(num_envs: int = 1, **kwargs) -> MassSpringVectorEnv:
        task, env_kwargs = split(kwargs)
        return MassSpringVectorEnv(task, num_envs=num_envs, **env_kwargs)

    make.__signature__ = inspect.Signature(parameters, return_annotation=MassSpringEnv)
    count = inspect.Parameter("num_envs", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=1,
                              annotation=int)
    limit = inspect.Parameter("max_episode_steps", inspect.Parameter.KEYWORD_ONLY, default=None,
                              annotation="int | None")
    make_vector.__signature__ = inspect.Signature([count] + parameters + [limit],
                                                  return_annotation=MassSpringVectorEnv)
    env_table = arguments_table(parameters[len(task_names):], ENV_ARGUMENTS)
    doc = inspect.cleandoc(task_class.__doc__)
    make.__doc__ = make_vector.__doc__ = (
        f"{doc}\n\nThe env's own keyword arguments (every task's):\n\n{env_table}\n")
    return make, make_vector


for _name, _task_class in TASKS.items():
    for _function, _suffix in zip(_factories(_task_class), ("", "_vector")):
        _function.__name__ = _function.__qualname__ = f"make_{_name}{_suffix}"
        globals()[_function.__name__] = _function
