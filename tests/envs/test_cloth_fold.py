"""ClothFold (its checkers, batching and determinism: test_task_contract): the reward against a
fold made by hand, the held corners' motion and workspace, the floor holding the other half,
bad input, stability under violent driving, rendering, and room for control (the scripted fold
against random and still)."""

import gymnasium as gym
import numpy as np
import pytest

import msenv  # noqa: F401  (registers the ids)
from agents.heuristics import ClothFoldController, random_policy
from agents.rollout import first_episodes

ENV_ID = "msenv/ClothFold-v0"
HELD_OUT = range(500, 516)
"""seeds the controller's tuning did not see (it ran on 0-7)"""


def grid(x: np.ndarray, cells: int) -> np.ndarray:
    """(cells + 1, cells + 1, 3) particle (i, j) of (N, 3) positions."""
    return x.reshape(cells + 1, cells + 1, 3)


@pytest.mark.parametrize("cells", [10, 4])
def test_the_reward_of_a_fold_made_by_hand_is_its_pair_distance_and_displacement(cells):
    """The held half laid on its mirror image 1 cm up: every pair 1 cm apart, the other half
    where it lay; shifting the folded cloth 3 cm adds 1.2 x 3 cm and undoes the success."""
    env = gym.make(ENV_ID, cells=cells).unwrapped
    env.reset(seed=4)
    start = env.sim.x[0].copy()
    folded = grid(start.copy(), cells)
    half = cells // 2
    for i in range(half + 1, cells + 1):
        folded[i] = folded[cells - i] + np.array([0.0, 0.01, 0.0])
    zero = np.zeros((1, 6))
    for shift, reward, success in ((0.0, -0.01, True), (0.03, -0.01 - 1.2 * 0.03, False)):
        env.sim.x = folded.reshape(-1, 3) + np.array([shift, 0.0, 0.0])
        terms, terminated, folded_now = env.task.outcome(env.sim, zero)
        assert sum(terms.values())[0] == pytest.approx(reward, abs=1e-12)
        assert terms["pair_distance"][0] == pytest.approx(-0.01, abs=1e-12)
        assert folded_now[0] == success and not terminated[0]
    env.sim.x = start  # lying flat: every pair the distance across the fold line apart
    terms, _, folded_now = env.task.outcome(env.sim, zero)
    flat = np.mean([2 * (i - half) * 0.3 / cells for i in range(half + 1, cells + 1)])
    assert terms["pair_distance"][0] == pytest.approx(-flat, abs=1e-12)
    assert terms["displacement"][0] == 0.0 and not folded_now[0]


def test_reward_terms_sum_to_the_reward_and_the_observation_holds_the_fold_errors():
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=3)
    layout = env.unwrapped.observation_layout
    for _ in range(40):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        terms = {key: value for key, value in info.items() if key.startswith("reward_")}
        assert set(terms) == {"reward_pair_distance", "reward_displacement", "reward_unstable",
                              "reward_escaped"}
        assert sum(terms.values()) == pytest.approx(reward, abs=1e-12)
        pair, moved = obs[layout["pair_distance"]][0], obs[layout["displacement"]][0]
        assert reward == pytest.approx(-pair - 1.2 * moved, abs=1e-6)
        assert "sim_unstable" in info and "is_success" in info
        if terminated or truncated:
            break


def test_the_observation_layout_ends_with_the_fold_measures_and_the_corner_offsets():
    env = gym.make(ENV_ID).unwrapped
    layout = env.observation_layout
    assert list(layout)[-3:] == ["pair_distance", "displacement", "corner_offsets"]
    obs, _ = env.reset(seed=0)
    env.step(np.array([0.2, 0.5, -0.1, 0.3, 0.4, 0.0], dtype=np.float32))
    obs = env.step(np.zeros(6, dtype=np.float32))[0]
    x = grid(env.sim.x[0], 10)
    start = grid(env.task.starts[0], 10)
    expected = np.concatenate([start[0, 0] - x[10, 0], start[0, 10] - x[10, 10]])
    np.testing.assert_allclose(obs[layout["corner_offsets"]], expected, atol=1e-6)


def test_the_start_lies_flat_turned_and_shifted_within_the_ranges():
    env = gym.make(ENV_ID).unwrapped
    for seed in range(8):
        env.reset(seed=seed)
        x = grid(env.sim.x[0], 10)
        assert np.abs(x[..., 1]).max() == 0.0 and np.abs(env.sim.v).max() == 0.0
        edge = x[10, 0] - x[0, 0]  # along the fold direction, 0.3 m
        assert np.linalg.norm(edge) == pytest.approx(0.3, rel=1e-12)
        assert abs(np.arctan2(-edge[2], edge[0])) <= 0.25
        assert np.abs(x.reshape(-1, 3).mean(axis=0)[[0, 2]]).max() <= 0.05


@pytest.mark.parametrize("integrator", ["semi-implicit", "implicit"])
def test_the_held_corners_move_at_the_commanded_velocities(integrator):
    env = gym.make(ENV_ID, max_speed=0.4, integrator=integrator).unwrapped
    env.reset(seed=0)
    held = env.task.held
    control_dt = env.vector.control_dt
    for action in ([0.3, 0.5, 1.0, -1.0, 0.25, -0.7], [-0.5, 0.1, 0.0, 0.0, 1.0, 0.5]):
        start = env.sim.x[0, held].copy()
        env.step(np.array(action, dtype=np.float32))
        commanded = 0.4 * np.array(action, dtype=np.float32).astype(np.float64).reshape(2, 3)
        np.testing.assert_allclose(env.sim.x[0, held] - start, commanded * control_dt,
                                   rtol=0, atol=1e-9)


