"""Every keyword argument is checked at construction: a bad value raises a ValueError that
names it; a value that is accepted runs. Every argument and its default is discoverable."""

import dataclasses
import inspect
import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import msenv  # noqa: F401  (registers the ids)
from msenv.envs import ENV_ARGUMENTS, env_parameters, make_hold_height, make_soft_landing_vector
from msenv.physics import Body, PhysicsParams, Simulator
from msenv.tasks import (Carrier, ClothFold, HoldHeight, Jumper, Pusher, RopeReach, SoftLanding,
                         Walker)

IDS = {"msenv/SoftLanding-v0": SoftLanding, "msenv/HoldHeight-v0": HoldHeight,
       "msenv/Walker-v0": Walker, "msenv/Jumper-v0": Jumper, "msenv/Carrier-v0": Carrier,
       "msenv/Pusher-v0": Pusher, "msenv/RopeReach-v0": RopeReach,
       "msenv/ClothFold-v0": ClothFold}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        *[(dict(render_width=value), "render_width must be an integer in \\[16, 4096\\]")
          for value in (-1, 0, 1.5, True, np.nan, 1e300)],
        *[(dict(size=value), "size must be a real number")
          for value in ("1", None, [1.0], 1 + 1j)],
        (dict(render_height="480"), "render_height"),
        (dict(size=1e-300), "size must be in"),
        (dict(size=1e110), "size must be in"),
        (dict(resolution=1e300), "resolution must be an integer in \\[1, 64\\]"),
        (dict(dt=5e-324), "dt must be in \\[1e-07, 1\\]"),
        (dict(mass="5"), "mass must be a real number"),
        (dict(mass=1e307), "mass must be in"),
        (dict(mass=1e-310), "mass must be in"),
        (dict(drag=True), "drag must be a real number"),
        (dict(stiffness_damping=1e305), "stiffness_damping must be in"),
        (dict(stiffness_range="12"), "stiffness_range must be a \\(low, high\\) pair"),
        (dict(stiffness_range=(1.0, 1e300)), "stiffness_range must satisfy"),
        (dict(mass_range=(0.5, "2")), "mass_range must be a \\(low, high\\) pair"),
        (dict(stiffness_scale_range=(1.0, 1e6)), "stiffness_scale_range must"),
        (dict(substeps=1e300), "substeps must be an integer in \\[1, 1000000\\]"),
        (dict(substeps=2**63), "substeps must be an integer"),
        (dict(substeps=10**12), "substeps must be an integer"),
        (dict(max_force=np.inf), "max_force must be"),
        (dict(arena_size=1e300), "arena_size must be in"),
        (dict(body=["cube"]), "body must be one of 'cube', 'four_cubes'"),
        (dict(integrator=np.array(["rk4"])), "integrator must be one of"),
        (dict(action_mode=b"force"), "action_mode must be one of"),
        (dict(num_envs=3), "num_envs is for gymnasium.make_vec"),
    ],
)
@pytest.mark.parametrize("env_id", IDS)
def test_bad_arguments_raise_a_value_error_naming_them(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


def test_task_arguments_are_checked_as_strictly():
    with pytest.raises(ValueError, match="max_tilt must be a real number"):
        gym.make("msenv/SoftLanding-v0", max_tilt="0.1")
    with pytest.raises(ValueError, match="impact_weight must be in"):
        gym.make("msenv/SoftLanding-v0", impact_weight=1e308)
    with pytest.raises(ValueError, match="target_range must be a \\(low, high\\) pair"):
        gym.make("msenv/HoldHeight-v0", target_range="12")


@pytest.mark.parametrize("kwargs", [dict(max_tilt=-0.0), dict(max_lateral_speed=-0.0),
                                    dict(max_tilt=0.0, max_lateral_speed=0.0)])
def test_negative_zero_is_zero(kwargs):
    env = gym.make("msenv/SoftLanding-v0", **kwargs)
    obs, _ = env.reset(seed=0)
    env.step(env.action_space.sample())
    assert np.isfinite(obs).all()


def test_unknown_keyword_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="unexpected keyword argument 'mas'"):
        gym.make("msenv/HoldHeight-v0", mas=2.0)


def test_complex_and_string_actions_are_rejected():
    env = gym.make("msenv/HoldHeight-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions? must be real numbers"):
        env.step(np.array([0.5 + 0.5j, 0.0, 0.0]))
    with pytest.raises(ValueError, match="actions? must be real numbers"):
        env.step(np.array(["1", "0", "0"]))


def test_the_single_env_takes_numpy_integer_seeds():
    env = gym.make("msenv/HoldHeight-v0")
    first, _ = env.reset(seed=np.int64(3))
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(first, again)


