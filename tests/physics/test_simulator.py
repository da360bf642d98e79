"""The Simulator's contract: batching, per-body constants, forces, queries and bad input."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator, precompile

from .conftest import assert_batch_equals_runs_alone, perturbed_cube


def run_batch_and_singles(integrator, num_envs, picked, steps=200, substeps=5):
    """Step a batch with per-body constants, masses and forces, and each picked body alone."""
    rng = np.random.default_rng(3)
    params = PhysicsParams(integrator=integrator, dt=1e-3)
    body = Body.cube().translated((0.0, 0.3, 0.0))
    k = rng.uniform(200.0, 3000.0, (3, num_envs))
    masses = rng.uniform(0.2, 2.0, num_envs)
    start = body.positions + 0.02 * rng.standard_normal((num_envs, 8, 3))
    velocity = rng.standard_normal((num_envs, 8, 3))
    forces = 5.0 * rng.standard_normal((num_envs, 8, 3))
    batch = Simulator(body, params, num_envs=num_envs)
    batch.set_stiffness(*k)
    batch.set_mass(masses)
    batch.reset(positions=start, velocities=velocity)
    singles = []
    for b in picked:
        sim = Simulator(body, params.replace(mass=masses[b], k_regular=k[0, b], k_face=k[1, b],
                                             k_diagonal=k[2, b]))
        sim.reset(positions=start[b], velocities=velocity[b])
        singles.append(sim)
    for _ in range(steps):
        batch.step(substeps, forces=forces)
        for b, sim in zip(picked, singles):
            sim.step(substeps, forces=forces[b])
    return batch, singles


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_batch_equals_separate_simulations(integrator):
    batch, singles = run_batch_and_singles(integrator, 4, picked=range(4))
    for b, sim in enumerate(singles):
        np.testing.assert_allclose(batch.x[b], sim.x[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.v[b], sim.v[0], rtol=0, atol=1e-12)


def test_threaded_batch_equals_separate_simulations():
    picked = [0, 200, 999]  # several chunks on several threads
    batch, singles = run_batch_and_singles("semi-implicit", 1000, picked, steps=50)
    for b, sim in zip(picked, singles):
        np.testing.assert_allclose(batch.x[b], sim.x[0], rtol=0, atol=1e-12)


def test_a_threaded_batch_of_larger_bodies_in_longer_chunks_equals_separate_simulations():
    """A 64-segment rope (65 particles) at B = 1024 steps in chunks of _CHUNK_MIN = 128
    bodies (a scene of bodies that collide, or a body too large for the caches, gets 64; on
    a machine of other than 1, 2, 4 or 8 threads the chunks are shared out to fit): bodies at
    a chunk's start and end and in the last chunk step as simulations of their own."""
    import numba

    from msenv.physics.simulator import _CHUNK_MIN, _chunk_bounds

    def chunks(body, size):
        return (Simulator(body, num_envs=1024)._chunks.tolist(),
                _chunk_bounds(1024, size, numba.get_num_threads()).tolist())

    rope = Body.rope(1.0, 64, origin=(0.0, 1.5, 0.0)).with_pinned([0])
    assert _CHUNK_MIN == 128
    actual, expected = chunks(rope, 128)
    assert actual == expected
    start = np.repeat(rope.positions[None], 1024, axis=0)
    start[:, 1:, 2] += np.random.default_rng(3).uniform(-0.2, 0.2, 1024)[:, None]
    batch = assert_batch_equals_runs_alone(rope, PhysicsParams(), start, 20, 10,
                                           picked=[0, 127, 128, 1023])
    assert batch.x[:, -1, 1].max() < 1.45  # every rope has swung down from level
    cloth = Body.cloth(1.0, 1.0, 32, 32, origin=(0.0, 1.5, 0.0))
    scene = Body.combine(Body.cube(resolution=2), Body.cube(resolution=2).translated((0, 2, 0)))
    for body in (cloth, scene):
        actual, expected = chunks(body, 64)
        assert actual == expected


