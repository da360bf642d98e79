"""Gymnasium's RecordVideo works on msenv's rgb_array frames (with the `video` extra)."""

import gymnasium as gym
import pytest

import msenv  # noqa: F401

pytest.importorskip("moviepy")


def test_record_video_writes_an_episode(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = gym.make("msenv/HoldHeight-v0", render_mode="rgb_array", render_width=96,
                   render_height=96)
    env = RecordVideo(env, video_folder=str(tmp_path / "videos"), episode_trigger=lambda episode: True,
                      disable_logger=True)
    env.reset(seed=0)
    for _ in range(10):
        env.step(env.action_space.sample())
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0
