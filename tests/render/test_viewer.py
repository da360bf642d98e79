"""The viewer, driven headless through its own buttons, sliders, keys and methods."""

import matplotlib

matplotlib.use("Agg")

import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backend_bases import KeyEvent, MouseEvent  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402

from msenv.physics import PhysicsParams, SpringType  # noqa: E402
from msenv.render.renderer import SPRING_TYPE_COLORS, strain_colors  # noqa: E402
from msenv.render.scene import DROP_HEIGHT, JITTER  # noqa: E402
from msenv.render.viewer import (BODY_DEFAULTS, CLOTH_CELLS, CONTROLS, HAIR_SEGMENTS,  # noqa: E402
                                 MAX_ATTACHED, RATE_WINDOW, SIZE_FACTOR, TIME_STEP_FACTOR,
                                 Viewer, instructions)


@pytest.fixture
def viewer():
    viewer = Viewer(frame_size=(160, 120))
    yield viewer
    viewer.quit()


class FakeClock:
    """A wall clock that moves only when told to."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def click_at(viewer, axes, fraction):
    """Press and release the mouse at (fraction, 0.5) of `axes`, as a user would."""
    x, y = axes.transAxes.transform((fraction, 0.5))
    canvas = viewer.figure.canvas
    MouseEvent("button_press_event", canvas, x, y, button=1)._process()
    MouseEvent("button_release_event", canvas, x, y, button=1)._process()


def click(viewer, name):
    """Press and release the mouse over the middle of a button."""
    click_at(viewer, viewer.buttons[name].ax, 0.5)


def press(viewer, key):
    KeyEvent("key_press_event", viewer.figure.canvas, key)._process()


def test_cube_button_adds_a_body(viewer):
    click(viewer, "cube")
    assert len(viewer.bodies) == 1
    assert viewer.num_particles == viewer.sim.body.num_particles == 8


def test_four_cubes_button_adds_four_attached_cubes(viewer):
    viewer.add_cube()
    click(viewer, "four_cubes")
    assert len(viewer.bodies) == 2
    assert viewer.sim.body.num_particles == 8 + 18
    assert viewer.sim.body.num_cells == 1 + 4


def run_frames(viewer, frames):
    """The physics of `frames` viewer steps, without drawing; every state finite and stable."""
    for _ in range(frames):
        viewer.scene.step(viewer.substeps_per_frame)
        assert np.isfinite(viewer.sim.x).all() and not viewer.sim.unstable[0]


def test_cloth_button_adds_a_cloth_held_at_two_corners_that_hangs_down(viewer):
    viewer.add_cube()
    run_frames(viewer, 30)
    click(viewer, "cloth")
    assert len(viewer.bodies) == 2
    cloth = viewer.sim.body
    count = (CLOTH_CELLS + 1) ** 2
    assert viewer.num_particles == 8 + count
    assert len(cloth.surface_triangles) == 2 * CLOTH_CELLS ** 2
    held = 8 + np.array([0, CLOTH_CELLS])  # the corners of its low-x edge
    np.testing.assert_array_equal(np.flatnonzero(cloth.pinned), held)
    start = viewer.sim.x[0].copy()
    # Held its side's length above the drop height over the cube (1 m): it hangs clear.
    assert start[8:, 1].min() == pytest.approx(1.0 + (DROP_HEIGHT + 1.0) * viewer.cube_size,
                                               abs=0.02)
    run_frames(viewer, 45)  # 1.5 s
    x = viewer.sim.x[0]
    np.testing.assert_array_equal(x[held], start[held])
    far_edge = 8 + np.arange(count - CLOTH_CELLS - 1, count)
    assert (start[far_edge, 1] - x[far_edge, 1]).min() > 0.5 * viewer.cube_size  # swung down
    viewer.step()  # and draws


def test_hair_button_adds_a_hair_clamped_at_one_end_that_bends_down(viewer):
    press(viewer, "h")
    assert len(viewer.bodies) == 1
    hair = viewer.sim.body
    assert viewer.num_particles == HAIR_SEGMENTS + 1
    np.testing.assert_array_equal(hair.strands, viewer.bodies[0].strands)
    assert len(hair.strands) == HAIR_SEGMENTS
    np.testing.assert_array_equal(np.flatnonzero(hair.pinned), [0, 1])
    start = viewer.sim.x[0].copy()
    run_frames(viewer, 45)
    x = viewer.sim.x[0]
    np.testing.assert_array_equal(x[:2], start[:2])
    assert x[-1, 1] < start[-1, 1] - 0.05
    viewer.step()


def hair_droop(stiffness):
    """Mean drop in m of a new hair's tip below its root over its second second, at
    `stiffness` E I in N m^2 set by its slider."""
    viewer = Viewer(frame_size=(160, 120))
    try:
        viewer.set_slider("hair_bending_stiffness", stiffness)
        viewer.add_hair()
        run_frames(viewer, 30)
        drops = []
        for _ in range(30):
            run_frames(viewer, 1)
            drops.append(viewer.sim.x[0, 0, 1] - viewer.sim.x[0, -1, 1])
        return float(np.mean(drops))
    finally:
        viewer.quit()


def test_the_hair_slider_sets_the_next_hairs_bending_stiffness():
    # A 1 m cantilever of 1.1 kg: w L^3 / (8 E I) = 0.135 m at E I = 10 N m^2 (small-
    # deflection theory; less as it bends), nearly a hanging chain at 0.01.
    stiff, soft = hair_droop(10.0), hair_droop(0.01)
    assert stiff < 0.2 and soft > 0.7


def test_bending_sliders_change_the_next_body_only(viewer):
    assert viewer.cloth_bending_stiffness == BODY_DEFAULTS["cloth_bending_stiffness"]
    first = viewer.add_cloth()
    viewer.set_slider("cloth_bending_stiffness", 2.0)
    assert viewer.sliders["cloth_bending_stiffness"].valtext.get_text() == "2 N m"
    second = viewer.add_cloth()
    # Square cells: each fold element K = D hz / (4 hx) = D / 4.
    np.testing.assert_allclose(first.dihedral_stiffness,
                               BODY_DEFAULTS["cloth_bending_stiffness"] / 4)
    np.testing.assert_allclose(second.dihedral_stiffness, 0.5)
    scene = viewer.sim.body.dihedral_stiffness
    np.testing.assert_allclose(scene[:len(scene) // 2], first.dihedral_stiffness)
    # The slider's track spans 1e-3 to 10 N m^2 on a log scale: three quarters along is 1.
    click_at(viewer, viewer.sliders["hair_bending_stiffness"].ax, 0.75)
    assert viewer.hair_bending_stiffness == pytest.approx(1.0, rel=0.05)
    hair = viewer.add_hair()
    segment = viewer.cube_size / HAIR_SEGMENTS
    np.testing.assert_allclose(hair.rod_hinge_stiffness, viewer.hair_bending_stiffness
                               / (2 * segment))
    for bad in (0.0, 100.0, float("nan"), "stiff", True):
        with pytest.raises(ValueError, match="cloth_bending_stiffness"):
            viewer.set_bending_stiffness(cloth=bad)
    with pytest.raises(ValueError, match="hair_bending_stiffness"):
        viewer.set_bending_stiffness(hair=20.0)
    assert viewer.cloth_bending_stiffness == 2.0


def test_new_bodies_appear_above_the_scene_with_a_gap_and_at_rest(viewer):
    # Replaces the seed-era test that new bodies appear 1 to 2.5 m up, apart from each other:
    # now each is dropped DROP_HEIGHT above what lies under it, the floor for the first.
    for _ in range(3):
        viewer.add_cube()
    x, gap = viewer.sim.x[0], DROP_HEIGHT * viewer.cube_size
    bottoms = [x[k:k + 8, 1].min() for k in (0, 8, 16)]
    tops = [x[k:k + 8, 1].max() for k in (0, 8, 16)]
    assert bottoms[0] == pytest.approx(gap)
    assert bottoms[1] == pytest.approx(tops[0] + gap)
    assert bottoms[2] == pytest.approx(tops[1] + gap)
    np.testing.assert_array_equal(viewer.sim.v, 0.0)
    centres = [x[k:k + 8, [0, 2]].mean(axis=0) for k in (0, 8, 16)]
    assert np.abs(centres[0]).max() <= JITTER * viewer.cube_size
    assert np.abs(centres[1] - centres[0]).max() <= JITTER * viewer.cube_size


def test_a_body_beside_the_footprint_does_not_raise_the_drop(viewer):
    # Two 3 m towers standing on the floor 5 m either side of the centroid, where a cube drops.
    viewer.set_attached(count=3, layout="tower")
    for side in (-1, 1):
        tower = viewer.add_attached()
        x = viewer.sim.x[0].copy()
        low, high = tower.positions.min(axis=0), tower.positions.max(axis=0)
        foot = np.array([0.5 * (low[0] + high[0]), low[1], 0.5 * (low[2] + high[2])])
        x[-tower.num_particles:] = tower.positions - foot + (5.0 * side, 0.0, 0.0)
        viewer.sim.x = x
    cube = viewer.add_cube()
    assert np.abs(cube.positions[:, [0, 2]].mean(axis=0)).max() <= JITTER * viewer.cube_size
    assert cube.positions[:, 1].min() == pytest.approx(DROP_HEIGHT * viewer.cube_size)


def test_adding_a_body_keeps_the_others_state_and_the_parameters(viewer):
    viewer.add_cube()
    viewer.set_slider("mass", 2.5)
    viewer.set_slider("k_face", 1e3)
    for _ in range(5):
        viewer.step()
    x, v = viewer.sim.x[0].copy(), viewer.sim.v[0].copy()
    assert np.abs(v).max() > 0.1  # falling
    viewer.add_four_cubes()
    np.testing.assert_array_equal(viewer.sim.x[0, :8], x)
    np.testing.assert_array_equal(viewer.sim.v[0, :8], v)
    np.testing.assert_array_equal(viewer.sim.v[0, 8:], 0.0)
    np.testing.assert_allclose(viewer.sim.mass, [2.5])
    assert viewer.sim.stiffness[0, SpringType.FACE] == pytest.approx(1e3)
    assert viewer.sim.body.num_components == 2


def inside_another_body(body, x):
    """Whether any particle lies strictly inside another component's volume (x: (N, 3)).

    A component's volume is bounded by its outer faces, each split as the contact stage splits
    it, into the triangles (0, 1, 2) and (0, 2, 3); a point is inside when the solid angles of
    the triangles seen from it add up to 4 pi (winding number 1), computed with van Oosterom
    and Strackee's formula."""
    triangles = np.concatenate([body.faces[:, [0, 1, 2]], body.faces[:, [0, 2, 3]]])
    owner = body.components[triangles[:, 0]]
    for component in range(body.num_components):
        corners = x[triangles[owner == component]]  # (T, 3, 3)
        low, high = corners.min(axis=(0, 1)), corners.max(axis=(0, 1))
        points = x[body.components != component]
        points = points[((points > low) & (points < high)).all(axis=1)]  # (P, 3)
        r = corners[None] - points[:, None, None]  # (P, T, 3, 3)
        length = np.linalg.norm(r, axis=-1)  # (P, T, 3)
        a, b, c = r[..., 0, :], r[..., 1, :], r[..., 2, :]
        la, lb, lc = length[..., 0], length[..., 1], length[..., 2]
        triple = (a * np.cross(b, c)).sum(axis=-1)
        dots = (la * lb * lc + (a * b).sum(axis=-1) * lc + (a * c).sum(axis=-1) * lb
                + (b * c).sum(axis=-1) * la)
        winding = 2.0 * np.arctan2(triple, dots).sum(axis=-1) / (4.0 * np.pi)  # (P,)
        if (winding > 0.5).any():
            return True
    return False


