"""Model v2 against mechanics: unequal masses, pinned and driven particles, muscles."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator, SpringType

from .conftest import FREE_SPACE, free_params

# ------------------------------------------------------------------------- per-particle masses


def two_masses(m1, m2, k, integrator, dt, stretch=0.05):
    """Two particles 1 m apart on one REGULAR spring, pulled apart by `stretch`, in free space."""
    body = Body(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), [[0, 1]], [SpringType.REGULAR],
                particle_masses=[m1, m2])
    sim = Simulator(body, free_params(k_regular=k, damping=0.0, dt=dt, integrator=integrator))
    # Stretch about the centre of mass, so that it stays at rest where it is.
    centre = (m1 * 0.0 + m2 * 1.0) / (m1 + m2)
    x = body.positions.copy()
    x[:, 0] = centre + (x[:, 0] - centre) * (1.0 + stretch)
    sim.x = x
    return sim


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_unequal_masses_oscillate_at_the_reduced_mass_frequency(integrator):
    m1, m2, k = 1.0, 3.0, 400.0
    mu = m1 * m2 / (m1 + m2)
    period = 2 * np.pi * np.sqrt(mu / k)
    sim = two_masses(m1, m2, k, integrator, dt=period / 2000)
    centre0 = (sim.particle_mass[0] @ sim.x[0]) / sim.particle_mass[0].sum()
    lengths, times, centres = [], [], []
    for _ in range(6000):  # three periods
        sim.step(1)
        lengths.append(sim.spring_lengths()[0, 0] - 1.0)
        times.append(sim.time[0])
        centres.append((sim.particle_mass[0] @ sim.x[0]) / sim.particle_mass[0].sum())
    lengths = np.array(lengths)
    # Upward zero crossings of the stretch, interpolated.
    up = np.flatnonzero((lengths[:-1] < 0) & (lengths[1:] >= 0))
    crossings = [times[i] + (times[i + 1] - times[i]) * -lengths[i] / (lengths[i + 1] - lengths[i])
                 for i in up]
    assert len(crossings) >= 2
    measured = np.diff(crossings).mean()
    assert measured == pytest.approx(period, rel=5e-3)
    assert np.abs(np.array(centres) - centre0).max() <= 1e-12


def test_per_particle_masses_can_be_set_per_body_and_particle():
    body = Body.cube().with_particle_masses(np.arange(1.0, 9.0))
    sim = Simulator(body, num_envs=2)
    np.testing.assert_array_equal(sim.particle_mass, [np.arange(1.0, 9.0)] * 2)
    sim.set_mass([1.0, 2.0])
    np.testing.assert_array_equal(sim.particle_mass[1], 2.0 * np.arange(1.0, 9.0))
    per_particle = np.full((2, 8), 0.5)
    per_particle[1, 3] = 4.0
    sim.set_mass(per_particle)
    assert sim.particle_mass[1, 3] == 16.0 and sim.particle_mass[0, 3] == 2.0
    # Weight is per particle: the floor carries the total once the cube rests.
    sim.reset()
    sim.step(10000)
    total = sim.particle_mass.sum(axis=1) * 9.81
    np.testing.assert_allclose(sim.contact_force()[:, 1], total, rtol=1e-4)


@pytest.mark.parametrize("mass, match", [
    (0.0, r"mass must be in"), (np.full((2, 8), -1.0), r"mass must be in"),
    (np.full((2, 8), np.nan), r"mass must be in"), (np.ones((2, 7)), r"mass must be a scalar"),
    (np.ones((3,)), r"mass must be a scalar"),
])
def test_bad_masses_are_rejected(mass, match):
    sim = Simulator(Body.cube(), num_envs=2)
    with pytest.raises(ValueError, match=match):
        sim.set_mass(mass)


def test_bad_relative_masses_are_rejected():
    with pytest.raises(ValueError, match="particle_masses must be"):
        Body.cube().with_particle_masses(np.zeros(8))
    with pytest.raises(ValueError, match="particle_masses must be"):
        Body.cube().with_particle_masses(np.ones(7))

# ---------------------------------------------------------------------- pinned and driven


def hanging_chain(n, k, integrator, mass=0.5, damping=2.0, drag=1.0):
    """n particles below a pinned one, 1 m apart, REGULAR springs, gravity, no floor."""
    positions = np.array([[0.0, 100.0 - i, 0.0] for i in range(n + 1)])
    springs = [[i, i + 1] for i in range(n)]
    body = Body(positions, springs, [SpringType.REGULAR] * n).with_pinned([0])
    params = PhysicsParams(mass=mass, k_regular=k, damping=damping, drag=drag,
                           floor_stiffness=0.0, floor_damping=0.0, friction=0.0, dt=1e-3,
                           integrator=integrator)
    return Simulator(body, params)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_particle_hanging_from_a_pin_settles_at_m_g_over_k(integrator):
    k, m = 500.0, 0.5
    sim = hanging_chain(1, k, integrator, mass=m)
    top = sim.x[0, 0].copy()
    for _ in range(40):
        sim.step(500)
    extension = sim.spring_lengths()[0, 0] - 1.0
    assert extension == pytest.approx(m * 9.81 / k, rel=1e-6)
    np.testing.assert_array_equal(sim.x[0, 0], top)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_hanging_chain_has_the_extensions_of_loaded_series_springs(integrator):
    n, k, m = 4, 800.0, 0.5
    sim = hanging_chain(n, k, integrator, mass=m)
    for _ in range(60):
        sim.step(500)
    # Spring j (from the top) carries the n - j particles below it.
    expected = np.array([(n - j) * m * 9.81 / k for j in range(n)])
    np.testing.assert_allclose(sim.spring_lengths()[0] - 1.0, expected, rtol=1e-6)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_pinned_particle_never_moves_however_large_the_forces(integrator):
    sim = hanging_chain(3, 1000.0, integrator, mass=0.5)
    top = sim.x[0, 0].copy()
    forces = np.zeros((4, 3))
    forces[0] = [1e6, -1e6, 1e6]  # on the pinned particle itself
    forces[3] = [0.0, -50.0, 0.0]
    for _ in range(20):
        sim.step(50, forces=forces)
        np.testing.assert_array_equal(sim.x[0, 0], top)
        assert np.array_equal(sim.v[0, 0], np.zeros(3))
    assert not sim.unstable[0]


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_driven_particle_moves_as_assigned_and_drags_its_neighbour(integrator):
    sim = hanging_chain(1, 2000.0, integrator, damping=5.0)
    v = sim.v.copy()
    v[0, 0] = [2.0, 0.0, 0.0]  # drive the pinned particle sideways at 2 m/s
    sim.v = v
    start = sim.x[0, 0].copy()
    for _ in range(100):
        sim.step(10)
    # Kinematic: x advances by v dt exactly, whatever the spring pulls.
    np.testing.assert_allclose(sim.x[0, 0], start + [2.0 * sim.time[0], 0.0, 0.0], rtol=1e-12)
    assert sim.x[0, 1, 0] > 1.0  # the hanging particle followed
    assert not sim.unstable[0]
    # Driving it fast is not an instability (its speed is the driver's, not the time step's).
    v[0, 0] = [2000.0, 0.0, 0.0]
    sim.v = v
    sim.step(1)
    assert not sim.unstable[0]


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_pinned_particle_takes_no_floor_force(integrator):
    # A pinned corner held 5 cm inside the floor, the rest of the cube above it: nothing
    # touches the floor but the pin, whose floor force would show in the contact record.
    body = Body.cube().translated((0.0, 0.5, 0.0)).with_pinned([0])
    sim = Simulator(body, PhysicsParams(integrator=integrator, gravity=0.0))
    x = sim.x.copy()
    x[0, 0, 1] = -0.05
    sim.x = x
    sim.step(10)
    assert sim.x[0, 0, 1] == -0.05
    np.testing.assert_array_equal(sim.contact_force()[0], 0.0)
    assert sim.peak_contact_force()[0] == 0.0


def test_bad_pins_are_rejected():
    with pytest.raises(ValueError, match=r"indices must be particle indices in \[0, 7\]"):
        Body.cube().with_pinned([8])
    with pytest.raises(ValueError, match=r"indices must be particle indices"):
        Body.cube().with_pinned([-1])
    with pytest.raises(ValueError, match=r"indices as a mask must have shape \(8,\)"):
        Body.cube().with_pinned(np.ones(7, dtype=bool))
    with pytest.raises(ValueError, match=r"pinned must be a \(8,\) bool array"):
        Body(Body.cube().positions, Body.cube().springs, Body.cube().spring_types,
             pinned=np.zeros(8))

# -------------------------------------------------------------------------------- muscles


def muscle_cube(strength=0.3, damping=20.0, **changes):
    """One actuated unit cell in free space."""
    body = Body.from_voxels(np.ones((1, 1, 1)), actuated=np.ones((1, 1, 1)))
    params = free_params(muscle_strength=strength, damping=damping, **changes)
    return Simulator(body.translated((0.0, 5.0, 0.0)), params)


def test_a_voxel_body_has_one_actuator_per_actuated_cell():
    mask = np.ones((3, 1, 2), dtype=bool)
    actuated = np.zeros_like(mask)
    actuated[0, 0, 0] = actuated[2, 0, 1] = True
    body = Body.from_voxels(mask, actuated=actuated)
    assert body.num_actuators == 2
    weights = body.muscle_weights()
    assert weights.shape == (body.num_springs, 2)
    # A spring of one actuated cell follows it alone; a passive cell's own springs none.
    assert set(np.unique(weights.sum(axis=1))) == {0.0, 1.0}
    assert Body.cube().num_actuators == 0


def test_a_spring_shared_by_two_muscles_takes_the_mean_of_their_actuations():
    body = Body.from_voxels(np.ones((2, 1, 1)), actuated=np.ones((2, 1, 1)))
    sim = Simulator(body, PhysicsParams(muscle_strength=0.4))
    sim.set_actuation([[1.0, -0.5]])
    shared = np.flatnonzero((body.muscle_weights() > 0).all(axis=1))
    assert shared.size == 4 + 2  # the shared face's four edges and two diagonals
    np.testing.assert_allclose(sim.rest_lengths()[0, shared],
                               body.rest_lengths[shared] * (1 + 0.4 * 0.25))
    # The kernel sets the rest lengths it steps with from the actuation itself, at each call:
    # the same numbers as the query's before the step, whatever the query left behind.
    before, inverse = sim.rest_lengths(), sim._muscle_inv_rest.copy()
    sim._muscle_rest[...] = sim._muscle_inv_rest[...] = 1.0
    sim.step(1)
    np.testing.assert_array_equal(sim.rest_lengths(), before)
    np.testing.assert_array_equal(sim._muscle_inv_rest, inverse)


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("a", [-1.0, 0.5, 1.0])
def test_a_held_muscle_relaxes_to_its_rest_shape_scaled(integrator, a):
    sim = muscle_cube(strength=0.3, integrator=integrator, dt=5e-4)
    sim.set_actuation([[a]])
    for _ in range(30):
        sim.step(200)
    scale = 1.0 + 0.3 * a
    np.testing.assert_allclose(sim.spring_lengths()[0], sim.body.rest_lengths * scale,
                               rtol=1e-6)


SPIN_TOLERANCE = {"semi-implicit": 1e-12, "rk4": 1e-8, "implicit": 1e-3, "euler": 5e-3}
"""relative angular momentum each integrator keeps at dt = 0.25 ms (exact for the symplectic
one, its truncation error for the others: first order for Euler and backward Euler)"""


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_muscles_never_move_the_centre_of_mass_nor_spin_the_body(integrator):
    # Internal forces in equal and opposite pairs: the centre of mass and the linear momentum
    # are exact under every integrator; the angular momentum is exact under the symplectic
    # one and conserved to its truncation error under the others.
    mask = np.ones((3, 1, 2), dtype=bool)
    actuated = np.zeros_like(mask)
    actuated[0, 0, 0] = actuated[2, 0, 1] = actuated[1, 0, 0] = True
    body = Body.from_voxels(mask, actuated=actuated).with_particle_masses(
        np.linspace(0.5, 2.0, 24))
    sim = Simulator(body, free_params(integrator=integrator, damping=1.0, dt=2.5e-4,
                                      cg_tolerance=1e-14))
    masses = sim.particle_mass[0]
    centre0 = masses @ sim.x[0] / masses.sum()
    rng = np.random.default_rng(0)
    for _ in range(50):
        sim.set_actuation(rng.uniform(-1, 1, (1, 3)))
        sim.step(10)
        momentum = masses @ sim.v[0]
        angular = (masses[:, None] * np.cross(sim.x[0] - centre0, sim.v[0])).sum(axis=0)
        scale = (masses * np.linalg.norm(sim.v[0], axis=1)).sum()  # sum of |p_i|
        assert np.abs(momentum).max() <= 1e-12 * scale + 1e-15
        spin_tolerance = SPIN_TOLERANCE[integrator]
        assert np.abs(angular).max() <= spin_tolerance * scale + 1e-15
        np.testing.assert_allclose(masses @ sim.x[0] / masses.sum(), centre0, atol=1e-12)
    assert scale > 0.1  # the muscles did move the particles


def jumping_cube():
    """A 2 x 2 x 2 voxel cube of muscles standing on the floor."""
    mask = np.ones((2, 2, 2), dtype=bool)
    body = Body.from_voxels(mask, cell_size=0.25, actuated=mask)
    params = PhysicsParams(muscle_strength=0.25, mass=0.1, k_regular=300.0, k_face=300.0,
                           k_diagonal=300.0, damping=0.5, drag=0.0)
    return Simulator(body, params)


def centroid_height(sim):
    masses = sim.particle_mass[0]
    return masses @ sim.x[0, :, 1] / masses.sum()


def test_a_contracting_then_extending_body_jumps_no_higher_than_its_stored_energy_allows():
    sim = jumping_cube()
    mass = sim.particle_mass[0].sum()
    sim.set_actuation(-np.ones((1, 8)))  # contract and settle
    sim.step(3000)
    crouched = centroid_height(sim)
    before = sim.energy()[0]
    sim.set_actuation(np.ones((1, 8)))   # extend at once: the springs now store energy
    stored = sim.energy()[0] - before    # the elastic energy the new rest lengths give
    peak, airborne = -np.inf, False
    for _ in range(1500):
        sim.step(1)
        peak = max(peak, centroid_height(sim))
        airborne |= sim.lowest_height()[0] > 0.01
    assert not sim.unstable[0]
    assert airborne  # it jumped
    assert peak - crouched <= stored / (mass * 9.81)


@pytest.mark.parametrize("actuation, match", [
    (np.full((1, 1), 1.5), r"actuation must be in \[-1, 1\]"),
    (np.full((1, 1), np.nan), r"actuation must be in \[-1, 1\]"),
    (np.zeros((1, 2)), r"actuation must have shape \(1, 1\)"),
    (np.zeros(1, dtype=complex), "actuation must be real"),
])
def test_bad_actuation_is_rejected(actuation, match):
    sim = muscle_cube()
    with pytest.raises(ValueError, match=match):
        sim.set_actuation(actuation)


def test_actuating_a_body_without_muscles_is_an_error():
    with pytest.raises(ValueError, match="actuation needs a body with muscles"):
        Simulator(Body.cube()).set_actuation(np.zeros((1, 0)))


def test_a_bad_actuated_mask_is_rejected():
    with pytest.raises(ValueError, match="actuated must mark only filled cells"):
        Body.from_voxels(np.eye(2)[:, :, None].astype(bool), actuated=np.ones((2, 2, 1)))
    with pytest.raises(ValueError, match="actuated must be a bool array of the mask's shape"):
        Body.from_voxels(np.ones((2, 1, 1)), actuated=np.ones((1, 1, 1)))


def test_semi_implicit_energy_stays_bounded_with_muscles_held():
    sim = muscle_cube(integrator="semi-implicit", damping=0.0, dt=2e-4)
    sim.set_actuation([[0.8]])
    start = sim.energy()[0]
    assert start > 1.0  # the new rest lengths store energy
    energies = []
    for _ in range(500):
        sim.step(100)  # 10 s, 50,000 substeps
        energies.append(sim.energy()[0])
    energies = np.array(energies)
    # Symplectic Euler: the energy oscillates by O(w dt) about its value and does not drift.
    assert np.abs(energies / start - 1.0).max() < 0.05
    assert abs(energies[-100:].mean() / energies[:100].mean() - 1.0) < 0.005

# ------------------------------------------------------------------------------- batching


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_batch_equals_separate_runs_with_masses_pins_and_actuation(integrator):
    mask = np.ones((2, 1, 2), dtype=bool)
    body = Body.from_voxels(mask, actuated=mask).with_pinned([0]).with_particle_masses(
        np.linspace(0.5, 1.5, 18)).translated((0.0, 0.5, 0.0))
    params = PhysicsParams(integrator=integrator, muscle_strength=0.4)
    rng = np.random.default_rng(2)
    b = 5
    masses = rng.uniform(0.5, 2.0, (b, 18))
    actions = rng.uniform(-1, 1, (30, b, 4))
    batch = Simulator(body, params, num_envs=b)
    batch.set_mass(masses)
    singles = [Simulator(body, params) for _ in range(b)]
    for i, sim in enumerate(singles):
        sim.set_mass(masses[i:i + 1])
    for step in range(30):
        batch.set_actuation(actions[step])
        batch.step(5)
        for i, sim in enumerate(singles):
            sim.set_actuation(actions[step, i:i + 1])
            sim.step(5)
    for i, sim in enumerate(singles):
        np.testing.assert_array_equal(batch.x[i], sim.x[0])
        np.testing.assert_array_equal(batch.v[i], sim.v[0])


def test_a_threaded_batch_of_muscle_bodies_equals_unthreaded_batches():
    # At B >= 256 the kernel runs on threads, chunk by chunk: every body's muscle rest lengths
    # and positions bit for bit those of unthreaded batches.
    from msenv.physics.simulator import _PARALLEL_MIN_BODIES

    mask = np.ones((2, 1, 2), dtype=bool)
    body = Body.from_voxels(mask, actuated=mask).translated((0.0, 0.5, 0.0))
    params = PhysicsParams(muscle_strength=0.4)
    b = _PARALLEL_MIN_BODIES + 37
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (4, b, 4))
    threaded = Simulator(body, params, num_envs=b)
    parts = [Simulator(body, params, num_envs=n) for n in (200, b - 200)]
    assert threaded._parallel and not any(part._parallel for part in parts)
    for step in range(4):
        threaded.set_actuation(actions[step])
        threaded.step(5)
        for part, start in zip(parts, (0, 200)):
            part.set_actuation(actions[step, start:start + part.num_envs])
            part.step(5)
        np.testing.assert_array_equal(
            threaded.rest_lengths(), np.concatenate([part.rest_lengths() for part in parts]))
        stepped = threaded.rest_lengths()  # the kernel's, chunk by chunk
        threaded._update_muscles()  # the same from Python, all bodies at once
        np.testing.assert_array_equal(threaded.rest_lengths(), stepped)
    np.testing.assert_array_equal(threaded.x, np.concatenate([part.x for part in parts]))


def test_each_body_gets_its_own_actuation_in_any_array_order():
    mask = np.ones((2, 1, 1), dtype=bool)
    body = Body.from_voxels(mask, actuated=mask)
    sim = Simulator(body, PhysicsParams(muscle_strength=0.4), num_envs=3)
    a = np.array([[1.0, -1.0], [0.5, 0.0], [-0.2, 0.9]])
    expected = body.rest_lengths * (1.0 + 0.4 * (a @ body.muscle_weights().T))
    for given in (a, np.asfortranarray(a), a.tolist(), a.astype(np.float32)):
        sim.reset()
        sim.set_actuation(given)
        np.testing.assert_allclose(sim.rest_lengths(), expected, rtol=1e-7)
        np.testing.assert_allclose(sim.actuation, a, rtol=1e-7)


def test_reset_relaxes_the_muscles():
    sim = muscle_cube()
    sim.set_actuation([[1.0]])
    sim.reset()
    np.testing.assert_array_equal(sim.actuation, [[0.0]])
    np.testing.assert_array_equal(sim.rest_lengths()[0], sim.body.rest_lengths)
    # After a step (whose call set the actuated lengths), resetting some bodies relaxes
    # theirs alone, before the next step and through it.
    body = sim.body
    sim = Simulator(body, sim.params, num_envs=2)
    sim.set_actuation([[1.0], [-1.0]])
    sim.step(1)
    contracted = sim.rest_lengths()[1]
    assert (contracted < body.rest_lengths).all()
    sim.reset(indices=[0])
    for _ in range(2):
        np.testing.assert_array_equal(sim.rest_lengths()[0], body.rest_lengths)
        np.testing.assert_array_equal(sim.rest_lengths()[1], contracted)
        sim.step(1)


def test_free_space_is_free():
    assert FREE_SPACE["gravity"] == 0.0
