"""The single environment: the native vector environment with one body."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from msenv.envs.vector_env import MassSpringVectorEnv, _seeds
from msenv.physics.simulator import real_array
from msenv.tasks.base import check_choice


class MassSpringEnv(gym.Env):
    """A Gymnasium Env over a `MassSpringVectorEnv` of one body (the dynamics live there)."""

    metadata = {"render_modes": ["human", "rgb_array"]}

    def __init__(self, task, render_mode: str | None = None, **kwargs):
        if "max_episode_steps" in kwargs:
            raise ValueError("max_episode_steps is set by gymnasium.make's TimeLimit for a single env")
        if "num_envs" in kwargs:
            raise ValueError("num_envs is for gymnasium.make_vec(id, num_envs=B, "
                             "vectorization_mode='vector_entry_point'); a single env holds one "
                             f"body, got num_envs={kwargs['num_envs']!r}")
        if render_mode is not None:
            check_choice("render_mode", render_mode, self.metadata["render_modes"], "or None")
        frames = None if render_mode is None else "rgb_array"
        self.vector = MassSpringVectorEnv(task, num_envs=1, render_mode=frames, **kwargs)
        self._window = None
        self.task = task
        self.sim = self.vector.sim
        self.body = self.vector.body
        self.observation_layout = self.vector.observation_layout
        """name -> slice of every observation entry (see `msenv.envs.observation_layout`)"""
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.vector.metadata["render_fps"]}
        self.action_space = self.vector.single_action_space
        self.observation_space = self.vector.single_observation_space

    def reset(self, *, seed=None, options=None):
        """Start an episode; `seed` seeds the env's generator (Gymnasium's convention)."""
        if seed is not None:  # checked as the vector env checks it; numpy ints taken
            seed = _seeds(seed, 1)[0]
        super().reset(seed=seed)
        self.vector._rngs[0] = self.np_random
        obs, _ = self.vector.reset(options=options)
        if self.render_mode == "human":
            self.render()
        return obs[0], {}

    def step(self, action):
        """One control step; see the task for the reward terms in `info`."""
        action = real_array("action", action)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        vector = self.vector
        # The vector env's step without its autoreset (an ended episode is reset by the
        # caller) and without the masks of its info, which this one would drop.
        rewards, terms, terminated, truncated, unstable = vector._advance(
            action[None].astype(np.float64, copy=False))
        obs = vector._observation()
        info = {f"reward_{name}": value[0] for name, value in terms.items()}
        info["sim_unstable"] = unstable[0]
        # Whether the episode succeeds if it ends here: the time limit is TimeLimit's.
        info["is_success"] = bool(vector._success[0])
        if self.render_mode == "human":
            self.render()
        return obs[0], float(rewards[0]), bool(terminated[0]), bool(truncated[0]), info

    def __getstate__(self) -> dict:
        # A window belongs to the display it was opened on: a copy opens its own.
        state = self.__dict__.copy()
        state["_window"] = None
        return state

    def render(self):
        """(H, W, 3) uint8 frame for "rgb_array"; for "human", show it in a window."""
        if self.render_mode is None:
            return None
        frame = self.vector.render_frame(0)
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            from msenv.render.viewer import HumanWindow

            self._window = HumanWindow(title=type(self.task).__name__)
        self._window.show(frame)
        return None

    def close(self):
        """Release the renderer and close the window."""
        if self._window is not None:
            self._window.close()
            self._window = None
        self.vector.close()
