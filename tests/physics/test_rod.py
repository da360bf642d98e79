"""A rod (Body.rope with a bending stiffness): its mechanics, the bending force against its
energy, and a clamped rod against Euler-Bernoulli beam theory under every integrator."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator
from msenv.physics.kernels.layout import SPILL_MIN_BODIES
from tests.physics.conftest import assert_force_is_minus_the_energy_gradient

LENGTH, RADIUS, EI, MU = 1.0, 0.02, 73.0, 1.0
"""a 1 m rod of 2 cm radius, bending stiffness 73 N m^2 and 1 kg/m: its slowest mode (30 rad/s)
is critically damped by a drag of 60 m per particle, and its weight bends it by 1.6 % of its
length, small enough for linear beam theory (the nonlinearity is O(deflection^2))"""
YOUNGS = EI * 4 / (np.pi * RADIUS ** 4)
DENSITY = MU / (np.pi * RADIUS ** 2)
SETTLE = 0.6
"""s of simulated time to come to rest: 18 time constants of the slowest mode"""


def clamped_rod(segments: int) -> Body:
    """The rod along x at height 1 m, clamped at its first end (its first two particles
    pinned). Its discrete clamp lies midway between them, where the first hinge's Voronoi
    length begins, so it is a cantilever of length LENGTH - l / 2."""
    rod = Body.rope(LENGTH, segments, origin=(0.0, 1.0, 0.0), radius=RADIUS,
                    youngs_modulus=YOUNGS, density=DENSITY)
    return rod.with_pinned([0, 1])


def settling(integrator: str) -> dict:
    """Time step and damping per integrator for 20 segments: semi-implicit Euler and RK4 well
    inside the stretch springs' limit (5.9e-5 s; bending's is 1.5e-4 s); explicit Euler with
    Rayleigh damping beta > dt / 2 on the fast modes; implicit Euler at 10x the step."""
    return {"euler": dict(dt=1e-5, stiffness_damping=2e-5),
            "semi-implicit": dict(dt=2e-5), "rk4": dict(dt=2e-5),
            "implicit": dict(dt=2e-4)}[integrator]


def tip_deflection(rod: Body, gravity: float, tip_force: float, **changes) -> float:
    """Downward deflection of the free end at rest, under gravity and a downward tip force."""
    segments = rod.num_particles - 1
    params = rod.rod.params(**{**dict(drag=60 * MU * LENGTH / segments, damping=0.0,
                                      gravity=gravity, floor_stiffness=0.0, floor_damping=0.0),
                               **changes})
    sim = Simulator(rod, params)
    forces = np.zeros((rod.num_particles, 3))
    forces[-1, 1] = -tip_force
    sim.step(round(SETTLE / params.dt), forces=forces)
    assert not sim.unstable.any()
    assert np.abs(sim.v).max() < 1e-4  # at rest
    return 1.0 - sim.x[0, -1, 1]


def own_weight_error(segments: int, **changes) -> float:
    """Relative error of the tip's sag under the rod's weight against q L^4 / (8 E I)."""
    span = LENGTH - LENGTH / segments / 2
    expected = MU * 9.81 * span ** 4 / (8 * EI)
    return tip_deflection(clamped_rod(segments), 9.81, 0.0, **changes) / expected - 1.0


def tip_load_error(segments: int, load: float = 2.0, **changes) -> float:
    """Relative error of the tip's deflection under a tip load P against P L^3 / (3 E I)."""
    span = LENGTH - LENGTH / segments / 2
    expected = load * span ** 3 / (3 * EI)
    return tip_deflection(clamped_rod(segments), 0.0, load, **changes) / expected - 1.0


def test_a_clamped_rod_sags_under_its_own_weight_as_beam_theory_says():
    errors = [abs(own_weight_error(n, dt=1e-5)) for n in (10, 20, 40)]
    assert max(errors) < 0.03
    # Second order in the segment length: each halving cuts the error by about 4.
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 2.5


def test_a_clamped_rod_bends_under_a_tip_load_as_beam_theory_says():
    errors = [abs(tip_load_error(n, dt=1e-5)) for n in (10, 20, 40)]
    assert max(errors) < 0.03
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 2.5


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_every_integrator_bends_a_clamped_rod_as_beam_theory_says(integrator):
    changes = dict(integrator=integrator, **settling(integrator))
    assert abs(own_weight_error(20, **changes)) < 0.03
    assert abs(tip_load_error(20, **changes)) < 0.03