def test_the_inside_check_finds_a_particle_inside_another_body():
    from msenv.physics import Body

    scene = Body.combine(Body.cube(), Body.cube().translated((0.0, 1.5, 0.0)))
    x = scene.positions.copy()
    assert not inside_another_body(scene, x)
    x[8] = (0.5, 0.9, 0.5)  # a corner of the upper cube sunk into the lower one
    assert inside_another_body(scene, x)


def test_three_cubes_dropped_in_turn_stack_and_come_to_rest():
    viewer = Viewer(frame_size=(160, 120))
    try:
        stack_three_cubes(viewer)
    finally:
        viewer.quit()


def test_three_cubes_stack_and_come_to_rest_at_half_the_time_step():
    viewer = Viewer(frame_size=(160, 120))
    try:
        press(viewer, "-")
        stack_three_cubes(viewer)
    finally:
        viewer.quit()


def test_the_library_default_friction_regularization_chatters_under_the_stack():
    # Why the scene regularizes friction below 5 cm/s (SCENE_PARAMS): with PhysicsParams'
    # 1 cm/s, mu N / eps passes the explicit step's limit 2 m / dt under the stack's corners.
    viewer = Viewer(params=PhysicsParams(), frame_size=(160, 120))
    try:
        with pytest.raises(AssertionError, match="the fastest particle moves at"):
            stack_three_cubes(viewer)
    finally:
        viewer.quit()


