"""Dynamics against analytic solutions: free fall, drag, one spring, conservation laws."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator, SpringType

from .conftest import free_params, perturbed_cube

G = 9.81


def drop(params, duration, height=100.0):
    """Centroid height and velocity of a cube, released at rest with its centroid at `height`,
    after `duration` s (far above the floor)."""
    sim = Simulator(Body.cube().translated((-0.5, height - 0.5, -0.5)), params)
    steps = round(duration / params.dt)
    sim.step(steps)
    return sim.centroid()[0, 1], sim.centroid_velocity()[0, 1]


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_free_fall_matches_analytic(integrator):
    params = PhysicsParams(drag=0.0, integrator=integrator, dt=1e-3)
    y, vy = drop(params, 1.0)
    # First-order schemes are off by g dt t / 2; RK4 is exact on a constant acceleration.
    tolerance = 1e-10 if integrator == "rk4" else 0.6 * G * params.dt
    assert abs(y - (100.0 - G / 2)) < tolerance
    assert abs(vy + G) < max(tolerance, 1e-10)


@pytest.mark.parametrize(
    "integrator, order", [("euler", 1), ("semi-implicit", 1), ("implicit", 1), ("rk4", 4)]
)
def test_error_shrinks_at_the_integrators_order(integrator, order):
    # Linear drag makes the motion non-polynomial: y(t) = y0 - g t / c + g (1 - exp(-c t)) / c^2
    # for unit mass and drag c.
    mass, drag, duration = 1.0, 2.0, 1.0
    c = drag / mass
    exact = 100.0 - G * duration / c + G * (1.0 - np.exp(-c * duration)) / c**2
    errors = []
    for dt in (0.02, 0.01, 0.005):
        params = PhysicsParams(mass=mass, drag=drag, integrator=integrator, dt=dt)
        errors.append(abs(drop(params, duration)[0] - exact))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 2.0**order, rtol=0.12)


def test_linear_drag_reaches_terminal_speed():
    mass, drag = 0.5, 2.0
    _, vy = drop(PhysicsParams(mass=mass, drag=drag, dt=1e-3), duration=8.0, height=1000.0)
    assert vy == pytest.approx(-mass * G / drag, rel=1e-6)


def two_particles(k, damping, mass=1.0, stretch=0.1, dt=2e-4, integrator="rk4",
                  stiffness_damping=0.0):
    body = Body(positions=[[0.0, 5.0, 0.0], [1.0, 5.0, 0.0]], springs=[[0, 1]],
                spring_types=[SpringType.REGULAR])
    params = free_params(mass=mass, k_regular=k, damping=damping, dt=dt, integrator=integrator,
                         stiffness_damping=stiffness_damping)
    sim = Simulator(body, params)
    sim.reset(positions=[[-stretch / 2, 5.0, 0.0], [1.0 + stretch / 2, 5.0, 0.0]])
    return sim


def extension_history(sim, steps):
    history = np.empty(steps)
    for n in range(steps):
        sim.step()
        history[n] = sim.spring_lengths()[0, 0] - 1.0
    return history


def test_two_particle_period_is_two_pi_sqrt_mu_over_k():
    k, mass = 400.0, 1.0
    sim = two_particles(k, damping=0.0, mass=mass)
    history = extension_history(sim, 20000)
    # Times of upward zero crossings, interpolated between samples.
    t = (np.arange(history.size) + 1) * sim.params.dt
    up = np.nonzero((history[:-1] < 0) & (history[1:] >= 0))[0]
    crossings = t[up] - history[up + 1] * sim.params.dt / (history[up + 1] - history[up])
    period = np.diff(crossings).mean()
    assert period == pytest.approx(2 * np.pi * np.sqrt((mass / 2) / k), rel=1e-5)


def test_spring_damping_gives_the_analytic_decay_rate():
    k, kd, mass = 400.0, 2.0, 1.0
    sim = two_particles(k, damping=kd, mass=mass)
    history = extension_history(sim, 20000)
    t = (np.arange(history.size) + 1) * sim.params.dt
    peaks = np.nonzero((history[1:-1] > history[:-2]) & (history[1:-1] >= history[2:]))[0] + 1
    slope = np.polyfit(t[peaks], np.log(history[peaks]), 1)[0]
    # Relative motion: mu x'' = -k x - kd x' with mu = m / 2, so amplitude ~ exp(-kd t / m).
    assert slope == pytest.approx(-kd / mass, rel=1e-3)


@pytest.mark.parametrize("integrator", ["semi-implicit", "implicit"])
@pytest.mark.parametrize("k", [100.0, 400.0])
def test_stiffness_proportional_damping_decays_at_beta_k_over_m(integrator, k):
    # Rayleigh damping: the spring's damping is kd + beta k, so the decay rate follows k.
    kd, beta, mass = 0.5, 0.005, 1.0
    sim = two_particles(k, damping=kd, mass=mass, stiffness_damping=beta, integrator=integrator,
                        dt=1e-4)
    history = extension_history(sim, 40000)
    t = (np.arange(history.size) + 1) * sim.params.dt
    peaks = np.nonzero((history[1:-1] > history[:-2]) & (history[1:-1] >= history[2:]))[0] + 1
    slope = np.polyfit(t[peaks], np.log(history[peaks]), 1)[0]
    rate = (kd + beta * k) / mass
    if integrator == "implicit":
        # Backward Euler damps on its own: its exact per-step growth is the eigenvalue of
        # (I - h A)^-1 for the relative motion x'' = -(2k/m) x - 2 rate x'.
        h = sim.params.dt
        a = np.array([[0.0, 1.0], [-2.0 * k / mass, -2.0 * rate]])
        growth = np.abs(np.linalg.eigvals(np.linalg.inv(np.eye(2) - h * a))).max()
        rate = -np.log(growth) / h
    assert slope == pytest.approx(-rate, rel=5e-3)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_momentum_is_conserved_without_external_forces(integrator):
    sim = perturbed_cube(free_params(damping=3.0, integrator=integrator), amplitude=0.05,
                         speed=1.0)
    before = sim.momentum()
    sim.step(2000)
    np.testing.assert_allclose(sim.momentum(), before, atol=1e-11)


SOFT = dict(k_regular=100.0, k_face=100.0, k_diagonal=100.0)
"""springs with w = 2 sqrt(2) sqrt(k / m) = 28 rad/s, so h w = 0.028 at dt = 1 ms"""


def test_semi_implicit_energy_stays_in_a_small_band():
    sim = perturbed_cube(free_params(damping=0.0, dt=1e-3, **SOFT), amplitude=0.02)
    e0 = sim.energy()[0]
    energies = np.empty(1000)
    for n in range(energies.size):
        sim.step(100)  # 100,000 steps in all
        energies[n] = sim.energy()[0]
    band = np.abs(energies - e0).max() / e0
    assert band < 0.02
    # Bounded, not drifting: the last tenth wanders no further than the first.
    assert np.abs(energies[-100:] - e0).max() < 1.5 * np.abs(energies[:100] - e0).max()


def test_explicit_euler_energy_grows_without_damping():
    sim = perturbed_cube(free_params(damping=0.0, dt=1e-3, integrator="euler", **SOFT),
                         amplitude=0.02)
    e0 = sim.energy()[0]
    sim.step(5000)
    assert not sim.unstable[0]
    assert sim.energy()[0] > 2.0 * e0


@pytest.mark.parametrize("integrator, dt", [("semi-implicit", 1e-3), ("implicit", 1e-3),
                                            ("implicit", 0.05)])
def test_energy_never_rises_with_damping(integrator, dt):
    sim = perturbed_cube(free_params(damping=5.0, dt=dt, integrator=integrator), amplitude=0.05,
                         speed=0.5)
    energies = [sim.energy()[0]]
    for _ in range(2000):
        sim.step()
        energies.append(sim.energy()[0])
    rises = np.diff(energies)
    assert rises.max() <= 1e-12 * energies[0]
    assert energies[-1] < 0.5 * energies[0]


def test_energy_accounts_for_every_term():
    body = Body.cube().translated((0.0, 2.0, 0.0))
    params = PhysicsParams(mass=0.5, k_regular=100.0, k_face=200.0, k_diagonal=300.0)
    sim = Simulator(body, params)
    positions = body.positions.copy()
    positions[0, 1] = -0.01  # one particle 1 cm into the floor
    velocities = np.zeros_like(positions)
    velocities[3] = [1.0, 2.0, 2.0]
    sim.reset(positions=positions, velocities=velocities)
    kinetic = 0.5 * 0.5 * 9.0
    gravitational = 0.5 * 9.81 * positions[:, 1].sum()
    lengths = np.linalg.norm(positions[body.springs[:, 0]] - positions[body.springs[:, 1]], axis=1)
    k = np.array([100.0, 200.0, 300.0])[body.spring_types]
    elastic = 0.5 * (k * (lengths - body.rest_lengths) ** 2).sum()
    floor = 0.5 * params.floor_stiffness * 0.01**2
    assert sim.kinetic_energy()[0] == pytest.approx(kinetic)
    assert sim.energy()[0] == pytest.approx(kinetic + gravitational + elastic + floor)
