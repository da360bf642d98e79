"""Contact between the components of a scene: momentum, no interpenetration, stacking,
friction, and independence of far-apart bodies."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator
from tests.physics.conftest import assert_batch_equals_runs_alone

NO_WORLD = dict(gravity=0.0, drag=0.0, floor_stiffness=0.0, floor_damping=0.0, friction=0.0)
"""only springs and contact act"""


def inside_other_cells(body: Body, x: np.ndarray) -> bool:
    """Whether any particle lies strictly inside another component's volume: the union of its
    cells, bounded by its outer faces, each split as the contact stage splits it into the
    triangles (0, 1, 2) and (0, 2, 3). Inside: the triangles' solid angles seen from the
    particle add up to 4 pi (winding number 1; van Oosterom & Strackee 1983).

    x: (N, 3) positions."""
    triangles = np.concatenate([body.faces[:, [0, 1, 2]], body.faces[:, [0, 2, 3]]])
    owner = body.components[triangles[:, 0]]
    for component in range(body.num_components):
        corners = x[triangles[owner == component]]  # (T, 3, 3)
        if not len(corners):  # a cloth or a rope: no volume
            continue
        low, high = corners.min(axis=(0, 1)), corners.max(axis=(0, 1))
        others = np.flatnonzero(body.components != component)
        near = others[((x[others] > low) & (x[others] < high)).all(axis=1)]
        for p in near:
            r = corners - x[p]  # (T, 3, 3)
            lengths = np.linalg.norm(r, axis=2)
            triple = np.einsum("ij,ij->i", r[:, 0], np.cross(r[:, 1], r[:, 2]))
            dots = (lengths[:, 0] * lengths[:, 1] * lengths[:, 2]
                    + np.einsum("ij,ij->i", r[:, 0], r[:, 1]) * lengths[:, 2]
                    + np.einsum("ij,ij->i", r[:, 0], r[:, 2]) * lengths[:, 1]
                    + np.einsum("ij,ij->i", r[:, 1], r[:, 2]) * lengths[:, 0])
            winding = 2.0 * np.arctan2(triple, dots).sum() / (4.0 * np.pi)
            if winding > 0.5:
                return True
    return False


def momenta(sim):
    """(linear (3,), angular about the origin (3,), sum of |p_i|) of body 0."""
    m, x, v = sim.particle_mass[0], sim.x[0], sim.v[0]
    return (m @ v, (m[:, None] * np.cross(x, v)).sum(axis=0),
            (m * np.linalg.norm(v, axis=1)).sum())


def head_on(resolution, speed, integrator="semi-implicit"):
    """Two cubes 0.5 m apart closing at `speed` m/s along x, in zero gravity without floor.

    A lone corner particle (1 kg) meeting a face at the closing speed v stops within the
    contact margin (5 % of a cell edge) if the contact stiffness is at least m v^2 / margin^2:
    four times that, or the default if larger, with a time step a tenth of its period."""
    first = Body.cube(resolution=resolution)
    second = Body.cube(resolution=resolution).translated((1.5, 0.2, 0.1))
    scene = Body.combine(first, second)
    margin = 0.05 / resolution
    stiffness = max(PhysicsParams().contact_stiffness, 4.0 * speed**2 / margin**2)
    dt = min(2e-4, 0.1 / np.sqrt(stiffness))
    sim = Simulator(scene, PhysicsParams(integrator=integrator, dt=dt, contact_stiffness=stiffness,
                                         contact_damping=2.0 * np.sqrt(stiffness), **NO_WORLD))
    v = np.zeros((scene.num_particles, 3))
    n = first.num_particles
    v[:n, 0], v[n:, 0] = speed / 2, -speed / 2
    sim.v = v
    return sim, n


@pytest.mark.parametrize("speed", [0.5, 2.0, 5.0, 10.0])
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_cubes_meeting_head_on_bounce_apart_keeping_momentum(integrator, speed):
    sim, n = head_on(1, speed, integrator)
    linear0, angular0, scale = momenta(sim)
    steps = round(1.2 / speed / sim.params.dt)
    for step in range(steps):
        sim.step(1)
        if step % 10 == 0:
            assert not inside_other_cells(sim.body, sim.x[0]), step
            linear, angular, _ = momenta(sim)
            assert np.abs(linear - linear0).max() <= 1e-9 * scale
            # Exact under the symplectic integrator; the others keep it to their truncation
            # error of the stiff contact (RK4 about 1e-7 here).
            tolerance = 1e-9 if integrator == "semi-implicit" else 1e-4
            assert np.abs(angular - angular0).max() <= tolerance * scale
    assert not sim.unstable[0]
    # They met and now move apart.
    assert sim.v[0, n:, 0].mean() - sim.v[0, :n, 0].mean() > 0.0


@pytest.mark.parametrize("resolution", [2, 3])
@pytest.mark.parametrize("speed", [0.5, 10.0])
def test_finer_cubes_meet_head_on_without_interpenetrating(resolution, speed):
    sim, n = head_on(resolution, speed)
    linear0, angular0, scale = momenta(sim)
    for step in range(round(1.2 / speed / sim.params.dt)):
        sim.step(1)
        if step % 20 == 0:
            assert not inside_other_cells(sim.body, sim.x[0]), step
    linear, angular, _ = momenta(sim)
    assert np.abs(linear - linear0).max() <= 1e-9 * scale
    assert np.abs(angular - angular0).max() <= 1e-9 * scale
    assert sim.v[0, n:, 0].mean() > sim.v[0, :n, 0].mean()


def stack(angle=0.0, integrator="semi-implicit"):
    """A unit cube dropped from 0.3 m above a unit cube resting on the floor, rotated by
    `angle` about y."""
    bottom = Body.cube()
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    top_positions = (Body.cube().positions - 0.5) @ rotation.T + np.array([0.5, 1.8, 0.5])
    top = Body(top_positions, Body.cube().springs, Body.cube().spring_types, Body.cube().cells,
               Body.cube().faces)
    return Simulator(Body.combine(bottom, top), PhysicsParams(integrator=integrator))


@pytest.mark.parametrize("angle", [0.0, np.pi / 4])
def test_a_cube_dropped_on_a_cube_comes_to_rest_on_it_and_stays(angle):
    sim = stack(angle)
    for _ in range(80):  # 8 s to land and settle
        sim.step(100)
        assert not inside_other_cells(sim.body, sim.x[0])
    rested = sim.x[0].copy()
    total = sim.particle_mass[0].sum() * 9.81
    assert sim.contact_force()[0, 1] == pytest.approx(total, rel=1e-3)  # the floor carries both
    assert sim.x[0, 8:, 1].min() > 0.95  # on the bottom cube, not beside it
    for _ in range(60):
        sim.step(1000)
        assert np.linalg.norm(sim.v[0], axis=1).max() < 1e-3
        assert not inside_other_cells(sim.body, sim.x[0])
    assert np.abs(sim.x[0] - rested).max() < 1e-3
    assert not sim.unstable[0]


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_stack_rests_under_every_integrator(integrator):
    sim = stack(integrator=integrator)
    for _ in range(80):
        sim.step(100)
    assert not sim.unstable[0]
    assert not inside_other_cells(sim.body, sim.x[0])
    assert sim.contact_force()[0, 1] == pytest.approx(sim.particle_mass[0].sum() * 9.81,
                                                      rel=1e-3)


@pytest.mark.parametrize("mu, v0", [(0.5, 1.0), (0.3, 1.5)])
def test_a_cube_sliding_on_a_cube_stops_at_the_coulomb_distance(mu, v0):
    # A small cube on a long fixed slab: the slab's particles are pinned, so that only the
    # contact's friction decelerates the slider.
    slab = Body.attached_cubes(8, size=1.0).with_pinned(np.arange(36))
    # Placed a margin above (contact pushes from 5 % of the shortest edge out: 2.5 cm here).
    slider = Body.cube(size=0.5).translated((0.25, 1.03, 0.25))
    sim = Simulator(Body.combine(slab, slider),
                    PhysicsParams(contact_friction=mu, friction=0.0, drag=0.0))
    sim.step(2000)  # settle onto the slab
    start = sim.x[0, 36:, 0].mean()
    v = sim.v.copy()
    v[0, 36:, 0] += v0
    sim.v = v
    for _ in range(1000):
        sim.step(10)
        if abs(sim.v[0, 36:, 0].mean()) < 1e-4:
            break
    distance = sim.x[0, 36:, 0].mean() - start
    assert distance == pytest.approx(v0**2 / (2 * mu * 9.81), rel=0.05)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_components_far_apart_move_as_if_alone(integrator):
    params = PhysicsParams(integrator=integrator)
    first = Body.cube().translated((0.0, 1.0, 0.0))
    second = Body.cube(resolution=2).translated((5.0, 1.5, 0.0))
    scene = Simulator(Body.combine(first, second), params)
    alone = [Simulator(first, params), Simulator(second, params)]
    for _ in range(200):
        scene.step(5)
        for sim in alone:
            sim.step(5)
    if integrator == "implicit":  # one conjugate-gradient solve for the scene: to its tolerance
        np.testing.assert_allclose(scene.x[0, :8], alone[0].x[0], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(scene.x[0, 8:], alone[1].x[0], rtol=1e-9, atol=1e-9)
        return
    np.testing.assert_array_equal(scene.x[0, :8], alone[0].x[0])
    np.testing.assert_array_equal(scene.x[0, 8:], alone[1].x[0])


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_batch_of_colliding_scenes_equals_separate_runs(integrator):
    # 9 envs: the batch's contact boxes take the vector loops (8 envs or more), the single
    # runs' the scalar ones, which must agree bit for bit.
    rng = np.random.default_rng(4)
    params = PhysicsParams(integrator=integrator)
    b = 9
    offsets = rng.uniform(-0.3, 0.3, b)
    start = np.repeat(stack().x, b, axis=0)
    start[:, 8:, 0] += offsets[:, None]
    assert_batch_equals_runs_alone(stack().body, params, start, 100, 10)


def test_a_threaded_batch_of_colliding_scenes_equals_separate_runs():
    """B = 256 steps on threads (each calling the separately compiled contact stage) in chunks
    of envs; envs at a chunk's start, middle and end step as runs of their own."""
    b = 256
    offsets = np.random.default_rng(5).uniform(-0.3, 0.3, b)
    start = np.repeat(stack().x, b, axis=0)
    start[:, 8:, 0] += offsets[:, None]
    batch = assert_batch_equals_runs_alone(stack().body, PhysicsParams(), start, 50, 20,
                                           picked=[0, 7, 100, 255])
    assert batch.x[:, 8:, 1].min() > 0.95  # every top cube landed on its bottom cube


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_batch_env_where_a_pair_does_not_touch_gets_nothing_from_it(integrator):
    """Env 0: a cube resting on another. Env 1: the top cube far above, and one corner of the
    bottom cube's top face moved to the face's centre, which flattens one of its triangles
    (zero area; the first corner is off the quad's diagonal). The pair is evaluated in both envs since it touches in env 0; env 1 must
    step exactly as a run of its own, not get 0 * inf = NaN from the flat triangle."""
    params = PhysicsParams(integrator=integrator, gravity=0.0)
    body = Body.combine(Body.cube(), Body.cube().translated((0.0, 1.04, 0.0)))
    top = np.flatnonzero(np.isclose(body.positions[:8, 1], 1.0))[0]
    start = np.repeat(body.positions[None], 2, axis=0)
    start[1, 8:, 1] += 0.3  # apart in env 1
    start[1, top] = (0.5, 1.0, 0.5)
    batch = Simulator(body, params, num_envs=2)
    batch.x = start
    alone = Simulator(body, params)
    alone.x = start[1:]
    for _ in range(5):
        batch.step(2)
        alone.step(2)
    assert not batch.unstable.any()
    np.testing.assert_array_equal(batch.x[1], alone.x[0])


