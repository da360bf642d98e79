"""The renderer: frame format, faithfulness to the state, determinism, and no side effects."""

import numpy as np
import pytest
from PIL import Image

from msenv.physics import Body, PhysicsParams, Simulator
from msenv.render import Renderer, tile_frames, write_gif
from msenv.render.renderer import CLOTH, FLOOR, GRID, ROPE, SHADOW, SKY, TARGET

SIZE = 160  # small frames keep the tests fast; the geometry does not depend on the size


def body_mask(frame, tolerance=40):
    """(H, W) bool: pixels that are none of the scene's background colours."""
    backgrounds = 255 * np.array([SKY, FLOOR, GRID, SHADOW])
    distance = np.abs(frame[:, :, None, :].astype(float) - backgrounds).max(axis=-1)
    return distance.min(axis=-1) > tolerance


@pytest.fixture
def falling_cube():
    body = Body.cube().translated((-0.5, 1.5, -0.5))
    return Simulator(body, PhysicsParams())


@pytest.mark.parametrize("style", ["springs", "shaded"])
@pytest.mark.parametrize("spring_colors", ["type", "strain"])
def test_frame_is_height_width_rgb_uint8(falling_cube, style, spring_colors):
    renderer = Renderer(falling_cube.body, width=SIZE, height=SIZE // 2, style=style,
                        spring_colors=spring_colors)
    frame = renderer.render(falling_cube.x[0])
    assert frame.shape == (SIZE // 2, SIZE, 3)
    assert frame.dtype == np.uint8


def test_identical_states_give_identical_frames(falling_cube):
    renderer = Renderer(falling_cube.body, width=SIZE, height=SIZE, style="shaded")
    first = renderer.render(falling_cube.x[0])
    renderer.render(falling_cube.x[0] + 0.3)
    again = renderer.render(falling_cube.x[0].copy())
    other = Renderer(falling_cube.body, width=SIZE, height=SIZE, style="shaded")
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, other.render(falling_cube.x[0]))


