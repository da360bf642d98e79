"""The RLlib adapter: PPO on env runners that each hold a native vector env, on local Ray."""

import gymnasium as gym
import numpy as np
import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")
pytest.importorskip("torch")

import msenv.rllib  # noqa: E402
from msenv.envs import MassSpringVectorEnv  # noqa: E402

ENV_ID = "msenv/HoldHeight-v0"
RUNNERS, ENVS = 2, 8
BATCH = 2000
"""steps per iteration over both runners: 125 per env, so two iterations end every episode"""


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray instance (2 CPUs) for this module's tests."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def ppo(local_ray):
    """RLlib PPO on local Ray: 2 remote env runners of 8 native envs each."""
    from ray.rllib.algorithms.ppo import PPOConfig

    config = msenv.rllib.configure(PPOConfig(), ENV_ID, num_env_runners=RUNNERS,
                                   num_envs_per_env_runner=ENVS)
    config = config.training(train_batch_size_per_learner=BATCH, minibatch_size=500,
                             num_epochs=2).debugging(seed=0)
    algo = config.build_algo()
    yield algo
    algo.stop()


def _runner_envs(runner):
    env = runner.env.unwrapped
    return runner.worker_index, type(runner).__name__, type(env).__name__, env.num_envs


def test_every_env_runner_holds_one_native_vector_env(ppo):
    found = ppo.env_runner_group.foreach_env_runner(_runner_envs, local_env_runner=False)
    assert sorted(found) == [(1, "VectorEnvRunner", "MassSpringVectorEnv", ENVS),
                             (2, "VectorEnvRunner", "MassSpringVectorEnv", ENVS)]


def _local_runner(runner_cls=None, restart_failed_sub_environments=False, on_episode_end=None):
    """The driver's env runner of PPO on ENVS native envs, seed 0: msenv's VectorEnvRunner,
    or with runner_cls RLlib's own on the same native vector env."""
    from ray.rllib.algorithms.ppo import PPOConfig

    config = msenv.rllib.configure(PPOConfig(), ENV_ID, num_env_runners=0,
                                   num_envs_per_env_runner=ENVS).debugging(seed=0)
    config = config.fault_tolerance(
        restart_failed_sub_environments=restart_failed_sub_environments)
    if runner_cls is not None:
        config = config.env_runners(env_runner_cls=runner_cls)
    if on_episode_end is not None:
        config = config.callbacks(on_episode_end=on_episode_end)
    algo = config.build_algo()
    return algo, algo.env_runner


def _samples(runner, calls: int, steps_per_env: int):
    """The episodes of `calls` sample calls, with torch's generator seeded as for the other
    runner, and the runner's metrics after them."""
    import torch

    torch.manual_seed(0)
    episodes = [runner.sample(num_timesteps=ENVS * steps_per_env, explore=True)
                for _ in range(calls)]
    return episodes, runner.get_metrics()


def _key(episode):
    return episode.t_started, episode.get_observations(0).tobytes()


def test_vector_env_runner_samples_the_episodes_rllibs_own_runner_samples(local_ray):
    from ray.rllib.core.columns import Columns
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    # 3 calls of 100 steps per env cross every env's 250-step episode end (and autoreset).
    got, expected = [], []
    for runner_cls, out in ((None, got), (SingleAgentEnvRunner, expected)):
        algo, runner = _local_runner(runner_cls)
        try:
            assert type(runner).__name__ == ("VectorEnvRunner" if runner_cls is None
                                             else "SingleAgentEnvRunner")
            out.extend(_samples(runner, 3, 100))
        finally:
            algo.stop()
    (got_calls, got_metrics), (expected_calls, expected_metrics) = got, expected
    for got_episodes, expected_episodes in zip(got_calls, expected_calls):
        assert len(got_episodes) == len(expected_episodes)
        assert sum(map(len, got_episodes)) == sum(map(len, expected_episodes)) >= ENVS * 100
        pairs = zip(sorted(got_episodes, key=_key), sorted(expected_episodes, key=_key))
        for mine, theirs in pairs:
            assert (len(mine), mine.t_started, mine.is_terminated, mine.is_truncated) == (
                len(theirs), theirs.t_started, theirs.is_terminated, theirs.is_truncated)
            assert mine.is_numpy and theirs.is_numpy
            for name in ("observations", "actions", "rewards"):
                np.testing.assert_array_equal(getattr(mine, f"get_{name}")(),
                                              getattr(theirs, f"get_{name}")())
            for name in (Columns.ACTION_LOGP, Columns.ACTION_DIST_INPUTS):
                np.testing.assert_array_equal(mine.get_extra_model_outputs(name),
                                              theirs.get_extra_model_outputs(name))
            if mine.is_done:
                assert mine.get_infos(-1)["is_success"] == theirs.get_infos(-1)["is_success"]
    done = [episode for episodes in got_calls for episode in episodes if episode.is_done]
    assert len(done) == ENVS  # one 250-step episode per env
    for name in ("episode_return_mean", "episode_len_mean", "num_episodes", "is_success",
                 "num_env_steps_sampled"):
        assert got_metrics[name].peek() == pytest.approx(expected_metrics[name].peek()), name
    assert got_metrics["episode_len_mean"].peek() == 250


