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