def test_the_kernels_spring_and_fold_order_sweeps_the_particles_keeping_each_ones_order():
    """_local_order: a permutation that keeps every particle's springs (and folds) in the
    body's order, and sweeps a cloth's particles once: the springs near one in the order
    stay within a few grid rows (a fold spans two), where the body lists them family by
    family, each family across the whole sheet."""
    from msenv.physics.simulator import _local_order

    cloth = Body.cloth(1.0, 1.0, 24, 24, bending_stiffness=1e-3)
    row = 25  # particles per grid row
    for items in (cloth.springs, cloth.dihedral_elements):
        order = _local_order(items)
        assert sorted(order.tolist()) == list(range(len(items)))
        # Each particle's items, in the kernel's order, come in the body's order.
        position = np.empty_like(order)
        position[order] = np.arange(len(order))
        owner = np.repeat(np.arange(len(items)), items.shape[1])
        particle = items.ravel()
        by_particle = np.lexsort((position[owner], particle))
        same = particle[by_particle][1:] == particle[by_particle][:-1]
        assert same.sum() > len(items)  # the particles' items, compared pair by pair
        assert (np.diff(owner[by_particle])[same] >= 0).all()

        def spread(sequence):  # how far behind the sweep's front an item reaches
            front = np.maximum.accumulate(items[sequence].max(axis=1))
            return int((front - items[sequence].min(axis=1)).max())

        assert spread(order) <= 8 * row < 3 * 8 * row < spread(np.arange(len(items)))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_the_kernels_spring_and_fold_order_steps_bit_for_bit_as_the_bodys(integrator,
                                                                         monkeypatch):
    """The Simulator hands the kernel its springs and folds in _local_order: the forces on
    each particle are summed in the same order, so a cloth with folds and a body of
    muscles step exactly as in the body's order (_local_order made the identity)."""
    import msenv.physics.simulator as simulator

    cloth = Body.cloth(0.5, 0.5, 5, 5, origin=(0.0, 0.05, 0.0),
                       bending_stiffness=1e-3).with_pinned([0, 5])
    actuated = np.ones((3, 1, 2), dtype=bool)
    actuated[1, 0, 0] = actuated[0, 0, 1] = False  # passive springs, which get reordered
    muscles = Body.from_voxels(np.ones((3, 1, 2), dtype=bool), cell_size=0.5,
                               actuated=actuated)
    rng = np.random.default_rng(11)
    local_order = simulator._local_order
    for body, params in (
            (cloth, PhysicsParams(mass=0.01, k_regular=500.0, k_face=100.0, dt=2e-4,
                                  integrator=integrator, stiffness_damping=1e-3)),
            (muscles, PhysicsParams(integrator=integrator, dt=1e-3))):
        start = body.positions + 0.02 * rng.standard_normal((9, body.num_particles, 3))
        sims = []
        for order in (local_order, lambda items: np.arange(len(items))):
            monkeypatch.setattr(simulator, "_local_order", order)
            sim = Simulator(body, params, num_envs=9)
            sim.x = start
            sims.append(sim)
        reordered, kept = sims[0]._kernel_args[2], sims[1]._kernel_args[2]
        assert not np.array_equal(reordered[0], kept[0])  # the passive springs
        if body.num_dihedrals:
            assert not np.array_equal(reordered[16], kept[16])  # and the folds
        for _ in range(10):
            for sim in sims:
                if body.num_actuators:
                    sim.set_actuation(np.sin(0.3 * sim.time[:, None] + np.arange(
                        body.num_actuators)))
                sim.step(20)
        assert np.isfinite(sims[0].x).all()
        assert np.array_equal(sims[0].x, sims[1].x) and np.array_equal(sims[0].v, sims[1].v)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_body_alone_steps_bit_for_bit_as_in_a_batch(integrator):
    """A batch of one body runs its integrator's kernels.SINGLE entry point, the chunk
    function with constant bounds: a cloth with folds, a body of muscles and a rod with
    hinges step exactly as the same bodies in a batch, which runs the chunk function.
    (Scenes in contact and strain-limited cloths are compared so in test_collisions and
    test_strain_limit, their single runs being batches of one.)"""
    from msenv.physics import kernels

    cloth = Body.cloth(0.5, 0.5, 4, 4, origin=(0.0, 0.05, 0.0),
                       bending_stiffness=1e-3).with_pinned([0, 4])
    actuated = np.ones((2, 1, 2), dtype=bool)
    muscles = Body.from_voxels(actuated, cell_size=0.5, actuated=actuated)
    rod = Body.rope(1.0, 6, origin=(0.0, 1.0, 0.0), radius=0.01, youngs_modulus=1e7,
                    shear_modulus=1e6).with_pinned([0])
    assert cloth.num_dihedrals and muscles.num_actuators and rod.num_hinges and rod.num_dihedrals
    rng = np.random.default_rng(12)
    for body, params in (
            (cloth, PhysicsParams(mass=0.01, k_regular=500.0, k_face=100.0, dt=2e-4,
                                  integrator=integrator, stiffness_damping=1e-3)),
            (muscles, PhysicsParams(integrator=integrator, dt=1e-3)),
            (rod, PhysicsParams(mass=0.01, dt=2e-4, integrator=integrator))):
        start = body.positions + 0.02 * rng.standard_normal((3, body.num_particles, 3))
        batch = Simulator(body, params, num_envs=3)
        batch.x = start
        alone = Simulator(body, params)
        alone.x = start[1:2]
        assert alone._advance is kernels.SINGLE[integrator]
        for _ in range(10):
            actions = np.sin(0.3 * batch.time[:, None] + np.arange(body.num_actuators))
            for sim, action in ((batch, actions), (alone, actions[1:2])):
                if body.num_actuators:
                    sim.set_actuation(action)
                sim.step(20)
        assert np.isfinite(batch.x).all() and not batch.unstable.any()
        assert np.array_equal(alone.x[0], batch.x[1]) and np.array_equal(alone.v[0], batch.v[1])