def test_vector_env_runner_samples_whole_episodes_through_rllibs_runner(local_ray):
    algo, runner = _local_runner()
    try:
        runner.sample(num_timesteps=ENVS * 10, explore=True)
        episodes = runner.sample(num_episodes=2, explore=False)  # RLlib's path, from a reset
        assert len(episodes) >= 2 and all(e.is_done and len(e) == 250 and e.t_started == 0
                                          for e in episodes)
        chunks = runner.sample(num_timesteps=ENVS * 10, explore=True)  # arrays, from a reset
        assert len(chunks) == ENVS and all(len(c) == 10 and c.t_started == 0 for c in chunks)
    finally:
        algo.stop()


def test_ppo_trains_two_iterations_and_reports_episodes_returns_and_success(ppo):
    results = [ppo.train() for _ in range(2)]
    runners = results[-1]["env_runners"]
    assert runners["num_env_steps_sampled_lifetime"] >= 2 * BATCH
    # 250-step episodes: each of the 16 envs ends its first one in the second iteration.
    assert runners["num_episodes_lifetime"] >= RUNNERS * ENVS
    assert -250.0 < runners["episode_return_mean"] < 0.0  # every step of HoldHeight costs
    assert runners["episode_len_max"] <= 250
    assert 0.0 <= runners["is_success"] <= 1.0
    assert "learners" in results[-1]


def _rollout(seeds, steps: int, vector_env):
    """Observations (T + 1, B, D), rewards, terminations and successes (T, B) of `steps`
    steps of fixed pseudo-random actions from reset(seed=seeds)."""
    actions = np.random.default_rng(7).uniform(-1, 1, (steps, len(seeds), 3))
    obs, _ = vector_env.reset(seed=list(seeds))
    observations, rewards, ends = [obs], [], []
    for action in actions.astype(np.float32):
        obs, reward, terminated, truncated, infos = vector_env.step(action)
        observations.append(obs)
        rewards.append(reward)
        ends.append(terminated | truncated)
    return np.array(observations), np.array(rewards), np.array(ends)


def _runner_rollout(runner):
    return _rollout(range(100, 100 + ENVS), 40, runner.env.unwrapped)


def test_env_runner_trajectories_equal_make_vec_outside_ray(ppo):
    # Runs after training in this module: it leaves the runners' envs mid-episode.
    inside = ppo.env_runner_group.foreach_env_runner(_runner_rollout, local_env_runner=False)
    outside_env = gym.make_vec(ENV_ID, num_envs=ENVS, vectorization_mode="vector_entry_point")
    assert isinstance(outside_env.unwrapped, MassSpringVectorEnv)
    outside = _rollout(range(100, 100 + ENVS), 40, outside_env)
    assert len(inside) == RUNNERS
    for runner in inside:
        for got, expected in zip(runner, outside):
            np.testing.assert_array_equal(got, expected)


def test_configure_rejects_bad_counts_and_unknown_ids():
    from ray.rllib.algorithms.ppo import PPOConfig

    with pytest.raises(ValueError, match=r"num_envs_per_env_runner must be an integer in \[1"):
        msenv.rllib.configure(PPOConfig(), ENV_ID, num_envs_per_env_runner=0)
    with pytest.raises(ValueError, match=r"num_env_runners must be an integer in \[0, inf\)"):
        msenv.rllib.configure(PPOConfig(), ENV_ID, num_env_runners=-1)
    with pytest.raises(ValueError, match="ids must be registered msenv ids"):
        msenv.rllib.register(["msenv/NoSuchTask-v0"])


def test_registered_creator_gives_a_native_vector_env_or_a_single_env():
    from ray.tune.registry import ENV_CREATOR, _global_registry

    assert ENV_ID in msenv.rllib.register()
    creator = _global_registry.get(ENV_CREATOR, ENV_ID)
    batched = creator({"num_envs": 4, "body": "two_cubes"})
    assert isinstance(batched.unwrapped, MassSpringVectorEnv) and batched.num_envs == 4
    assert batched.unwrapped.body.num_particles == 12
    single = creator({"body": "two_cubes"})
    assert single.spec.max_episode_steps == 250 and single.observation_space.shape == (
        batched.single_observation_space.shape)


def _failing_once(runner, at: int):
    """Make the runner's vector env raise at its `at`-th step from now (once: RLlib's fault
    tolerance makes the env again)."""
    inner = runner.env.env
    step, count = inner.step, [0]

    def failing(actions):
        count[0] += 1
        if count[0] == at:
            raise RuntimeError("a failing step")
        return step(actions)

    inner.step = failing


def test_episodes_that_ended_before_an_env_failure_are_returned_as_rllibs_runner_does(local_ray):
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    found = {}
    for runner_cls in (None, SingleAgentEnvRunner):
        algo, runner = _local_runner(runner_cls, restart_failed_sub_environments=True)
        try:
            runner.sample(num_timesteps=ENVS * 200, explore=True)
            _failing_once(runner, 100)  # the 250-step episodes end 50 steps before it
            episodes = runner.sample(num_timesteps=ENVS * 200, explore=True)
            found[runner_cls] = (sum(e.is_done for e in episodes),
                                 runner.get_metrics()["num_episodes"].peek())
        finally:
            algo.stop()
    assert found[None] == found[SingleAgentEnvRunner] == (ENVS, ENVS)


def test_a_callback_of_ones_own_gets_every_steps_infos_through_rllibs_path(local_ray):
    seen = []

    def count_infos(*, episode, **kwargs):
        seen.append(sum(bool(info) for info in episode.get_infos()))

    algo, runner = _local_runner(on_episode_end=[msenv.rllib.report_success, count_infos])
    try:
        runner.sample(num_timesteps=ENVS * 260, explore=True)
    finally:
        algo.stop()
    assert seen == [250] * ENVS  # every step's infos (msenv's reset gives none; arrays: the last)