@pytest.mark.parametrize("seed", [True, np.True_, 3.0, "3"])
def test_the_single_and_vector_envs_refuse_the_same_seeds(seed):
    vector = gym.make_vec("msenv/HoldHeight-v0", num_envs=1,
                          vectorization_mode="vector_entry_point")
    for env in (gym.make("msenv/HoldHeight-v0").unwrapped, vector):
        with pytest.raises(ValueError, match="seed must be an int"):
            env.reset(seed=seed)


def test_a_control_step_of_seconds_has_a_positive_frame_rate():
    # Rounded to an int it would be 0 frames/s, at which no video can be written.
    assert gym.make("msenv/HoldHeight-v0", dt=1.0, substeps=5).metadata["render_fps"] == 0.2
    assert gym.make("msenv/HoldHeight-v0").metadata["render_fps"] == 50


@pytest.mark.parametrize("env_id, kwargs, match", [
    ("msenv/SoftLanding-v0", dict(drop_height_range=(50.0, 60.0)),
     "drop_height_range must start the body inside the arena"),
    ("msenv/SoftLanding-v0", dict(drop_height_range=(1.0, 2.0), arena_size=2.5),
     "drop_height_range must start the body inside the arena"),
    ("msenv/SoftLanding-v0", dict(size=50.0), "drop_height_range must start the body inside"),
    ("msenv/HoldHeight-v0", dict(target_range=(1.0, 30.0)),
     "target_range must lie inside the arena"),
    ("msenv/HoldHeight-v0", dict(size=15.0), "target_range \\(by default 1.6 to 4 times"),
    ("msenv/Walker-v0", dict(size=30.0), "arena_size must hold the scene's start"),
    ("msenv/Walker-v0", dict(arena_size=1.5), "arena_size must hold the scene's start"),
    ("msenv/RopeReach-v0", dict(arena_size=0.5), "arena_size must hold the scene's start"),
    ("msenv/Pusher-v0", dict(box_distance=80.0), "Pusher's box_size, box_distance"),
    ("msenv/SoftLanding-v0", dict(size=3000.0, arena_size=1000.0),
     "must keep every particle within 1000 m of the scene's centroid"),
    ("msenv/SoftLanding-v0", dict(size=3000.0, arena_size=1e6), "arena_size must be in"),
])
def test_starts_targets_and_bodies_outside_the_arena_are_rejected(env_id, kwargs, match):
    # Each would end every episode as escaped at its first step, or be observed clipped.
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id, kwargs", [
    ("msenv/HoldHeight-v0", dict(target_range=(1.0, 20.0))),  # a target at the edge is in
    ("msenv/HoldHeight-v0", dict(size=10.0)),
    ("msenv/Pusher-v0", dict(box_distance=30.0)),  # the scene's centroid stays inside
    ("msenv/HoldHeight-v0", dict(body=np.ones((41, 1, 1), dtype=bool))),  # 41 m, centred
])
def test_scenes_reaching_past_the_arena_with_their_centroid_inside_are_taken(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    assert not terminated and info["reward_escaped"] == 0.0


def test_a_large_body_and_its_targets_are_observed_unclipped():
    env = gym.make("msenv/HoldHeight-v0", size=100.0, arena_size=1000.0).unwrapped
    obs, _ = env.reset(seed=0)
    layout = env.observation_layout
    assert env.task.targets[0] > 100.0  # 1.6 to 4 times the 50 m rest centroid height
    np.testing.assert_allclose(obs[layout["target_height"]], env.task.targets, rtol=1e-6)
    positions = obs[layout["positions"]].reshape(-1, 3)
    np.testing.assert_allclose(positions, env.sim.x[0] - env.sim.x[0].mean(axis=0), atol=1e-4)
    assert env.observation_space.contains(obs)


def test_the_vector_env_takes_numpy_integers():
    env = gym.make_vec("msenv/HoldHeight-v0", num_envs=np.int64(2),
                       vectorization_mode="vector_entry_point")
    first, _ = env.reset(seed=np.int64(3))
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(first, again)
    seeded, _ = env.reset(seed=np.array([3, 4]))
    np.testing.assert_array_equal(seeded, again)
    with pytest.raises(ValueError, match="seed must be an int or a sequence of 2 ints"):
        env.reset(seed=[3])
    with pytest.raises(ValueError, match="seed must be"):
        env.reset(seed="3")


@pytest.mark.parametrize("env_id, task_class", IDS.items())
def test_every_keyword_and_its_default_is_in_the_signature_and_docstring(env_id, task_class):
    entry = gym.spec(env_id).entry_point
    factory = getattr(msenv.envs, entry.split(":")[1])
    signature = inspect.signature(factory)
    names = [p.name for p in env_parameters(task_class)]
    assert list(signature.parameters) == names
    assert set(names) - set(inspect.signature(task_class.__init__).parameters) == set(ENV_ARGUMENTS)
    doc = inspect.getdoc(factory)
    for parameter in signature.parameters.values():
        assert f"| `{parameter.name}` | `{parameter.default!r}` |" in doc, parameter.name
    assert "**kwargs" not in str(signature)


def test_vector_factories_take_num_envs_and_the_same_keywords():
    signature = inspect.signature(make_soft_landing_vector)
    assert list(signature.parameters)[0] == "num_envs"
    assert "drop_height_range" in signature.parameters and "dt" in signature.parameters
    assert inspect.signature(make_hold_height).parameters["dt"].default == 2e-3


# ------------------------------------------------------------------------ property-based test
_STRINGS = ["cube", "four_cubes", "euler", "semi-implicit", "rk4", "implicit", "stiffness",
            "force", "particle", "body", "rgb_array", "human", "", "x"]
_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-10.0, 3e4),
    st.integers(-3, 12),
    st.sampled_from([0, -1, 10**7, 10**12, 2**63, 10**400, -0.0, 5e-324, 1e-310, 1e300]),
    st.booleans(),
    st.none(),
    st.sampled_from(_STRINGS),
    st.complex_numbers(max_magnitude=10.0),
    st.tuples(st.floats(-1.0, 1e4), st.floats(-1.0, 1e4)),
    st.lists(st.floats(allow_nan=False), max_size=3),
)