def test_each_simulator_calls_its_own_compiled_kernel_without_numbas_dispatch():
    # Bodies of several kinds compile the same chunk function for several argument types:
    # each simulator still calls its own overload's entry point, not the dispatcher (whose
    # per-call type dispatch is a noticeable share of a small body's step).
    cube = Body.cube().translated((0.0, 1.0, 0.0))
    scene = Body.combine(Body.cube(), Body.cube().translated((0.0, 1.05, 0.0)))
    sims = [Simulator(body, num_envs=b) for body in (cube, scene) for b in (1, 4)]
    for sim in sims:
        sim.step(2)
    assert len(sims[1]._advance.overloads) >= 2  # the cube's and the scene's
    for sim in sims:
        assert sim._entry is not sim._advance
        assert sim._entry is sim._advance.overloads[sim._kernel_signature()].entry_point


def test_external_force_accelerates_the_centroid():
    params = PhysicsParams(gravity=0.0, drag=0.0, mass=0.5)
    sim = Simulator(Body.cube().translated((0.0, 5.0, 0.0)), params, num_envs=2)
    force = np.zeros((2, 8, 3))
    force[1, :, 0] = 1.0  # 8 N on a 4 kg body
    sim.step(1000, forces=force)
    np.testing.assert_allclose(sim.centroid_velocity()[:, 0], [0.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(sim.time, [1.0, 1.0])


def test_per_body_forces_broadcast_over_particles():
    rng = np.random.default_rng(5)
    per_body = rng.normal(0.0, 3.0, (3, 1, 3))
    spread, full = (Simulator(Body.cube().translated((0.0, 0.5, 0.0)), num_envs=3)
                    for _ in range(2))
    for _ in range(20):
        spread.step(10, forces=per_body)
        full.step(10, forces=np.broadcast_to(per_body, (3, 8, 3)))
    np.testing.assert_array_equal(spread.x, full.x)
    np.testing.assert_array_equal(spread.v, full.v)


@pytest.mark.parametrize("num_envs", [1, 70, 300])  # unpadded and padded storage
def test_relative_state_is_the_state_in_the_centroid_frame(num_envs):
    rng = np.random.default_rng(num_envs)
    sim = Simulator(Body.cube(resolution=2), num_envs=num_envs)
    sim.x = sim.x + rng.normal(0.0, 0.3, sim.x.shape)
    sim.v = rng.normal(0.0, 2.0, sim.v.shape)
    centroid, velocity = sim.x.mean(axis=1), sim.v.mean(axis=1)
    expected = np.concatenate([
        centroid, velocity, (sim.x - centroid[:, None]).reshape(num_envs, -1),
        (sim.v - velocity[:, None]).reshape(num_envs, -1)], axis=1)
    np.testing.assert_allclose(sim.relative_state(), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.centroid(), centroid, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.centroid_velocity(), velocity, rtol=0, atol=1e-12)
    # Into a wider float32 array, clipped: the rest of each row is left alone.
    out = np.full((num_envs, expected.shape[1] + 2), 7.0, dtype=np.float32)
    sim.relative_state(out, limit=1.0)
    np.testing.assert_array_equal(out[:, :-2], np.clip(expected, -1.0, 1.0).astype(np.float32))
    np.testing.assert_array_equal(out[:, -2:], 7.0)


@pytest.mark.parametrize("num_envs", [1, 70, 300])
def test_the_centroid_of_some_particles_is_their_mean_as_numpy_sums_it(num_envs):
    rng = np.random.default_rng(num_envs)
    sim = Simulator(Body.cube(resolution=2), num_envs=num_envs)
    sim.x = sim.x + rng.normal(0.0, 0.3, sim.x.shape)
    sim.v = rng.normal(0.0, 2.0, sim.v.shape)
    mask = np.arange(27) % 3 == 1
    # Any numpy index of the particles: ints in any order, negative ones, a list, a mask.
    for particles in (np.array([5, 0, 26, 13]), np.array([-1, 2]), [3], mask,
                      np.array([4, 4, 9], dtype=np.int32)):
        picked = np.arange(27)[particles]
        # Bit for bit the tasks' former numpy expression: summed in the index's order / K.
        expected_x = np.add.reduce(sim.x.transpose(1, 0, 2)[picked], axis=0) * (1 / picked.size)
        expected_v = np.add.reduce(sim.v.transpose(1, 0, 2)[picked], axis=0) * (1 / picked.size)
        np.testing.assert_array_equal(sim.centroid(particles), expected_x)
        np.testing.assert_array_equal(sim.centroid_velocity(particles), expected_v)
    for bad, message in ((np.array([27]), "particles must index the 27 particles"),
                         ([0, -28], "particles must index the 27 particles"),
                         ([], "at least one particle"), (np.zeros(27, bool), "at least one"),
                         ([[1, 2]], "1-D index")):
        with pytest.raises(ValueError, match=message):
            sim.centroid(bad)
        with pytest.raises(ValueError, match=message):
            sim.centroid_velocity(bad)


@pytest.mark.parametrize("num_envs", [1, 5])
def test_set_velocities_sets_the_listed_particles_and_leaves_the_rest(num_envs):
    rng = np.random.default_rng(num_envs)
    sim = Simulator(Body.cube(resolution=2), num_envs=num_envs)
    sim.v = rng.normal(0.0, 2.0, sim.v.shape)
    for particles in (np.array([5, 0, 26]), [-1, 3], np.arange(27) % 4 == 1):
        picked = np.arange(27)[particles]
        before = sim.v.copy()
        new = rng.normal(0.0, 1.0, (num_envs, picked.size, 3))
        sim.set_velocities(particles, new)
        expected = before.copy()
        expected[:, picked] = new
        np.testing.assert_array_equal(sim.v, expected)
    sim.set_velocities(np.array([7, 8]), [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])  # (H, 3): every body
    np.testing.assert_array_equal(sim.v[:, 7:9], np.broadcast_to([[1, 2, 3], [4, 5, 6]],
                                                                 (num_envs, 2, 3)))
    for particles, velocities, message in (
            (np.array([27]), np.zeros((1, 3)), "particles must index the 27 particles"),
            ([0, -28], np.zeros((2, 3)), "particles must index the 27 particles"),
            ([], np.zeros((0, 3)), "at least one particle"),
            ([1, 2], np.zeros((3, 3)), r"velocities must have shape \(%d, 2, 3\)" % num_envs),
            ([1], [[0.0, np.nan, 0.0]], "velocities must be finite"),
            ([1], [[0.0, 2e9, 0.0]], "velocities must be finite")):
        before = sim.v.copy()
        with pytest.raises(ValueError, match=message):
            sim.set_velocities(particles, velocities)
        np.testing.assert_array_equal(sim.v, before)  # nothing set


def test_stiffness_version_counts_changes():
    sim = Simulator(Body.cube(), num_envs=2)
    before = sim.stiffness_version
    sim.set_stiffness(100.0, 200.0, 300.0)
    sim.set_stiffness(k_face=[1.0, 2.0])
    sim.update_params(k_diagonal=50.0)
    assert sim.stiffness_version == before + 3
    sim.step(1)
    sim.set_mass(2.0)
    assert sim.stiffness_version == before + 3


def test_state_is_read_through_views_and_written_through_the_setters():
    sim = Simulator(Body.cube(), num_envs=3)
    view = sim.x
    with pytest.raises(ValueError, match="read-only"):
        view[1, :, 1] += 2.0  # a write that bypassed the setter's checks
    x = sim.x.copy()
    x[1, :, 1] += 2.0
    sim.x = x
    assert sim.centroid()[1, 1] == pytest.approx(2.5)
    assert view[1, 0, 1] == 2.0  # the view follows the state
    sim.v = np.ones((8, 3))
    assert sim.centroid_velocity().tolist() == [[1.0, 1.0, 1.0]] * 3


def test_queries_at_rest():
    body = Body.cube(resolution=2).translated((0.0, 3.0, 0.0))
    sim = Simulator(body, num_envs=2)
    assert sim.centroid().shape == (2, 3)
    np.testing.assert_allclose(sim.volume_ratio(), 1.0)
    np.testing.assert_allclose(sim.spring_strain(), 0.0, atol=1e-15)
    assert sim.lowest_height().tolist() == [3.0, 3.0]
    squashed = body.positions * np.array([1.0, 0.5, 1.0])
    sim.reset(indices=[1], positions=squashed[None])
    np.testing.assert_allclose(sim.volume_ratio()[1], 0.5)
    inverted = body.positions * np.array([1.0, -1.0, 1.0])
    sim.reset(indices=[0], positions=inverted[None])
    assert np.all(sim.volume_ratio()[0] < 0)


def test_update_params_changes_the_simulation():
    sim = Simulator(Body.cube(), num_envs=2)
    sim.update_params(dt=2e-3, k_face=123.0, mass=0.25)
    assert sim.params.dt == 2e-3
    np.testing.assert_array_equal(sim.stiffness[:, 1], [123.0, 123.0])
    np.testing.assert_array_equal(sim.mass, [0.25, 0.25])
    sim.step(10)
    np.testing.assert_allclose(sim.time, 0.02)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda sim: sim.step(forces=np.zeros((3, 8, 2))), "forces must have shape"),
        (lambda sim: sim.step(forces=np.zeros((2, 3))), "forces must have shape"),
        (lambda sim: sim.step(forces=np.zeros((2, 2, 3))), "forces must have shape"),
        (lambda sim: sim.step(forces=np.full((2, 1, 3), np.nan)), "forces must be finite"),
        (lambda sim: sim.relative_state(np.zeros((2, 53))), "out must have shape"),
        (lambda sim: sim.step(forces=np.full((8, 3), np.nan)), "forces must be finite"),
        (lambda sim: sim.step(forces=np.full((8, 3), np.inf)), "forces must be finite"),
        (lambda sim: sim.step(substeps=0), "substeps"),
        (lambda sim: sim.set_mass(0.0), r"mass must be in \[1e-06, 1e\+06\]"),
        (lambda sim: sim.set_mass([1.0, -1.0]), r"mass must be in \[1e-06"),
        (lambda sim: sim.set_stiffness(k_face=-1.0), r"k_face must be in \[0"),
        (lambda sim: sim.set_stiffness(k_regular=[1.0, 2.0, 3.0]), r"k_regular must be .* \(2,\)"),
        (lambda sim: sim.update_params(dt=0.0), "dt"),
        (lambda sim: sim.update_params(integrator="leapfrog"), "integrator"),
        (lambda sim: setattr(sim, "x", np.zeros((2, 7, 3))), "x must have shape"),
        (lambda sim: sim.reset([5]), r"indices must be body indices in \[0, 1\]"),
        (lambda sim: sim.reset([-1]), r"indices must be body indices in \[0, 1\]"),
        (lambda sim: sim.reset([0.5]), "indices must be body indices"),
        (lambda sim: sim.reset([True, False, True]), r"bool mask must have shape \(2,\)"),
        (lambda sim: sim.reset([[0]]), "indices must be body indices"),
    ],
)
def test_bad_input_raises_a_clear_error(call, match):
    sim = Simulator(Body.cube(), num_envs=2)
    with pytest.raises(ValueError, match=match):
        call(sim)


