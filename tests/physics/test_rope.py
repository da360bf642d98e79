"""A rope (Body.rope): a chain of stretch springs, against the catenary and the hanging
chain's slowest pendulum mode, under every integrator."""

import math

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator

STIFF = dict(mass=0.01, floor_stiffness=0.0, floor_damping=0.0)
"""10 g particles, no floor: a rope of 50 segments whose stretch is stiff against its weight"""


def time_step(integrator: str) -> dict:
    """The stretch springs' axial mode is fast (sqrt(4 k / m) ~ 9000 rad/s): explicit Euler,
    which amplifies every undamped oscillation, needs a smaller step and axial damping."""
    return dict(dt=1e-5, damping=5.0) if integrator == "euler" else dict(dt=5e-5, damping=0.0)


def catenary_sag(length: float, span: float) -> float:
    """Sag of an inextensible chain of `length` hung between two points `span` apart at one
    height: a (cosh(span / 2a) - 1), with a from 2 a sinh(span / 2a) = length."""
    low, high = 1e-6 * length, 1e6 * length
    for _ in range(200):  # bisection in log a
        a = math.sqrt(low * high)
        low, high = (a, high) if 2 * a * math.sinh(span / (2 * a)) > length else (low, a)
    return a * (math.cosh(span / (2 * a)) - 1)


def bessel_j0(x: np.ndarray) -> np.ndarray:
    """J0 by its power series (converges fast for the x <= 2.405 used here)."""
    return sum((-1) ** k * (x / 2) ** (2 * k) / math.factorial(k) ** 2 for k in range(30))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_rope_pinned_at_both_ends_hangs_as_the_catenary_of_its_length(integrator):
    length, segments, span, height = 2.0, 50, 1.2, 3.0
    rope = Body.rope(length, segments, origin=(0.0, height, 0.0)).with_pinned([0, segments])
    # Start as a V of the rope's length between the two pins; drag brings it to rest.
    s = np.linspace(0.0, length, segments + 1)
    along = np.minimum(s, length - s) / (length / 2)  # 0 at the pins, 1 at the middle
    x = np.zeros((segments + 1, 3))
    x[:, 0] = s / length * span
    x[:, 1] = height - along * math.sqrt((length / 2) ** 2 - (span / 2) ** 2)
    params = PhysicsParams(k_regular=5e5, drag=0.1, integrator=integrator, **STIFF,
                           **time_step(integrator))
    sim = Simulator(rope, params)
    sim.x = x[None]
    sim.step(round(3.0 / params.dt))
    assert not sim.unstable.any()
    assert np.abs(sim.v).max() < 1e-3  # at rest
    stretch = np.linalg.norm(np.diff(sim.x[0], axis=0), axis=1).sum() / length - 1
    assert stretch < 1e-3  # stiff: the chain keeps its length
    sag = height - sim.x[0, :, 1].min()
    assert abs(sag - catenary_sag(length, span)) < 0.01 * span


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_hanging_chain_swings_at_its_slowest_mode(integrator):
    """Omega_1 = (2.405 / 2) sqrt(g / L), 2.405 the first zero of J0, whose mode shape is
    J0(2.405 sqrt(z / L)), z measured up from the free end (Bernoulli's hanging chain)."""
    length, segments, g = 1.0, 50, 9.81
    rope = Body.rope(length, segments, origin=(0.0, 2.0, 0.0), direction=(0, -1, 0))
    rope = rope.with_pinned([0])
    z = length - np.linspace(0.0, length, segments + 1)
    x = rope.positions.copy()
    x[1:, 0] = 0.01 * bessel_j0(2.405 * np.sqrt(z[1:] / length))  # 1 cm: small swings
    params = PhysicsParams(k_regular=2e5, drag=0.0, gravity=g, integrator=integrator, **STIFF,
                           **time_step(integrator))
    sim = Simulator(rope, params)
    sim.x = x[None]
    sample = 0.002
    tip = []
    for _ in range(round(8.0 / sample)):  # nearly five periods
        sim.step(round(sample / params.dt))
        tip.append(sim.x[0, -1, 0])
    tip = np.array(tip)
    t = sample * np.arange(1, tip.size + 1)
    i = np.flatnonzero(np.sign(tip[1:]) != np.sign(tip[:-1]))
    crossings = t[i] - tip[i] * (t[i + 1] - t[i]) / (tip[i + 1] - tip[i])
    assert crossings.size >= 8
    omega = np.pi / np.median(np.diff(crossings))
    assert omega == pytest.approx(1.2024 * math.sqrt(g / length), rel=0.02)


def test_rope_arguments_are_checked():
    rope = Body.rope(2.0, 4, origin=(1.0, 2.0, 3.0), direction=(0.0, 0.0, 2.0))
    np.testing.assert_allclose(rope.positions[-1], (1.0, 2.0, 5.0))
    np.testing.assert_allclose(rope.rest_lengths, 0.5)
    assert rope.num_cells == 0 and len(rope.faces) == 0
    with pytest.raises(ValueError, match="segments must be an integer in"):
        Body.rope(1.0, 0)
    with pytest.raises(ValueError, match="length must be in"):
        Body.rope(-1.0)
    with pytest.raises(ValueError, match="direction must be a non-zero vector"):
        Body.rope(direction=(0, 0, 0))
    with pytest.raises(ValueError, match="direction must be three real numbers"):
        Body.rope(direction=(1, 0))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_rope_dropped_on_the_floor_comes_to_rest_on_it(integrator):
    """A 20-segment rope dropped level from 0.3 m lands, stops (floor damping 20 N s/m, 0.45
    of the 10 g particles' critical) and lies straight on the floor, sunk by its weight over
    the floor stiffness. The implicit solve damps the bounce by itself: at 2 N s/m, its
    velocities decay geometrically to denormals within the 3 s, where the solve once divided
    0 by 0 and froze the rope as unstable (1.25 s)."""
    rope = Body.rope(1.0, 20, origin=(0.0, 0.3, 0.0), direction=(1.0, 0.0, 0.0))
    step = dict(dt=2e-5, damping=1.0) if integrator == "euler" else dict(dt=2e-4, damping=0.05)
    params = PhysicsParams(mass=0.01, k_regular=500.0, drag=0.005,
                           floor_damping=2.0 if integrator == "implicit" else 20.0,
                           integrator=integrator, **step)
    sim = Simulator(rope, params)
    sim.step(round(3.0 / params.dt))
    assert not sim.unstable.any()
    assert np.abs(sim.v).max() < 1e-6
    sunk = 0.01 * 9.81 / params.floor_stiffness
    assert sim.x[0, :, 1] == pytest.approx(-sunk, rel=1e-3)
    assert sim.x[0, :, 0] == pytest.approx(rope.positions[:, 0], abs=1e-6)  # straight, in place
