"""Cloth (Body.cloth): stretch and shear springs against the lattice's membrane stiffness,
bending by fold elements against a clamped rod, and a cloth dropped on the floor and on a
cube."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator
from msenv.physics.kernels.layout import SPILL_MIN_BODIES
from msenv.physics.kernels.stages.contact import SHEET, face_projection
from tests.physics.conftest import (assert_batch_equals_runs_alone,
                                   assert_force_is_minus_the_energy_gradient)
from tests.physics.test_collisions import inside_other_cells, momenta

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


@pytest.mark.parametrize("fold_degrees", [30.0, 120.0, 170.0])
def test_a_folded_cloths_bending_force_is_minus_the_gradient_of_its_energy(fold_degrees):
    """Two cells folded about their shared grid line, past a right angle too (where the fold
    stage's arctangent takes its x < 0 branch): one semi-implicit step from rest with only
    bending acting gives v = dt f / m, f minus the gradient of the dihedral energy."""
    cloth = Body.cloth(1.0, 0.5, 2, 1, bending_stiffness=0.1)
    x = cloth.positions.copy()
    angle = np.radians(fold_degrees)
    beyond = x[:, 0] > 0.5 + 1e-9  # the second cell's far edge, rotated about x = 0.5
    lever = x[beyond, 0] - 0.5
    x[beyond, 0] = 0.5 + lever * np.cos(angle)
    x[beyond, 1] = x[beyond, 1] + lever * np.sin(angle)
    x += 0.01 * np.random.default_rng(2).standard_normal(x.shape)
    params = PhysicsParams(mass=1.0, k_regular=0.0, k_face=0.0, k_diagonal=0.0, gravity=0.0,
                           drag=0.0, damping=0.0, floor_stiffness=0.0, floor_damping=0.0,
                           dt=1e-7)
    sim = Simulator(cloth, params)
    sim.x = x[None]
    folds = np.abs(sim.dihedral_angles()[0])
    assert folds.max() > np.radians(fold_degrees) - 0.1
    sim.step(1)
    force = sim.v[0] / (params.dt / cloth.particle_masses[:, None])
    assert_force_is_minus_the_energy_gradient(sim, x, force, sim.dihedral_energy)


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
    """Large enough a batch that its folds take the spill path (layout.spill_arrays), the
    single runs the scalar one."""
    cloth = Body.cloth(0.5, 0.5, 4, 4, origin=(0.0, 0.05, 0.0), bending_stiffness=1e-3)
    params = PhysicsParams(mass=0.01, k_regular=500.0, k_face=100.0, integrator=integrator,
                           floor_damping=2.0, dt=2e-4, stiffness_damping=1e-3)
    rng = np.random.default_rng(5)
    b = SPILL_MIN_BODIES + 1
    starts = cloth.positions + 0.02 * rng.standard_normal((b, cloth.num_particles, 3))
    batch = Simulator(cloth, params, num_envs=b)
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
    assert not batch.unstable.any()  # frozen bodies would be trivially equal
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
    the cube. Its particles meet the cube's faces, and the cube's top corners its cells.
    Here the corners lie right under four cloth particles; the cell that holds a corner
    changes as its particle moves, and with it the direction of the push (the cloth is
    tented over the corner), so that under RK4 and the implicit solve, at their larger
    steps, two of those particles keep jittering at a few cm/s (left in the README); all
    the others come to rest. (Shifted half a cell, its particles beside the cube's top
    edges slip over them into the cube under Euler, with or without the cells: the faces
    reach only 1 % past an edge.)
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
    speed = np.linalg.norm(sim.v[0, cube.num_particles:], axis=1).reshape(17, 17)
    on_corners = np.zeros((17, 17), dtype=bool)
    on_corners[[3, 3, 13, 13], [3, 13, 3, 13]] = True
    assert speed[~on_corners].max() < 2e-2  # at rest
    assert speed[on_corners].max() < 0.1  # bounded
    assert np.abs(sim.v[0, :cube.num_particles]).max() < 2e-3
    middle = x[4:13, 4:13, 1]  # over the top face, away from its edges
    # Within the skin, and the few um the cube's top corners give under the cells' push.
    assert (middle > top).all() and (middle < top + margin + 1e-5).all()
    assert (x[[0, 0, -1, -1], [0, -1, 0, -1], 1] < top - 0.3).all()  # the corners hang


# Bodies meeting a cloth: its cells are two-sided faces (Body.sheet_faces) that the other
# components' particles meet, as the cloth's particles meet their faces.

HAMMOCK_STEP = {"euler": 1e-4, "semi-implicit": 1e-3, "rk4": 1e-3, "implicit": 1e-3}
HAMMOCK_MARGIN = 0.05 * 0.1  # the contact skin: 5 % of the scene's shortest edge, the cloth's


def hammock(offset=(0.0, 0.0, 0.0)):
    """A 1 m cloth of 10 x 10 cells held at its four corners 1 m up, and a 0.3 m cube 0.1 m
    above its middle. The cube's corners lie over the middle of cloth cells, where the
    cloth's particles cannot hold them: only the cells can."""
    cloth = Body.cloth(1.0, 1.0, 10, 10, origin=(-0.5, 1.0, -0.5)).with_pinned([0, 10, 110, 120])
    cube = Body.cube(0.3).translated(np.add((-0.15, 1.1, -0.15), offset))
    return Body.combine(cloth, cube), cloth


def height_over_cloth(x, cloth, below=False):
    """The lowest height of a cube particle (those after the cloth's) over the cloth's
    surface straight beneath it (the cell triangle whose x-z projection holds it), inf if
    none is over the cloth; `below`: the lowest depth under the cloth instead."""
    corners = x[cloth.surface_triangles]  # (T, 3, 3)
    a, b, c = (corners[:, k][:, [0, 2]] for k in range(3))
    lowest = np.inf
    for q in x[cloth.num_particles:]:
        e1, e2, r = b - a, c - a, q[[0, 2]] - a
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        w1 = (r[:, 0] * e2[:, 1] - r[:, 1] * e2[:, 0]) / det
        w2 = (e1[:, 0] * r[:, 1] - e1[:, 1] * r[:, 0]) / det
        w0 = 1.0 - w1 - w2
        over = (w0 >= 0.0) & (w1 >= 0.0) & (w2 >= 0.0)
        y = w0 * corners[:, 0, 1] + w1 * corners[:, 1, 1] + w2 * corners[:, 2, 1]
        if over.any():
            lowest = min(lowest, ((y[over] - q[1]) if below else (q[1] - y[over])).min())
    return lowest


def hammock_params(integrator, **changes):
    return PhysicsParams(integrator=integrator, dt=HAMMOCK_STEP[integrator], k_regular=2e4,
                         k_face=2e3, damping=2.0, drag=2.0, **changes)


CUBE_PLACES = {"corners mid-cell": (0.0, 0.0, 0.0), "corners on grid lines": (0.05, 0.0, 0.0),
               "near grid lines": (-0.004, 0.0, 0.046), "corners on particles": (0.05, 0.0, 0.05)}
"""offsets of the hammock's cube: its corners over the middle of cells, on grid lines along
z (x on one), 4 mm off grid lines, and right over the cloth's particles"""


@pytest.mark.parametrize("place", CUBE_PLACES)
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_cube_dropped_on_a_held_cloth_comes_to_rest_on_it(integrator, place):
    """The cloth sags under the cube and wraps it, its cells tilting up past the cube's
    bottom corners: a corner is held by the cell over it (or, over a particle, by that
    particle meeting the cube's faces), pushed to its own body's side of the cloth. Without
    the cells (or pushed to the side it is on) corners sink through; with cells that left
    out a strip along every grid line, corners over one sank 54-60 mm."""
    scene, cloth = hammock(CUBE_PLACES[place])
    params = hammock_params(integrator)
    sim = Simulator(scene, params)
    for _ in range(round(5.0 / (50 * params.dt))):
        sim.step(50)
        # Above the cloth, to within its creases: near one, the cell straight beneath a
        # corner is not always the one that holds it (pushed to the side they were on,
        # corners sank 6 to 28 mm through).
        assert height_over_cloth(sim.x[0], cloth) > -0.1 * HAMMOCK_MARGIN
    assert not sim.unstable.any()
    assert np.abs(sim.v).max() < 1e-2  # at rest
    assert sim.x[0, cloth.num_particles:, 1].min() < 0.8  # on the sagging cloth
    # Resting in the skin: the bottom corners within the margin over the cloth.
    assert 0.0 < height_over_cloth(sim.x[0], cloth) < HAMMOCK_MARGIN
    assert not inside_other_cells(sim.body, sim.x[0])  # nor the cloth inside the cube


@pytest.mark.parametrize("direction", [-1.0, 1.0])
@pytest.mark.parametrize("integrator, speed", [
    ("semi-implicit", 0.5), ("semi-implicit", 2.0), ("semi-implicit", 5.0),
    *((integrator, 2.0) for integrator in INTEGRATORS if integrator != "semi-implicit")])
def test_a_cube_meeting_a_free_cloth_keeps_momentum_and_stays_on_its_side(integrator, speed,
                                                                           direction):
    """Zero gravity, no floor: a cube flies into a free cloth at `speed`, off its middle,
    sliding and spinning, and carries it along: from above (direction -1) or from below (1,
    the side the cloth's normals point to). The contact forces sum to zero and have no
    moment (linear momentum kept to rounding, angular too under the symplectic integrator);
    the cube stays on its side under each integrator. Stiffness and step scaled with the speed as for two cubes
    (test_collisions.head_on): a 1 kg corner stopped within the margin."""
    scene, cloth = hammock()
    scene = scene._with(pinned=np.zeros(scene.num_particles, dtype=bool))
    stiffness = max(PhysicsParams().contact_stiffness, 4.0 * speed**2 / HAMMOCK_MARGIN**2)
    dt = min(2e-4, 0.1 / np.sqrt(stiffness))
    sim = Simulator(scene, PhysicsParams(dt=dt, k_regular=2e4, k_face=2e3,
                                         contact_stiffness=stiffness,
                                         contact_damping=2.0 * np.sqrt(stiffness),
                                         gravity=0.0, drag=0.0, integrator=integrator,
                                         **NO_FLOOR))
    # Off the middle, sliding and spinning, so that the friction couples (which a symmetric
    # landing cancels pairwise) count in the angular momentum.
    below = direction > 0  # 0.1 m under the cloth, not over it
    cube = sim.x[0, cloth.num_particles:] + np.array([0.07, -0.5 if below else 0.0, 0.03])
    spin = np.cross([0.0, 2.0 * speed, 0.0], cube - cube.mean(axis=0))
    x, v = sim.x[0].copy(), np.zeros((scene.num_particles, 3))
    x[cloth.num_particles:] = cube
    v[cloth.num_particles:] = spin + np.array([0.3 * speed, direction * speed, 0.0])
    sim.x, sim.v = x, v
    linear0, angular0, scale = momenta(sim)
    for step in range(round(0.3 / speed / dt)):
        sim.step(1)
        if step % 10 == 0:
            assert height_over_cloth(sim.x[0], cloth, below) > 0.0, step
    linear, angular, _ = momenta(sim)
    assert np.abs(linear - linear0).max() <= 1e-9 * scale
    # Exact under the symplectic integrator; the others to their truncation error, as for
    # two cubes (test_collisions).
    tolerance = 1e-9 if integrator == "semi-implicit" else 1e-4
    assert np.abs(angular - angular0).max() <= tolerance * scale
    assert not sim.unstable[0]
    # It met the cloth and gave it most of its momentum (the cloth weighs 100 kg to its 8).
    mass = sim.particle_mass[0, :cloth.num_particles]
    assert direction * (mass @ sim.v[0, :cloth.num_particles, 1]) > 0.5 * 8.0 * speed


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_batch_of_cubes_on_cloths_equals_separate_runs(integrator):
    rng = np.random.default_rng(5)
    params = hammock_params(integrator)
    scene, cloth = hammock()
    start = np.repeat(scene.positions[None], 3, axis=0)
    start[:, cloth.num_particles:, [0, 2]] += rng.uniform(-0.1, 0.1, (3, 1, 2))
    # Through the landing.
    assert_batch_equals_runs_alone(scene, params, start, round(0.6 / (50 * params.dt)), 50)


def test_sheet_faces_combine_and_are_checked():
    cloth = Body.cloth(1.0, 1.0, 2, 3)
    assert cloth.sheet_faces.shape == (6, 4)
    assert len(cloth.faces) == 0  # no volume
    scene = Body.combine(Body.cube().translated((0.0, 1.0, 0.0)), cloth)
    np.testing.assert_array_equal(scene.sheet_faces, cloth.sheet_faces + 8)
    with pytest.raises(ValueError, match="sheet_faces"):
        cloth._with(sheet_faces=np.array([[0, 1, 2, 99]]))
    cube = Body.cube()
    with pytest.raises(ValueError, match="faces .a volume. or sheet_faces"):
        cube._with(sheet_faces=np.array([[0, 1, 3, 2]]))  # a cube with a cell of cloth
    with pytest.raises(ValueError, match="sheet_faces must join particles of one component"):
        scene._with(sheet_faces=np.concatenate([scene.sheet_faces, [[0, 8, 9, 10]]]))


def test_a_cloths_cells_tile_it():
    """Every point over a flat cloth, on its grid lines and particles too, is pushed by
    exactly one of its cells (contact.face_projection): not by two or six, which would
    double or sextuple the push where a corner rests on a grid line or a particle."""
    cloth = Body.cloth(0.3, 0.3, 3, 3)
    sim = Simulator(Body.combine(cloth, Body.cube(0.1).translated((0.0, 1.0, 0.0))))
    triangles = sim._triangles[sim._triangles[:, 3] >= SHEET]
    x = cloth.positions
    margin = sim._contact_margin
    rng = np.random.default_rng(0)
    lines = x[[4, 8], 0]  # the cloth's inner grid lines (x of particles (1, 0), (2, 0))
    grid = np.concatenate([lines, lines - 0.05, lines + 0.03])  # on them and between
    points = [(a, b) for a in grid for b in grid] + list(rng.uniform(0.01, 0.29, (50, 2)))
    for a, b in points:
        for height in (0.5 * margin, -0.5 * margin):
            p = (a, height, b)
            centre = (a, 10.0 * height / margin, b)  # the particle's body on its side
            count = 0
            for t in triangles:
                q = [tuple(x[i]) for i in t[:3]]
                normal = np.cross(np.subtract(q[1], q[0]), np.subtract(q[2], q[0]))
                frame = (*(normal / np.linalg.norm(normal)), 1.0 / np.linalg.norm(normal))
                count += face_projection.py_func(p, *q, frame, margin, 0.5, t[3], centre)[5]
            assert count == 1, (a, b, height)