def test_the_bending_force_is_minus_the_gradient_of_the_bending_energy():
    """One semi-implicit step from rest with only bending acting: v = dt f / m."""
    rng = np.random.default_rng(1)
    rod = Body.rope(1.0, 6, bending_stiffness=3.0)
    x = rod.positions + 0.05 * rng.standard_normal(rod.positions.shape)  # bent in 3-D
    params = PhysicsParams(mass=1.0, k_regular=0.0, gravity=0.0, drag=0.0, damping=0.0,
                           floor_stiffness=0.0, floor_damping=0.0, dt=1e-7)
    sim = Simulator(rod, params)
    sim.x = x
    sim.step(1)
    assert_force_is_minus_the_energy_gradient(sim, x, sim.v[0] / params.dt, sim.bending_energy)


def test_bending_energy_is_k_times_the_curvature_binormal_squared():
    rod = Body.rope(2.0, 2, bending_stiffness=5.0)  # one hinge, K = E I / (2 l) = 2.5 N m
    sim = Simulator(rod)
    angle = 0.3
    x = rod.positions.copy()
    x[2] = x[1] + np.array([np.cos(angle), np.sin(angle), 0.0])
    sim.x = x
    assert sim.bending_energy()[0] == pytest.approx(2.5 * (2 * np.tan(angle / 2)) ** 2)


def test_semi_implicit_bending_is_stable_below_its_documented_step_and_not_above():
    """dt < 0.5 sqrt(m l^3 / E I) (stages/bending.py), with a soft stretch; implicit Euler
    holds at 30 times that step."""
    segments, mass = 40, 0.025
    limit = 0.5 * np.sqrt(mass * (1.0 / segments) ** 3 / EI)
    rod = Body.rope(1.0, segments, stretch_stiffness=10.0, bending_stiffness=EI)
    rng = np.random.default_rng(0)
    x = rod.positions.copy()
    x[:, 1] += 1e-6 * rng.standard_normal(segments + 1)
    for integrator, factor, stable in [("semi-implicit", 0.95, True),
                                       ("semi-implicit", 1.05, False),
                                       ("implicit", 30.0, True)]:
        params = rod.rod.params(mass=mass, gravity=0.0, drag=0.0, damping=0.0, dt=factor * limit,
                                floor_stiffness=0.0, floor_damping=0.0, integrator=integrator,
                                max_substep_travel=1.0)
        sim = Simulator(rod, params)
        sim.x = x
        sim.step(2_000)  # an unstable mode grows by about 1.9 a step at 1.05 times the limit
        assert sim.unstable[0] != stable, (integrator, factor)
        assert np.isfinite(sim.x).all()


def test_a_bent_rod_without_damping_keeps_its_energy_under_semi_implicit_euler():
    rod = Body.rope(0.5, 10, origin=(0.0, 1.0, 0.0), stretch_stiffness=200.0,
                    bending_stiffness=0.05).with_pinned([0, 1])
    params = rod.rod.params(mass=0.01, drag=0.0, damping=0.0, dt=1e-4, floor_stiffness=0.0,
                            floor_damping=0.0)
    sim = Simulator(rod, params)
    energies = []
    for _ in range(100):  # 1 s of swinging from straight out: 10^4 substeps
        sim.step(100)
        energies.append(sim.energy()[0])
    energies = np.array(energies)
    swing = np.ptp(sim.x[0, :, 1])
    assert not sim.unstable.any() and swing > 0.05  # it moved, and bent
    start = Simulator(rod, params).energy()[0]
    assert np.abs(energies - start).max() < 0.01 * abs(start)


def test_a_rod_folded_back_on_itself_is_flagged_unstable_and_stays_finite():
    rod = Body.rope(1.0, 2, bending_stiffness=1.0)
    sim = Simulator(rod, PhysicsParams(floor_stiffness=0.0))
    x = rod.positions.copy()
    x[2] = x[0]  # the hinge's edges opposite: kb = 2 a x b / 0
    sim.x = x
    sim.step(3)
    assert sim.unstable[0]
    assert np.isfinite(sim.x).all() and np.isfinite(sim.v).all()


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_batch_of_rods_equals_separate_runs(integrator):
    """Rods with bending and twist, pinned at one end, falling onto the floor (friction):
    each body of a batch steps bit for bit as it would alone. The batch is large enough that
    its hinges and folds take the spill path (layout.spill_arrays), the single runs the
    scalar one."""
    rod = Body.rope(0.5, 8, origin=(0.0, 0.02, 0.0), stretch_stiffness=500.0,
                    bending_stiffness=0.02, twisting_stiffness=0.01).with_pinned([0])
    params = rod.rod.params(integrator=integrator, dt=1e-4, stiffness_damping=1e-3)
    rng = np.random.default_rng(3)
    b = SPILL_MIN_BODIES + 1
    # Heavy enough for the step: with 5 to 20 g the ghosts made every body unstable (frozen
    # bodies are trivially equal) under explicit and semi-implicit Euler.
    masses = rng.uniform(0.02, 0.05, (b, rod.num_particles))
    starts = rod.positions + 0.01 * rng.standard_normal((b, rod.num_particles, 3))
    batch = Simulator(rod, params, num_envs=b)
    batch.set_mass(masses)
    batch.x = starts
    singles = []
    for i in range(b):
        sim = Simulator(rod, params)
        sim.set_mass(masses[i:i + 1])
        sim.x = starts[i:i + 1]
        singles.append(sim)
    touched = False
    for _ in range(40):
        batch.step(25)
        for sim in singles:
            sim.step(25)
        touched |= (batch.lowest_height() < 0.0).any()
    assert touched  # the floor took part
    assert not batch.unstable.any()
    for i, sim in enumerate(singles):
        np.testing.assert_array_equal(batch.x[i], sim.x[0])
        np.testing.assert_array_equal(batch.v[i], sim.v[0])


