"""Topology of the bodies: counts, sharing, rest lengths, cells and faces."""

import numpy as np
import pytest

from msenv.physics import Body, SpringType


def spring_counts(body):
    return [body.count_springs(t) for t in SpringType]


@pytest.mark.parametrize("n", [1, 2, 3])
def test_cube_counts_match_the_lattice(n):
    body = Body.cube(size=1.0, resolution=n)
    assert body.num_particles == (n + 1) ** 3
    # edges along 3 axes; 2 diagonals on each of the 3 n^2 (n + 1) faces; 4 per cell
    assert spring_counts(body) == [3 * n * (n + 1) ** 2, 6 * n * n * (n + 1), 4 * n**3]
    assert body.num_cells == n**3
    assert body.faces.shape == (6 * n * n, 4)


def test_unit_cube_has_the_seed_springs():
    body = Body.cube()
    assert body.num_particles == 8
    assert spring_counts(body) == [12, 12, 4]
    assert body.num_springs == 28


def test_four_cubes_is_a_two_by_two_slab():
    body = Body.four_cubes(size=0.5, origin=(1.0, 2.0, 3.0))
    assert body.num_particles == 3 * 2 * 3
    # edges: 12 along x, 9 along y, 12 along z; 20 distinct faces; 4 cells
    assert spring_counts(body) == [33, 40, 16]
    np.testing.assert_allclose(body.positions.min(axis=0), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(body.positions.max(axis=0), [2.0, 2.5, 4.0])


def test_l_shaped_voxels_share_particles_and_springs():
    mask = np.zeros((2, 2, 1), dtype=bool)
    mask[0, 0, 0] = mask[1, 0, 0] = mask[0, 1, 0] = True
    body = Body.from_voxels(mask, cell_size=1.0)
    assert body.num_particles == 16  # the 3 x 3 x 2 lattice less its unused corner column
    # 10 + 10 + 8 edges; 16 distinct faces, 2 diagonals each; 4 per cell
    assert spring_counts(body) == [28, 32, 12]
    assert body.faces.shape == (14, 4)  # 3 cells x 6 faces less the 2 shared ones, twice


@pytest.mark.parametrize("body", [Body.cube(resolution=3), Body.four_cubes()])
def test_shared_springs_exist_once(body):
    pairs = np.sort(body.springs, axis=1)
    assert len(np.unique(pairs, axis=0)) == body.num_springs


def test_rest_lengths_are_the_initial_distances():
    cell = 0.25
    body = Body.cube(size=2 * cell, resolution=2)
    expected = np.array([cell, np.sqrt(2) * cell, np.sqrt(3) * cell])[body.spring_types]
    np.testing.assert_allclose(body.rest_lengths, expected, rtol=1e-14)
    distances = np.linalg.norm(body.positions[body.springs[:, 0]] - body.positions[body.springs[:, 1]], axis=1)
    np.testing.assert_array_equal(body.rest_lengths, distances)


def test_faces_point_outward():
    body = Body.cube(resolution=2, origin=(-1, -1, -1), size=2.0)
    p = body.positions[body.faces]
    normals = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 1])
    centres = p.mean(axis=1)
    assert np.all(np.einsum("fi,fi->f", normals, centres) > 0)


def test_rest_volumes_are_cell_volumes():
    body = Body.cube(size=3.0, resolution=3)
    np.testing.assert_allclose(body.rest_volumes, 1.0, rtol=1e-12)


def test_custom_body_from_arrays():
    body = Body(positions=[[0, 0, 0], [2, 0, 0]], springs=[[0, 1]], spring_types=[SpringType.FACE])
    assert body.num_particles == 2 and body.num_springs == 1
    assert body.rest_lengths[0] == 2.0
    assert body.num_cells == 0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(positions=[[0, 0, 0]], springs=[[0, 1]], spring_types=[0]), "springs"),
        (dict(positions=[[0, 0, 0], [1, 0, 0]], springs=[[0, 0]], spring_types=[0]), "different"),
        (dict(positions=[[0, 0, 0], [0, 0, 0]], springs=[[0, 1]], spring_types=[0]), "rest length"),
        (dict(positions=[[0, 0, 0], [1, 0, 0]], springs=[[0, 1]], spring_types=[3]), "spring_types"),
        (dict(positions=[[0, 0, np.nan]], springs=[], spring_types=[]), "finite"),
    ],
)
def test_bad_bodies_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Body(**kwargs)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Body.cube(resolution=0), "resolution"),
        (lambda: Body.cube(resolution=1.5), "resolution"),
        (lambda: Body.cube(size=-1.0), "size"),
        (lambda: Body.from_voxels(np.zeros((2, 2, 2))), "at least one"),
        (lambda: Body.from_voxels(np.ones((2, 2))), "3-D"),
        (lambda: Body.from_voxels(np.ones((1, 1, 1)), cell_size=0.0), "cell_size"),
    ],
)
def test_bad_shapes_are_rejected(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Body.cube(size="1"), r"size must be a real number"),
        (lambda: Body.cube(size=None), r"size must be a real number"),
        (lambda: Body.cube(size=[1.0]), r"size must be a real number"),
        (lambda: Body.cube(size=1 + 0j), r"size must be a real number"),
        (lambda: Body.cube(size=True), r"size must be a real number"),
        (lambda: Body.cube(size=1e-300), r"size must be in \[0.0001, 10000\]"),
        (lambda: Body.cube(size=1e200), r"size must be in \[0.0001, 10000\]"),
        (lambda: Body.cube(resolution=1e300), r"resolution must be an integer in \[1, 64\]"),
        (lambda: Body.four_cubes(size=1e110), r"size must be in"),
        (lambda: Body.cube(origin=(0.0, np.nan, 0.0)), r"origin"),
        (lambda: Body.cube(origin=(0.0, 1.0)), r"origin"),
        (lambda: Body.from_voxels(np.ones((1, 1, 1)), cell_size=1e-9), r"cell_size must be in"),
        (lambda: Body.from_voxels(np.full((1, 1, 1), "x")), r"mask must be"),
    ],
)
def test_sizes_and_origins_are_real_numbers_in_range(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_numpy_scalars_are_accepted_as_sizes():
    body = Body.cube(size=np.float32(2.0), resolution=np.int64(2))
    assert body.num_particles == 27
    assert body.positions.max() == 2.0
