"""The documented stability limits hold on the unit cube, and blow-ups are caught."""

import numpy as np
import pytest

from msenv.physics import Body, PhysicsParams, Simulator

from .conftest import free_params, perturbed_cube

K, MASS = 100.0, 1.0
OMEGA = 2 * np.sqrt(2) * np.sqrt(K / MASS)
"""fastest mode of the unit cube with equal spring constants (DESIGN.md)"""
LIMITS = {"semi-implicit": 2 / OMEGA, "rk4": 2 * np.sqrt(2) / OMEGA}


def run_cube(integrator, dt, damping=0.0, steps=3000):
    params = free_params(mass=MASS, k_regular=K, k_face=K, k_diagonal=K, damping=damping, dt=dt,
                         integrator=integrator)
    sim = perturbed_cube(params, amplitude=1e-4)
    start = sim.x[0] - sim.centroid()[0]
    sim.step(steps)
    shape = sim.x[0] - sim.centroid()[0]
    return sim, np.abs(shape - start).max() / 1e-4


@pytest.mark.parametrize("integrator", sorted(LIMITS))
def test_stable_just_below_the_limit(integrator):
    sim, growth = run_cube(integrator, 0.98 * LIMITS[integrator])
    assert not sim.unstable[0]
    assert growth < 20.0


@pytest.mark.parametrize("integrator", sorted(LIMITS))
def test_unstable_just_above_the_limit(integrator):
    sim, _ = run_cube(integrator, 1.02 * LIMITS[integrator])
    assert sim.unstable[0]
    assert np.isfinite(sim.x).all() and np.isfinite(sim.v).all()


def test_explicit_euler_needs_dt_below_kd_over_k():
    kd = 1.0
    stable, growth = run_cube("euler", 0.95 * kd / K, damping=kd)
    assert not stable.unstable[0] and growth < 20.0
    unstable, _ = run_cube("euler", 1.05 * kd / K, damping=kd, steps=20000)
    assert unstable.unstable[0]


def test_implicit_is_stable_at_ten_times_the_semi_implicit_limit():
    dt = 10 * LIMITS["semi-implicit"]
    params = free_params(mass=MASS, k_regular=K, k_face=K, k_diagonal=K, damping=0.0, dt=dt,
                         integrator="implicit")
    sim = perturbed_cube(params, amplitude=0.05)
    e0 = sim.energy()[0]
    energies = []
    for _ in range(500):
        sim.step()
        energies.append(sim.energy()[0])
    assert not sim.unstable[0]
    assert max(energies) <= e0 * (1 + 1e-9)


def test_a_blown_up_body_is_flagged_and_frozen_while_the_others_go_on():
    params = PhysicsParams(k_regular=1e5, k_face=1e5, k_diagonal=1e5, dt=5e-3)
    body = Body.cube().translated((0.0, 1.0, 0.0))
    batch = Simulator(body, params, num_envs=3)
    batch.set_stiffness(k_regular=[100.0, 1e5, 100.0], k_face=[100.0, 1e5, 100.0],
                        k_diagonal=[100.0, 1e5, 100.0])  # body 1: h w = 4.5
    rng = np.random.default_rng(1)
    start = body.positions + 1e-3 * rng.standard_normal((3, 8, 3))
    batch.reset(positions=start)
    alone = Simulator(body, params.replace(k_regular=100.0, k_face=100.0, k_diagonal=100.0))
    alone.reset(positions=start[2])
    for _ in range(100):
        batch.step(10)
        alone.step(10)
    np.testing.assert_array_equal(batch.unstable, [False, True, False])
    assert np.isfinite(batch.x).all() and np.isfinite(batch.v).all()
    np.testing.assert_array_equal(batch.x[2], alone.x[0])
    frozen = batch.x[1].copy()
    batch.step(10)
    np.testing.assert_array_equal(batch.x[1], frozen)
    assert batch.time[1] < batch.time[0]
    batch.reset(indices=[1])
    assert not batch.unstable.any()
