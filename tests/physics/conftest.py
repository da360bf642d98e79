"""Shared set-ups for the physics tests."""

import numpy as np

from msenv.physics import Body, PhysicsParams, Simulator

FREE_SPACE = dict(gravity=0.0, drag=0.0, floor_stiffness=0.0, floor_damping=0.0, friction=0.0)
"""parameters that leave only the springs acting"""


def perturbed_cube(params, amplitude=1e-3, num_envs=1, seed=0, height=10.0, speed=0.0):
    """A unit cube high above the floor, its particles nudged at random."""
    rng = np.random.default_rng(seed)
    body = Body.cube().translated((0.0, height, 0.0))
    sim = Simulator(body, params, num_envs=num_envs)
    n = body.num_particles
    sim.reset(positions=body.positions + amplitude * rng.standard_normal((num_envs, n, 3)),
              velocities=speed * rng.standard_normal((num_envs, n, 3)))
    return sim


def free_params(**changes):
    """PhysicsParams with only springs (no gravity, drag, floor), changed by `changes`."""
    return PhysicsParams(**{**FREE_SPACE, **changes})


def assert_force_is_minus_the_energy_gradient(sim, x, force, energy):
    """`force` ((N, 3), the simulator's at positions x) equals minus the central-difference
    gradient of `energy()` ((B,) J, read after sim.reset to each shifted x; step 1e-6 m),
    and sums to zero (momentum kept)."""
    gradient = np.zeros_like(x)
    for index in np.ndindex(x.shape):
        for sign in (1.0, -1.0):
            shifted = x.copy()
            shifted[index] += sign * 1e-6
            sim.reset(positions=shifted)
            gradient[index] += sign * energy()[0] / 2e-6
    np.testing.assert_allclose(force, -gradient, rtol=1e-5, atol=1e-6 * np.abs(force).max())
    assert np.abs(force.sum(axis=0)).max() < 1e-9 * np.abs(force).max()


def assert_batch_equals_runs_alone(body, params, start, calls, substeps, picked=None):
    """A batch of len(start) bodies started at positions `start` ((B, N, 3)) and the bodies
    `picked` (all by default) each simulated alone, `calls` steps of `substeps`: equal bit for
    bit. Returns the batch's Simulator."""
    batch = Simulator(body, params, num_envs=len(start))
    batch.x = start
    picked = range(len(start)) if picked is None else picked
    singles = [Simulator(body, params) for _ in picked]
    for i, sim in zip(picked, singles):
        sim.x = start[i:i + 1]
    for _ in range(calls):
        batch.step(substeps)
        for sim in singles:
            sim.step(substeps)
    assert not batch.unstable.any()  # frozen bodies would be trivially equal
    for i, sim in zip(picked, singles):
        np.testing.assert_array_equal(batch.x[i], sim.x[0])
        np.testing.assert_array_equal(batch.v[i], sim.v[0])
    return batch
