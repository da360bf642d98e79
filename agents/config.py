"""Training configs: YAML files in configs/, loaded strictly into typed dataclasses.

An unknown key, a key given twice, a missing required value, a wrong type or a bad value
raises `ConfigError` naming the key and the file, in one line. The algorithm's
hyperparameters are checked against the signature of the stable-baselines3 class they are
passed to, and the env's keyword arguments by building the env once.

The configs in configs/ are also package data (`agents.configs`), so that a wheel install
has them: `config_file("demo")` finds a bundled config by name.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.resources
import inspect
import re
import sys
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml

ALGOS = ("PPO", "SAC")
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")


class UsageError(ValueError):
    """An error in what the user asked for (a config, a run directory), said in one line."""


class ConfigError(UsageError):
    """A config that cannot be used, with the file and key that are wrong."""


@contextlib.contextmanager
def usage_errors(prog: str):
    """Turn a `UsageError` into one line on stderr and exit status 2 (argparse's usage status)."""
    try:
        yield
    except UsageError as error:
        print(f"{prog}: error: {' '.join(str(error).splitlines())}", file=sys.stderr)
        raise SystemExit(2) from None


# ------------------------------------------------------------------------------------- YAML
class DuplicateKeyError(yaml.constructor.ConstructorError):
    """A mapping that gives a key twice; `key` is its dotted path."""

    def __init__(self, key: str, mark):
        super().__init__(problem=f"duplicate key '{key}'", problem_mark=mark)
        self.key = key


class StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader, except that a key given twice in one mapping is an error.

    The safe loader keeps the last value silently, so a typo'd copy of a key would win.
    """

    def construct_document(self, node):
        _reject_duplicate_keys(node, "")
        return super().construct_document(node)


def _reject_duplicate_keys(node, prefix: str) -> None:
    if isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            _reject_duplicate_keys(item, f"{prefix}[{index}].")
    if not isinstance(node, yaml.MappingNode):
        return
    seen = set()
    for key_node, value_node in node.value:
        if not isinstance(key_node, yaml.ScalarNode):  # a list or mapping as a key
            _reject_duplicate_keys(value_node, f"{prefix}<{key_node.tag}>.")
            continue
        name = f"{prefix}{key_node.value}"
        if (key_node.tag, key_node.value) in seen:
            raise DuplicateKeyError(name, key_node.start_mark)
        seen.add((key_node.tag, key_node.value))
        _reject_duplicate_keys(value_node, name + ".")


def read_yaml(text: str):
    """The YAML document in `text`, read by `StrictLoader` (safe, no duplicate keys)."""
    return yaml.load(text, Loader=StrictLoader)


def _yaml_problem(error: yaml.YAMLError) -> str:
    """One line for a YAML error: its problem and where (PyYAML's own text spans lines)."""
    if isinstance(error, DuplicateKeyError):
        return f"{error.problem} (line {error.problem_mark.line + 1})"
    if isinstance(error, yaml.MarkedYAMLError) and error.problem_mark is not None:
        mark = error.problem_mark
        return (f"invalid YAML at line {mark.line + 1}, column {mark.column + 1}: "
                f"{error.problem}")
    return f"invalid YAML: {' '.join(str(error).split())}"


# ------------------------------------------------------------------------- bundled configs
def bundled_configs():
    """The bundled configs: a wheel's package agents.configs, or in a source tree (an editable
    install) configs/ itself, beside agents/."""
    try:
        return importlib.resources.files("agents.configs")
    except ModuleNotFoundError:
        return Path(__file__).resolve().parent.parent / "configs"


def bundled_names(folder: str | None = None) -> list[str]:
    """Names of the bundled configs, e.g. ["demo", "ppo_hold_height", ...] (of msenv-train);
    folder="rllib": those of configs/rllib/ (msenv-rllib's)."""
    root = bundled_configs() if folder is None else bundled_configs() / folder
    return sorted(entry.name.removesuffix(".yaml") for entry in root.iterdir()
                  if entry.name.endswith(".yaml"))


def config_file(name_or_path, folder: str | None = None):
    """The config file at the path `name_or_path`, or else the bundled config of that name
    (in the bundled subfolder `folder`, e.g. "rllib", when given)."""
    path = Path(name_or_path)
    if path.exists():
        return path
    name = path.name.removesuffix(".yaml")
    root = bundled_configs() if folder is None else bundled_configs() / folder
    if path.parent == Path(".") and name in bundled_names(folder):
        return root / f"{name}.yaml"
    raise ConfigError(f"{name_or_path}: no such config file, nor a bundled config of that name "
                      f"(bundled: {', '.join(bundled_names(folder))})")


@dataclass
class EnvConfig:
    id: str
    """a registered Gymnasium id, e.g. msenv/HoldHeight-v0"""
    num_envs: int = 16
    """bodies stepped together by the native vector env"""
    kwargs: dict = field(default_factory=dict)
    """keyword arguments of the env (physics and task options)"""


@dataclass
class NormalizeConfig:
    observation: bool = True
    """normalize observations by running mean and std (SB3's VecNormalize norm_obs)"""
    reward: bool = True
    """scale rewards by the running std of the discounted return (VecNormalize norm_reward)"""
    clip_observation: float = 10.0
    """bound of the normalized observations, in standard deviations"""


@dataclass
class EvalConfig:
    episodes: int = 100
    """episodes of the final evaluation (one per env, seeds seed .. seed + episodes - 1)"""
    seed: int = 10_000
    """first evaluation seed; disjoint from the training seeds"""
    freq: int = 50_000
    """timesteps between periodic evaluations during training (0: none)"""
    periodic_episodes: int = 32
    """episodes of each periodic evaluation"""


@dataclass
class PolicyConfig:
    net_arch: list = field(default_factory=lambda: [64, 64])
    """hidden layer widths of the policy and value networks"""
    activation: str = "tanh"
    """activation of the hidden layers: tanh, relu, elu or leaky_relu"""
    log_std_init: float | None = None
    """initial log standard deviation of the Gaussian actions (None: SB3's default)"""


@dataclass
class TrainConfig:
    env: EnvConfig
    """the environment and its batch"""
    algo: str
    """the stable-baselines3 algorithm: PPO or SAC"""
    total_timesteps: int
    """env steps to train for, summed over the batch"""
    seed: int = 0
    """seed of the training envs and the networks"""
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    """observation and reward normalization"""
    eval: EvalConfig = field(default_factory=EvalConfig)
    """periodic and final deterministic evaluation"""
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    """the networks of the policy"""
    hyperparameters: dict = field(default_factory=dict)
    """keyword arguments of the stable-baselines3 algorithm class"""

    def to_dict(self) -> dict:
        """The config as plain data (what config.yaml of a run holds)."""
        return dataclasses.asdict(self)


# ---------------------------------------------------------------------------------- loading

def _check_policy(config, bad) -> None:
    """The policy section of either kind of config (`bad(key, message)` raises)."""
    if config.policy.activation not in ACTIVATIONS:
        bad("policy.activation", f"must be one of {', '.join(ACTIVATIONS)}, got "
            f"{config.policy.activation!r}")
    if not config.policy.net_arch or not all(
            isinstance(w, int) and not isinstance(w, bool) and w > 0 for w in config.policy.net_arch):
        bad("policy.net_arch", f"must be a list of positive integers, got {config.policy.net_arch!r}")


def _check_env(config, source: str, bad) -> None:
    """env.id registered and env.kwargs accepted by its factory."""
    import gymnasium as gym

    import msenv  # noqa: F401  (registers the ids)

    if config.env.id not in gym.registry:
        bad("env.id", f"is not a registered environment id: {config.env.id!r}")
    _check_env_kwargs(config, source)

def load_config(path, overrides: dict | None = None) -> TrainConfig:
    """Load and check the YAML config at `path`; `overrides` maps dotted keys to values.

    path: a file path, or a bundled config (`config_file(name)`).
    """
    path = Path(path) if isinstance(path, str) else path
    return from_dict(read_config(path, overrides), str(path))


def read_config(path, overrides: dict | None = None) -> dict:
    """The mapping of the YAML config at `path` (a Path or Traversable), `overrides` (dotted
    key -> value) applied; a file that cannot be read or is no mapping raises ConfigError."""
    try:
        data = read_yaml(path.read_text())
    except OSError as error:
        raise ConfigError(f"{path}: cannot read the config: {error.strerror or error}") from error
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: {_yaml_problem(error)}") from error
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the config must be a mapping, got {type(data).__name__}")
    for dotted, value in (overrides or {}).items():
        node = data
        *parents, last = dotted.split(".")
        for depth, key in enumerate(parents):
            node = node.setdefault(key, {})
            if not isinstance(node, dict):
                raise ConfigError(f"{path}: cannot set '{dotted}': "
                                  f"'{'.'.join(parents[:depth + 1])}' is not a mapping")
        node[last] = value
    return data


def from_dict(data: dict, source: str = "<config>") -> TrainConfig:
    """A checked TrainConfig from a plain mapping; `source` names the file in errors."""
    config = _build(TrainConfig, data, source, "")
    _check(config, source)
    return config


def _build(cls, data, source: str, prefix: str):
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: '{prefix.rstrip('.') or 'config'}' must be a mapping, "
                          f"got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{source}: unknown key '{prefix}{unknown[0]}' "
                          f"(allowed: {', '.join(fields)})")
    values = {}
    for name, spec in fields.items():
        key = prefix + name
        if name not in data:
            if spec.default is dataclasses.MISSING and spec.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{source}: missing required key '{key}'")
            continue
        values[name] = _convert(hints[name], data[name], source, key)
    return cls(**values)


def _convert(hint, value, source: str, key: str):
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, source, key + ".")
    optional = typing.get_origin(hint) in (typing.Union, getattr(__import__("types"), "UnionType"))
    if optional:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        hint = args[0]
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    expected = {float: float, int: int, str: str, bool: bool, dict: dict, list: list}.get(hint, hint)
    wrong_bool = isinstance(value, bool) and expected in (int, float)
    if not isinstance(value, expected) or wrong_bool:
        raise ConfigError(f"{source}: '{key}' must be of type {expected.__name__}, "
                          f"got {value!r} ({type(value).__name__})")
    return value