def _plausible(default):
    """Values near an argument's default, of its type: most are accepted."""
    if isinstance(default, bool) or default is None:
        return st.one_of(st.none(), st.floats(0.0, 1e4), st.sampled_from(_STRINGS),
                         st.tuples(st.floats(0.0, 1e4), st.floats(0.0, 1e4)))
    if isinstance(default, int):
        return st.integers(1, max(2 * default, 3))
    if isinstance(default, float):
        return st.floats(0.0, max(4.0 * default, 1.0))
    if isinstance(default, str):
        return st.sampled_from(_STRINGS)
    return st.tuples(st.floats(0.0, 5.0), st.floats(0.0, 5.0)).map(lambda pair: tuple(sorted(pair)))


def _keywords(parameters):
    """Dictionaries of 1 to 3 of `parameters` (name -> default), each value near its default
    (three times in four) or anything at all."""
    defaults = dict(parameters)
    return st.lists(st.sampled_from(sorted(defaults)), min_size=1, max_size=3,
                    unique=True).flatmap(lambda names: st.fixed_dictionaries(
                        {name: _either(_plausible(defaults[name])) for name in names}))


def _either(plausible):
    """`plausible` three times in four, else anything of _VALUES."""
    return st.integers(0, 3).flatmap(lambda pick: _VALUES if pick == 0 else plausible)


_FUZZ = settings(max_examples=400, deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
_FUZZ_CONTACT = settings(_FUZZ, max_examples=100)
"""the scenes of two bodies in contact step some 10x slower: fewer examples keep the suite short"""
CONTACT_IDS = ("msenv/Carrier-v0", "msenv/Pusher-v0")


def _runs_finite(env, seed: int) -> None:
    """50 steps of random actions: finite observations inside the space, finite rewards."""
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    for _ in range(50):
        assert env.observation_space.contains(obs)
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.isfinite(reward), info
        assert all(np.isfinite(v) for v in info.values() if isinstance(v, float))
        if terminated or truncated:
            obs, _ = env.reset()
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("env_id, task_class", IDS.items())
def test_fuzzed_keywords_are_rejected_by_name_or_run_finite(env_id, task_class):
    parameters = [(p.name, p.default) for p in env_parameters(task_class)
                  if p.name not in ("render_mode", "render_width", "render_height")]

    @(_FUZZ_CONTACT if env_id in CONTACT_IDS else _FUZZ)
    @given(_keywords(parameters))
    def check(kwargs):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # no silent conversions
                env = gym.make(env_id, **kwargs)
        except ValueError as error:
            assert any(name in str(error) for name in kwargs), (kwargs, error)
            event("rejected")
            return
        event("accepted")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            _runs_finite(env, seed=0)

    check()


@_FUZZ
@given(_keywords([(f.name, f.default) for f in dataclasses.fields(PhysicsParams)]))
def test_fuzzed_physics_params_are_rejected_by_name_or_step_finite(kwargs):
    try:
        params = PhysicsParams(**kwargs)
    except ValueError as error:
        assert any(name in str(error) for name in kwargs), (kwargs, error)
        event("rejected")
        return
    event("accepted")
    sim = Simulator(Body.cube().translated((0.0, 0.5, 0.0)), params, num_envs=2)
    rng = np.random.default_rng(0)
    for _ in range(50):
        sim.step(2, forces=rng.normal(0.0, 10.0, (2, 8, 3)))
        for value in (sim.x, sim.v, sim.energy(), sim.contact_force(), sim.centroid()):
            assert np.isfinite(value).all(), (kwargs, sim.unstable)