def test_rgba_frames_are_the_rgb_frames_made_opaque(falling_cube):
    renderer = Renderer(falling_cube.body, width=SIZE, height=SIZE // 2, style="shaded")
    rgba = renderer.render_rgba(falling_cube.x[0])
    assert rgba.shape == (SIZE // 2, SIZE, 4) and rgba.dtype == np.uint8
    np.testing.assert_array_equal(rgba[..., :3], renderer.render(falling_cube.x[0]))
    assert (rgba[..., 3] == 255).all()
    kept = rgba.copy()
    renderer.render(falling_cube.x[0] + 0.2)
    np.testing.assert_array_equal(rgba, kept)  # a copy, not the canvas that changed


def test_frame_changes_when_state_changes(falling_cube):
    renderer = Renderer(falling_cube.body, width=SIZE, height=SIZE)
    before = renderer.render(falling_cube.x[0])
    falling_cube.step(100)
    assert not np.array_equal(before, renderer.render(falling_cube.x[0]))


def test_body_moves_down_the_image_as_it_falls(falling_cube):
    renderer = Renderer(falling_cube.body, width=SIZE, height=SIZE, style="shaded")
    rows = []
    for _ in range(3):
        mask = body_mask(renderer.render(falling_cube.x[0]))
        rows.append(np.nonzero(mask)[0].mean())
        falling_cube.step(200)  # 0.2 s
    assert rows[0] < rows[1] < rows[2]


def test_shaded_view_fills_more_pixels_than_springs_view(falling_cube):
    springs = Renderer(falling_cube.body, width=SIZE, height=SIZE, style="springs")
    shaded = Renderer(falling_cube.body, width=SIZE, height=SIZE, style="shaded")
    wire_pixels = body_mask(springs.render(falling_cube.x[0])).sum()
    shaded_pixels = body_mask(shaded.render(falling_cube.x[0])).sum()
    assert shaded_pixels > wire_pixels


def test_rendering_leaves_the_simulator_state_unchanged(falling_cube):
    falling_cube.step(300)
    x, v, time = falling_cube.x.copy(), falling_cube.v.copy(), falling_cube.time
    for style in ("springs", "shaded"):
        renderer = Renderer(falling_cube.body, width=SIZE, height=SIZE, style=style,
                            spring_colors="strain")
        renderer.render(falling_cube.x[0], strain=falling_cube.spring_strain()[0])
    np.testing.assert_array_equal(falling_cube.x, x)
    np.testing.assert_array_equal(falling_cube.v, v)
    np.testing.assert_array_equal(falling_cube.time, time)


def test_empty_scene_renders_the_floor():
    frame = Renderer(None, width=SIZE, height=SIZE).render()
    assert frame.shape == (SIZE, SIZE, 3)
    assert not body_mask(frame).any()


def test_a_fixed_look_at_keeps_the_view_still_as_the_body_moves():
    body = Body.cube()
    renderer = Renderer(body, width=SIZE, height=SIZE, look_at=(2.0, -1.0), look_height=0.8,
                        distance=30.0)
    follow = Renderer(body, width=SIZE, height=SIZE, look_height=0.8, distance=30.0)
    for shift in [(0.0, 0.0, 0.0), (1.5, 0.3, -0.7)]:
        eye, look_at, _ = renderer.camera(body.positions + shift)
        np.testing.assert_allclose(look_at, (2.0, 0.8, -1.0))
        assert np.linalg.norm(eye - look_at) == pytest.approx(30.0)
    moved = body.positions + (1.0, 0.0, 0.0)
    np.testing.assert_allclose(follow.camera(moved)[1], (1.5, 0.8, 0.5))  # the centroid's x, z
    # The floor and its grid stay where they were: only the body and its shadow move.
    frames = renderer.render(body.positions), renderer.render(moved)
    shadow = [np.abs(f.astype(float) - 255 * np.array(SHADOW)).max(axis=-1) < 40 for f in frames]
    moving = body_mask(frames[0]) | body_mask(frames[1]) | shadow[0] | shadow[1]
    np.testing.assert_array_equal(frames[0][~moving], frames[1][~moving])
    assert (frames[0] != frames[1]).any()
    for bad in [(1.0,), (0.0, np.nan), "centre"]:
        with pytest.raises(ValueError, match="look_at"):
            Renderer(body, width=SIZE, height=SIZE, look_at=bad)


def test_wrong_positions_shape_is_an_error(falling_cube):
    with pytest.raises(ValueError, match="positions must have shape"):
        Renderer(falling_cube.body, width=SIZE, height=SIZE).render(np.zeros((3, 3)))


def target_pixels(frame, tolerance=50):
    """(rows, columns) of the pixels drawn in the target colour (no other scene colour is near)."""
    distance = np.abs(frame.astype(float) - 255 * np.array(TARGET)).max(axis=-1)
    return np.nonzero(distance < tolerance)


def projected(renderer, positions, points, target_height, target_point=None):
    """(K, 2) (row, column) pixels of world points (K, 3) in m, by the documented pinhole camera."""
    eye, _, basis = renderer.camera(positions, target_height, target_point)
    camera_points = (points - eye) @ basis.T
    focal = 0.5 * renderer.height / np.tan(np.radians(45.0) / 2)  # the default fov
    x, y = (camera_points[:, :2] * focal / camera_points[:, 2:3]).T
    return np.stack([0.5 * renderer.height - y, 0.5 * renderer.width + x], axis=1)


@pytest.mark.parametrize("style", ["springs", "shaded"])
def test_target_height_is_drawn_where_the_camera_sees_that_height(style):
    body = Body.cube().translated((-0.5, 0.0, -0.5))  # on the floor
    renderer = Renderer(body, width=240, height=240, style=style)
    assert len(target_pixels(renderer.render(body.positions))[0]) == 0
    rows_by_height = []
    for height in (0.5, 1.4):
        rows, _ = target_pixels(renderer.render(body.positions, target_height=height))
        assert len(rows) > 40
        corners = projected(renderer, body.positions,
                            renderer.target_outline(body.positions, height), height)
        # The outline, and its label (beside it, or just above it), lie in its rows.
        assert corners[:, 0].min() - 20 <= rows.min() and rows.max() <= corners[:, 0].max() + 8
        rows_by_height.append(rows.mean())
    assert rows_by_height[1] < rows_by_height[0]  # a higher target is drawn higher up


def test_target_outline_surrounds_the_footprint_at_the_target_height():
    body = Body.cube().translated((1.0, 0.3, -2.0))
    corners = Renderer.target_outline(body.positions, 1.7)
    np.testing.assert_allclose(corners[:, 1], 1.7)
    low, high = corners[:, [0, 2]].min(axis=0), corners[:, [0, 2]].max(axis=0)
    assert (low < [1.0, -2.0]).all() and (high > [2.0, -1.0]).all()
    np.testing.assert_allclose(0.5 * (low + high), [1.5, -1.5])


def test_a_high_target_stays_in_view():
    body = Body.cube().translated((-0.5, 0.0, -0.5))
    renderer = Renderer(body, width=SIZE, height=SIZE)
    assert len(target_pixels(renderer.render(body.positions, target_height=4.0))[0]) > 20


def test_target_height_must_be_finite(falling_cube):
    renderer = Renderer(falling_cube.body, width=SIZE, height=SIZE)
    with pytest.raises(ValueError, match="target_height must be finite"):
        renderer.render(falling_cube.x[0], target_height=float("nan"))


def test_tile_frames_lays_frames_out_in_a_grid():
    frames = [np.full((4, 6, 3), k, dtype=np.uint8) for k in range(1, 6)]
    image = tile_frames(frames)
    assert image.shape == (2 * 4, 3 * 6, 3)  # 3 columns, 2 rows, one blank tile
    assert image[0, 0, 0] == 1 and image[0, 6, 0] == 2 and image[4, 0, 0] == 4
    assert tile_frames(frames, columns=5).shape == (4, 30, 3)


def test_write_gif_stores_every_frame(tmp_path, falling_cube):
    renderer = Renderer(falling_cube.body, width=64, height=48)
    frames = []
    for _ in range(4):
        frames.append(renderer.render(falling_cube.x[0]))
        falling_cube.step(50)
    path = write_gif(frames, tmp_path / "fall.gif", fps=25)
    with Image.open(path) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == 4
        assert gif.size == (64, 48)


def colour_pixels(frame, colour, tolerance=12):
    """(H, W) bool: pixels within `tolerance` (of 255) of `colour` (3,) in [0, 1]."""
    return np.abs(frame.astype(float) - 255 * np.asarray(colour)).max(axis=-1) <= tolerance


def lit_cloth_colour(renderer, normal):
    """The RGB in [0, 1] of a cloth triangle of unit `normal` (3,): lit from either side."""
    light = np.array([0.6, 1.0, 0.8]) / np.linalg.norm([0.6, 1.0, 0.8])  # the default light
    return (renderer.ambient + renderer.diffuse * abs(np.dot(normal, light))) * np.array(CLOTH)


def inside_polygon(rows, columns, corners):
    """(K,) bool: whether pixel centres (rows, columns) lie inside the convex polygon of
    `corners` (M, 2) (row, column), given in order around it."""
    inside = np.ones(len(rows), dtype=bool)
    sign = None
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        side = (b[0] - a[0]) * (columns - a[1]) - (b[1] - a[1]) * (rows - a[0])
        sign = np.sign(side.sum()) if sign is None else sign
        inside &= side * sign >= 0
    return inside


def cloth_square(height=0.8, cells=4):
    """A 1 m square cloth of cells x cells centred over the origin at `height` m."""
    return Body.cloth(1.0, 1.0, cells, cells, origin=(-0.5, height, -0.5))


@pytest.mark.parametrize("style", ["springs", "shaded"])
def test_a_cloth_is_drawn_in_its_surface_colour_where_it_is_and_nowhere_else(style):
    cloth, size = cloth_square(), 2 * SIZE
    renderer = Renderer(cloth, width=size, height=size, style=style, mass_size=1.0)
    frame = renderer.render(cloth.positions)
    surface = colour_pixels(frame, lit_cloth_colour(renderer, (0.0, 1.0, 0.0)))
    corners = projected(renderer, cloth.positions, cloth.positions[[0, 4, 24, 20]], None)
    rows, columns = np.mgrid[0:size, 0:size] + 0.5
    inside = inside_polygon(rows.ravel(), columns.ravel(), corners).reshape(size, size)
    # Beside the outline by more than a pixel (antialiasing), no pixel has the surface colour;
    # inside it, most do (the rest is the wireframe, and the springs in the springs view).
    grown = inside.copy()
    for shift in (-2, -1, 1, 2):
        grown |= np.roll(inside, shift, axis=0) | np.roll(inside, shift, axis=1)
    assert not surface[~grown].any()
    assert surface[inside].mean() > (0.6 if style == "shaded" else 0.1)
    assert inside.sum() > 1000  # the cloth covers a good part of the frame


def test_a_cloth_is_lit_alike_from_both_sides():
    # The same flat square with its triangles wound the other way (its normals down, as if
    # turned over) gives the same frame; a one-sided light would leave it at the ambient level.
    cloth = cloth_square()
    turned = cloth._with(surface_triangles=cloth.surface_triangles[:, ::-1])
    frames = [Renderer(body, width=2 * SIZE, height=2 * SIZE, style="shaded")
              .render(cloth.positions) for body in (cloth, turned)]
    # (up to rasterization: a path traced the other way antialiases its edges a level apart)
    assert np.abs(frames[0].astype(int) - frames[1]).max() <= 3
    colour = lit_cloth_colour(Renderer(cloth), (0.0, 1.0, 0.0))
    assert colour_pixels(frames[1], colour).sum() > 1000


def test_a_cloth_shows_its_wireframe_in_a_darker_shade():
    from msenv.render.renderer import WIREFRAME_SHADE

    cloth = cloth_square(cells=8)
    renderer = Renderer(cloth, width=2 * SIZE, height=2 * SIZE, style="shaded")
    frame = renderer.render(cloth.positions)
    colour = lit_cloth_colour(renderer, (0.0, 1.0, 0.0))
    wire = colour_pixels(frame, WIREFRAME_SHADE * colour, tolerance=25)
    surface = colour_pixels(frame, colour)
    assert wire.sum() > 0.1 * surface.sum()
    # The wireframe runs through the surface: along a row across the cloth's middle, the
    # surface is broken by about as many wire crossings as the cloth has cells across.
    row = int(np.median(np.nonzero(surface)[0]))
    runs = np.count_nonzero(np.diff(surface[row].astype(int)) == 1)
    assert runs >= 6


def rope_across(style="shaded", strand_width=4.0, **rope):
    """A frame of a level 1.2 m rope through the look-at point, and its column of pixels."""
    body = Body.rope(1.2, 12, origin=(-0.6, 0.6, 0.0), **rope)
    renderer = Renderer(body, width=SIZE, height=SIZE, style=style, azimuth=0.0,
                        elevation=10.0, strand_width=strand_width)
    return renderer.render(body.positions)


def rope_thickness(frame):
    """Median over the columns of the rope's run of pixels in its colour."""
    rope = colour_pixels(frame, ROPE, tolerance=20)
    counts = rope.sum(axis=0)
    return float(np.median(counts[counts > 0])), int((counts > 0).sum())


def test_a_rope_is_drawn_as_a_thick_line():
    thickness, columns = rope_thickness(rope_across())
    points = 4.0 * 100 / 72  # 4 points at the figure's 100 dpi, in pixels
    assert thickness == pytest.approx(points, abs=1.5)
    assert columns > SIZE // 3  # along the rope, across much of the frame
    wider, _ = rope_thickness(rope_across(strand_width=8.0))
    assert wider == pytest.approx(2 * points, abs=1.5)


def test_a_twisted_rope_draws_its_centre_line_not_its_ghosts():
    plain = Body.rope(1.0, 6)
    twisted = Body.rope(1.0, 6, twisting_stiffness=1.0)
    assert twisted.num_particles == 3 * 6 + 1
    np.testing.assert_array_equal(twisted.strands, plain.strands)
    np.testing.assert_array_equal(plain.strands, np.column_stack([np.arange(6), np.arange(1, 7)]))
    thickness, _ = rope_thickness(rope_across(twisting_stiffness=1.0))
    assert thickness == pytest.approx(4.0 * 100 / 72, abs=1.5)


def test_combined_scenes_keep_each_cloth_and_rope_for_drawing():
    cube, cloth, rope = Body.cube(), cloth_square(3.0), Body.rope(1.0, 4, origin=(3, 1, 0))
    scene = Body.combine(cube, cloth, rope)
    np.testing.assert_array_equal(scene.surface_triangles, cloth.surface_triangles + 8)
    np.testing.assert_array_equal(scene.strands, rope.strands + 8 + cloth.num_particles)
    assert len(cloth.surface_triangles) == 2 * 4 * 4 and len(cube.surface_triangles) == 0
    with pytest.raises(ValueError, match="surface_triangles"):
        cloth._with(surface_triangles=[[0, 1, 99]])
    with pytest.raises(ValueError, match="strands"):
        rope._with(strands=[[0, 1, 2]])


def test_a_target_point_is_marked_where_the_camera_sees_it():
    body = Body.rope(0.5, 10, origin=(0.0, 1.2, 0.0), direction=(0, -1, 0))
    renderer = Renderer(body, width=SIZE, height=SIZE, style="shaded")
    assert len(target_pixels(renderer.render(body.positions))[0]) == 0
    point = np.array([0.3, 0.4, 0.2])
    given = point.copy()
    rows, columns = target_pixels(renderer.render(body.positions, target_point=point))
    np.testing.assert_array_equal(point, given)  # read, never written
    assert len(rows) > 10
    (row, column), = projected(renderer, body.positions, point[None], None, point)
    assert abs(rows.mean() - row) < 2 and abs(columns.mean() - column) < 2
    for bad in [(0.0, 1.0), (0.0, np.nan, 0.0)]:
        with pytest.raises(ValueError, match="target_point"):
            renderer.render(body.positions, target_point=bad)


def test_a_cloth_lying_on_a_cube_covers_its_top():
    from msenv.render.renderer import FACE

    cube = Body.cube().translated((-0.5, 0.0, -0.5))
    cloth = Body.cloth(2.0, 2.0, 16, 16, origin=(-1.0, 1.01, -1.0))
    scene = Body.combine(cube, cloth)
    renderer = Renderer(scene, width=2 * SIZE, height=2 * SIZE, style="shaded",
                        show_springs_on_shaded=False)
    light = np.array([0.6, 1.0, 0.8]) / np.linalg.norm([0.6, 1.0, 0.8])
    top = (renderer.ambient + renderer.diffuse * light[1]) * np.array(FACE)  # lit from above
    alone = Renderer(cube, width=2 * SIZE, height=2 * SIZE, style="shaded",
                     show_springs_on_shaded=False)
    assert colour_pixels(alone.render(cube.positions), top).sum() > 500
    assert colour_pixels(renderer.render(scene.positions), top).sum() == 0