def _check(config: TrainConfig, source: str) -> None:
    def bad(key, message):
        raise ConfigError(f"{source}: '{key}' {message}")

    if config.algo not in ALGOS:
        bad("algo", f"must be one of {', '.join(ALGOS)}, got {config.algo!r}")
    if config.total_timesteps < 1:
        bad("total_timesteps", f"must be an integer in [1, inf), got {config.total_timesteps}")
    if config.env.num_envs < 1:
        bad("env.num_envs", f"must be an integer in [1, inf), got {config.env.num_envs}")
    if config.eval.episodes < 1:
        bad("eval.episodes", f"must be an integer in [1, inf), got {config.eval.episodes}")
    if config.eval.periodic_episodes < 1:
        bad("eval.periodic_episodes", f"must be an integer in [1, inf), got "
            f"{config.eval.periodic_episodes}")
    if config.eval.freq < 0:
        bad("eval.freq", f"must be an integer in [0, inf), got {config.eval.freq}")
    if not config.normalize.clip_observation > 0:
        bad("normalize.clip_observation", f"must be in (0, inf), got "
            f"{config.normalize.clip_observation}")
    _check_policy(config, bad)
    _check_hyperparameters(config, source)
    _check_env(config, source, bad)


def _check_env_kwargs(config: TrainConfig, source: str) -> None:
    """Build the env once: it rejects an unknown keyword (TypeError) or a bad value (ValueError)."""
    import gymnasium as gym

    try:
        gym.make(config.env.id, **config.env.kwargs).close()
    except (TypeError, ValueError) as error:
        # Gymnasium appends the creator and all kwargs to a TypeError; the first part says it.
        reason = str(error).split(" was raised from the environment creator")[0]
        name = _argument_named(reason, config.env.kwargs)
        key = "env.kwargs" if name is None else f"env.kwargs.{name}"
        raise ConfigError(f"{source}: '{key}' is rejected by {config.env.id}: {reason}") from error


