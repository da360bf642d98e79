"""The muscle tasks (Walker, Jumper, Carrier, Pusher; their checkers, batching and determinism:
test_task_contract): reward terms, bad input, room for control, and a task of one's own from the public classes."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import msenv  # noqa: F401  (registers the ids)
from agents.heuristics import jump_pulse, muscles_at_rest, periodic_gait, random_policy
from agents.rollout import first_episodes

IDS = ["msenv/Walker-v0", "msenv/Jumper-v0", "msenv/Carrier-v0", "msenv/Pusher-v0"]
BOX_IDS = ["msenv/Carrier-v0", "msenv/Pusher-v0"]
HELD_OUT = range(500, 508)
"""seeds none of the searches saw (they ran on 0-7)"""


@pytest.mark.parametrize("env_id", IDS)
def test_reward_terms_sum_to_the_reward_and_observations_stay_in_space(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=3)
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        terms = [value for key, value in info.items() if key.startswith("reward_")]
        assert len(terms) >= 4
        assert sum(terms) == pytest.approx(reward, abs=1e-12)
        assert "sim_unstable" in info and "is_success" in info


@pytest.mark.parametrize("env_id", IDS)
def test_the_observation_layout_ends_with_the_actuation_the_last_action(env_id):
    env = gym.make(env_id).unwrapped
    layout = env.observation_layout
    env.reset(seed=0)
    action = np.linspace(-1, 1, env.action_space.shape[0]).astype(np.float32)
    obs, *_ = env.step(action)
    np.testing.assert_allclose(obs[layout["actuation"]], action, atol=1e-7)
    assert list(layout)[-1] == "actuation"


def test_walker_rewards_the_distance_walked():
    env = gym.make("msenv/Walker-v0", ctrl_weight=0.0)
    env.reset(seed=0)
    start = env.unwrapped.sim.centroid()[0, 0]
    total = 0.0
    gait = periodic_gait("msenv/Walker-v0")
    obs = np.zeros((1, 1))
    for _ in range(100):
        total += env.step(gait(obs)[0])[1]
    walked = env.unwrapped.sim.centroid()[0, 0] - start
    assert walked > 1.0
    assert total == pytest.approx(walked, rel=1e-9)


def test_jumper_pays_only_for_new_heights():
    env = gym.make("msenv/Jumper-v0", drift_weight=0.0)
    env.reset(seed=0)
    pulse = jump_pulse()
    start = env.unwrapped.task.start_height[0]
    peak, total, obs = -np.inf, 0.0, np.zeros((1, 1))
    for _ in range(150):
        _, reward, _, _, info = env.step(pulse(obs)[0])
        total += reward
        peak = max(peak, env.unwrapped.sim.centroid()[0, 1])
        assert reward >= 0.0  # coming down costs nothing
    assert total == pytest.approx(10.0 * (peak - start), rel=1e-9)
    assert peak - start > 1.0 and info["is_success"]


# Held-out means measured (random, rest, tuned): Walker -0.36, -0.00, 8.77; Jumper -2.87,
# -0.11, 14.84 (gait) and 15.21 (pulse); Carrier -4.68, -0.00, 4.54 (each carries the box
# some way, then drops it: no success); Pusher -0.84, -0.00, 2.20.
@pytest.mark.parametrize("env_id, heuristic, margin, succeed", [
    ("msenv/Walker-v0", "gait", 5.0, True), ("msenv/Jumper-v0", "gait", 5.0, True),
    ("msenv/Jumper-v0", "pulse", 5.0, True), ("msenv/Carrier-v0", "gait", 2.0, False),
    ("msenv/Pusher-v0", "gait", 1.5, True)])
def test_the_tuned_open_loop_controller_scores_clearly_above_random_and_rest(env_id, heuristic,
                                                                            margin, succeed):
    size = gym.make(env_id).action_space.shape[0]
    policy = jump_pulse() if heuristic == "pulse" else periodic_gait(env_id)
    tuned, tuned_success, _ = first_episodes(policy, HELD_OUT, env_id)
    floor = max(first_episodes(random_policy(size), HELD_OUT, env_id)[0].mean(),
                first_episodes(muscles_at_rest(size), HELD_OUT, env_id)[0].mean())
    assert tuned.mean() > floor + margin
    if succeed:
        assert tuned_success.all()


@pytest.mark.parametrize("env_id", IDS)
def test_a_body_without_muscles_is_named(env_id):
    with pytest.raises(ValueError, match="body must have actuated cells"):
        gym.make(env_id, body="cube")
    with pytest.raises(ValueError, match="body must have actuated cells"):
        gym.make(env_id, body=np.ones((2, 1, 1), dtype=bool))


@pytest.mark.parametrize("actuated, match", [
    (np.ones((2, 2, 2), dtype=bool), "actuated must be a bool array of the mask's shape"),
    (np.full((3, 1, 1), 0.5), "actuated must be"),
    (np.array([[[True]], [[True]], [[True]]]), "only filled cells"),
])
def test_an_actuated_mask_that_does_not_match_the_voxels_is_named(actuated, match):
    body = np.array([[[True]], [[False]], [[True]]])
    with pytest.raises(ValueError, match=match):
        gym.make("msenv/Walker-v0", body=body, actuated=actuated)
    with pytest.raises(ValueError, match="actuated is for a voxel-mask body"):
        gym.make("msenv/Walker-v0", actuated=np.ones((3, 2, 1), dtype=bool))


@pytest.mark.parametrize("env_id", IDS)
def test_only_the_muscle_mode_is_allowed(env_id):
    with pytest.raises(ValueError, match="action_mode must be one of 'muscle'"):
        gym.make(env_id, action_mode="force")
    with pytest.raises(ValueError, match="action_mode must be one of 'stiffness', 'force'"):
        gym.make("msenv/HoldHeight-v0", action_mode="muscle")


def test_a_robot_of_ones_own_is_given_by_body_and_actuated():
    mask = np.zeros((4, 2, 1), dtype=bool)
    mask[:, 1] = True
    mask[[0, 3], 0] = True
    muscles = mask.copy()
    muscles[1:3, 1] = False  # a passive back between two muscular legs
    env = gym.make("msenv/Walker-v0", body=mask, actuated=muscles, size=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    assert env.action_space.shape == (4,)
    assert env.unwrapped.body.num_particles == 28  # 5 x 2 x 2 of the back, 2 x 2 x 2 of the feet


@pytest.mark.parametrize("kwargs, name", [
    (dict(ctrl_weight=-1.0), "ctrl_weight"), (dict(success_distance=0.0), "success_distance"),
    (dict(start_noise=0.5), "start_noise"), (dict(muscle_strength=1.0), "muscle_strength"),
])
def test_bad_walker_arguments_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("msenv/Walker-v0", **kwargs)


@pytest.mark.parametrize("kwargs, name", [
    (dict(height_weight=np.nan), "height_weight"), (dict(drift_weight=-1.0), "drift_weight"),
    (dict(success_height=0.0), "success_height"),
])
def test_bad_jumper_arguments_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("msenv/Jumper-v0", **kwargs)


# ------------------------------------------------------------------ the box tasks
@pytest.mark.parametrize("env_id", BOX_IDS)
def test_the_box_is_a_second_body_observed_relative_to_the_robot(env_id):
    env = gym.make(env_id).unwrapped
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
    task, sim, layout = env.task, env.sim, env.observation_layout
    assert env.body.num_components == 2 and task.box_particles.size == 8
    robot = sim.x[0, task.robot_particles].mean(axis=0)
    box = sim.x[0, task.box_particles].mean(axis=0)
    np.testing.assert_allclose(obs[layout["box_position"]], box - robot, atol=1e-5)
    velocity = sim.v[0, task.box_particles].mean(axis=0) - sim.v[0, task.robot_particles].mean(0)
    np.testing.assert_allclose(obs[layout["box_velocity"]], velocity, atol=1e-5)


def test_the_carrier_box_rests_on_a_robot_at_rest():
    env = gym.make("msenv/Carrier-v0", start_noise=0.0)
    env.reset(seed=0)
    task, sim = env.unwrapped.task, env.unwrapped.sim
    start = task.box_centroid(sim)[0].copy()
    for _ in range(250):
        _, _, terminated, _, _ = env.step(np.zeros(5, dtype=np.float32))
        assert not terminated
    # It settles on the robot's back, which sags under it (legs 1 m tall, springs 200 N/m).
    box, robot = task.box_centroid(sim)[0], task.robot_centroid(sim)[0]
    np.testing.assert_allclose(box[[0, 2]], start[[0, 2]], atol=0.05)
    assert start[1] - 0.25 < box[1] < start[1] and box[1] > robot[1] + 1.0
    assert np.abs(sim.v[0]).max() < 0.05


def test_dropping_the_carrier_box_ends_the_episode_with_a_penalty():
    env = gym.make("msenv/Carrier-v0")
    env.reset(seed=0)
    sim, task = env.unwrapped.sim, env.unwrapped.task
    x = sim.x.copy()
    x[0, task.box_particles] += [0.0, -2.0, 2.0]  # beside the robot, on the floor
    sim.x = x
    _, reward, terminated, _, info = env.step(np.zeros(5, dtype=np.float32))
    assert terminated and not info["is_success"]
    assert info["reward_fall"] == -5.0 and reward < -4.9


def test_the_pusher_pays_for_closing_in_and_charges_for_falling_behind():
    env = gym.make("msenv/Pusher-v0", box_distance=1.0)
    env.reset(seed=0)
    sim, task = env.unwrapped.sim, env.unwrapped.task
    x = sim.x.copy()
    x[0, task.box_particles] += [0.5, 0.0, 0.0]  # the box 0.5 m farther away
    sim.x = x
    _, _, _, _, info = env.step(np.zeros(5, dtype=np.float32))
    assert info["reward_separation"] == pytest.approx(-0.5, abs=0.01)
    assert info["reward_box"] == pytest.approx(0.25, abs=0.01)


@pytest.mark.parametrize("env_id, kwargs, match", [
    ("msenv/Pusher-v0", dict(box_distance=-0.3), "box_distance must be >= 0 .*inside the box"),
    ("msenv/Carrier-v0", dict(box_gap=-0.1), "box_gap must be >= 0 .*inside the robot"),
    ("msenv/Carrier-v0", dict(box_size=0.0), "box_size"),
    ("msenv/Pusher-v0", dict(separation_weight=-1.0), "separation_weight"),
    ("msenv/Carrier-v0", dict(fall_penalty=np.inf), "fall_penalty"),
])
def test_a_box_inside_the_robot_and_other_bad_box_arguments_are_named(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


def test_a_task_whose_box_would_start_inside_the_robot_names_the_body():
    from msenv.envs import MassSpringVectorEnv
    from msenv.tasks import Pusher

    class Inside(Pusher):
        """A pusher whose box starts in the robot's torso."""

        def box_origin(self, robot):
            return np.array([0.25, 0.5, 0.25])

    with pytest.raises(ValueError, match="body: the robot would start inside the Inside box"):
        MassSpringVectorEnv(Inside(), body="walker")