def test_reset_takes_an_index_a_list_a_mask_or_nothing():
    sim = Simulator(Body.cube(), num_envs=3)
    sim.step(5)
    moved = sim.x.copy()
    for indices, reset in ((np.int64(1), [1]), ([], []), ([True, False, True], [0, 2]),
                           ((0, 1), [0, 1])):
        sim.x = moved
        sim.reset(indices)
        for b in range(3):
            expected = Body.cube().positions if b in reset else moved[b]
            np.testing.assert_array_equal(sim.x[b], expected)


def test_bad_construction_raises():
    with pytest.raises(ValueError, match="num_envs"):
        Simulator(Body.cube(), num_envs=0)
    with pytest.raises(ValueError, match="body"):
        Simulator("cube")


def test_blow_up_from_a_huge_velocity_is_flagged():
    sim = perturbed_cube(PhysicsParams(), num_envs=2)
    v = sim.v.copy()
    v[0, 0] = [0.0, 1e6, 0.0]
    sim.v = v
    sim.step(10)
    np.testing.assert_array_equal(sim.unstable, [True, False])
    assert np.isfinite(sim.x).all()


def _copy(how, obj):
    import copy
    import pickle

    import cloudpickle

    if how == "deepcopy":
        return copy.deepcopy(obj)
    if how == "pickle":
        return pickle.loads(pickle.dumps(obj))
    return cloudpickle.loads(cloudpickle.dumps(obj))


