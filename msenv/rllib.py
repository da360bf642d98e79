"""RLlib adapter: msenv ids registered with RLlib, each env runner stepping one native vector env.

    import msenv.rllib
    from ray.rllib.algorithms.ppo import PPOConfig

    config = msenv.rllib.configure(PPOConfig(), "msenv/HoldHeight-v0", num_env_runners=2,
                                   num_envs_per_env_runner=32)
    algo = config.build_algo()

RLlib's new API stack builds the envs of an env runner with `gymnasium.make_vec(...,
vectorization_mode=config.gym_env_vectorize_mode)`. `configure` sets that mode to
`"vector_entry_point"`, so each runner holds one `MassSpringVectorEnv` of
`num_envs_per_env_runner` bodies stepped by one compiled call, instead of RLlib's default: a
Python loop (`SyncVectorEnv`) over as many single envs. It also makes the runners
`VectorEnvRunner`s, which sample that env as arrays (RLlib's own runner does Python work for
every env at every step). Ray is imported here only: install it with
`pip install "msenv[rllib]"`.
"""

from __future__ import annotations

import time
import uuid

import gymnasium as gym
import numba
import numpy as np
from gymnasium.wrappers.vector import DictInfoToList

try:
    from ray.rllib.callbacks.callbacks import RLlibCallback
    from ray.rllib.callbacks.utils import make_callback
    from ray.rllib.core.columns import Columns
    from ray.rllib.core.rl_module.torch.torch_rl_module import TorchRLModule
    from ray.rllib.env.env_runner import NUM_ENV_STEP_FAILURES_LIFETIME
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner
    from ray.rllib.env.single_agent_episode import SingleAgentEpisode
    from ray.rllib.utils import force_list
    from ray.rllib.utils.metrics import ENV_STEP_TIMER, RLMODULE_INFERENCE_TIMER, WEIGHTS_SEQ_NO
    from ray.tune.registry import register_env
except ImportError as error:  # pragma: no cover - depends on the installed extras
    raise ImportError("msenv.rllib needs Ray's RLlib: pip install \"msenv[rllib]\"") from error
import torch  # noqa: E402  (the rllib extra installs it, with the train extra)

import msenv  # noqa: F401  (registers the ids with Gymnasium)

NATIVE = gym.VectorizeMode.VECTOR_ENTRY_POINT
"""the vectorization mode that gives each env runner msenv's native vector env"""
PER_ENV = gym.VectorizeMode.SYNC
"""RLlib's default: one single env per sub-env, stepped in a Python loop"""


def env_ids() -> list[str]:
    """Every msenv id registered with Gymnasium, e.g. ["msenv/HoldHeight-v0", ...]."""
    return sorted(env_id for env_id in gym.registry if env_id.startswith("msenv/"))


def make_env(env_id: str, env_config: dict):
    """The env RLlib asks for: `env_config` holds the env's keyword arguments, and "num_envs"
    when RLlib calls the vector entry point (then a native vector env of that many bodies).

    The Gymnasium id's registration adds its time limit (max_episode_steps) either way.
    """
    import msenv  # noqa: F401, F811  (an env runner's process registers the ids itself)

    kwargs = dict(env_config)
    if "num_envs" in kwargs:
        num_envs = kwargs.pop("num_envs")
        return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=NATIVE, **kwargs)
    return gym.make(env_id, **kwargs)


def register(ids=None) -> list[str]:
    """Register msenv ids (default: all of them) with RLlib's env registry, under the same
    names; returns the names. `configure` calls it; call it yourself to pass an id to RLlib
    (`config.environment("msenv/HoldHeight-v0")`) without `configure`."""
    names = env_ids() if ids is None else list(ids)
    for env_id in names:
        if env_id not in gym.registry:
            raise ValueError(f"ids must be registered msenv ids ({', '.join(env_ids())}), "
                             f"got {env_id!r}")
        register_env(env_id, lambda env_config, env_id=env_id: make_env(env_id, env_config))
    return names


def report_success(*, episode, metrics_logger, **kwargs) -> None:
    """RLlib's on_episode_end callback: logs the episode's `is_success` as the metric
    "is_success" (its mean over the iteration's episodes is the success rate)."""
    infos = episode.get_infos(-1)
    metrics_logger.log_value("is_success", float(bool(infos.get("is_success", False))),
                             reduce="mean")