def stack_three_cubes(viewer):
    """Press Cube three times, each cube falling onto the previous one, then let the stack
    settle: never inside each other, stacked, every particle slower than 1 cm/s in the end."""
    frame = viewer.substeps_per_frame
    for count in (1, 2, 3):
        press(viewer, "c")
        assert len(viewer.bodies) == count
        for _ in range(int(1.5 / (frame * viewer.params.dt))):  # 1.5 s to land
            viewer.scene.step(frame)  # the physics of viewer.step(), without drawing
            assert not inside_another_body(viewer.sim.body, viewer.sim.x[0])
        viewer.step()
    for _ in range(20):  # 20 s to settle
        viewer.scene.step(round(1.0 / viewer.params.dt))
        assert not inside_another_body(viewer.sim.body, viewer.sim.x[0])
    x = viewer.sim.x[0]
    size = viewer.cube_size
    for k in range(3):  # each cube on the one below (within the contact margin and sag)
        cube = x[8 * k:8 * k + 8]
        assert cube[:, 1].min() == pytest.approx(k * size, abs=0.1 * size)
        assert cube[:, 1].max() == pytest.approx((k + 1) * size, abs=0.1 * size)
    fastest = np.linalg.norm(viewer.sim.v[0], axis=1).max()
    assert fastest < 0.01, f"the fastest particle moves at {fastest:.3g} m/s"
    assert not viewer.sim.unstable[0]


