"""Every registered env passes the checkers, is deterministic, and its vector env is exact."""

import copy
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import msenv  # noqa: F401  (registers the ids)
from tests.envs.vector_checks import assert_vector_equals_singles

IDS = ["msenv/SoftLanding-v0", "msenv/HoldHeight-v0"]
MODES = ["stiffness", "force"]
CASES = [(env_id, mode) for env_id in IDS for mode in MODES]


@pytest.mark.parametrize("env_id, mode", CASES)
def test_gymnasium_check_env_passes_without_warnings(env_id, mode):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id, action_mode=mode).unwrapped)


@pytest.mark.parametrize("env_id", IDS)
def test_body_force_mode_and_four_cubes_pass_check_env(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id, action_mode="force", force_mode="body",
                           body="four_cubes").unwrapped)


@pytest.mark.parametrize("env_id, mode", CASES)
def test_stable_baselines3_check_env_passes(env_id, mode):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(gym.make(env_id, action_mode=mode), warn=True)


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    trajectory = [obs]
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        trajectory.append(obs)
        if terminated or truncated:
            obs, _ = env.reset()
            trajectory.append(obs)
    return np.array(trajectory)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_and_actions_give_the_same_trajectory(env_id):
    env = gym.make(env_id)
    actions = np.random.default_rng(0).uniform(-1, 1, (60,) + env.action_space.shape)
    first = rollout(env, 7, actions)
    again = rollout(gym.make(env_id), 7, actions)
    other = rollout(env, 8, actions)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first[0], other[0])


@pytest.mark.parametrize("env_id, mode", CASES)
def test_vector_env_equals_single_envs_across_autoresets(env_id, mode):
    num_envs, steps, seed = 3, 300, 11  # past the 250-step time limit
    vector = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                          action_mode=mode)
    singles = [gym.make(env_id, action_mode=mode) for _ in range(num_envs)]
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (steps, num_envs) + singles[0].action_space.shape)
    assert assert_vector_equals_singles(vector, singles, actions, seed) >= num_envs


@pytest.mark.parametrize("env_id, mode", CASES)
def test_reward_terms_sum_to_the_reward_and_observations_stay_in_space(env_id, mode):
    env = gym.make(env_id, action_mode=mode)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        terms = [value for key, value in info.items() if key.startswith("reward_")]
        assert len(terms) >= 2
        assert sum(terms) == pytest.approx(reward, abs=1e-12)
        assert "sim_unstable" in info and "is_success" in info
        if terminated or truncated:
            obs, _ = env.reset()


def test_vector_infos_carry_reward_terms_and_success_masks():
    vector = gym.make_vec("msenv/HoldHeight-v0", num_envs=4, vectorization_mode="vector_entry_point")
    vector.reset(seed=0)
    _, rewards, _, _, infos = vector.step(vector.action_space.sample())
    total = sum(value for key, value in infos.items() if key.startswith("reward_"))
    np.testing.assert_allclose(total, rewards, atol=1e-12)
    assert infos["_is_success"].shape == (4,) and not infos["_is_success"].any()


def test_a_steps_returned_arrays_are_not_changed_by_the_next_step():
    vector = gym.make_vec("msenv/HoldHeight-v0", num_envs=2, vectorization_mode="vector_entry_point",
                          max_episode_steps=2)
    vector.reset(seed=0)
    actions = np.zeros(vector.action_space.shape, dtype=np.float32)
    vector.step(actions)
    ended = vector.step(actions)  # the time limit: both envs end here
    kept = copy.deepcopy(ended)
    vector.step(actions)  # their autoreset
    for got, expected in zip(ended, kept):
        for key in (expected if isinstance(expected, dict) else [None]):
            np.testing.assert_array_equal(got if key is None else got[key],
                                          expected if key is None else expected[key], err_msg=key)
    assert ended[4]["_is_success"].all()