class VectorEnvRunner(SingleAgentEnvRunner):
    """RLlib's SingleAgentEnvRunner, sampling its vector env as arrays.

    RLlib's runner turns every vector step into per-env Python work: the batch unbatched into
    items, an `add_env_step` on each env's episode, per-env info dicts, connector and callback
    calls, about as much time per env step as a whole single-env step of msenv. This runner
    does per vector step only the batched work (one module forward, one action distribution,
    one `step` of the vector env under RLlib's info wrapper) and keeps (T, B, ...) arrays; at
    the end of `sample` it cuts them into the `SingleAgentEpisode` chunks, one per episode
    segment per env, that RLlib's runner returns (numpy'ized, no lookback buffer), with the
    same metrics and `on_episode_end` callbacks, made after the fact.

    The episodes differ from the base class's in two things that RLlib's learners do not
    read: a chunk has no lookback buffer, and of a chunk's per-step infos only its last
    step's are kept (the others are empty dicts). It takes this path only where that is all
    that differs: sampling `num_timesteps` (RLlib's truncate_episodes), a stateless torch
    module on the CPU and a Box observation, the default connector pipelines (no learner
    connector of the user's, a lookback horizon of at most 1), no action normalization or
    clipping (`configure` turns both off), and no callbacks but `on_sample_end` and msenv's
    `report_success`. Anything else (whole episodes, random actions, custom connectors or
    callbacks) runs the base class, which then starts from a reset.
    """

    def __init__(self, *, config, **kwargs):
        super().__init__(config=config, **kwargs)
        # Between sample calls, per env: the observation to act on, whether its next step
        # is an autoreset, and its ongoing episode's id, t_started and start time (None: at
        # its next chunk's first step). _obs is None until the first array sample.
        self._obs = self._resetting = None
        self._ids, self._started, self._start_times = [], [], []
        # A remote runner's physics threads: the CPUs Ray gives it (at least one), not every
        # core of the machine for each of the runners sharing it.
        self._threads = None
        if self.worker_index:
            self._threads = min(numba.config.NUMBA_NUM_THREADS,
                                max(1, int(config.num_cpus_per_env_runner)))

    def _array_path(self, num_timesteps, num_episodes, random_actions) -> bool:
        config = self.config
        return (num_timesteps is not None and num_episodes is None and not random_actions
                and isinstance(self.module, TorchRLModule) and not self.module.is_stateful()
                and isinstance(self.env, DictInfoToList)  # the wrapper RLlib puts on the env
                and isinstance(self.env.single_observation_space, gym.spaces.Box)
                and config._env_to_module_connector is None
                and config._module_to_env_connector is None
                and config.add_default_connectors_to_env_to_module_pipeline
                and config.add_default_connectors_to_module_to_env_pipeline
                and config._learner_connector is None and config.episode_lookback_horizon <= 1
                and not config.normalize_actions and not config.clip_actions
                and self.episodes_to_numpy and str(self._device).startswith("cpu")
                and all(type(callback) is RLlibCallback for callback in self._callbacks)
                and not any(getattr(config, f"callbacks_{name}") for name in (
                    "on_episode_created", "on_episode_start", "on_episode_step"))
                and all(callback is report_success
                        for callback in force_list(config.callbacks_on_episode_end)))

    def _sample(self, *, num_timesteps=None, num_episodes=None, explore, random_actions=False,
                force_reset=False):
        if self._threads is not None:
            numba.set_num_threads(self._threads)  # per calling thread: set where it samples
        if not self._array_path(num_timesteps, num_episodes, random_actions):
            if self._obs is not None:  # the base class's episodes are not the arrays'
                self._obs, force_reset = None, True
            return super()._sample(num_timesteps=num_timesteps, num_episodes=num_episodes,
                                   explore=explore, random_actions=random_actions,
                                   force_reset=force_reset)
        if force_reset or self._needs_initial_reset or self._obs is None:
            self._reset_arrays()
        done_episodes = []
        while True:
            done, chunks, steps, failed = self._collect(num_timesteps, explore)
            done_episodes += done
            if not failed:
                break
            # The env failed and was made again: as RLlib's runner does, keep the episodes
            # that ended, drop the unfinished ones and sample num_timesteps from a reset.
            self._reset_arrays()
        self._done_episodes_for_metrics.extend(done_episodes)
        if steps:
            self._log_env_steps(metric=self._metrics_num_env_steps_sampled, num_steps=steps)
        self._increase_sampled_metrics(steps, len(done_episodes))
        return done_episodes + chunks

    def _collect(self, num_timesteps: int, explore: bool):
        """(done episodes, ongoing chunks, env steps, failed): num_timesteps env steps (or
        fewer when the env's step failed: then no chunks) as arrays, cut into episodes."""
        module = self.module
        dist_class = (module.get_exploration_action_dist_cls() if explore
                      else module.get_inference_action_dist_cls())
        runners = self.config.num_env_runners or 1
        obs, resetting = self._obs, self._resetting
        observations, actions, rewards, terminateds, truncateds = [obs], [], [], [], []
        resets, outputs, infos, times = [], [], [], []
        steps, failed = 0, False
        inference_time = step_time = 0.0  # RLlib's timers, logged once per call (their mean)
        # forward_exploration and forward_inference are the module's _forward_* between
        # eval() and train(), each a walk over every submodule: done once per sample here.
        was_training = module.training
        module.eval()
        forward = module._forward_exploration if explore else module._forward_inference
        while steps < num_timesteps:
            began = time.perf_counter()
            batch = {Columns.OBS: torch.from_numpy(obs)}
            with torch.no_grad():
                if explore:
                    t = (self.num_env_steps_sampled_lifetime // runners + steps) * runners
                    out = forward(batch, t=t)
                else:
                    out = forward(batch)
                if Columns.ACTIONS not in out:  # as RLlib's GetActions connector
                    dist = dist_class.from_logits(out[Columns.ACTION_DIST_INPUTS])
                    if not explore:
                        dist = dist.to_deterministic()
                    out[Columns.ACTIONS] = dist.sample()
                    if Columns.ACTION_LOGP not in out:
                        out[Columns.ACTION_LOGP] = dist.logp(out[Columns.ACTIONS])
            out = {key: value.numpy() for key, value in out.items()}
            action = out.pop(Columns.ACTIONS)
            stepping = time.perf_counter()
            results = self._step_arrays(action)
            inference_time += stepping - began
            step_time += time.perf_counter() - stepping
            if results is None:
                failed = True
                break
            obs, reward, terminated, truncated, info = results
            observations.append(obs)
            actions.append(action)
            rewards.append(reward)
            terminateds.append(terminated)
            truncateds.append(truncated)
            resets.append(resetting)
            outputs.append(out)
            infos.append(info)
            times.append(time.perf_counter())
            steps += self.num_envs - int(np.count_nonzero(resetting))  # a reset is no step
            resetting = terminated | truncated
        if was_training:
            module.train()
        if not actions:  # num_timesteps=0, or a failure at the first step
            return [], [], 0, failed
        for timer, seconds in ((RLMODULE_INFERENCE_TIMER, inference_time),
                               (ENV_STEP_TIMER, step_time)):
            self.metrics.log_value(timer, seconds / len(actions), reduce="ema")
        done, chunks = self._cut(observations, actions, rewards, terminateds, truncateds,
                                 resets, outputs, infos, times)
        self._obs, self._resetting = obs, resetting
        return done, ([] if failed else chunks), steps, failed

    def _reset_arrays(self) -> None:
        self._ongoing_episodes_for_metrics.clear()  # their episodes end unseen
        obs, _ = self._try_env_reset(seed=self._seed if self._needs_initial_reset else None,
                                     options=None)
        self._needs_initial_reset = False
        self._obs, self._resetting = np.asarray(obs), np.zeros(self.num_envs, dtype=bool)
        self._ids = [uuid.uuid4().hex for _ in range(self.num_envs)]
        self._started = [0] * self.num_envs
        self._start_times = [time.perf_counter()] * self.num_envs

    def _step_arrays(self, action):
        """The vector env's step, its infos as Gymnasium's dict of arrays (under RLlib's
        wrapper, which makes a dict per env), or None when it failed and RLlib's fault
        tolerance made the env again."""
        try:
            return self.env.env.step(action)
        except Exception as error:
            self.metrics.log_value(NUM_ENV_STEP_FAILURES_LIFETIME, 1, reduce="lifetime_sum")
            if not self.config.restart_failed_sub_environments:
                raise RuntimeError(f"{type(self).__name__}: the env's step failed") from error
            self.make_env()
            return None

    def _cut(self, observations, actions, rewards, terminateds, truncateds, resets, outputs,
             infos, times):
        """(done episodes, ongoing chunks): the sample's arrays cut per env at its episode ends
        and resets (`times`: when each step returned); updates the ids, t_started and start
        times of the envs' ongoing episodes."""
        obs = np.stack(observations, axis=1)  # (B, T + 1, D): one env's slices contiguous
        act = np.stack(actions, axis=1)
        rew = np.stack(rewards, axis=1)
        term, trunc, reset = (np.stack(a, axis=1) for a in (terminateds, truncateds, resets))
        outs = {key: np.stack([out[key] for out in outputs], axis=1) for key in outputs[0]}
        seq_no = self._weights_seq_no
        length = act.shape[1]
        ids, started, start_times = self._ids, self._started, self._start_times
        done, chunks = [], []

        def episode(b, s, e, terminated=False, truncated=False):
            """Env b's steps s..e - 1 (observations s..e) as an episode (chunk)."""
            extra = {key: value[b, s:e] for key, value in outs.items()}
            extra[WEIGHTS_SEQ_NO] = np.full(e - s, seq_no)
            step_infos = [{} for _ in range(e - s)]
            step_infos.append(_env_info(infos[e - 1], b))  # the step's infos: the last only
            made = SingleAgentEpisode(
                id_=ids[b], observations=obs[b, s:e + 1], actions=act[b, s:e],
                rewards=rew[b, s:e], infos=step_infos, terminated=terminated,
                truncated=truncated, extra_model_outputs=extra, t_started=started[b],
                len_lookback_buffer=0, observation_space=self.env.single_observation_space,
                action_space=self.env.single_action_space)
            # A chunk's clock starts at its first step (or reset), as RLlib's episodes' do.
            begun = times[s] if start_times[b] is None else start_times[b]
            made._start_time, made._last_step_time = begun, times[e - 1]
            return made

        ends = term | trunc
        for b in range(self.num_envs):
            start = 0
            for t in np.flatnonzero(ends[b] | reset[b]):
                if reset[b, t]:  # the env reset at this step: an episode starts at t + 1
                    start = int(t) + 1
                    ids[b], started[b], start_times[b] = uuid.uuid4().hex, 0, times[t]
                    continue
                made = episode(b, start, t + 1, bool(term[b, t]), bool(trunc[b, t]))
                make_callback("on_episode_end", callbacks_objects=self._callbacks,
                              callbacks_functions=self.config.callbacks_on_episode_end,
                              kwargs=dict(episode=made, env_runner=self,
                                          metrics_logger=self.metrics, env=self.env.unwrapped,
                                          rl_module=self.module, env_index=b,
                                          prev_episode_chunks=self._ongoing_episodes_for_metrics[
                                              ids[b]]))
                done.append(made)
                start = None
            if start is not None and start < length:
                made = episode(b, start, length)
                self._ongoing_episodes_for_metrics[ids[b]].append(made)
                chunks.append(made)
                started[b] += length - start
                start_times[b] = None  # the next chunk's clock starts at its first step
        return done, chunks


def _env_info(infos: dict, b: int) -> dict:
    """Env b's entries of a vector step's infos (Gymnasium's dict of arrays with "_" masks)."""
    return {key: value[b] for key, value in infos.items()
            if not key.startswith("_") and ("_" + key not in infos or infos["_" + key][b])}


def configure(config, env_id: str, *, num_env_runners: int = 2,
              num_envs_per_env_runner: int = 16, native: bool = True, env_config=None):
    """`config` (an RLlib AlgorithmConfig) set up for `env_id`: `num_env_runners` env
    runners (0: sample in the driver), each with `num_envs_per_env_runner` envs, native=True
    one native vector env sampled as arrays (`VectorEnvRunner`; native=False: RLlib's default,
    that many single envs and RLlib's runner), the env's
    keyword arguments `env_config`, and `is_success` reported (`report_success`)."""
    from msenv.physics.params import check_integer
    from msenv.physics.simulator import MAX_BODIES

    num_env_runners = check_integer("num_env_runners", num_env_runners, low=0)
    num_envs_per_env_runner = check_integer("num_envs_per_env_runner", num_envs_per_env_runner,
                                            high=MAX_BODIES)
    register([env_id])
    # Every msenv action space is [-1, 1] and its step clips to it: RLlib's unsquash-and-clip
    # of each env's action would be identity work, a third of a native runner's sampling time.
    return (config
            .environment(env_id, env_config=dict(env_config or {}), normalize_actions=False,
                         clip_actions=False)
            .env_runners(num_env_runners=num_env_runners,
                         num_envs_per_env_runner=num_envs_per_env_runner,
                         gym_env_vectorize_mode=NATIVE if native else PER_ENV,
                         env_runner_cls=VectorEnvRunner if native else None)
            .callbacks(on_episode_end=report_success))