def test_count_and_layout_controls_choose_the_next_attached_body(viewer):
    assert (viewer.attached_count, viewer.attached_layout) == (4, "row")
    assert viewer.attached_text.get_text() == "next attached body: 4 cubes, row"
    press(viewer, "]")
    click(viewer, "more_cubes")
    assert viewer.attached_count == 6
    press(viewer, "a")
    body = viewer.bodies[-1]
    assert body.num_cells == viewer.sim.body.num_cells == 6
    np.testing.assert_allclose(np.ptp(body.positions, axis=0), (6, 1, 1))
    press(viewer, "l")
    assert viewer.attached_layout == "tower"
    press(viewer, "[")
    assert viewer.attached_text.get_text() == "next attached body: 5 cubes, tower"
    click(viewer, "attached")
    assert viewer.bodies[-1].num_cells == 5 and viewer.sim.body.num_cells == 11
    np.testing.assert_allclose(np.ptp(viewer.bodies[-1].positions, axis=0), (1, 5, 1))
    click(viewer, "layout")
    assert viewer.attached_layout == "slab"
    press(viewer, "a")
    assert viewer.bodies[-1].num_cells == 5 and viewer.sim.body.num_cells == 16
    assert np.ptp(viewer.bodies[-1].positions, axis=0)[1] == pytest.approx(1.0)
    press(viewer, "l")
    assert viewer.attached_layout == "row"
    assert viewer.sim.body.num_components == 3


def test_attached_count_stays_within_its_range(viewer):
    for _ in range(5):
        press(viewer, "[")
    assert viewer.attached_count == 1
    assert viewer.attached_text.get_text() == "next attached body: 1 cube, row"
    viewer.set_attached(MAX_ATTACHED - 1)
    for _ in range(3):
        click(viewer, "more_cubes")
    assert viewer.attached_count == MAX_ATTACHED == 64
    assert viewer.add_attached().num_cells == 64
    for count in (0, 65, 2.5, True):
        with pytest.raises(ValueError, match="count"):
            viewer.set_attached(count)
    with pytest.raises(ValueError, match="layout"):
        viewer.set_attached(layout="ring")
    assert (viewer.attached_count, viewer.attached_layout) == (64, "row")


def test_clear_button_empties_the_scene(viewer):
    viewer.add_cube()
    viewer.add_four_cubes()
    click(viewer, "clear")
    assert viewer.bodies == [] and viewer.sim is None and viewer.num_particles == 0
    viewer.step()  # an empty scene still animates


def test_time_step_buttons_change_dt_by_the_documented_factor(viewer):
    viewer.add_cube()
    dt = viewer.params.dt
    click(viewer, "faster")
    assert viewer.sim.params.dt == pytest.approx(dt * TIME_STEP_FACTOR)
    click(viewer, "slower")
    click(viewer, "slower")
    assert viewer.sim.params.dt == pytest.approx(dt / TIME_STEP_FACTOR)
    viewer.add_cube()  # bodies created later use the current time step
    assert viewer.sim.params.dt == pytest.approx(dt / TIME_STEP_FACTOR)