COPIES = ["deepcopy", "pickle", "cloudpickle"]


def _drive(sim, rng, steps):
    """Steps with random per-body forces, stiffness and mass changes, a reset of body 1, and a
    forced blow-up of body 2; returns every state along the way."""
    record = []
    for step in range(steps):
        sim.set_stiffness(rng.uniform(100.0, 3000.0, sim.num_envs), k_face=None, k_diagonal=None)
        if step == 3:
            sim.set_mass(rng.uniform(0.5, 2.0, sim.num_envs))
        if step == 5:
            sim.reset(indices=[1])
        if step == 7:
            v = sim.v.copy()
            v[2, 0] = [0.0, 1e6, 0.0]
            sim.v = v
        sim.step(4, forces=rng.normal(0.0, 5.0, (sim.num_envs, 8, 3)))
        record.append((sim.x.copy(), sim.v.copy(), sim.unstable, sim.time, sim.contact_force(),
                       sim.energy()))
    return record


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("how", COPIES)
def test_a_copy_continues_exactly_as_the_original(how, integrator):
    sim = perturbed_cube(PhysicsParams(integrator=integrator), num_envs=3, height=0.2)
    sim.step(7, forces=np.ones((3, 1, 3)))  # mid-episode, after the kernel was entered
    copied = _copy(how, sim)
    original = _drive(sim, np.random.default_rng(1), 10)
    again = _drive(copied, np.random.default_rng(1), 10)
    assert original[-1][2].tolist() == [False, False, True]  # the blow-up was caught
    for a, b in zip(original, again):
        for left, right in zip(a, b):
            np.testing.assert_array_equal(left, right)


@pytest.mark.parametrize("how", COPIES)
def test_a_muscle_body_copied_between_set_actuation_and_step_continues_exactly(how):
    """The rest lengths that set_actuation asks for are set by the kernel's next call: a copy
    made in between, and a muscle_strength changed in between, step as the original."""
    mask = np.ones((2, 1, 1), dtype=bool)
    body = Body.from_voxels(mask, cell_size=0.5, actuated=mask)
    actuation = np.array([[1.0, -0.5], [-1.0, 0.3], [0.2, 0.9]])
    sims = []
    for strength in (0.2, 0.4):
        sim = Simulator(body, PhysicsParams(muscle_strength=strength), num_envs=3)
        sim.set_actuation(actuation)
        if strength == 0.2:
            sim.update_params(muscle_strength=0.4)
        sims.append(sim)
    sims.append(_copy(how, sims[0]))
    for sim in sims[1:]:  # before the kernel's call: computed on query
        np.testing.assert_array_equal(sim.rest_lengths(), sims[0].rest_lengths())
    for sim in sims:
        sim.step(30)
    for sim in sims[1:]:
        np.testing.assert_array_equal(sim.x, sims[0].x)
        np.testing.assert_array_equal(sim.rest_lengths(), sims[0].rest_lengths())
    assert not np.allclose(sims[0].rest_lengths(), body.rest_lengths)  # the muscles act


