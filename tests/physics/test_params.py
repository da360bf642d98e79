"""PhysicsParams rejects every invalid value with a message naming it and its range."""

import math

import pytest

from msenv.physics import PhysicsParams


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