def test_size_buttons_scale_masses_and_springs(viewer):
    mass_size, spring_width = viewer.renderer.mass_size, viewer.renderer.spring_width
    click(viewer, "bigger_masses")
    click(viewer, "thinner_springs")
    assert viewer.renderer.mass_size == pytest.approx(mass_size * SIZE_FACTOR)
    assert viewer.renderer.spring_width == pytest.approx(spring_width / SIZE_FACTOR)


def test_style_button_switches_the_view(viewer):
    click(viewer, "style")
    assert viewer.renderer.style == "shaded"
    click(viewer, "style")
    assert viewer.renderer.style == "springs"


def test_sliders_change_mass_and_spring_constants_of_the_simulation(viewer):
    viewer.add_cube()
    viewer.set_slider("mass", 2.5)
    viewer.set_slider("k_regular", 1e3)
    viewer.set_slider("k_face", 1e2)
    viewer.set_slider("k_diagonal", 1e4)
    viewer.set_slider("damping", 7.0)
    viewer.set_slider("drag", 0.5)
    np.testing.assert_allclose(viewer.sim.mass, [2.5])
    np.testing.assert_allclose(viewer.sim.stiffness, [[1e3, 1e2, 1e4]])
    assert viewer.sim.params.damping == pytest.approx(7.0)
    assert viewer.sim.params.drag == pytest.approx(0.5)


def test_stiffness_sliders_show_the_applied_value_in_newtons_per_metre(viewer):
    viewer.add_cube()
    assert viewer.sliders["k_regular"].valtext.get_text() == "2,000 N/m"  # the default
    # The track spans 10 to 100,000 N/m on a log scale: three quarters along is 10,000 N/m.
    click_at(viewer, viewer.sliders["k_regular"].ax, 0.75)
    applied = viewer.sim.stiffness[0, SpringType.REGULAR]
    assert applied == pytest.approx(1e4, rel=0.02)
    assert viewer.sliders["k_regular"].valtext.get_text() == f"{applied:,.0f} N/m"
    assert viewer.slider_value("k_regular") == pytest.approx(applied)


def test_sliders_follow_values_set_by_methods(viewer):
    viewer.set_stiffness(k_face=500.0)
    viewer.set_mass(3.0)
    assert viewer.sliders["k_face"].valtext.get_text() == "500 N/m"
    assert viewer.slider_value("k_face") == pytest.approx(500.0)
    assert viewer.sliders["mass"].valtext.get_text() == "3 kg"


def test_methods_change_mass_and_spring_constants(viewer):
    viewer.add_cube()
    viewer.set_mass(3.0)
    viewer.set_stiffness(k_face=500.0)
    np.testing.assert_allclose(viewer.sim.mass, [3.0])
    np.testing.assert_allclose(viewer.sim.stiffness[0, 1], 500.0)


def test_stepping_advances_the_physics(viewer):
    viewer.add_cube()
    height = viewer.sim.centroid()[0, 1]
    for _ in range(5):
        viewer.step()
    assert viewer.time == pytest.approx(5 * viewer.substeps_per_frame * viewer.params.dt)
    assert viewer.sim.time[0] > 0
    assert viewer.sim.centroid()[0, 1] < height


def test_every_button_shows_its_key(viewer):
    for name, label, keys, _, _ in CONTROLS:
        assert viewer.buttons[name].label.get_text() == f"{label} ({keys[0]})"


def legend_entries(viewer):
    """(labels, RGB colours) of the spring-colour legend."""
    labels = [text.get_text() for text in viewer.legend.get_texts()]
    colors = [to_rgb(handle.get_color()) for handle in viewer.legend.legend_handles]
    return labels, np.array(colors)


def test_legend_names_the_spring_type_colours(viewer):
    labels, colors = legend_entries(viewer)
    assert [label.split()[0] for label in labels] == ["REGULAR", "FACE", "DIAGONAL"]
    np.testing.assert_allclose(colors, SPRING_TYPE_COLORS[list(SpringType)])
    assert "type" in viewer.legend.get_title().get_text()


def test_strain_colouring_has_its_own_legend(viewer):
    press(viewer, "s")
    assert viewer.renderer.spring_colors == "strain"
    labels, colors = legend_entries(viewer)
    assert labels == ["compressed 20 % or more", "at rest", "stretched 20 % or more"]
    np.testing.assert_allclose(colors, strain_colors(np.array([-1.0, 0.0, 1.0])))
    click(viewer, "colors")
    assert viewer.renderer.spring_colors == "type"
    assert legend_entries(viewer)[0][0].startswith("REGULAR")