@pytest.mark.parametrize("how", COPIES)
def test_a_copy_is_independent_of_the_original(how):
    sim = perturbed_cube(PhysicsParams(), num_envs=2)
    copied = _copy(how, sim)
    before = sim.x.copy()
    copied.step(10, forces=np.ones((2, 8, 3)))
    copied.set_stiffness(10.0, 10.0, 10.0)
    np.testing.assert_array_equal(sim.x, before)
    assert sim.stiffness[0, 0] == 2000.0
    assert copied.time[0] > 0.0 and sim.time[0] == 0.0


def test_a_failed_set_stiffness_changes_nothing():
    sim = Simulator(Body.cube(), num_envs=2)
    version = sim.stiffness_version
    for call in (lambda: sim.set_stiffness(k_regular=5.0, k_face=-1.0),
                 lambda: sim.set_stiffness(k_regular=5.0, k_face=1.0, k_diagonal=np.nan),
                 lambda: sim.set_stiffness(k_regular=[5.0, 6.0], k_diagonal="7")):
        with pytest.raises(ValueError):
            call()
    assert sim.stiffness.tolist() == [[2000.0] * 3] * 2
    assert sim.stiffness_version == version


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda sim: sim.step(substeps=10**12), r"substeps must be an integer in \[1, 1000000\]"),
        (lambda sim: sim.step(substeps=1e300), r"substeps must be an integer"),
        (lambda sim: sim.step(substeps=2**63), r"substeps must be an integer"),
        (lambda sim: sim.step(substeps=True), r"substeps must be an integer"),
        (lambda sim: sim.step(forces=np.ones((8, 3), dtype=complex)), r"forces must be real"),
        (lambda sim: sim.step(forces=[["1", "2", "3"]] * 8), r"forces must be real"),
        (lambda sim: sim.set_mass("5"), r"mass must be real numbers"),
        (lambda sim: sim.set_mass(True), r"mass must be real numbers"),
        (lambda sim: sim.set_mass(1e-310), r"mass must be in"),
        (lambda sim: sim.set_stiffness(k_face=1e300), r"k_face must be in \[0, 1e\+09\]"),
        (lambda sim: setattr(sim, "x", np.full((8, 3), 1e300)), r"x must be finite, each entry"),
        (lambda sim: setattr(sim, "v", np.full((8, 3), np.inf)), r"v must be finite"),
        (lambda sim: sim.reset(positions=np.full((8, 3), np.nan)), r"positions must be finite"),
    ],
)
def test_out_of_range_input_is_rejected_naming_it(call, match):
    sim = Simulator(Body.cube(), num_envs=2)
    before = sim.x.copy()
    with pytest.raises(ValueError, match=match):
        call(sim)
    np.testing.assert_array_equal(sim.x, before)


def test_forces_of_ambiguous_shape_are_rejected_when_b_equals_n():
    sim = Simulator(Body.cube(), num_envs=8)  # B = N = 8: (8, 3) could be per body or particle
    with pytest.raises(ValueError, match=r"forces of shape \(8, 3\) are ambiguous"):
        sim.step(forces=np.ones((8, 3)))
    sim.step(forces=np.ones((1, 8, 3)))  # the unambiguous spellings work
    sim.step(forces=np.ones((8, 1, 3)))
    Simulator(Body.cube(), num_envs=3).step(forces=np.ones((8, 3)))  # (N, 3) where B != N


@pytest.mark.parametrize("num_envs, match", [(1e300, r"num_envs must be an integer in \[1, "),
                                              (10**8, r"num_envs must be an integer in \[1, "),
                                              ("4", "num_envs"), (True, "num_envs")])
def test_num_envs_out_of_range_names_the_argument(num_envs, match):
    with pytest.raises(ValueError, match=match):
        Simulator(Body.cube(), num_envs=num_envs)


def test_numpy_integers_are_taken_for_ints():
    sim = Simulator(Body.cube(), num_envs=np.int64(2))
    sim.step(substeps=np.int32(3))
    np.testing.assert_allclose(sim.time, 3e-3)


def test_the_first_compilation_in_a_process_says_so(tmp_path):
    import subprocess
    import sys

    from msenv.physics.kernels import COMPILE_NOTICE

    # A fresh numba cache directory: the kernels compile instead of loading from disk.
    script = ("from msenv.physics import Body, Simulator\n"
              "sim = Simulator(Body.cube())\nsim.step(1)\nsim.step(1)\nsim.centroid()\n")
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env={**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path)},
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stderr.count(COMPILE_NOTICE) == 1, run.stderr
    warm = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env={**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path)},
                          timeout=300)
    assert COMPILE_NOTICE not in warm.stderr  # loaded from the cache: nothing to say


def _kernel_types(sim):
    import numba

    return tuple(numba.typeof(a) for a in sim._kernel_args)  # what the kernels take


