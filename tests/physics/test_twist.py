"""A rod's twist (Body.rope with a twisting stiffness): ghost particles off the segments carry
its material frame; twisting a clamped rod stores G J theta^2 / (2 L), and a bent and twisted
rod keeps its energy."""

import numpy as np
import pytest

from msenv.physics import INTEGRATORS, Body, PhysicsParams, Simulator
from tests.physics.conftest import assert_force_is_minus_the_energy_gradient

GJ = 0.5
"""N m^2: a twisting stiffness of the order of a 1 cm rubber rod's bending"""


def rotate(points: np.ndarray, axis_point: np.ndarray, angle: float) -> np.ndarray:
    """(K, 3) points rotated by `angle` about the x axis through `axis_point`."""
    c, s = np.cos(angle), np.sin(angle)
    relative = points - axis_point
    turned = relative.copy()
    turned[:, 1] = c * relative[:, 1] - s * relative[:, 2]
    turned[:, 2] = s * relative[:, 1] + c * relative[:, 2]
    return axis_point + turned


def held_rod(segments: int, **mechanics) -> Body:
    """A rod along x, its first and last segments held: both their ends and their ghosts
    pinned (a clamp, and a driven grip)."""
    rod = Body.rope(1.0, segments, origin=(0.0, 1.0, 0.0), stretch_stiffness=1e4,
                    twisting_stiffness=GJ, **mechanics)
    ghosts = rod.rod.ghosts
    return rod.with_pinned(np.concatenate([[0, 1, segments - 1, segments], ghosts[0],
                                           ghosts[-1]]))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_twisting_a_clamped_rod_stores_gj_theta_squared_over_2l(integrator):
    segments, theta = 20, 1.0
    rod = held_rod(segments, bending_stiffness=0.5)
    ghosts = rod.rod.ghosts
    # The grip's segment and ghost turned by theta about the rod's axis.
    x = rod.positions.copy()
    grip = np.concatenate([[segments - 1, segments], ghosts[-1]])
    x[grip] = rotate(x[grip], np.array([0.0, 1.0, 0.0]), theta)
    params = rod.rod.params(mass=0.01, drag=0.05, damping=1.0, gravity=0.0, floor_stiffness=0.0,
                            floor_damping=0.0, integrator=integrator,
                            dt=1e-4 if integrator == "implicit" else 2e-5,
                            stiffness_damping=1e-4 if integrator == "euler" else 0.0)
    sim = Simulator(rod, params)
    sim.x = x
    sim.step(round(2.0 / params.dt))
    assert not sim.unstable.any()
    assert np.abs(sim.v).max() < 1e-3  # at rest
    # The twisted span: between the midpoints of the held segments.
    span = 1.0 - 1.0 / segments
    expected = GJ * theta ** 2 / (2 * span)
    assert sim.potential_energy()[0] == pytest.approx(expected, rel=0.02)
    assert sim.dihedral_energy()[0] == pytest.approx(expected, rel=0.02)
    # Uniform: every element, of either ghost's side, carries the same share of the twist.
    angles = sim.dihedral_angles()[0]
    assert angles.shape == (2 * (segments - 1),)
    np.testing.assert_allclose(angles, theta / (segments - 1), rtol=0.02)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_couple_at_the_free_end_twists_a_clamped_rod_by_t_l_over_gj(integrator):
    """Equal and opposite forces F on the free segment's two ghosts (l apart), square to the
    rod and to its frame: a couple T = F l cos(theta) about the axis at the end's twist
    theta, against G J theta / L, L the span between the clamped and the loaded segments'
    midpoints."""
    segments, force = 10, 1.0
    rod = Body.rope(1.0, segments, origin=(0.0, 1.0, 0.0), stretch_stiffness=1e4,
                    bending_stiffness=0.5, twisting_stiffness=GJ)
    ghosts = rod.rod.ghosts
    rod = rod.with_pinned(np.concatenate([[0, 1], ghosts[0]]))
    forces = np.zeros((rod.num_particles, 3))
    forces[ghosts[-1, 0], 1] = -force  # the director tips along +z: this turns it about +x
    forces[ghosts[-1, 1], 1] = force
    params = rod.rod.params(mass=0.01, drag=0.05, damping=1.0, gravity=0.0, floor_stiffness=0.0,
                            floor_damping=0.0, integrator=integrator,
                            dt=1e-4 if integrator == "implicit" else 2e-5,
                            stiffness_damping=1e-4 if integrator == "euler" else 0.0)
    sim = Simulator(rod, params)
    sim.step(round(2.0 / params.dt), forces=forces)
    assert not sim.unstable.any() and np.abs(sim.v).max() < 1e-3
    sides = sim.dihedral_angles()[0].reshape(2, segments - 1)  # the two ghosts' elements
    theta = abs(sides.sum(axis=1).mean())
    assert np.ptp(sides.sum(axis=1)) < 1e-3 * theta  # the pair turned as one
    span = (segments - 1) * rod.rod.segment_length
    couple = force * rod.rod.segment_length * np.cos(theta)
    assert theta > 0.1  # a real twist
    assert GJ * theta / span == pytest.approx(couple, rel=0.02)