# ------------------------------------------------------------- a task of one's own
def test_a_throwaway_task_is_built_from_the_public_task_and_actuator_classes():
    from msenv.actuators import ACTUATORS, MuscleActuator
    from msenv.envs import MassSpringEnv, MassSpringVectorEnv
    from msenv.tasks import Task

    class Crouch(Task):
        """Squat: keep the centroid low, by muscles."""

        action_modes = ("muscle",)
        default_action_mode = "muscle"
        extra_names = ("height",)

        def initial_state(self, index, rng):
            return self.body.positions, np.zeros_like(self.body.positions)

        def extras(self, sim):
            return sim.centroid()[:, 1:2]

        def extra_bounds(self):
            return np.array([-10.0]), np.array([10.0])

        def outcome(self, sim, action):
            height = sim.centroid()[:, 1]
            terms = {"low": -height * self.control_dt,
                     "effort": -0.01 * (action ** 2).mean(axis=1)}
            return terms, np.zeros(self.num_envs, bool), height < 0.8

    mask = np.ones((1, 2, 1), dtype=bool)
    assert ACTUATORS["muscle"] is MuscleActuator
    env = MassSpringEnv(Crouch(), body=mask, actuated=mask)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)  # made without gymnasium.make: no spec
    assert isinstance(env.vector.actuator, MuscleActuator)
    vector = MassSpringVectorEnv(Crouch(), num_envs=2, body=mask, actuated=mask)
    vector.reset(seed=0)
    for _ in range(100):  # both cells contracted: the tower shrinks to 70 %
        _, reward, _, _, info = vector.step(-np.ones((2, 2)))
    np.testing.assert_allclose(info["reward_low"] + info["reward_effort"] + info["reward_unstable"]
                               + info["reward_escaped"], reward)
    assert vector.sim.centroid()[0, 1] == pytest.approx(0.7, abs=0.03)
    assert info["is_success"].tolist() == [False, False]  # none ended: only the flag at ends
    assert vector.task.outcome(vector.sim, -np.ones((2, 2)))[2].all()
