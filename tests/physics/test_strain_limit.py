"""Provot's strain limiting (kernels/stages/strain_limit.py): limited springs stop at their
limit under both integrators that run it, momentum is kept, springs within it are
untouched; explicit Euler and RK4 refuse it."""

import numpy as np
import pytest

from msenv.physics import Body, PhysicsParams, Simulator
from msenv.physics.kernels.stages.strain_limit import STRAIN_LIMITED
from tests.physics.conftest import assert_batch_equals_runs_alone
from tests.physics.test_cloth import NO_FLOOR, strip_strain
from tests.physics.test_collisions import momenta

DT = 2e-4


def pulled_strip(limit, integrator):
    """test_cloth's strip, clamped by its first column and pulled along x by a force that
    stretches it by 30 % in small strain (its springs' law), after 0.5 s; (sim, body, the
    strain between its columns 10 and 20)."""
    nx, nz, length, width, k_s, k_d = 30, 4, 1.5, 0.2, 1e4, 3e3
    force = 0.3 / strip_strain(1.0, nx, nz, length / nx, width / nz, k_s, k_d)
    strip = Body.cloth(length, width, nx, nz, origin=(0.0, 1.0, 0.0), strain_limit=limit)
    strip = strip.with_pinned(np.arange(nz + 1))
    forces = np.zeros((strip.num_particles, 3))
    forces[-(nz + 1):, 0] = force / (nz + 1)
    params = PhysicsParams(mass=0.01, k_regular=k_s, k_face=k_d, damping=0.5, drag=1.0,
                           gravity=0.0, dt=DT, integrator=integrator,
                           **NO_FLOOR)
    sim = Simulator(strip, params)
    sim.step(round(0.5 / params.dt), forces=forces)
    x = sim.x[0].reshape(nx + 1, nz + 1, 3)
    strain = (x[20, :, 0] - x[10, :, 0]).mean() / (10 * length / nx) - 1.0
    return sim, strip, strain


@pytest.mark.parametrize("integrator", STRAIN_LIMITED)
def test_a_strip_pulled_past_its_strain_limit_stops_at_it(integrator):
    sim, strip, strain = pulled_strip(None, integrator)
    assert not sim.unstable.any() and strain > 0.25  # 0.3 in small strain
    sim, strip, strain = pulled_strip(0.1, integrator)
    assert not sim.unstable.any() and np.abs(sim.v).max() < 1e-6
    # At its limit, a little past it: under three times the load that takes it there, two
    # sweeps a substep leave the 30 springs of a line 0.6 % of rest length past it (at
    # rest: what the load pulls out in a substep, the sweeps take back).
    assert 0.1 < strain < 0.107
    assert sim.spring_strain().max() < 0.1 + 0.012


@pytest.mark.parametrize("integrator", STRAIN_LIMITED)
def test_a_soft_cloth_held_at_two_corners_stretches_no_more_than_its_limit(integrator):
    """Provot's super-elastic corners: a soft 20 x 20 cloth hung by two corners stretches its
    springs near them by far more than 10 %, with the limit by 10 % at most; the held
    corners stay where they are."""
    n = 20

    def hang(limit):
        cloth = Body.cloth(1.0, 1.0, n, n, origin=(0.0, 2.0, 0.0), strain_limit=limit)
        corners = [0, n]  # particles (0, 0) and (0, n): the ends of the edge x = 0
        cloth = cloth.with_pinned(corners)
        params = PhysicsParams(mass=0.005, k_regular=300.0, k_face=100.0, damping=0.05,
                               drag=0.02, dt=DT, integrator=integrator,
                               **NO_FLOOR)
        sim = Simulator(cloth, params)
        sim.step(round(2.0 / params.dt))
        assert not sim.unstable.any()
        np.testing.assert_array_equal(sim.x[0, corners], cloth.positions[corners])
        return sim.spring_strain().max()

    assert hang(None) > 0.3
    assert hang(0.1) < 0.1 + 0.002


@pytest.mark.parametrize("integrator", STRAIN_LIMITED)
def test_strain_limiting_keeps_momentum(integrator):
    """A free soft cloth in zero gravity, spun about its normal fast enough to stretch it
    past 10 %: the limit holds it (its corners and edges weigh less than its middle), and
    its linear and angular momentum stay what they were."""
    cloth = Body.cloth(1.0, 1.0, 8, 8, strain_limit=0.1)
    params = PhysicsParams(k_regular=50.0, k_face=20.0, gravity=0.0, drag=0.0, damping=0.05,
                           dt=DT, integrator=integrator, **NO_FLOOR)
    sim = Simulator(cloth, params)
    rng = np.random.default_rng(3)
    start = cloth.positions - cloth.positions.mean(axis=0) + (0.0, 1.0, 0.0)
    spin = np.cross((0.0, 12.0, 0.0), start - start.mean(axis=0))
    sim.reset(positions=start, velocities=spin + rng.normal(0.0, 0.5, start.shape))
    linear, angular, _ = momenta(sim)
    sim.step(round(0.5 / params.dt))
    linear_after, angular_after, scale = momenta(sim)
    assert not sim.unstable.any()
    assert 0.09 < sim.spring_strain().max() < 0.1 + 1.1e-3  # at the limit
    assert np.abs(linear_after - linear).max() < 1e-12 * scale
    if integrator == "semi-implicit":  # linearized backward Euler keeps it to 1e-3 alone
        assert np.abs(angular_after - angular).max() < 1e-9 * np.abs(angular).max()


