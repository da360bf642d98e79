"""A check that the env tests share: the native vector env steps as separate single envs."""

import numpy as np
import pytest


def assert_vector_equals_singles(vector, singles, actions, seed) -> int:
    """Reset `vector` with `seed` and single env i with seed + i, step them all with
    `actions` (steps, B, ...), and assert that every observation (1e-6), reward (1e-9) and
    episode end agree, across the vector env's autoresets (NEXT_STEP: the step after an end
    resets that env and ignores its action). Returns how many episodes ended."""
    obs, _ = vector.reset(seed=seed)
    for i, env in enumerate(singles):
        np.testing.assert_allclose(obs[i], env.reset(seed=seed + i)[0], rtol=0, atol=1e-6)
    ended = np.zeros(len(singles), dtype=bool)
    episodes = 0
    for step_actions in actions:
        obs, rewards, terminated, truncated, _ = vector.step(step_actions)
        for i, env in enumerate(singles):
            if ended[i]:
                single = (env.reset()[0], 0.0, False, False)
            else:
                single = env.step(step_actions[i])[:4]
            np.testing.assert_allclose(obs[i], single[0], rtol=0, atol=1e-6)
            assert rewards[i] == pytest.approx(single[1], abs=1e-9)
            assert (terminated[i], truncated[i]) == (single[2], single[3])
        ended = terminated | truncated
        episodes += int(ended.sum())
    return episodes