def bent_and_twisted(rod: Body, bend: float, twist: float) -> np.ndarray:
    """(N, 3) positions of `rod` (along x from its origin) bent into an arc in the x-y plane,
    turning by `bend` rad a segment after the first, its material frames (ghosts) turned by
    `twist` rad a segment about the tangent."""
    segments, l = rod.rod.segments, rod.rod.segment_length
    x = rod.positions.copy()
    for e in range(segments):
        t = np.array([np.cos(bend * e), np.sin(bend * e), 0.0])
        normal = np.array([-t[1], t[0], 0.0])
        x[e + 1] = x[e] + l * t
        ghost = np.cos(twist * e) * np.array([0.0, 0.0, -1.0]) + np.sin(twist * e) * normal
        x[rod.rod.ghosts[e]] = 0.5 * (x[e] + x[e + 1]) + 0.5 * l * np.outer([1.0, -1.0], ghost)
    return x


def test_a_bent_and_twisted_rod_keeps_its_energy_without_damping():
    """Released from an arc with twisted frames, clamped at one end: semi-implicit Euler with
    no damping keeps the energy bounded over 10^5 steps, with no drift."""
    segments = 8
    rod = Body.rope(0.4, segments, origin=(0.0, 1.0, 0.0), stretch_stiffness=200.0,
                    bending_stiffness=0.02, twisting_stiffness=0.02)
    rod = rod.with_pinned(np.concatenate([[0, 1], rod.rod.ghosts[0]]))
    params = rod.rod.params(mass=0.01, gravity=0.0, drag=0.0, damping=0.0, dt=2e-5,
                            floor_stiffness=0.0, floor_damping=0.0)
    sim = Simulator(rod, params)
    sim.x = bent_and_twisted(rod, 0.1, 0.15)
    start = sim.energy()[0]
    assert sim.dihedral_energy()[0] > 0.2 * start and sim.bending_energy()[0] > 0.2 * start
    energies = []
    for _ in range(100):
        sim.step(1000)
        energies.append(sim.energy()[0])
    assert not sim.unstable.any()
    energies = np.array(energies)
    assert np.abs(energies / start - 1.0).max() < 0.02
    assert abs(energies[-10:].mean() / energies[:10].mean() - 1.0) < 0.005


def test_the_twist_force_is_minus_the_gradient_of_the_dihedral_energy():
    """One semi-implicit step from rest with only twist acting (no springs): v = dt f / m."""
    rng = np.random.default_rng(4)
    rod = Body.rope(1.0, 4, twisting_stiffness=2.0)
    x = rod.positions + 0.03 * rng.standard_normal(rod.positions.shape)
    params = PhysicsParams(mass=1.0, k_regular=0.0, gravity=0.0, drag=0.0, damping=0.0,
                           floor_stiffness=0.0, floor_damping=0.0, dt=1e-7)
    sim = Simulator(rod, params)
    sim.x = x
    assert sim.dihedral_energy()[0] > 0.0
    sim.step(1)
    force = sim.v[0] / (params.dt / rod.particle_masses[:, None])
    assert_force_is_minus_the_energy_gradient(sim, x, force, sim.dihedral_energy)


