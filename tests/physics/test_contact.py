"""The penalty floor: a dropped cube comes to rest, stays put, and friction obeys Coulomb,
under every integrator (the fused explicit pass, RK4's stages and the implicit solve each
reach the floor's force law through a path of their own)."""

import numpy as np
import pytest

from msenv.physics import Body, PhysicsParams, Simulator
from msenv.physics.params import INTEGRATORS

PENETRATION_TOLERANCE = 0.02
"""deepest a particle may sink into the floor (m) when a cube lands from 1 m at the defaults;
README.md quotes it"""


@pytest.fixture(scope="module", params=INTEGRATORS)
def landed(request):
    """A unit cube dropped from 1 m at the default parameters, with its record."""
    sim = Simulator(Body.cube().translated((0.0, 1.0, 0.0)),
                    PhysicsParams(integrator=request.param))
    steps_per_record = 10
    lowest, fastest = [], []
    for _ in range(round(5.0 / (sim.params.dt * steps_per_record))):
        sim.step(steps_per_record)
        lowest.append(sim.lowest_height()[0])
        fastest.append(np.abs(sim.v[0]).max())
    return sim, np.array(lowest), np.array(fastest)


def test_dropped_cube_comes_to_rest_within_five_seconds(landed):
    sim, _, fastest = landed
    assert fastest.max() > 1.0  # it did fall
    assert np.linalg.norm(sim.v[0], axis=1).max() < 1e-3


def test_dropped_cube_never_sinks_past_the_tolerance(landed):
    _, lowest, _ = landed
    assert lowest.min() < 0.0  # the floor is a penalty: contact needs some depth
    assert lowest.min() > -PENETRATION_TOLERANCE


def test_resting_cube_stays_put_for_a_minute(landed):
    sim, _, _ = landed
    rested = sim.x[0].copy()
    for _ in range(60):
        sim.step(1000)
        assert np.linalg.norm(sim.v[0], axis=1).max() < 1e-3
    assert np.abs(sim.x[0] - rested).max() < 1e-4
    assert not sim.unstable[0]


def test_resting_floor_force_carries_the_weight(landed):
    sim, _, _ = landed
    sim.step(10)
    total_mass = sim.params.mass * sim.body.num_particles
    np.testing.assert_allclose(sim.contact_force()[0], [0.0, total_mass * 9.81, 0.0], atol=1e-3)
    assert sim.peak_contact_force()[0] == pytest.approx(total_mass * 9.81, rel=1e-4)


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("mu, v0, dt", [(0.5, 2.0, 1e-3), (0.3, 1.0, 1e-3), (0.8, 3.0, 5e-4)])
def test_sliding_cube_stops_at_the_coulomb_distance(integrator, mu, v0, dt):
    params = PhysicsParams(friction=mu, drag=0.0, dt=dt, integrator=integrator)
    sim = Simulator(Body.cube(), params)
    sim.step(round(2.0 / dt))  # settle onto the floor
    start = sim.centroid()[0, 0]
    sim.v = sim.v + np.array([v0, 0.0, 0.0])
    for _ in range(round(10.0 / (10 * dt))):
        sim.step(10)
        if np.abs(sim.centroid_velocity()[0, 0]) < 1e-4:
            break
    distance = sim.centroid()[0, 0] - start
    assert distance == pytest.approx(v0**2 / (2 * mu * 9.81), rel=0.05)
