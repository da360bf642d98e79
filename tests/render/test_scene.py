"""The viewer's scene: bodies dropped one by one into one colliding Body.combine scene."""

import numpy as np
import pytest

from msenv.physics import Body, PhysicsParams
from msenv.render.scene import DROP_HEIGHT, Scene


def test_bodies_that_fell_where_others_appeared_can_still_be_added():
    scene = Scene()
    for _ in range(3):
        scene.add(Body.cube())
        scene.step(1500)  # lands: the second cube rests where the first one appeared
    # Where they appeared, the first two overlap: their rest shapes are kept apart instead.
    with pytest.raises(ValueError, match="overlap"):
        Body.combine(*scene.bodies)
    assert scene.body.num_components == 3
    np.testing.assert_allclose(scene.body.rest_lengths,
                               np.concatenate([b.rest_lengths for b in scene.bodies]))
    np.testing.assert_allclose(scene.body.rest_volumes,
                               np.concatenate([b.rest_volumes for b in scene.bodies]))
    for k in range(3):
        assert scene.positions[scene.component(k), 1].min() == pytest.approx(k, abs=0.1)


def test_the_drop_clears_everything_under_the_footprint():
    scene = Scene(seed=4)
    slab = scene.add(Body.attached_cubes(9, layout="slab"))
    scene.step(2000)
    tilted = scene.sim.x[0].copy()
    tilted[:, 1] += 0.3 * tilted[:, 0]  # lean the slab: its high side is under the next body
    scene.sim.x = tilted
    cube = scene.add(Body.cube())
    below = tilted[:, 1].max()
    assert cube.positions[:, 1].min() == pytest.approx(below + DROP_HEIGHT)
    assert slab.num_particles + cube.num_particles == scene.num_particles


def test_parameters_apply_to_the_scene_and_to_later_bodies():
    scene = Scene(PhysicsParams(dt=5e-4))
    scene.set_param("contact_friction", 0.2)
    scene.add(Body.cube())
    assert scene.sim.params.contact_friction == 0.2 and scene.sim.params.dt == 5e-4
    scene.set_param("mass", 2.0)
    np.testing.assert_allclose(scene.sim.mass, [2.0])
    scene.clear()
    assert scene.sim is None and scene.num_particles == 0 and scene.positions.shape == (0, 3)
    scene.step(10)  # an empty scene steps too


def test_a_body_without_cells_counts_by_its_springs():
    scene = Scene()
    rod = Body(np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), np.array([[0, 1]]), np.array([0]))
    rod = scene.add(rod)  # dropped from DROP_HEIGHT above the floor
    assert rod.positions[:, 1] == pytest.approx([DROP_HEIGHT, DROP_HEIGHT])
    cube = scene.add(Body.cube())  # over the rod's middle, where it has no particle
    assert cube.positions[:, 1].min() == pytest.approx(2 * DROP_HEIGHT)


def test_a_clearance_holds_a_body_that_much_higher():
    scene = Scene()
    cube = scene.add(Body.cube())
    hair = scene.add(Body.rope(1.0, 4, origin=(0.0, 0.0, 0.0)), clearance=1.0)
    top = cube.positions[:, 1].max()  # the hair's footprint lies over the cube
    assert hair.positions[:, 1] == pytest.approx(top + DROP_HEIGHT + 1.0)
    for bad in (-0.1, float("inf"), "high"):
        with pytest.raises(ValueError, match="clearance"):
            scene.add(Body.cube(), clearance=bad)
    assert scene.body.num_components == 2