def test_rod_mechanics_follow_the_section():
    rod = Body.rope(2.0, 4, radius=0.01, youngs_modulus=2e11, density=7850.0)
    area, inertia = np.pi * 0.01 ** 2, np.pi * 0.01 ** 4 / 4
    assert rod.rod.stretch_stiffness == pytest.approx(2e11 * area)
    assert rod.rod.bending_stiffness == pytest.approx(2e11 * inertia)
    assert rod.rod.segment_mass == pytest.approx(7850.0 * area * 0.5)
    np.testing.assert_array_equal(rod.particle_masses, [0.5, 1.0, 1.0, 1.0, 0.5])
    np.testing.assert_array_equal(rod.rod_hinges, [[0, 1, 2], [1, 2, 3], [2, 3, 4]])
    np.testing.assert_allclose(rod.rod_hinge_stiffness, 2e11 * inertia / (2 * 0.5))
    params = rod.rod.params(dt=1e-5)
    assert params.k_regular == pytest.approx(2e11 * area / 0.5)
    assert params.mass == pytest.approx(7850.0 * area * 0.5) and params.dt == 1e-5
    direct = Body.rope(2.0, 4, stretch_stiffness=10.0, bending_stiffness=3.0)
    assert direct.rod.spring_constant == pytest.approx(20.0) and direct.rod.segment_mass is None
    np.testing.assert_array_equal(direct.particle_masses, 1.0)
    chain = Body.rope(2.0, 4)
    assert chain.num_hinges == 0 and chain.rod.bending_stiffness is None
    scene = Body.combine(Body.cube(), direct.translated((0.0, 3.0, 0.0)))
    np.testing.assert_array_equal(scene.rod_hinges, direct.rod_hinges + 8)


@pytest.mark.parametrize("arguments, message", [
    (dict(radius=0.0), "radius must be in"),
    (dict(radius=-1.0, youngs_modulus=1e9), "radius must be in"),
    (dict(youngs_modulus=1e9), "youngs_modulus needs a radius"),
    (dict(density=1000.0), "density needs a radius"),
    (dict(radius=0.01, youngs_modulus=0.0), "youngs_modulus must be in"),
    (dict(radius=0.01, youngs_modulus=1e9, bending_stiffness=1.0), "not both"),
    (dict(radius=0.01, density=-1.0), "density must be in"),
    (dict(radius=100.0, youngs_modulus=1e13), r"stretch_stiffness = E pi r\^2"),
    (dict(radius=1.0, youngs_modulus=1e12), r"bending_stiffness = E pi r\^4"),
    (dict(bending_stiffness=float("nan")), "bending_stiffness must be in"),
    (dict(bending_stiffness="1"), "bending_stiffness must be a real number"),
    (dict(stretch_stiffness=0.0), "stretch_stiffness must be in"),
])
def test_rod_arguments_are_checked(arguments, message):
    with pytest.raises(ValueError, match=message):
        Body.rope(1.0, 10, **arguments)


def test_rod_hinges_are_checked():
    rod = Body.rope(1.0, 3, bending_stiffness=1.0)
    with pytest.raises(ValueError, match="rod_hinge_stiffness must be"):
        rod._with(rod_hinge_stiffness=[1.0])
    with pytest.raises(ValueError, match="rod_hinge_stiffness must be in"):
        rod._with(rod_hinge_stiffness=[-1.0, 1.0])
    with pytest.raises(ValueError, match="rod_hinges must hold particle indices"):
        rod._with(rod_hinges=[[0, 1, 4], [1, 2, 3]])
    bent = rod.positions.copy()
    bent[3, 1] += 0.1
    with pytest.raises(ValueError, match="straight at rest"):
        rod._with(positions=bent)
