"""Cloth (Body.cloth): stretch and shear springs against the lattice's membrane stiffness,
bending by fold elements against a clamped rod, and a cloth dropped on the floor and on a
cube."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator
from tests.physics.test_collisions import inside_other_cells

NO_FLOOR = dict(floor_stiffness=0.0, floor_damping=0.0)


def strip_strain(force: float, nx: int, nz: int, hx: float, hz: float, k_s: float,
                 k_d: float) -> float:
    """Strain of a strip of nx x nz cells (hx by hz) pulled along x by `force`, its sides
    free: a uniform strain, nz + 1 stretch springs and 2 nz shear springs across every cut,
    the lateral strain r e_xx set by zero force across the strip."""
    d2 = hx * hx + hz * hz
    ratio = -2 * k_d * hx * hx / (k_s * d2 + 2 * k_d * hz * hz)
    return force / ((nz + 1) * k_s * hx + 2 * nz * k_d * hx * (hx * hx + ratio * hz * hz) / d2)


def test_a_cloth_strip_stretched_by_a_force_lengthens_as_its_springs_say():
    nx, nz, length, width, force = 30, 4, 1.5, 0.2, 20.0
    k_s, k_d = 1e4, 3e3
    strip = Body.cloth(length, width, nx, nz, origin=(0.0, 1.0, 0.0))
    strip = strip.with_pinned(np.arange(nz + 1))  # the first column
    forces = np.zeros((strip.num_particles, 3))
    forces[-(nz + 1):, 0] = force / (nz + 1)  # the last column, pulled along x
    params = PhysicsParams(mass=0.01, k_regular=k_s, k_face=k_d, damping=0.5, drag=1.0,
                           gravity=0.0, dt=2e-4, **NO_FLOOR)
    sim = Simulator(strip, params)
    sim.step(round(0.5 / params.dt), forces=forces)
    assert not sim.unstable.any() and np.abs(sim.v).max() < 1e-6
    # The strain away from the ends (St Venant: the clamp and the load spread within a width).
    x = sim.x[0].reshape(nx + 1, nz + 1, 3)
    strain = (x[20, :, 0] - x[10, :, 0]).mean() / (10 * length / nx) - 1.0
    expected = strip_strain(force, nx, nz, length / nx, width / nz, k_s, k_d)
    assert strain == pytest.approx(expected, rel=0.02)
    # Without shear springs, each of the nz + 1 lines takes its share alone.
    lines_only = strip_strain(force, nx, nz, length / nx, width / nz, k_s, 0.0)
    assert lines_only == pytest.approx(force / ((nz + 1) * k_s * length / nx))


@pytest.mark.parametrize("integrator", ["semi-implicit", "implicit"])
def test_a_cloth_strip_clamped_at_one_edge_bends_like_a_rod_of_its_bending_per_width(integrator):
    """D = E I / W: the strip's tip sags under its weight by q L^4 / (8 E I), as the rod of
    test_rod (-0.15 % there at 20 segments); clamped by its first two columns, so the
    cantilever is L - hx / 2."""
    nx, nz, length, width, ei, mu = 20, 4, 1.0, 0.2, 73.0, 1.0
    hx, hz = length / nx, width / nz
    strip = Body.cloth(length, width, nx, nz, origin=(0.0, 1.0, 0.0),
                       bending_stiffness=ei / width)
    strip = strip.with_pinned(np.arange(2 * (nz + 1)))
    particle = mu / width * hx * hz  # areal density times the cell area
    params = PhysicsParams(mass=particle, k_regular=2e5, k_face=2e4, damping=0.0,
                           drag=60 * particle, integrator=integrator,
                           dt=2e-4 if integrator == "implicit" else 2e-5, **NO_FLOOR)
    sim = Simulator(strip, params)
    sim.step(round(0.6 / params.dt))
    assert not sim.unstable.any() and np.abs(sim.v).max() < 1e-4
    sag = 1.0 - sim.x[0, -(nz + 1):, 1]
    expected = mu * 9.81 * (length - hx / 2) ** 4 / (8 * ei)
    assert sag.mean() == pytest.approx(expected, rel=0.03)
    assert np.ptp(sag) < 1e-3 * sag.mean()  # cylindrical: a plate of Poisson ratio 0


def test_cloth_bending_energy_is_the_plates_under_uniform_curvature():
    """Bent onto a cylinder of curvature kappa (along x, then along z), the fold elements
    store D / 2 kappa^2 per area, less the half cells at the two bent-across edges."""
    nx, nz, width, depth, d, kappa = 8, 6, 0.8, 0.9, 2.0, 0.5
    cloth = Body.cloth(width, depth, nx, nz, bending_stiffness=d)
    sim = Simulator(cloth)
    for axis, cells, size, other in ((0, nx, width, depth), (2, nz, depth, width)):
        x = cloth.positions.copy()
        s = x[:, axis].copy()  # bent about the other in-plane axis: arc length s on radius 1/kappa
        x[:, axis] = np.sin(kappa * s) / kappa
        x[:, 1] = (1.0 - np.cos(kappa * s)) / kappa
        sim.x = x
        h = size / cells
        # Each fold is the angle between neighbouring cells' chords, kappa h exactly; the
        # lines along the bend (and the diagonals) stay flat.
        expected = 0.5 * d * kappa ** 2 * (size - h) * other
        assert sim.dihedral_energy()[0] == pytest.approx(expected, rel=1e-9)


def test_a_cloth_dropped_on_the_floor_comes_to_rest_flat():
    cloth = Body.cloth(1.0, 1.0, 10, 10, origin=(0.0, 0.0, 0.0), bending_stiffness=1e-3)
    x = cloth.positions.copy()
    x[:, 1] = 0.05 + 0.3 * x[:, 0]  # tilted: one edge lands first, the rest folds down on it
    # 10 g particles: a floor damping of 2 N s/m keeps the semi-implicit step inside its
    # damping limit 2 m / c_floor.
    params = PhysicsParams(mass=0.01, k_regular=500.0, k_face=100.0, damping=0.05, drag=0.005,
                           floor_damping=2.0, dt=2e-4)
    sim = Simulator(cloth, params)
    sim.x = x
    sim.step(round(3.0 / params.dt))
    assert not sim.unstable.any()
    assert np.abs(sim.v).max() < 1e-3  # at rest
    assert np.abs(sim.x[0, :, 1]).max() < 1e-3  # flat on the floor (its weight sinks 2 um)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_batch_of_cloths_equals_separate_runs(integrator):
    cloth = Body.cloth(0.5, 0.5, 4, 4, origin=(0.0, 0.05, 0.0), bending_stiffness=1e-3)
    params = PhysicsParams(mass=0.01, k_regular=500.0, k_face=100.0, integrator=integrator,
                           floor_damping=2.0, dt=2e-4, stiffness_damping=1e-3)
    rng = np.random.default_rng(5)
    starts = cloth.positions + 0.02 * rng.standard_normal((3, cloth.num_particles, 3))
    batch = Simulator(cloth, params, num_envs=3)
    batch.x = starts
    singles = []
    for start in starts:
        sim = Simulator(cloth, params)
        sim.x = start
        singles.append(sim)
    for _ in range(20):
        batch.step(25)
        for sim in singles:
            sim.step(25)
    for i, sim in enumerate(singles):
        np.testing.assert_array_equal(batch.x[i], sim.x[0])
        np.testing.assert_array_equal(batch.v[i], sim.v[0])


def test_cloth_topology():
    cloth = Body.cloth(2.0, 1.0, 4, 2, origin=(1.0, 3.0, 0.0), bending_stiffness=1.0)
    assert cloth.num_particles == 15
    assert cloth.count_springs(0) == 4 * 3 + 5 * 2 and cloth.count_springs(1) == 2 * 8
    np.testing.assert_allclose(cloth.positions[-1], (3.0, 3.0, 1.0))
    assert cloth.particle_masses.sum() == pytest.approx(8.0)  # one per cell
    # Interior lines: 3 along z of 2 cells, 1 along x of 4 cells; two elements each.
    assert cloth.num_dihedrals == 2 * (3 * 2 + 4)
    np.testing.assert_allclose(cloth.dihedral_stiffness[:12], 1.0 * 0.5 / (4 * 0.5))
    assert Body.cloth(1.0, 1.0, 3, 3).num_dihedrals == 0


@pytest.mark.parametrize("arguments, message", [
    (dict(nx=0), "nx must be an integer in"),
    (dict(nz=2.5), "nz must be an integer in"),
    (dict(width=0.0), "width must be in"),
    (dict(depth=-1.0), "depth must be in"),
    (dict(bending_stiffness=-1.0), "bending_stiffness must be in"),
    (dict(origin=(0, 0)), "origin must be three real numbers"),
])
def test_cloth_arguments_are_checked(arguments, message):
    with pytest.raises(ValueError, match=message):
        Body.cloth(**arguments)


DRAPE_STEP = {"euler": 2e-5, "semi-implicit": 1e-4, "rk4": 4e-4, "implicit": 1e-3}


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_cloth_dropped_on_a_cube_drapes_over_it_without_entering_it(integrator):
    """A 1.6 m cloth dropped 0.1 m onto a unit cube on the floor: its middle comes to rest
    on the top face, its borders hang down the sides, and no particle of it is ever inside
    the cube (the cloth has no faces: its particles meet the cube's, not the other way).
    Each integrator at a step it is stable at: Euler, the least stable, at a fifth of the
    semi-implicit step and through the landing only (1 s).

    Light cloth particles (2.5-10 g against the cube's 1 kg) need a soft contact: a particle
    that slides past a face's edge into its skin gets the push of its depth at once, kc
    depth^2 / 2 of energy, and at the cubes' contact stiffness that is many times what the
    drop gave the particle (the cloth never settles). 300 N/m holds each particle's weight
    0.3 mm into the 5 mm skin."""
    cube = Body.cube()
    cloth = Body.cloth(1.6, 1.6, 16, 16, origin=(-0.3, 1.1, -0.3), bending_stiffness=1e-3)
    scene = Body.combine(cube, cloth).with_particle_masses(
        np.concatenate([np.full(cube.num_particles, 100.0), cloth.particle_masses]))
    euler = integrator == "euler"
    params = PhysicsParams(mass=0.01, k_regular=2000.0, k_face=400.0, damping=0.05, drag=0.02,
                           contact_stiffness=300.0, contact_damping=0.5,
                           friction_velocity=0.1, dt=DRAPE_STEP[integrator],
                           integrator=integrator)
    sim = Simulator(scene, params)
    for _ in range(4 if euler else 14):  # 0.25 s each
        sim.step(round(0.25 / params.dt))
        assert not sim.unstable.any()
        assert not inside_other_cells(sim.body, sim.x[0])
    if euler:
        return
    x = sim.x[0, cube.num_particles:].reshape(17, 17, 3)
    top = sim.x[0, cube.top_particles(), 1].mean()
    margin = 0.05 * 0.1  # the contact skin: 5 % of the scene's shortest edge, the cloth's
    assert np.abs(sim.v).max() < 2e-2  # at rest
    middle = x[4:13, 4:13, 1]  # over the top face, away from its edges
    assert (middle > top).all() and (middle < top + margin).all()
    assert (x[[0, 0, -1, -1], [0, -1, 0, -1], 1] < top - 0.3).all()  # the corners hang