def test_overlapping_bodies_cannot_be_combined():
    with pytest.raises(ValueError, match="the bodies overlap"):
        Body.combine(Body.cube(), Body.cube().translated((0.5, 0.5, 0.5)))
    assert Body.combine(Body.cube(), Body.cube().translated((1.0, 0.0, 0.0))).num_components == 2


@pytest.mark.parametrize("offset, resolution", [
    ((0.0, 0.0, 0.0), 1), ((0.0, 0.0, 0.0), 2),  # two cubes in one place: no corner inside
    ((0.5, 0.0, 0.0), 1), ((0.5, 0.5, 0.0), 1), ((0.999, 0.0, 0.0), 1),  # half into each other
    ((0.5, 0.0, 0.0), 2), ((0.0, 0.25, 0.0), 2)])
def test_cubes_overlapping_without_a_particle_inside_cannot_be_combined(offset, resolution):
    # No particle lies strictly inside the other's cells here (they meet its corners, edges or
    # faces): a cell's centre, or a face's or an edge's midpoint, does.
    cube = Body.cube(resolution=resolution)
    with pytest.raises(ValueError, match="the bodies overlap"):
        Body.combine(cube, cube.translated(offset))


@pytest.mark.parametrize("offset", [(0.0, 1.0, 0.0), (1.0, 1.0, 1.0), (0.3, 1.0, 0.7)])
def test_cubes_touching_at_a_face_edge_or_corner_combine(offset):
    assert Body.combine(Body.cube(), Body.cube().translated(offset)).num_components == 2


