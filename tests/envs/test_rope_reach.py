"""RopeReach and the driven-particle actuator (checkers, batching, determinism:
test_task_contract): reward terms, the driven end's exact motion and workspace, bad input, stability under violent
driving, rendering, and room for control (the scripted controller against random and still)."""

import gymnasium as gym
import numpy as np
import pytest

import msenv  # noqa: F401  (registers the ids)
from agents.heuristics import RopeReachController, random_policy
from agents.rollout import first_episodes
from msenv.actuators import DrivenActuator
from msenv.physics import Body

ENV_ID = "msenv/RopeReach-v0"
HELD_OUT = range(500, 516)
"""seeds the controller's tuning did not see (it ran on 0-31)"""


def test_reward_terms_sum_to_the_reward_and_the_reward_is_minus_the_distance():
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=3)
    layout = env.unwrapped.observation_layout
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        terms = {key: value for key, value in info.items() if key.startswith("reward_")}
        assert set(terms) == {"reward_distance", "reward_unstable", "reward_escaped"}
        assert sum(terms.values()) == pytest.approx(reward, abs=1e-12)
        offset = obs[layout["target_offset"]].astype(np.float64)
        assert reward == pytest.approx(-np.linalg.norm(offset), abs=1e-6)
        assert "sim_unstable" in info and "is_success" in info
        if terminated or truncated:
            break


def test_the_observation_layout_ends_with_the_target_and_its_offset():
    env = gym.make(ENV_ID).unwrapped
    layout = env.observation_layout
    assert list(layout)[-2:] == ["target", "target_offset"]
    obs, _ = env.reset(seed=0)
    target = env.task.targets[0]
    np.testing.assert_allclose(obs[layout["target"]], target, atol=1e-6)
    np.testing.assert_allclose(obs[layout["target_offset"]], target - env.sim.x[0, -1],
                               atol=1e-6)
    assert (env.task.TARGET_LOW <= target).all() and (target <= env.task.TARGET_HIGH).all()


@pytest.mark.parametrize("integrator", ["semi-implicit", "implicit"])
def test_the_driven_end_moves_at_the_commanded_velocity(integrator):
    env = gym.make(ENV_ID, max_speed=0.8, integrator=integrator).unwrapped
    env.reset(seed=0)
    control_dt = env.vector.control_dt
    for action in ([0.3, -0.5, 1.0], [-1.0, 0.25, -0.7], [0.0, 0.0, 0.0]):
        start = env.sim.x[0, 0].copy()
        env.step(np.array(action, dtype=np.float32))
        commanded = 0.8 * np.array(action, dtype=np.float32).astype(np.float64)
        np.testing.assert_allclose(env.sim.x[0, 0] - start, commanded * control_dt,
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(env.sim.v[0, 0], commanded, rtol=0, atol=1e-12)


def test_the_workspace_stops_the_driven_end_at_its_wall():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    low, high = env.task.workspace
    for _ in range(60):  # 1.2 s at 1 m/s: past the top and the +x and -z walls
        env.step(np.array([1.0, 1.0, -1.0], dtype=np.float32))
        held = env.sim.x[0, 0]
        assert (low - 1e-12 <= held).all() and (held <= high + 1e-12).all()
    np.testing.assert_allclose(env.sim.x[0, 0], [high[0], high[1], low[2]], atol=1e-12)
    start = env.sim.x[0, 0].copy()
    env.step(np.array([-1.0, 0.0, 1.0], dtype=np.float32))  # back in from the walls
    np.testing.assert_allclose(env.sim.x[0, 0] - start, [-0.02, 0.0, 0.02], atol=1e-9)


def test_bad_actions_give_the_same_errors_as_the_other_modes():
    for env_id in (ENV_ID, "msenv/HoldHeight-v0"):
        env = gym.make(env_id)
        env.reset(seed=0)
        with pytest.raises(ValueError, match=r"action must have shape \(3,\)"):
            env.step(np.zeros(4))
        with pytest.raises(ValueError, match="actions must be finite"):
            env.step(np.array([0.0, np.nan, 0.0]))
    vector = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    vector.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 3\)"):
        vector.step(np.zeros((2, 4)))


