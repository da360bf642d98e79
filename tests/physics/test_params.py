"""PhysicsParams rejects every invalid value with a message naming it and its range."""

import math

import numpy as np
import pytest

from msenv.physics import PhysicsParams
from msenv.physics.params import RANGES


@pytest.mark.parametrize(
    "name, value",
    [
        ("mass", 0.0), ("mass", -1.0), ("mass", math.nan), ("mass", math.inf),
        ("k_regular", -1.0), ("k_face", -0.1), ("k_diagonal", math.nan),
        ("damping", -1.0), ("drag", -1.0), ("gravity", -9.81),
        ("floor_stiffness", -1.0), ("floor_damping", -1.0), ("friction", -0.5),
        ("friction_velocity", 0.0), ("dt", 0.0), ("dt", -1e-3), ("dt", 2.0), ("dt", "fast"),
        ("max_stretch", 1.0), ("cg_tolerance", 0.0), ("cg_max_iterations", 0),
        ("cg_max_iterations", 2.5),
    ],
)
def test_invalid_value_names_the_parameter_and_range(name, value):
    with pytest.raises(ValueError, match=rf"{name} must .*(\[|\()"):
        PhysicsParams(**{name: value})


def test_unknown_integrator_lists_the_known_ones():
    with pytest.raises(ValueError, match="integrator must be one of 'euler', 'semi-implicit'"):
        PhysicsParams(integrator="verlet")


def test_defaults_are_valid_and_replace_validates():
    params = PhysicsParams()
    assert params.integrator == "semi-implicit"
    assert params.replace(dt=2e-3).dt == 2e-3
    with pytest.raises(ValueError, match="dt"):
        params.replace(dt=0)
    with pytest.raises(ValueError, match="unknown"):
        params.replace(time_step=1e-3)


def test_zero_spring_constants_are_allowed():
    assert PhysicsParams(k_regular=0, k_face=0, k_diagonal=0).stiffness == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("value", ["5", b"5", True, np.bool_(False), 1 + 0j, None, [1.0]])
def test_only_real_numbers_are_taken_for_numbers(value):
    with pytest.raises(ValueError, match=r"mass must be a real number in \[1e-06, 1e\+06\]"):
        PhysicsParams(mass=value)


@pytest.mark.parametrize(
    "name, value",
    [("mass", 1e-310), ("mass", 1e307), ("k_regular", 1e300), ("stiffness_damping", 1e305),
     ("gravity", 1e300), ("dt", 5e-324), ("friction_velocity", 1e-300), ("max_stretch", 1e300),
     ("max_substep_travel", 1e300), ("cg_max_iterations", 10**12), ("mass", 10**400)],
)
def test_extreme_values_are_rejected_at_construction(name, value):
    # Each of these used to be accepted and then overflowed in the kernel (1 / mass, k x
    # stretch, travel / dt) into inf or NaN.
    with pytest.raises(ValueError, match=rf"{name} must be "):
        PhysicsParams(**{name: value})


def test_every_range_is_finite():
    for name, (low, high, _, _) in RANGES.items():
        assert np.isfinite(low) and np.isfinite(high), name


def test_numpy_numbers_and_negative_zero_are_accepted():
    params = PhysicsParams(mass=np.float32(2.0), k_face=np.int64(100), drag=-0.0,
                           cg_max_iterations=np.int64(50))
    assert (params.mass, params.k_face, params.cg_max_iterations) == (2.0, 100.0, 50)
    assert math.copysign(1.0, params.drag) == 1.0