@pytest.mark.parametrize("count", [1, 5, 64])
@pytest.mark.parametrize("layout", ["row", "tower", "slab"])
def test_attached_cubes_come_in_any_number(count, layout):
    body = Body.attached_cubes(count, size=0.5, layout=layout)
    assert body.num_cells == count and body.num_components == 1
    np.testing.assert_allclose(body.rest_volumes, 0.125)


def test_bad_contact_parameters_and_shapes_are_rejected():
    with pytest.raises(ValueError, match="contact_stiffness must be in"):
        PhysicsParams(contact_stiffness=-1.0)
    with pytest.raises(ValueError, match="contact_friction must be in"):
        PhysicsParams(contact_friction=np.nan)
    with pytest.raises(ValueError, match="layout must be one of"):
        Body.attached_cubes(3, layout="ring")
    with pytest.raises(ValueError, match="count must be an integer in"):
        Body.attached_cubes(0)


def test_the_broad_phases_boxes_are_the_exact_bounds_of_their_points():
    # A component's (or a particle leaf's) box and the edges' boxes, through a chunk's vector
    # loops (12 envs) and env by env below 8 envs (chunks of 3): numpy's minima and maxima of
    # the same points, and the two paths the same bit for bit, zeros' signs included (-0.0
    # and 0.0 tie in a minimum). A box that misses a point lets a contact through, which the
    # scenes above may not show: a cube's other corners span its box.
    from numba import njit

    from msenv.physics.kernels.stages import contact

    @njit
    def boxes_of(x, members, edges, nb, b0, m, boxes):
        contact._bounds(x, members, 1, 6, nb, b0, m, boxes, 0)
        contact._edge_boxes(x, edges, 0, edges.shape[0], boxes, 1, nb, b0, m)

    rng = np.random.default_rng(0)
    x = rng.normal(size=(10, 3, 12))  # the kernels' (N, 3, B) storage
    members = rng.permutation(10)  # members 1..5 bound box 0
    edges = np.array([[members[1], members[3]], [members[3], members[1]], [0, 9], [4, 7]])
    x[members[1:6], 1] = np.abs(x[members[1:6], 1])
    x[members[1], 1], x[members[3], 1] = np.where(np.arange(12) % 2, -0.0, 0.0), 0.0
    x[members[3], 1, ::2] = -0.0  # a first and a later zero of either sign
    rows = 1 + len(edges)

    def stored(chunks):
        boxes = tuple(np.full(rows * 12, np.nan) for _ in range(6))
        for b0, b1 in chunks:  # m a uint64, as the kernels pass it
            boxes_of(x.reshape(-1), members, edges, 12, b0, np.uint64(b1 - b0), boxes)
        return np.stack(boxes).reshape(6, rows, 12)

    vector, scalar = stored([(0, 12)]), stored([(0, 3), (3, 6), (6, 9), (9, 12)])
    np.testing.assert_array_equal(vector.view(np.int64), scalar.view(np.int64))
    points = x[members[1:6]]  # (5, 3, B)
    np.testing.assert_array_equal(vector[:3, 0], points.min(axis=0))
    np.testing.assert_array_equal(vector[3:, 0], points.max(axis=0))
    ends = x[edges]  # (E, 2, 3, B)
    np.testing.assert_array_equal(vector[:3, 1:], ends.min(axis=1).transpose(1, 0, 2))
    np.testing.assert_array_equal(vector[3:, 1:], ends.max(axis=1).transpose(1, 0, 2))
    only = stored([(3, 6)])  # one chunk writes its own envs only
    assert np.isnan(np.delete(only, np.arange(3, 6), axis=2)).all()