@pytest.mark.parametrize("integrator", STRAIN_LIMITED)
def test_springs_within_their_limit_are_left_as_they_were(integrator):
    """A cloth dropped flat on the floor, its springs never near 50 %: with that limit and
    without, the same trajectory bit for bit."""
    def drop(limit):
        cloth = Body.cloth(0.6, 0.6, 6, 6, origin=(0.0, 0.2, 0.0), strain_limit=limit)
        sim = Simulator(cloth, PhysicsParams(mass=0.01, dt=DT,
                                             integrator=integrator))
        sim.step(round(0.3 / sim.params.dt))
        return sim.x[0].copy(), sim.v[0].copy()

    for free, limited in zip(drop(None), drop(0.5)):
        np.testing.assert_array_equal(free, limited)


def test_a_call_of_many_substeps_equals_as_many_calls_of_one():
    """The semi-implicit step keeps the next substep's base force (drag included) between
    substeps; a limited spring's velocity change updates it, as a new call computes it."""
    cloth = Body.cloth(1.0, 1.0, 6, 6, origin=(0.0, 1.0, 0.0), strain_limit=0.05)
    params = PhysicsParams(mass=0.1, k_regular=20.0, k_face=5.0, damping=0.05, drag=0.5,
                           **NO_FLOOR)
    sims = [Simulator(cloth.with_pinned([0]), params) for _ in range(2)]
    sims[0].step(400)
    for _ in range(400):
        sims[1].step(1)
    assert sims[0].spring_strain().max() > 0.04  # the limit acted
    np.testing.assert_allclose(sims[0].x, sims[1].x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sims[0].v, sims[1].v, rtol=0, atol=1e-9)


@pytest.mark.parametrize("integrator", STRAIN_LIMITED)
def test_a_batch_of_limited_cloths_equals_separate_runs(integrator):
    cloth = Body.cloth(1.0, 1.0, 5, 5, origin=(0.0, 1.0, 0.0), strain_limit=0.1)
    cloth = cloth.with_pinned([0, 5])
    params = PhysicsParams(mass=0.01, k_regular=100.0, k_face=30.0, dt=DT,
                           integrator=integrator)
    rng = np.random.default_rng(1)
    start = cloth.positions + rng.normal(0.0, 0.02, (3, cloth.num_particles, 3))
    start[:, [0, 5]] = cloth.positions[[0, 5]]
    assert_batch_equals_runs_alone(cloth, params, start, calls=5, substeps=40)


def test_strain_limits_are_checked():
    cube = Body.cube()
    for limits, message in [(-0.1, "strain_limits"), (0.0, "strain_limits"),
                            (np.nan, "strain_limits"), (np.ones(3), "shape")]:
        with pytest.raises(ValueError, match=message):
            cube.with_strain_limits(limits)
    limited = cube.with_strain_limits(0.2)
    assert np.all(limited.strain_limits == 0.2)
    assert np.all(np.isinf(cube.strain_limits))
    with pytest.raises(ValueError, match="strain_limit"):
        Body.cloth(1.0, 1.0, 4, 4, strain_limit=-1.0)
    walker = Body.from_voxels(np.ones((2, 1, 1), bool), actuated=np.array([[[True]], [[False]]]))
    with pytest.raises(ValueError, match="actuated"):
        walker.with_strain_limits(0.1)
    # combine keeps each body's limits.
    scene = Body.combine(cube, limited.translated((3.0, 0.0, 0.0)))
    assert np.isinf(scene.strain_limits[:cube.num_springs]).all()
    assert np.all(scene.strain_limits[cube.num_springs:] == 0.2)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_integrators_without_strain_limiting_refuse_it(integrator):
    cloth = Body.cloth(1.0, 1.0, 4, 4, strain_limit=0.1)
    with pytest.raises(ValueError, match="integrator must be one of 'semi-implicit', 'implicit'"):
        Simulator(cloth, PhysicsParams(integrator=integrator))
    sim = Simulator(cloth)
    with pytest.raises(ValueError, match="strain_limits"):
        sim.update_params(integrator=integrator)
    assert sim.params.integrator == "semi-implicit"
    Simulator(Body.cloth(1.0, 1.0, 4, 4), PhysicsParams(integrator=integrator))  # no limits


def test_a_spring_between_two_pinned_particles_held_past_its_limit_is_left_alone():
    """A gripper may hold two neighbours farther apart than the limit: nothing can move them
    (no mass to share the correction), and the rest of the cloth steps on."""
    cloth = Body.cloth(1.0, 1.0, 4, 4, origin=(0.0, 1.0, 0.0), strain_limit=0.1)
    cloth = cloth.with_pinned([0, 1])
    sim = Simulator(cloth, PhysicsParams(dt=DT))
    start = cloth.positions.copy()
    start[1, 2] += 0.2  # particle 1 is 0.25 m from particle 0: now 0.45 m
    sim.reset(positions=start)
    sim.step(100)
    assert not sim.unstable.any() and np.isfinite(sim.x).all()
    np.testing.assert_array_equal(sim.x[0, :2], start[:2])
    (spring,) = np.flatnonzero((cloth.springs == [0, 1]).all(axis=1))
    assert sim.spring_strain()[0, spring] == pytest.approx(0.8)