@pytest.mark.parametrize("make", [
    lambda: Body.combine(Body.cube(), Body.cube().translated((0.0, 1.05, 0.0))),
    lambda: Body.rope(1.0, 8, bending_stiffness=1e-3, twisting_stiffness=1e-3),
    lambda: Body.cloth(1.0, 1.0, 3, 3, bending_stiffness=1e-3),
], ids=["scene", "rope", "cloth"])
def test_a_pickled_or_copied_body_steps_with_the_same_kernel_types(make):
    # numba types an array's writeability: a body that went through pickle (a helper
    # process, SubprocVecEnv) or deepcopy must not compile the kernels again.
    import copy
    import pickle

    body = make()
    types = _kernel_types(Simulator(body))
    assert _kernel_types(Simulator(pickle.loads(pickle.dumps(body)))) == types
    assert _kernel_types(Simulator(copy.deepcopy(body))) == types


def test_the_kernel_compiled_ahead_is_the_one_a_step_calls():
    # The helper's signature is the one numba's dispatch computes for a step's call.
    sim = Simulator(Body.combine(Body.cube(), Body.cube().translated((0.0, 1.05, 0.0))))
    sim.step(1)  # the contact stage first: here, unlike in the helper, the kernel needs it
    dispatched = tuple(sim._advance.typeof_pyval(a) for a in sim._calls(1)[0])
    assert dispatched in sim._advance.overloads
    before = set(sim._advance.overloads)
    assert sim._compile_kernel() == dispatched
    assert set(sim._advance.overloads) == before  # nothing else compiled


@pytest.mark.skipif(precompile._cores() < 2, reason="the helper runs only on two cores or more")
def test_a_scenes_helper_begun_at_its_building_compiles_its_share_of_the_first_step(tmp_path):
    # A fresh numba cache: building a scene begins a helper (msenv.physics.precompile), one per
    # kernel function however many simulators of it are built (a later scene or body of the
    # same integrator begins none); it compiles edge_walk and the kernel into the cache, and a
    # later process's first step of the scene then compiles only face_walk and add_contact.
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    scene = "Body.combine(Body.cube(), Body.cube().translated((0.0, 1.05, 0.0)))"
    helper = subprocess.run([sys.executable, "-c", (
        "import sys, time\nfrom msenv.physics import Body, Simulator, precompile\n"
        f"sim = Simulator({scene})\n"
        "begun = list(precompile._BEGUN.values())\n"
        f"Simulator({scene}), Simulator(Body.cube())\n"
        "assert len(begun) == 1 and list(precompile._BEGUN.values()) == begun, begun\n"
        "time.sleep(precompile.LEAD)\n"
        "helper = precompile.take(sim)\n"
        "assert helper is not None and helper.args[-1] == 'edge' and not precompile._BEGUN\n"
        "sys.exit(helper.wait(timeout=300))\n")],
        capture_output=True, text=True, env=env, timeout=320)
    assert helper.returncode == 0, helper.stderr
    step = subprocess.run([sys.executable, "-c", (
        "from numba.core import event\nfrom msenv.physics import Body, Simulator, precompile\n"
        "precompile.start = lambda simulator, edge=False: None\n"  # no helper: the first's cache
        "class Names(event.Listener):\n"
        "    def on_start(self, ev): print(ev.data['dispatcher'].py_func.__name__)\n"
        "    def on_end(self, ev): pass\n"
        "event.register('numba:compile', Names())\n"
        f"Simulator({scene}).step(1)\n")],
        capture_output=True, text=True, env=env, timeout=300)
    assert step.returncode == 0, step.stderr
    compiled = set(step.stdout.split())
    assert {"face_walk", "add_contact"} <= compiled  # this process's share
    # The helper's (a batch of one body compiles chunk_semi_implicit inside its SINGLE entry).
    assert not {"edge_walk", "chunk_semi_implicit", "single_semi_implicit"} & compiled, compiled


@pytest.mark.skipif(precompile._cores() < 2, reason="the helper runs only on two cores or more")
def test_a_bodys_helper_compiles_its_kernel_while_this_process_goes_on(tmp_path):
    # A fresh numba cache: building a single body begins a helper for the kernel alone; a
    # first step after LEAD waits for it and loads the kernel from its cache instead of
    # compiling it. A second process finds the kernel cached and begins none.
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    script = ("import sys, time\nfrom numba.core import event\n"
              "from msenv.physics import Body, Simulator, precompile\n"
              "class Names(event.Listener):\n"
              "    def on_start(self, ev): print(ev.data['dispatcher'].py_func.__name__)\n"
              "    def on_end(self, ev): pass\n"
              "event.register('numba:compile', Names())\n"
              "sim = Simulator(Body.cube().translated((0.0, 0.5, 0.0)))\n"
              "begun = list(precompile._BEGUN.values())\n"
              "print('begun', len(begun), begun[0].args[-1] if begun else None)\n"
              "time.sleep(precompile.LEAD)\n"
              "sim.step(1)\n"
              "print('helper', begun[0].returncode if begun else None)\n")
    runs = [subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           env=env, timeout=300) for _ in range(2)]
    for run in runs:
        assert run.returncode == 0, run.stderr
    cold, warm = (run.stdout.split("\n") for run in runs)
    assert "begun 1 kernel" in cold and "helper 0" in cold, cold
    for kernel in ("single_semi_implicit", "chunk_semi_implicit"):  # B = 1's entry, its callee
        assert kernel not in cold, cold  # the helper's, loaded from its cache
        assert kernel not in warm, warm
    assert "begun 0 None" in warm, warm