def test_make_without_importing_msenv_first():
    code = ("import gymnasium as gym; env = gym.make('msenv:msenv/HoldHeight-v0'); "
            "print(env.reset(seed=0)[0].shape)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert out.stdout.strip() == "(59,)"


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(body="sphere"), "body"), (dict(resolution=0), "resolution"),
        (dict(mass=-1.0), "mass"), (dict(k_face=-5.0), "k_face"), (dict(dt=0.0), "dt"),
        (dict(damping=-1.0), "damping"), (dict(drag=-1.0), "drag"),
        (dict(substeps=0), "substeps"), (dict(integrator="leapfrog"), "integrator"),
        (dict(action_mode="torque"), "action_mode"), (dict(force_mode="joint"), "force_mode"),
        (dict(stiffness_range=(10.0, 1.0)), "stiffness_range"),
        (dict(mass_range=(-1.0, 2.0)), "mass_range"),
        (dict(stiffness_scale_range=(2.0, 1.0)), "stiffness_scale_range"),
        (dict(max_force=0.0), "max_force"), (dict(render_mode="window"), "render_mode"),
        (dict(drop_height_range=(2.0, 1.0)), "drop_height_range"),
    ],
)
def test_invalid_arguments_are_named_at_construction(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("msenv/SoftLanding-v0", **kwargs)


def test_hold_height_rejects_a_bad_target_range():
    with pytest.raises(ValueError, match="target_range"):
        gym.make("msenv/HoldHeight-v0", target_range=(3.0, 1.0))


def test_an_unstable_simulation_terminates_with_a_penalty_and_finite_observations():
    env = gym.make("msenv/SoftLanding-v0", k_regular=1e7, k_face=1e7, k_diagonal=1e7,
                   action_mode="force")
    env.reset(seed=0)
    obs, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    assert info["sim_unstable"] and terminated
    assert info["reward_unstable"] < 0 and reward <= info["reward_unstable"]
    assert np.isfinite(obs).all() and env.observation_space.contains(obs)
    assert not info["is_success"]


def test_leaving_the_arena_ends_the_episode_as_a_failure_with_a_penalty():
    # Full upward force lifts the body out of a small arena; that must cost, not pay.
    env = gym.make("msenv/HoldHeight-v0", arena_size=2.5)
    env.reset(seed=0)
    for _ in range(250):
        obs, reward, terminated, truncated, info = env.step(np.array([0.0, 1.0, 0.0]))
        if terminated or truncated:
            break
    assert terminated and not info["is_success"]
    assert info["reward_escaped"] == -10.0 and reward <= -10.0
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("env_id", ["msenv/HoldHeight-v0", "msenv/Jumper-v0"])
def test_actions_outside_the_box_act_as_its_nearest_bound(env_id):
    runs = []
    for scale in (1.0, 5.0):
        env = gym.make(env_id).unwrapped
        env.reset(seed=3)
        size = env.action_space.shape[0]
        action = scale * np.where(np.arange(size) % 2 == 0, 1.0, -1.0)
        action[0] = 0.25  # inside the box: as it is
        runs.append([env.step(action)[:2] for _ in range(5)])
    for (obs, reward), (obs_out, reward_out) in zip(*runs):
        np.testing.assert_array_equal(obs, obs_out)
        assert reward == reward_out


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_leaving_the_arena_along_any_axis_ends_the_episode(axis):
    env = gym.make("msenv/HoldHeight-v0", arena_size=1.0, target_range=(0.5, 0.9)).unwrapped
    env.reset(seed=0)
    state = env.sim.x.copy()
    state[..., axis] += 1.5 if axis == 1 else -1.5  # the centroid 1.0 m past the edge
    env.sim.x = state
    _, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    assert terminated and info["reward_escaped"] == -10.0 and reward <= -10.0


def test_the_env_judges_every_combination_of_its_ends_as_documented():
    # The compiled judgement against its rules in numpy, over every combination of an
    # unstable body, a centroid out of the arena along each axis, the task's termination and
    # success, and the time limit (reached, not reached, none).
    from msenv.envs.vector_env import _judge

    grid = np.array(np.meshgrid(*[[0, 1]] * 7, indexing="ij")).reshape(7, -1).astype(bool)
    unstable, out_x, out_y, out_z, task_end, task_success, late = grid
    b = unstable.size
    centroid = np.where(np.array([out_x, out_y, out_z]), -25.0, 19.0)
    for max_steps in (-1, 5):
        elapsed = np.where(late, 4, 3).astype(np.int64)
        terms, ends = np.empty((2, b)), np.empty((3, b), dtype=bool)
        _judge(centroid, unstable, 20.0, task_end, task_success, elapsed, max_steps, terms, ends)
        escaped = out_x | out_y | out_z
        failed = unstable | escaped
        assert (elapsed == np.where(late, 5, 4)).all()
        np.testing.assert_array_equal(terms[0], np.where(unstable, -10.0, 0.0))
        np.testing.assert_array_equal(terms[1], np.where(escaped & ~unstable, -10.0, 0.0))
        np.testing.assert_array_equal(ends[0], task_end | failed)
        reached = late if max_steps == 5 else np.zeros(b, dtype=bool)
        np.testing.assert_array_equal(ends[1], reached & ~(task_end | failed))
        np.testing.assert_array_equal(ends[2], task_success & ~failed)


def test_domain_randomization_draws_mass_and_stiffness_per_episode():
    env = gym.make("msenv/HoldHeight-v0", mass_range=(0.5, 2.0), stiffness_scale_range=(0.5, 2.0))
    masses, stiffness = set(), set()
    for seed in range(5):
        env.reset(seed=seed)
        masses.add(float(env.unwrapped.sim.mass[0]))
        stiffness.add(float(env.unwrapped.sim.stiffness[0, 0]))
        assert 0.5 <= env.unwrapped.sim.mass[0] <= 2.0
    assert len(masses) == 5 and len(stiffness) == 5


def test_stiffness_action_maps_log_linearly_onto_the_range():
    env = gym.make("msenv/SoftLanding-v0", stiffness_range=(100.0, 10000.0))
    env.reset(seed=0)
    env.step(np.array([-1.0, 0.0, 1.0]))
    np.testing.assert_allclose(env.unwrapped.sim.stiffness[0], [100.0, 1000.0, 10000.0])


def test_hold_height_force_mode_lifts_the_body():
    env = gym.make("msenv/HoldHeight-v0")
    env.reset(seed=0)
    start = env.unwrapped.sim.centroid()[0, 1]
    for _ in range(25):  # full upward force: 2 g per particle, net 1 g up, for 0.5 s
        env.step(np.array([0.0, 1.0, 0.0]))
    # g t^2 / 2 less a little drag (0.1 N s/m per particle)
    assert env.unwrapped.sim.centroid()[0, 1] - start == pytest.approx(9.81 * 0.5**2 / 2, rel=0.03)


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_rendering_passes_check_env(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    assert env.metadata["render_fps"] == 50


def test_vector_env_renders_one_frame_per_env():
    vector = gym.make_vec("msenv/SoftLanding-v0", num_envs=2, vectorization_mode="vector_entry_point",
                          render_mode="rgb_array", render_width=160, render_height=120)
    vector.reset(seed=0)
    frames = vector.render()
    assert len(frames) == 2 and frames[0].shape == (120, 160, 3)


def test_hold_height_stiffness_targets_are_reachable_on_the_floor():
    env = gym.make("msenv/HoldHeight-v0", action_mode="stiffness")
    low, high = env.unwrapped.task.range
    heights = []
    for action in (-1.0, 1.0):
        env.reset(seed=0)
        for _ in range(200):
            env.step(np.full(3, action))
        heights.append(env.unwrapped.sim.centroid()[0, 1])
    assert heights[0] <= low + 0.05 and heights[1] >= high


def test_human_render_mode_shows_frames_headless():
    import matplotlib

    matplotlib.use("Agg")
    env = gym.make("msenv/HoldHeight-v0", render_mode="human", render_width=96, render_height=96)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    image = env.unwrapped._window._image.get_array()
    assert image.shape == (96, 96, 3)
    env.close()


@pytest.mark.parametrize("task", ["SoftLanding", "HoldHeight", "Walker", "Jumper", "Carrier",
                                  "Pusher", "RopeReach", "ClothFold"])
def test_task_docstrings_follow_gymnasiums_format(task):
    import msenv.tasks

    doc = getattr(msenv.tasks, task).__doc__
    for heading in ("Description", "Action Space", "Observation Space", "Rewards",
                    "Starting State", "Episode End", "Arguments", "Version History"):
        assert f"## {heading}" in doc, heading


@pytest.mark.parametrize("env_id", IDS)
def test_vector_infos_have_the_keys_and_masks_that_sync_vector_env_gives(env_id):
    native = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point",
                          max_episode_steps=4)
    sync = gym.make_vec(env_id, num_envs=3, vectorization_mode="sync", max_episode_steps=4)
    native.reset(seed=0)
    sync.reset(seed=0)
    actions = np.zeros(native.action_space.shape, dtype=np.float32)
    for step in range(6):  # through an end (step 3) and the autoreset step after it (4)
        _, _, _, _, mine = native.step(actions)
        _, _, _, _, theirs = sync.step(actions)
        # The env's own keys (an imported package may wrap TimeLimit to add some of its own).
        theirs = {k: v for k, v in theirs.items()
                  if k.lstrip("_").startswith(("reward_", "sim_unstable", "is_success"))}
        # Sync drops a key when no env stepped (all reset): the native env keeps it, masked.
        assert set(theirs) <= set(mine) and any(k.startswith("_reward_") for k in mine)
        for key in mine:
            if key.startswith("_") and key != "_is_success":
                expected = theirs.get(key, np.zeros(3, dtype=bool))
                np.testing.assert_array_equal(mine[key], expected, err_msg=f"{key} {step}")
        assert mine["_sim_unstable"].all() == (step != 4)


@pytest.mark.parametrize("env_id", IDS)
def test_the_observation_layout_names_every_entry(env_id):
    env = gym.make(env_id, body="four_cubes").unwrapped
    layout = env.vector.observation_layout
    size = env.observation_space.shape[0]
    covered = np.zeros(size, dtype=int)
    for part in layout.values():
        covered[part] += 1
    assert (covered == 1).all()  # every entry named exactly once
    obs, _ = env.reset(seed=1)
    sim = env.sim
    np.testing.assert_allclose(obs[layout["centroid"]], sim.centroid()[0], rtol=1e-6)
    np.testing.assert_allclose(obs[layout["positions"]].reshape(-1, 3),
                               sim.x[0] - sim.centroid()[0], atol=1e-6)
    for name in env.task.extra_names:
        assert layout[name].stop - layout[name].start == 1
    assert list(layout)[-len(env.task.extra_names):] == list(env.task.extra_names)


def test_hold_height_frames_show_the_target_height():
    env = gym.make("msenv/HoldHeight-v0", render_mode="rgb_array", render_width=96,
                   render_height=96)
    env.reset(seed=0)
    guides = env.unwrapped.task.render_guides(0)
    assert guides == {"target_height": pytest.approx(env.unwrapped.task.targets[0])}
    from msenv.render import Renderer

    renderer = Renderer(env.unwrapped.body, width=96, height=96)
    plain = renderer.render(env.unwrapped.sim.x[0])
    assert not np.array_equal(env.render(), plain)  # the env's frame has the target on it


@pytest.mark.parametrize("body", ["two_cubes", "row_of_four", "tower_of_three", "slab_of_nine",
                                  "voxels"])
@pytest.mark.parametrize("env_id", IDS)
def test_every_body_preset_and_a_voxel_mask_make_an_env(env_id, body):
    mask = np.zeros((3, 2, 2), dtype=bool)
    mask[:, 0, :] = True
    mask[1, 1, 1] = True  # an L-shaped robot-like body
    env = gym.make(env_id, body=mask if body == "voxels" else body, size=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    n = env.unwrapped.body.num_particles
    assert env.observation_space.shape == (6 + 6 * n + 3 + 2,)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and np.isfinite(reward)


@pytest.mark.parametrize("body, match", [
    ("pyramid", "body must be one of 'cube', 'four_cubes', 'two_cubes'"),
    (np.zeros((2, 2, 2), dtype=bool), "at least one filled cell"),
    (np.ones((2, 2)), "voxel mask"),
    (np.full((1, 1, 1), 0.5), "voxel mask"),
])
def test_bad_bodies_are_named(body, match):
    with pytest.raises(ValueError, match=match):
        gym.make("msenv/HoldHeight-v0", body=body)
    with pytest.raises(ValueError, match="resolution must be 1"):
        gym.make("msenv/HoldHeight-v0", body="two_cubes", resolution=2)