def test_real_time_factor_is_measured_over_the_recent_window():
    clock = FakeClock()
    viewer = Viewer(frame_size=(160, 120), clock=clock)
    try:
        viewer.add_cube()
        assert viewer.real_time_factor is None
        assert "measuring" in viewer.rate_text.get_text()
        frame_time = viewer.substeps_per_frame * viewer.params.dt  # simulated s per frame
        for _ in range(20):  # half real time: each frame takes twice its simulated time
            clock.now += 2 * frame_time
            viewer.step()
        factor, span = viewer.real_time_factor
        assert factor == pytest.approx(0.5)
        assert RATE_WINDOW <= span < RATE_WINDOW + 2 * frame_time + 1e-9
        text = viewer.rate_text.get_text()
        assert "real-time factor: 0.50" in text and "simulated s per wall-clock s" in text
        assert f"last {span:.1f} s" in text
        for _ in range(10):  # now a quarter of real time: the older frames leave the window
            clock.now += 4 * frame_time
            viewer.step()
        assert viewer.real_time_factor[0] == pytest.approx(0.25)
        assert "real-time factor: 0.25" in viewer.rate_text.get_text()
    finally:
        viewer.quit()


def test_viewer_without_a_display_says_what_is_missing_and_fails():
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    result = subprocess.run([sys.executable, "-m", "msenv.render.viewer"], env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    message = result.stderr
    assert "cannot open the viewer window" in message
    assert "DISPLAY and WAYLAND_DISPLAY are unset" in message
    assert "xvfb-run" in message and "MPLBACKEND" in message
    assert result.stdout == ""


def test_every_button_has_a_key_listed_in_the_instructions(viewer):
    text = instructions()
    for name, label, keys, _, _ in CONTROLS:
        assert f"{label}: {' or '.join(keys)}" in text
    press(viewer, "c")
    press(viewer, "f")
    assert len(viewer.bodies) == 2
    press(viewer, "i")
    assert viewer.instructions_shown
    click(viewer, "instructions")
    assert not viewer.instructions_shown


def test_quit_closes_the_viewer(viewer):
    import matplotlib.pyplot as plt

    number = viewer.figure.number
    click(viewer, "quit")
    assert viewer.closed
    assert not plt.fignum_exists(number)


def test_screenshot_is_saved(viewer, tmp_path):
    viewer.add_cube()
    viewer.add_four_cubes()
    for _ in range(3):
        viewer.step()
    path = viewer.screenshot(tmp_path / "viewer.png")
    from PIL import Image

    with Image.open(path) as image:
        assert image.format == "PNG"
        assert image.size == (1000, 660)


def window_pixels(viewer):
    """(H, W, 4) copy of what the window's canvas shows."""
    return np.asarray(viewer.figure.canvas.buffer_rgba()).copy()


@pytest.mark.parametrize("instructions_shown", [False, True])
def test_a_frame_redraws_only_the_scene_and_shows_what_a_full_draw_would(viewer,
                                                                        instructions_shown):
    viewer.add_cube()
    if instructions_shown:
        press(viewer, "i")  # the list stays on top of the scene
    draws = viewer.full_draws
    for _ in range(3):
        viewer.step()
    assert viewer.full_draws == draws  # blitted: the widgets were not drawn again
    blitted = window_pixels(viewer)
    viewer.figure.canvas.draw()
    assert viewer.full_draws == draws + 1
    np.testing.assert_array_equal(blitted, window_pixels(viewer))
    press(viewer, "]")  # a control draws the whole window
    assert viewer.full_draws == draws + 2


def test_screenshot_shows_the_window_as_drawn(viewer, tmp_path):
    from PIL import Image

    viewer.add_cube()
    for _ in range(3):
        viewer.step()
    shown = window_pixels(viewer)
    with Image.open(viewer.screenshot(tmp_path / "viewer.png")) as image:
        saved = np.asarray(image.convert("RGBA"))
    np.testing.assert_array_equal(saved, shown)
    viewer.step()  # and the animation goes on after it
    assert viewer.full_draws >= 1


def test_human_window_shows_frames_and_closes():
    import matplotlib.pyplot as plt

    from msenv.render.viewer import HumanWindow

    window = HumanWindow()
    frame = np.zeros((48, 64, 3), dtype=np.uint8)
    window.show(frame)
    window.show(frame + 100)
    np.testing.assert_array_equal(window._image.get_array(), frame + 100)
    number = window.figure.number
    window.close()
    assert not plt.fignum_exists(number)