def _argument_named(message: str, kwargs: dict) -> str | None:
    """The one keyword of `kwargs` that an error message names, if it names exactly one."""
    quoted = re.search(r"keyword argument '(\w+)'", message)
    if quoted and quoted.group(1) in kwargs:
        return quoted.group(1)
    named = [key for key in kwargs if re.search(rf"\b{re.escape(str(key))}\b", message)]
    return named[0] if len(named) == 1 else None


# SB3 arguments the trainer sets itself.
_RESERVED = ("policy", "env", "seed", "device", "verbose", "tensorboard_log", "policy_kwargs",
             "_init_setup_model")


def _check_hyperparameters(config: TrainConfig, source: str) -> None:
    algo_class = algorithm(config.algo)
    parameters = inspect.signature(algo_class.__init__).parameters
    for name, value in config.hyperparameters.items():
        key = f"hyperparameters.{name}"
        if name in _RESERVED:
            raise ConfigError(f"{source}: '{key}' is set by msenv-train; remove it")
        if name not in parameters:
            raise ConfigError(f"{source}: unknown key '{key}' for {config.algo}")
        default = parameters[name].default
        if isinstance(default, bool):
            ok = isinstance(value, bool)
        elif isinstance(default, (int, float)):
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        else:
            ok = True
        if not ok:
            raise ConfigError(f"{source}: '{key}' must be of type {type(default).__name__}, "
                              f"got {value!r} ({type(value).__name__})")
        if isinstance(value, (int, float)) and not isinstance(value, bool) and not value >= 0:
            raise ConfigError(f"{source}: '{key}' must be in [0, inf), got {value!r}")


def algorithm(name: str):
    """The stable-baselines3 class of `name` (PPO or SAC)."""
    import stable_baselines3

    return getattr(stable_baselines3, name)


def policy_kwargs(config: TrainConfig) -> dict:
    """The `policy_kwargs` of the SB3 class from the config's policy section."""
    import torch.nn as nn

    activation = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU,
                  "leaky_relu": nn.LeakyReLU}[config.policy.activation]
    kwargs = dict(net_arch=list(config.policy.net_arch), activation_fn=activation)
    if config.policy.log_std_init is not None:
        kwargs["log_std_init"] = config.policy.log_std_init
    return kwargs