@pytest.mark.parametrize("kwargs, name", [
    (dict(length=2.0), "length"), (dict(segments=1), "segments"),
    (dict(max_speed=0.0), "max_speed"), (dict(tolerance=-1.0), "tolerance"),
    (dict(distance_weight=np.nan), "distance_weight"), (dict(body="four_cubes"), "body"),
    (dict(size=2.0), "body, resolution, size"), (dict(action_mode="force"), "action_mode")])
def test_bad_arguments_raise_value_errors_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make(ENV_ID, **kwargs)


def test_the_driven_actuator_checks_its_particles_and_arguments():
    rope = Body.rope(0.5, 4)
    actuator = DrivenActuator([0], 1.0, 0.02, ([-1, -1, -1], [1, 1, 1]))
    with pytest.raises(ValueError, match="particles must be pinned"):
        actuator.check(rope)
    with pytest.raises(ValueError, match="particles must be indices"):
        DrivenActuator([7], 1.0, 0.02, ([-1, -1, -1], [1, 1, 1])).check(rope.with_pinned([0]))
    actuator.check(rope.with_pinned([0]))
    with pytest.raises(ValueError, match="max_speed"):
        DrivenActuator([0], -1.0, 0.02, ([-1, -1, -1], [1, 1, 1]))
    with pytest.raises(ValueError, match="workspace"):
        DrivenActuator([0], 1.0, 0.02, ([1, -1, -1], [1, 1, 1]))
    with pytest.raises(ValueError, match="workspace"):
        DrivenActuator([0], 1.0, 0.02, [[0, 0, 0]])


def test_violent_driving_never_flags_the_rope_unstable():
    # Random actions, and square waves on x and on the diagonal near the swing's resonance
    # (half-periods of 1 to 12 steps): the free end whips fastest there.
    halves = np.arange(1, 13)
    num_envs = 8 + 2 * halves.size
    vector = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                          max_episode_steps=250, tolerance=1e-9)  # no early success
    vector.reset(seed=0)
    rng = np.random.default_rng(0)
    axes = np.array([[1.0, 0.0, 0.0]] * halves.size + [[1.0, 1.0, 0.0]] * halves.size)
    periods = np.concatenate([halves, halves])
    for t in range(250):
        actions = np.empty((num_envs, 3))
        actions[:8] = rng.uniform(-1, 1, (8, 3))
        actions[8:] = np.where((t // periods) % 2 == 0, 1.0, -1.0)[:, None] * axes
        _, _, terminated, _, infos = vector.step(actions)
        assert not infos["sim_unstable"].any() and not terminated.any()


def test_rendering_a_rope_returns_frames():
    env = gym.make(ENV_ID, render_mode="rgb_array", render_width=64, render_height=48)
    env.reset(seed=0)
    env.step(np.array([0.5, 0.0, 0.0], dtype=np.float32))
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert frame.min() < frame.max()  # something is drawn
    env.close()


def test_frames_mark_the_target_point():
    from msenv.render import Renderer
    from msenv.render.renderer import TARGET

    env = gym.make(ENV_ID, render_mode="rgb_array", render_width=96, render_height=96)
    env.reset(seed=3)
    task = env.unwrapped.task
    assert env.unwrapped.task.render_guides(0).keys() == {"target_point"}
    np.testing.assert_array_equal(task.render_guides(0)["target_point"], task.targets[0])
    frame = env.render()
    plain = Renderer(env.unwrapped.body, width=96, height=96).render(env.unwrapped.sim.x[0])
    marked = np.abs(frame.astype(float) - 255 * np.array(TARGET)).max(axis=-1) < 50
    assert marked.sum() > 5 and not (np.abs(plain.astype(float) - 255 * np.array(TARGET))
                                     .max(axis=-1) < 50).any()
    env.close()


def test_the_scripted_controller_beats_random_and_still_actions():
    returns = {}
    for name, policy in [("controller", RopeReachController()), ("random", random_policy(3)),
                         ("still", lambda obs: np.zeros((len(obs), 3)))]:
        returns[name], success, _ = first_episodes(policy, HELD_OUT, ENV_ID)
        if name == "controller":
            assert success.mean() >= 0.9
    assert returns["controller"].mean() > returns["still"].mean() + 30
    assert returns["controller"].mean() > returns["random"].mean() + 30