def test_a_level_rod_with_twist_sags_as_beam_theory_says_and_does_not_twist():
    """The ghost pairs keep each segment's centre of mass on its axis: gravity puts no
    torque on a level rod, whose weight bends it as it would a rod without ghosts (-0.15 %
    at 20 segments, as test_rod's)."""
    segments, ei, mu = 20, 73.0, 1.0
    l = 1.0 / segments
    rod = Body.rope(1.0, segments, origin=(0.0, 1.0, 0.0), stretch_stiffness=7e5,
                    bending_stiffness=ei, twisting_stiffness=50.0)
    rod = rod.with_pinned(np.concatenate([[0, 1], rod.rod.ghosts[0]]))
    # Three particles a segment: a drag of 15 m each damps the slowest mode near critically.
    params = rod.rod.params(mass=mu * l, drag=15 * mu * l, damping=0.0, dt=1e-5,
                            floor_stiffness=0.0, floor_damping=0.0)
    sim = Simulator(rod, params)
    sim.step(round(0.8 / params.dt))
    assert not sim.unstable.any() and np.abs(sim.v).max() < 1e-4
    span = 1.0 - l / 2
    expected = mu * 9.81 * span ** 4 / (8 * ei)
    assert 1.0 - sim.x[0, segments, 1] == pytest.approx(expected, rel=0.03)
    # The rod's twist, the mean turn of each ghost pair, is nil; each ghost alone sags under
    # its own weight against its twist elements, the two of a pair in opposite senses.
    sides = sim.dihedral_angles()[0].reshape(2, segments - 1)
    assert np.abs(sides.mean(axis=0)).max() < 1e-9
    assert np.abs(sides).max() < 1e-3


def test_twist_mechanics_follow_the_section():
    rod = Body.rope(1.0, 5, radius=0.01, youngs_modulus=1e7, shear_modulus=4e6, density=900.0)
    assert rod.rod.twisting_stiffness == pytest.approx(4e6 * np.pi * 0.01 ** 4 / 2)
    assert rod.num_particles == 6 + 2 * 5 and rod.num_springs == 5 + 5 * 5
    assert rod.num_dihedrals == 2 * 4 and rod.num_hinges == 4
    np.testing.assert_allclose(rod.dihedral_stiffness, rod.rod.twisting_stiffness / (4 * 0.2))
    # The rope's mass is its segments' (rho A l each), centred on the axis.
    assert rod.particle_masses.sum() == pytest.approx(5.0)
    centre = (rod.particle_masses[:, None] * rod.positions).sum(axis=0) / 5.0
    np.testing.assert_allclose(centre, [0.5, 1.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(rod.rod.ghosts[:, 0], np.arange(6, 11))
    up = Body.rope(1.0, 3, direction=(0, 1, 0), twisting_stiffness=1.0)  # vertical: still square
    assert abs(np.dot(up.positions[up.rod.ghosts[0, 0]] - up.positions[:2].mean(axis=0),
                      (0, 1, 0))) < 1e-12
    scene = Body.combine(Body.cube(), rod.translated((0.0, 3.0, 0.0)))
    np.testing.assert_array_equal(scene.dihedral_elements, rod.dihedral_elements + 8)


@pytest.mark.parametrize("arguments, message", [
    (dict(shear_modulus=1e6), "shear_modulus needs a radius"),
    (dict(radius=0.01, shear_modulus=-1.0), "shear_modulus must be in"),
    (dict(radius=0.01, shear_modulus=1e6, twisting_stiffness=1.0), "not both"),
    (dict(twisting_stiffness=0.0), "twisting_stiffness must be in"),
    (dict(radius=1.0, shear_modulus=1e12), r"twisting_stiffness = G pi r\^4 / 2"),
])
def test_twist_arguments_are_checked(arguments, message):
    with pytest.raises(ValueError, match=message):
        Body.rope(1.0, 10, **arguments)


def test_dihedral_elements_are_checked():
    rod = Body.rope(1.0, 3, twisting_stiffness=1.0)
    with pytest.raises(ValueError, match="dihedral_stiffness must be"):
        rod._with(dihedral_stiffness=[1.0])
    with pytest.raises(ValueError, match="dihedral_elements must hold particle indices"):
        rod._with(dihedral_elements=[[0, 1, 2, 3, 4, 99], [0, 1, 2, 3, 4, 5]])
    turned = rod.positions.copy()
    turned[rod.rod.ghosts[1, 0], 1] += 0.05
    with pytest.raises(ValueError, match="flat at rest"):
        rod._with(positions=turned)