# ------------------------------------------------------------------------- RLlib configs
RLLIB_ALGOS = ("PPO",)
_RLLIB_RESERVED = ("env", "env_config", "num_env_runners", "num_envs_per_env_runner",
                   "gym_env_vectorize_mode", "seed", "model_config")
"""RLlib settings that msenv-rllib makes from the config's other sections"""


@dataclass
class RllibPolicyConfig:
    net_arch: list = field(default_factory=lambda: [64, 64])
    """hidden layer widths of the policy and value networks (RLlib's fcnet_hiddens)"""
    activation: str = "tanh"
    """activation of the hidden layers: tanh, relu, elu or leaky_relu"""


@dataclass
class RllibConfig:
    env: EnvConfig
    """the environment; num_envs is the batch of the native vector env of each env runner"""
    algo: str
    """the RLlib algorithm: PPO"""
    total_timesteps: int
    """env steps to train for, summed over all env runners (whole iterations: at least this)"""
    num_env_runners: int = 2
    """RLlib env runners (Ray actors), each stepping one native vector env; 0: the driver"""
    seed: int = 0
    """seed of the env runners' envs and the networks"""
    eval: EvalConfig = field(default_factory=EvalConfig)
    """periodic and final deterministic evaluation (on the driver, as msenv-train's)"""
    policy: RllibPolicyConfig = field(default_factory=RllibPolicyConfig)
    """the networks of the policy"""
    hyperparameters: dict = field(default_factory=dict)
    """keyword arguments of RLlib's PPOConfig.training (lr, gamma, lambda_, minibatch_size, ...)"""

    def to_dict(self) -> dict:
        """The config as plain data (what config.yaml of a run holds)."""
        return dataclasses.asdict(self)


def load_rllib_config(path, overrides: dict | None = None) -> RllibConfig:
    """Load and check the RLlib YAML config at `path` (`config_file(name, "rllib")`);
    `overrides` maps dotted keys to values. Checking the hyperparameters imports Ray."""
    path = Path(path) if isinstance(path, str) else path
    source = str(path)
    config = _build(RllibConfig, read_config(path, overrides), source, "")

    def bad(key, message):
        raise ConfigError(f"{source}: '{key}' {message}")

    if config.algo not in RLLIB_ALGOS:
        bad("algo", f"must be one of {', '.join(RLLIB_ALGOS)}, got {config.algo!r}")
    if config.total_timesteps < 1:
        bad("total_timesteps", f"must be an integer in [1, inf), got {config.total_timesteps}")
    if config.env.num_envs < 1:
        bad("env.num_envs", f"must be an integer in [1, inf), got {config.env.num_envs}")
    if config.num_env_runners < 0:
        bad("num_env_runners", f"must be an integer in [0, inf), got {config.num_env_runners}")
    for key in ("episodes", "periodic_episodes"):
        if getattr(config.eval, key) < 1:
            bad(f"eval.{key}", f"must be an integer in [1, inf), got {getattr(config.eval, key)}")
    if config.eval.freq < 0:
        bad("eval.freq", f"must be an integer in [0, inf), got {config.eval.freq}")
    _check_policy(config, bad)
    _check_rllib_hyperparameters(config, source)
    _check_env(config, source, bad)
    return config


def _check_rllib_hyperparameters(config: RllibConfig, source: str) -> None:
    """Each hyperparameter is a keyword of the algorithm config's `training` (its own or
    AlgorithmConfig's), of the type of RLlib's default, and not negative."""
    from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
    from ray.rllib.algorithms.ppo import PPOConfig

    defaults = PPOConfig()
    allowed = (set(inspect.signature(PPOConfig.training).parameters)
               | set(inspect.signature(AlgorithmConfig.training).parameters)) - {"self", "kwargs"}
    for name, value in config.hyperparameters.items():
        key = f"hyperparameters.{name}"
        if name in _RLLIB_RESERVED:
            raise ConfigError(f"{source}: '{key}' is set by msenv-rllib; remove it")
        if name not in allowed or not hasattr(defaults, name):
            raise ConfigError(f"{source}: unknown key '{key}' for RLlib {config.algo}")
        default = getattr(defaults, name)
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if isinstance(default, bool):
            ok = isinstance(value, bool)
        elif isinstance(default, (int, float)):
            ok = number
        else:
            ok = True
        if not ok:
            raise ConfigError(f"{source}: '{key}' must be of type {type(default).__name__}, "
                              f"got {value!r} ({type(value).__name__})")
        if number and not value >= 0:
            raise ConfigError(f"{source}: '{key}' must be in [0, inf), got {value!r}")