def test_the_workspace_keeps_the_corners_above_the_floor_and_in_reach():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    low, high = env.task.workspace
    held = env.task.held
    env.step(np.array([0.0, -1.0, 0.0, 0.0, -1.0, 0.0], dtype=np.float32))  # into the floor
    assert env.sim.x[0, held, 1].min() == 0.0
    for _ in range(60):  # 1.2 s at 0.5 m/s: out to the walls
        env.step(np.array([1.0, 1.0, -1.0, 1.0, 1.0, 1.0], dtype=np.float32))
        corners = env.sim.x[0, held]
        assert (low - 1e-12 <= corners).all() and (corners <= high + 1e-12).all()
    np.testing.assert_allclose(env.sim.x[0, held], [[high[0], high[1], low[2]], high],
                               atol=1e-12)


def test_the_floors_friction_holds_the_other_half_during_the_fold():
    def displacement(friction):
        vector = gym.make_vec(ENV_ID, num_envs=4, vectorization_mode="vector_entry_point")
        vector.sim.update_params(friction=friction)
        obs, _ = vector.reset(seed=list(HELD_OUT[:4]))
        controller, moved = ClothFoldController(), 0.0
        for _ in range(100):
            obs = vector.step(controller(obs))[0]
            moved = max(moved, obs[:, vector.observation_layout["displacement"]].max())
        return moved

    held = displacement(0.5)  # PhysicsParams' default, the env's
    assert held < 0.01
    assert displacement(0.0) > 3 * held


@pytest.mark.parametrize("kwargs, name", [
    (dict(side=2.0), "side"), (dict(cells=1), "cells"), (dict(cells=7), "cells must be an even"),
    (dict(max_speed=0.0), "max_speed"), (dict(max_yaw=-0.1), "max_yaw"),
    (dict(max_shift=0.5), "max_shift"), (dict(tolerance=0.0), "tolerance"),
    (dict(displacement_tolerance=np.inf), "displacement_tolerance"),
    (dict(distance_weight=np.nan), "distance_weight"),
    (dict(displacement_weight=-1.0), "displacement_weight"), (dict(body="four_cubes"), "body"),
    (dict(size=2.0), "body, resolution, size"), (dict(action_mode="force"), "action_mode")])
def test_bad_arguments_raise_value_errors_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make(ENV_ID, **kwargs)


def test_bad_actions_raise_value_errors():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(6,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="actions must be finite"):
        env.step(np.array([0.0, np.inf, 0.0, 0.0, 0.0, 0.0]))


def test_violent_driving_never_flags_the_cloth_unstable():
    # Random and bang-bang actions, and square waves (half-periods of 1 to 12 steps) along x,
    # along y, and pulling the corners apart and together along the edge.
    halves = np.arange(1, 13)
    num_envs = 16 + 3 * halves.size
    vector = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                          max_episode_steps=250)
    vector.reset(seed=0)
    rng = np.random.default_rng(0)
    axes = np.array([[1.0, 0.0, 0.0] * 2] * halves.size + [[0.0, 1.0, 0.0] * 2] * halves.size
                    + [[1.0, 1.0, -1.0, -1.0, 1.0, 1.0]] * halves.size)
    periods = np.concatenate([halves] * 3)
    for t in range(250):
        actions = np.empty((num_envs, 6))
        actions[:16] = rng.uniform(-1, 1, (16, 6))
        actions[:8] = np.sign(actions[:8])
        actions[16:] = np.where((t // periods) % 2 == 0, 1.0, -1.0)[:, None] * axes
        _, _, terminated, _, infos = vector.step(actions)
        assert not infos["sim_unstable"].any() and not terminated.any()


def test_rendering_a_cloth_returns_frames():
    env = gym.make(ENV_ID, render_mode="rgb_array", render_width=64, render_height=48)
    env.reset(seed=0)
    env.step(np.array([0.0, 0.5, 0.0, 0.0, 0.5, 0.0], dtype=np.float32))
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert frame.min() < frame.max()  # something is drawn
    env.close()


def test_the_scripted_fold_succeeds_and_random_and_still_actions_do_not():
    results = {}
    for name, policy in [("controller", ClothFoldController()), ("random", random_policy(6)),
                         ("still", lambda obs: np.zeros((len(obs), 6)))]:
        results[name] = first_episodes(policy, HELD_OUT, ENV_ID)[:2]
    returns, success = results["controller"]
    assert success.all()
    for name in ("random", "still"):
        assert not results[name][1].any()
        assert returns.mean() > results[name][0].mean() + 8


@pytest.mark.parametrize("kwargs", [dict(side=0.25), dict(side=0.4, cells=6), dict(cells=14)])
def test_the_scripted_fold_reads_the_cloths_size_from_the_observation(kwargs):
    side = kwargs.get("side", 0.3)
    layout = gym.make(ENV_ID, **kwargs).unwrapped.observation_layout
    controller = ClothFoldController(side=side, lift=0.4 * side, layout=layout)
    _, success, _ = first_episodes(controller, HELD_OUT[:4], ENV_ID, **kwargs)
    assert success.all()
