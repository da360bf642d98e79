"""The Simulator's contract: batching, per-body constants, forces, queries and bad input."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator

from .conftest import perturbed_cube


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


def test_state_views_write_through():
    sim = Simulator(Body.cube(), num_envs=3)
    sim.x[1, :, 1] += 2.0
    assert sim.centroid()[1, 1] == pytest.approx(2.5)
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
        (lambda sim: sim.set_mass(0.0), r"mass must be in \(0"),
        (lambda sim: sim.set_mass([1.0, -1.0]), r"mass must be in \(0"),
        (lambda sim: sim.set_stiffness(k_face=-1.0), r"k_face must be in \[0"),
        (lambda sim: sim.set_stiffness(k_regular=[1.0, 2.0, 3.0]), r"k_regular must be .* \(2,\)"),
        (lambda sim: sim.update_params(dt=0.0), "dt"),
        (lambda sim: sim.update_params(integrator="leapfrog"), "integrator"),
        (lambda sim: setattr(sim, "x", np.zeros((2, 7, 3))), "x must have shape"),
    ],
)
def test_bad_input_raises_a_clear_error(call, match):
    sim = Simulator(Body.cube(), num_envs=2)
    with pytest.raises(ValueError, match=match):
        call(sim)


def test_bad_construction_raises():
    with pytest.raises(ValueError, match="num_envs"):
        Simulator(Body.cube(), num_envs=0)
    with pytest.raises(ValueError, match="body"):
        Simulator("cube")


def test_blow_up_from_a_huge_velocity_is_flagged():
    sim = perturbed_cube(PhysicsParams(), num_envs=2)
    sim.v[0, 0] = [0.0, 1e6, 0.0]
    sim.step(10)
    np.testing.assert_array_equal(sim.unstable, [True, False])
    assert np.isfinite(sim.x).all()
