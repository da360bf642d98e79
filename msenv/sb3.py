"""stable-baselines3 adapter: a batched SB3 `VecEnv` over msenv's native vector env.

SB3 does not accept Gymnasium's `VectorEnv`, and resets an ended env within the same step
(the final observation goes into `infos[i]["terminal_observation"]`), where the native env
uses Gymnasium's NEXT_STEP autoreset. This adapter converts, without copying the dynamics.
"""

from __future__ import annotations

import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnv
except ImportError as error:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "msenv.sb3 needs stable-baselines3: pip install 'msenv[train]'"
    ) from error

import gymnasium as gym

__all__ = ["MsenvVecEnv", "make_vec_env"]


class MsenvVecEnv(VecEnv):
    """An SB3 VecEnv over a `MassSpringVectorEnv` (all B bodies stepped in one call)."""

    def __init__(self, vector_env):
        self.venv = vector_env
        super().__init__(vector_env.num_envs, vector_env.single_observation_space,
                         vector_env.single_action_space)
        self.render_mode = vector_env.render_mode
        self._seeds = None
        self._actions = None

    def reset(self):
        """Reset every env; returns (B, obs) observations (seeded once after `seed`)."""
        # set_options' options, the same for every env: the native env takes one dict.
        options = [o for o in self._options if o]
        if options and (len(options) < self.num_envs
                        or not all(_same_options(o, options[0]) for o in options[1:])):
            self._reset_options()  # dropped: the next reset is a plain one
            raise ValueError("set_options: msenv's envs share one reset, so every env must "
                             "get the same options (these are dropped)")
        obs, _ = self.venv.reset(seed=self._seeds, options=options[0] if options else None)
        self._seeds = None
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        info_list = [
            {key: value[i] for key, value in infos.items()
             if not key.startswith("_") and (key != "is_success" or dones[i])}
            for i in range(self.num_envs)
        ]
        if dones.any():
            ended = np.flatnonzero(dones)
            for i in ended:
                info_list[i]["terminal_observation"] = obs[i].copy()
                info_list[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            # SB3 resets within the step: start the ended envs' next episodes now.
            obs, _ = self.venv.reset(options={"reset_mask": dones})
            for i in ended:
                self.reset_infos[i] = {}
        return obs, rewards.astype(np.float32), dones, info_list

    def seed(self, seed=None):
        """Seed the next reset: env i gets seed + i."""
        if seed is None:
            return [None] * self.num_envs
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def close(self):
        self.venv.close()

    def get_images(self):
        """One (H, W, 3) uint8 frame per env."""
        return [self.venv.render_frame(i) for i in range(self.num_envs)]

    def _targets(self, indices):
        return list(range(self.num_envs)) if indices is None else list(
            [indices] if isinstance(indices, int) else indices)

    def get_attr(self, attr_name, indices=None):
        """The attribute of the shared vector env, once per requested index."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._targets(indices)]

    def set_attr(self, attr_name, value, indices=None):
        """Set an attribute of the shared vector env (all envs share it)."""
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        """Call a method of the shared vector env once (it acts on every env: `reset`
        resets them all); its result once per requested index."""
        targets = self._targets(indices)
        if not targets:
            return []
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in targets]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._targets(indices)]


def _same_options(first: dict, second: dict) -> bool:
    """Whether two options dicts are equal, arrays compared by value."""
    return first.keys() == second.keys() and all(
        np.array_equal(first[key], second[key]) for key in first)


def make_vec_env(env_id: str, num_envs: int = 1, **kwargs) -> MsenvVecEnv:
    """An SB3 VecEnv of `num_envs` bodies of the registered msenv id, natively batched."""
    import msenv  # noqa: F401  (registers the ids)

    vector_env = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                              **kwargs)
    return MsenvVecEnv(vector_env)