@pytest.mark.skipif(precompile._cores() < 2, reason="the helper runs only on two cores or more")
def test_a_scene_stepped_right_after_its_building_gets_a_helper_for_its_kernel_alone(tmp_path):
    # Its edge_walk would come too late to spare this process compiling its own: the first
    # step stops the helper begun at the building and starts one for the kernel only; with the
    # kernel in numba's cache (the second process) no helper is begun or started at all.
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    scene = "Body.combine(Body.cube(), Body.cube().translated((0.0, 1.05, 0.0)))"
    script = ("import sys\nfrom msenv.physics import Body, Simulator, precompile\n"
              f"sim = Simulator({scene})\n"
              "begun = list(precompile._BEGUN.values())\n"
              "helper = precompile.take(sim)\n"
              "print(len(begun), begun[0].poll() if begun else None,\n"
              "      helper.args[-1] if helper else None)\n"
              "sys.exit(helper.wait(timeout=300) if helper else 0)\n")
    cold = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, timeout=320)
    assert cold.returncode == 0, cold.stderr
    count, code, share = cold.stdout.split()
    assert count == "1" and code != "None" and share == "kernel", cold.stdout  # stopped
    warm = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, timeout=300)
    assert warm.returncode == 0, warm.stderr
    assert warm.stdout.split() == ["0", "None", "None"], warm.stdout


@pytest.mark.skipif(__import__("importlib").util.find_spec("fcntl") is None,
                    reason="the cache lock needs fcntl (POSIX)")
def test_concurrent_cache_saves_keep_every_overload_apart(tmp_path):
    # Two processes saving new entries to one numba cache index at once (what the test run's
    # workers and a scene's compile helper do): every key keeps its own data file.
    import subprocess
    import sys

    script = ("import sys\nimport msenv.physics  # installs the lock\n"
              "from numba.core.caching import IndexDataCacheFile\n"
              "cache = IndexDataCacheFile(sys.argv[1], 'race', 'stamp')\n"
              "for i in range(300):\n    cache.save((sys.argv[2], i), (sys.argv[2], i))\n")
    runs = [subprocess.Popen([sys.executable, "-c", script, str(tmp_path), tag])
            for tag in ("a", "b")]
    assert [run.wait(timeout=120) for run in runs] == [0, 0]
    from numba.core.caching import IndexDataCacheFile

    cache = IndexDataCacheFile(str(tmp_path), "race", "stamp")
    index = cache._load_index()
    assert len(index) == 600
    for key, name in index.items():
        assert cache._load_data(name) == key


@pytest.mark.parametrize("threads", [1, 2, 3, 8])
@pytest.mark.parametrize("num_bodies", [1, 7, 256, 1000, 1024, 4097])
def test_the_chunks_cover_every_body_once_and_share_it_out_evenly(num_bodies, threads):
    from msenv.physics.simulator import _chunk_bounds

    for chunk in (8, 64, 80, 112, 256):
        bounds = _chunk_bounds(num_bodies, chunk, threads)
        sizes = np.diff(bounds)
        assert bounds[0] == 0 and bounds[-1] == num_bodies and (sizes > 0).all()
        assert (bounds[:-1] % 8 == 0).all()  # each chunk starts on a multiple of 8
        if threads == 1:
            assert (sizes[:-1] == chunk).all() and sizes[-1] <= chunk
        elif chunk >= 16 and num_bodies >= 2 * chunk * threads:
            # prange gives each thread an equal run of chunks (threaded chunks are of 32 or
            # more: chunks near 8 cannot both start on multiples of 8 and be equal)
            assert sizes.size % threads == 0 and sizes.max() <= chunk + 8
            loads = sizes.reshape(threads, -1).sum(axis=1)
            assert loads.max() - loads.min() <= 16  # each boundary within 4 of its share's


def test_a_simulators_arrays_start_at_different_offsets_in_a_page():
    # The kernels stream a particle's rows of x, v, ext and f together: arrays that start at
    # one offset in a 4 KiB page (as page-aligned large allocations do) alias each other's
    # loads and stores. Every Simulator's, the first of a process too, lie apart.
    scene = Body.combine(Body.cube(), Body.cube().translated((3.0, 0.0, 0.0)))
    for body, num_envs in ((scene, 1), (Body.cube(), 1024)):
        sim = Simulator(body, num_envs=num_envs)
        arrays = [sim._store_x, sim._store_v, sim._store_ext, sim._store_mass,
                  sim._store_inv_mass, sim._store_k, sim._store_contact, sim._store_time,
                  sim._work, sim._spr, sim._scratch]
        if body is scene:
            arrays.append(sim._kernel_args[4][6])  # the contact stage's buffer
        offsets = [a.ctypes.data % 4096 for a in arrays]
        assert len(set(offsets)) == len(offsets)
        assert all(offset % 64 == 0 for offset in offsets)  # on cache lines
        assert all(a.flags.c_contiguous and a.flags.writeable for a in arrays)
        x = sim.x.copy()
        sim.step(5)
        assert np.isfinite(sim.x).all() and not np.array_equal(sim.x, x)
